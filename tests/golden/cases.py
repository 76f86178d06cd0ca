"""Golden cases: runs whose exact outputs are pinned in ``golden.json`` (see ``record.py``).

Each case is a function returning a list of named arrays; :func:`digest` turns them into a
sha256 of their bytes (float64 / int64 / bool, in the listed order) plus a few readable
numbers. The cases cover every policy, scenarios (noisy, and a user scenario with Python
callables), both message models, sync control, small N, a coarse dt, recorded series and
genomes, the three loop paths, the tick-by-tick engine API, a PettingZoo rollout and the SB3
adapter's transitions.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable

import numpy as np

from agents.loop import run_episodes
from swarm_ta_env import GaussianMixture, Scenario, SwarmEngine, WorldConfig

Arrays = list[tuple[str, np.ndarray]]
SHORT = WorldConfig(duration_s=3.0)
USER = Scenario("user_callable", f=GaussianMixture.of((0.2, 0.15, 1.0), (0.8, 0.1, 0.7)),
                g=lambda xbar: 1.0 - (xbar - 0.4) ** 2)
# f and g use + - * / and abs only, which IEEE 754 rounds the same on every CPU: numpy's float64
# exp is its own code on AVX-512 machines and libm's elsewhere, and the two differ in the last
# bit, so a digest of Pi computed with np.exp would pin the machine, not this code
USER_BOTH = Scenario("user_both", f=lambda x: 1.0 / (1.0 + ((x - 0.3) / 0.1) ** 2),
                     g=lambda xbar: 1.0 - np.abs(xbar - 0.6), noise_std=0.05)


def _canonical(a: np.ndarray) -> np.ndarray:
    a = np.asarray(a)
    if a.dtype == np.bool_:
        return a.astype(np.uint8)
    if np.issubdtype(a.dtype, np.integer):
        return a.astype(np.int64)
    return a.astype(np.float64)


def digest(arrays: Arrays) -> dict[str, object]:
    """sha256 of the named arrays (name, shape and bytes, in order) and their float sums."""
    h = hashlib.sha256()
    sums = {}
    for name, a in arrays:
        c = np.ascontiguousarray(_canonical(a))
        h.update(name.encode())
        h.update(str(c.shape).encode())
        h.update(c.tobytes())
        sums[name] = float(np.sum(c, dtype=np.float64))
    return {"sha256": h.hexdigest(), "sums": sums}


def _episodes(algorithm: str, scenario: str | Scenario = "scenario1", w: float = 0.5,
              seeds: int = 3, world: WorldConfig = SHORT, **kw: object) -> Arrays:
    res = run_episodes(algorithm, scenario, w, seeds, world, optimality_gap=False, **kw)
    out: Arrays = [(k, res.metrics[k]) for k in sorted(res.metrics)]
    if res.series is not None:
        out.append(("series", res.series))
    if res.genomes is not None:
        out.append(("genomes", res.genomes))
    return out


def _engine_rollout(scenario: str | Scenario, world: WorldConfig, n_envs: int, ticks: int) -> Arrays:
    """Tick by tick on SwarmEngine with a deterministic toy policy; every public view per tick."""
    e = SwarmEngine(world, scenario, 0.4, n_envs, record_series=True)
    e.reset(list(range(7, 7 + n_envs)))
    rng = np.random.default_rng(11)
    out: Arrays = []
    for _ in range(ticks):
        fires = e.begin_tick()
        out += [("fires", fires.copy()), ("pi", e.pi.copy()), ("count", e.inbox_count.copy()),
                ("inbox", e.inbox_messages.copy()), ("senders", e.inbox_senders.copy()),
                ("in_range", e.n_in_range.copy()), ("pos", e.positions), ("head", e.headings.copy())]
        shape = fires.shape
        e.end_tick(rng.uniform(0, 1, shape), rng.uniform(-1, 1, shape), rng.normal(0, 1, shape))
    out += [("genomes", e.genomes.copy()), ("y", e.msg_y.copy()), ("rho", e.msg_rho.copy()),
            ("series", e.state.series.copy()), ("time", np.array([e.time_s]))]
    m = e.episode_metrics()
    out += [(k, m[k]) for k in sorted(m)]
    return out


def _pettingzoo_rollout() -> Arrays:
    """200 steps of fixed pseudo-random actions through the raw float64 PettingZoo env."""
    from swarm_ta_env.envs.swarm_task_allocation import SwarmTaskAllocationEnv

    # dtype / action_mode: the first release's float64 observations and [x, y, rho] actions
    env = SwarmTaskAllocationEnv(n_robots=8, scenario="scenario2_noisy", w=0.3, comm_range_m=0.8,
                                 duration_s=3.0, dtype=np.float64, action_mode="raw")
    obs, infos = env.reset(seed=5)
    agents = list(env.possible_agents)
    rng = np.random.default_rng(3)
    out: Arrays = [("obs0", np.stack([obs[a] for a in agents]))]
    for _ in range(200):
        acts = {a: np.array([rng.uniform(0, 1), rng.uniform(-1, 1), rng.normal(0, 2)]) for a in agents}
        obs, rew, term, trunc, infos = env.step(acts)
        out += [("obs", np.stack([obs[a] for a in agents])),
                ("rew", np.array([rew[a] for a in agents])),
                ("term", np.array([term[a] for a in agents])),
                ("trunc", np.array([trunc[a] for a in agents])),
                ("n_in_range", np.array([infos[a]["n_in_range"] for a in agents]))]
    return out


def _sb3_transitions(landscapes: bool) -> Arrays:
    """A few SB3 VecEnv steps (including an episode end and auto-reset) with fixed actions."""
    from agents.learned.landscapes import LandscapeFamily
    from agents.learned.vec_env import SwarmVecEnv

    world = WorldConfig(control="sync", control_period_s=0.1, duration_s=1.0)
    env = SwarmVecEnv("scenario1", 0.5, 3, world, seed=4,
                      landscapes=LandscapeFamily(noise_std=0.05) if landscapes else None)
    out: Arrays = [("obs0", env.reset())]
    rng = np.random.default_rng(2)
    for _ in range(14):  # 10 loops per episode: 9 transitions, then into the next episode
        obs, rew, done, infos = env.step(rng.uniform(-1, 1, (env.num_envs, 1)).astype(np.float32))
        out += [("obs", obs), ("rew", rew), ("done", done)]
        if done.any():
            out += [("terminal", np.stack([i["terminal_observation"] for i in infos])),
                    ("mean_total", np.array([i["mean_total"] for i in infos]))]
    return out


CASES: dict[str, Callable[[], Arrays]] = {
    **{f"policy_{a}": (lambda a=a: _episodes(a)) for a in (
        "static", "random", "individual_random_walk", "baseline_ee", "affinity_ee", "biobjective_ee")},
    "scenario2_snapshot": lambda: _episodes("biobjective_ee", "scenario2", 0.3,
                                            world=SHORT.replace(message_model="snapshot")),
    "affinity_snapshot": lambda: _episodes("affinity_ee", "scenario1", 0.7,
                                           world=SHORT.replace(message_model="snapshot")),
    "noisy_scenario3_2": lambda: _episodes("baseline_ee", "scenario3_2_noisy", 0.5),
    "user_callable_g": lambda: _episodes("biobjective_ee", USER, 0.6),
    "user_callable_fg_snapshot": lambda: _episodes("baseline_ee", USER_BOTH, 0.4,
                                                   world=SHORT.replace(message_model="snapshot")),
    "sync": lambda: _episodes("biobjective_ee", world=SHORT.replace(control="sync")),
    "sync_period": lambda: _episodes("individual_random_walk", "scenario2",
                                     world=SHORT.replace(control="sync", control_period_s=0.2)),
    "n1": lambda: _episodes("biobjective_ee", world=SHORT.replace(n_robots=1)),
    "n2": lambda: _episodes("baseline_ee", world=SHORT.replace(n_robots=2)),
    "n5_user": lambda: _episodes("affinity_ee", USER, world=SHORT.replace(n_robots=5)),
    "dense_small_inbox": lambda: _episodes("biobjective_ee", world=SHORT.replace(
        n_robots=40, arena_side_m=1.0, inbox_capacity=4)),
    "coarse_dt": lambda: _episodes("biobjective_ee", "scenario2", world=WorldConfig(dt_s=0.05,
                                                                                    duration_s=6.0)),
    "record_series_genomes": lambda: _episodes("biobjective_ee", "scenario3_1", 0.5, seeds=2,
                                               record_series=True, record_genomes=True),
    "record_user": lambda: _episodes("individual_random_walk", USER, seeds=2, record_series=True,
                                     record_genomes=True),
    "batched_chunks": lambda: _episodes("baseline_ee", seeds=5, batch_size=2),
    **{f"path_{p}": (lambda p=p: _episodes("biobjective_ee", "scenario2", 0.5, seeds=2,
                                           world=WorldConfig(n_robots=6, duration_s=1.0), path=p,
                                           record_series=True))
       for p in ("fused", "engine", "pettingzoo")},
    "engine_ticks_compiled": lambda: _engine_rollout("scenario1_noisy", WorldConfig(duration_s=1.0), 3, 60),
    "engine_ticks_user": lambda: _engine_rollout(USER_BOTH, WorldConfig(
        duration_s=1.0, message_model="snapshot"), 2, 60),
    "engine_ticks_one": lambda: _engine_rollout("scenario2", WorldConfig(duration_s=1.0,
                                                                         control="sync"), 1, 100),
    "pettingzoo_200": _pettingzoo_rollout,
    "sb3_fixed": lambda: _sb3_transitions(False),
    "sb3_landscapes": lambda: _sb3_transitions(True),
}
