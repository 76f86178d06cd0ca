"""The issues' targets and the measured grids of ``swarm-ta bench``.

Absolute targets (``TARGET_*``) are in the unit of the row's rate and hold on the host they were
set on. Machines change from day to day (issue 24: ``python -m timeit "sum(range(10**6))"``
between 12 and 53 ms on this project's hosts), so the targets that judge speed from now on are
:data:`RATIO_TARGETS`: each compares two rates measured in the same run (or one rate with the
host probe of the same run), so a comparison between two commits or two hosts needs no absolute
figure.
"""

from __future__ import annotations

from typing import Literal, NamedTuple

PATHS = ("engine", "fused")
GRID_B = (1, 64, 1024)
GRID_N = (20, 200, 2000)
QUICK_GRID_B = (1, 64)
QUICK_GRID_N = (20, 200)

# Absolute targets from the issues (same unit as the measurement's rate).
TARGET_STATIC_N20_B1024 = 2e7  # robot-ticks/s, trivial policy, N = 20, B = 1024, both cores
TARGET_EE_N20_B1024 = 1.5e7  # robot-ticks/s, bi-objective EE, N = 20, B = 1024
TARGET_PETTINGZOO = 4e5  # robot-steps/s, one PettingZoo env of 20 robots, random actions (issue 10)
TARGET_NATIVE = 1e6  # robot-steps/s, native TorchRL env, 256 envs x 20 robots, random actions (issue 10)
TARGET_MAPPO_TRANSITIONS = 5e4  # robot transitions/s while training MAPPO on 2 cores (issue 11)
TARGET_COST_RATIO_MAX = 3.0  # cost per robot-tick at N = 2000 over N = 20
TARGET_REAL_TIME_100K = 2.0  # x real time, one swarm of 100,000 robots (issue 12)
TARGET_REPRODUCTION_S_MAX = 300.0  # whole paper reproduction, wall seconds
TARGET_HELP_S_MAX = 0.4  # `swarm-ta --help`, wall seconds in a fresh process
TARGET_RUN_ONE_SEED_S_MAX = 1.0  # `swarm-ta run` of one seed x 0.1 s, wall seconds, fresh process

HOST_REFERENCE_MS = 12.0  # the reference host's probe: host_speed()'s python loop, ms (a Zen 3)
EFFICIENCY_N = (2000, 20_000, 100_000, 1_000_000)  # robots of the efficiency rows (one swarm)
QUICK_EFFICIENCY_N = (2000, 20_000)
EFFICIENCY_THREADS = 2  # numba threads of the efficiency rows (issue 24)
NUMPY_REFERENCE_N = 20_000  # robots of the fused / plain-numpy row (quick: 2,000)
VMAS_SCENARIOS = ("dispersion", "flocking")
PEER_ENVS, PEER_AGENTS = 256, 20  # VMAS against the native TorchRL env: 256 envs x 20 agents


class Target(NamedTuple):
    """One target of ``swarm-ta bench``: ``value`` in ``unit``; ``kind`` "min" (the rate must
    reach it) or "max" (stay at or below it); ``ratio``: whether the row is a ratio of two
    rates measured in the same run (unit "ratio"), else a figure scaled by the run's own host
    probe; ``what`` says which row it judges, ``issue`` where it comes from."""

    value: float
    kind: Literal["min", "max"]
    ratio: bool
    unit: str
    what: str
    issue: str


_REPRODUCTION = Target(180.0, "max", False, "s", "full reproduction (`swarm-ta reproduce`), cold numba "
                       "cache, wall seconds scaled to a 12 ms host (x 12 / probe_ms)", "24")

# row name -> its target (issue 24, part 3)
RATIO_TARGETS: dict[str, Target] = {
    "efficiency/biobjective_ee/N100000": Target(
        0.85, "min", True, "ratio", "in-cache ceiling cost / measured cost, one swarm of 100,000 "
        "robots, bi-objective EE, 2 threads", "24"),
    "efficiency/biobjective_ee/N1000000": Target(
        0.7, "min", True, "ratio", "the same at 1,000,000 robots", "24"),
    "real_time_scaled/biobjective_ee/N100000": Target(
        2.5, "min", True, "ratio", "one swarm of 100,000 robots, real-time factor scaled to a "
        "12 ms host (x probe_ms / 12)", "24"),
    "peer/native_over_vmas/dispersion/rollout": Target(
        25.0, "min", True, "ratio", "native TorchRL env rollout / VMAS dispersion on CPU, "
        "256 envs x 20 agents, same process", "24"),
    "reproduction/cold_scaled": _REPRODUCTION,
    "reproduction_estimate/scaled": _REPRODUCTION._replace(
        what="the in-process estimate of the same, warm kernels, scaled to a 12 ms host"),
}
