"""Peer simulators, run in the same process (issue 24): the native TorchRL env against VMAS, and
the PettingZoo env against a textbook ParallelEnv.

- ``native/{loop}/B256/N20/k1``: the native TorchRL env
  (:func:`~benchmarks.throughput.torchrl_env.measure_native`);
- ``peer/vmas/{scenario}/{loop}``: VMAS (the ``vmas`` package) through TorchRL's ``VmasEnv`` on
  CPU, 256 envs x 20 agents, continuous actions drawn from its spec, no horizon;
- ``peer/native_over_vmas/{scenario}/{loop}`` (:func:`native_over_vmas_row`): native robot-steps/s
  over VMAS's, for scenarios dispersion and flocking, ``loop`` "rollout" (``env.rollout``) and
  "step" (``env.step`` by hand, about twice as fast as a rollout, which stacks its data);
- ``peer/pettingzoo_textbook_over_ours/N20``
  (:func:`benchmarks.throughput.pettingzoo.measure_pettingzoo_floor`).

Both TorchRL envs run on one numba and one torch thread (the trainers' setting: with 2 + 2 on
2 cores their OpenMP pools contend and the native env runs ~10x slower; VMAS too is no faster
on 2 torch threads here), one right after the other with the same loop
(:func:`~benchmarks.throughput.torchrl_env.torchrl_rate`). Without VMAS (``pip install
".[peers]"``) or TorchRL, the rows that need them say ``unavailable`` and the rest runs.
"""

from __future__ import annotations

import importlib.util
import warnings
from typing import Any

from benchmarks.throughput.harness import rate_of, ratio_row, result_row, unavailable_row
from benchmarks.throughput.pettingzoo import measure_pettingzoo_floor
from benchmarks.throughput.targets import PEER_AGENTS, PEER_ENVS, VMAS_SCENARIOS
from swarm_ta_env.sim.threaded.limit import thread_limit

INSTALL_HINT = 'pip install ".[peers]"'
PEER_THREADS = 1  # numba and torch threads of both TorchRL envs


def missing_peers() -> str | None:
    """Why the VMAS rows cannot run here (None: torch, torchrl and vmas are importable)."""
    for module in ("torch", "torchrl", "vmas"):
        if importlib.util.find_spec(module) is None:
            return f"{module} is not installed: {INSTALL_HINT}"
    return None


def measure_vmas(scenario: str, loop: str, *, num_envs: int = PEER_ENVS, n_agents: int = PEER_AGENTS,
                 seconds: float = 2.0, min_calls: int = 1, repeats: int = 3,
                 threads: int = PEER_THREADS) -> dict[str, Any]:
    """Robot-steps per second of VMAS scenario ``scenario`` through TorchRL's ``VmasEnv`` on CPU
    (``num_envs`` envs x ``n_agents`` agents, random continuous actions,
    :func:`~benchmarks.throughput.torchrl_env.torchrl_rate`'s ``loop``, ``repeats`` windows of
    at least ``min_calls`` calls: one rollout of VMAS takes seconds) on ``threads`` torch and
    numba threads."""
    from torchrl.envs.libs.vmas import VmasEnv

    from benchmarks.throughput.torchrl_env import torchrl_rate

    with thread_limit(threads) as used, warnings.catch_warnings():
        warnings.simplefilter("ignore")  # VMAS warns about gym's deprecation at import
        env = VmasEnv(scenario, num_envs=num_envs, n_agents=n_agents, continuous_actions=True,
                      max_steps=None, device="cpu", seed=0)
        t = torchrl_rate(env, loop, seconds=seconds, min_calls=min_calls, repeats=repeats)
    return result_row(f"peer/vmas/{scenario}/{loop}",
                      f"VMAS {scenario} via TorchRL VmasEnv (CPU), env.{loop}", path="vmas",
                      B=num_envs, N=n_agents, rate=t["robot_steps_per_s"],
                      unit="robot-steps/s", wall_s=t["wall_s"], cpu_s=t["cpu_s"], scenario=scenario,
                      loop=loop, windows=t["robot_steps_windows"], **used)


def native_over_vmas_row(native: dict[str, Any], vmas: dict[str, Any]) -> dict[str, Any]:
    """Native robot-steps/s over VMAS's for the same loop and size (unit ``ratio``; the target
    of :data:`~benchmarks.throughput.targets.RATIO_TARGETS` applies to dispersion, rollout)."""
    scenario, loop = vmas["scenario"], vmas["loop"]
    return ratio_row(
        f"peer/native_over_vmas/{scenario}/{loop}",
        f"native TorchRL env / VMAS {scenario}, env.{loop}, {vmas['B']} envs x {vmas['N']}",
        rate_of(f"native TorchRL env, env.{loop}", native["rate"], "robot-steps/s"),
        rate_of(f"VMAS {scenario} (CPU), env.{loop}", vmas["rate"], "robot-steps/s"),
        path="vmas", B=vmas["B"], N=vmas["N"], wall_s=native["wall_s"] + vmas["wall_s"],
        cpu_s=native["cpu_s"] + vmas["cpu_s"])


def run_peers(*, quick: bool = False, seconds: float = 1.5) -> list[dict[str, Any]]:
    """Every row of the module docstring; ``quick``: the rollout loop and dispersion only, one
    timed window per rate (else the best of 3). ``seconds``: wall time per row (at least
    0.3 s; a VMAS rollout of 100 steps alone takes several)."""
    secs = max(seconds, 0.3)
    repeats = 1 if quick else 3
    loops = ("rollout",) if quick else ("rollout", "step")
    scenarios = VMAS_SCENARIOS[:1] if quick else VMAS_SCENARIOS
    rows = [measure_pettingzoo_floor(20, seconds=secs)]
    reason = missing_peers()
    if reason is not None:
        return rows + [unavailable_row(f"peer/native_over_vmas/{s}/{lp}", f"native TorchRL env / VMAS {s}, "
                                       f"env.{lp}", reason, path="vmas", unit="ratio", B=PEER_ENVS,
                                       N=PEER_AGENTS) for s in scenarios for lp in loops]
    from benchmarks.throughput.torchrl_env import measure_native

    for loop in loops:
        native = measure_native(PEER_ENVS, PEER_AGENTS, loop=loop, seconds=secs, min_steps=1,
                                repeats=repeats, numba_threads=PEER_THREADS, torch_threads=PEER_THREADS)
        rows.append(native)
        for scenario in scenarios:
            vmas = measure_vmas(scenario, loop, seconds=secs, repeats=repeats)
            rows += [vmas, native_over_vmas_row(native, vmas)]
    return rows
