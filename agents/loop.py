"""The one common loop: run any policy for a list of seeds, one metrics row per run.

Three paths, chosen by ``path``; all give identical numbers for the same seeds (tested):
- ``"fused"``: a policy with a compiled form (:meth:`agents.base.Policy.compiled` is not None:
  the rule-based ones, or a plug-in's) on a compiled scenario; the whole episode runs inside
  one parallel compiled kernel that calls the same per-environment engine and policy functions
  (the fast path, used by the benchmark runner);
- ``"engine"``: tick by tick on the batched :class:`SwarmEngine`, any :class:`Policy`;
- ``"pettingzoo"``: one environment at a time through ``swarm_task_allocation_v0``, the
  policy reading only the PettingZoo observations.
``"auto"`` picks fused when it can, else engine; :attr:`EpisodeResults.path` says which ran.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from agents.base import LoopView, Policy
from agents.registry import make_policy
from swarm_ta_env.config import WorldConfig, check_choice, check_range
from swarm_ta_env.scenarios import Scenario, make_scenario
from swarm_ta_env.sim.engine import SwarmEngine
from swarm_ta_env.sim.metrics import METRIC_NAMES

PATHS = ("auto", "fused", "engine", "pettingzoo")
SUMMARY_METRICS = (*METRIC_NAMES, "optimality_gap")


def run_fused(engine: SwarmEngine, policy: Policy, until: int | None = None) -> None:
    """Run a reset engine and policy up to tick ``until`` (default: the episode's end) in one
    compiled kernel (:meth:`SwarmEngine.run` of ``policy.compiled()``)."""
    if not engine.compiled:
        raise ValueError("the fused path needs a scenario whose f and g are GaussianMixture objects")
    record = policy.compiled()
    if record is None:
        raise ValueError(f"the fused path needs a policy with a compiled form; {policy.name!r} has "
                         "none (its compiled() is None)")
    engine.run(record, until)


def run_engine(engine: SwarmEngine, policy: Policy) -> None:
    """Run a reset engine to the end, calling ``policy.act`` every tick."""
    view = LoopView.from_engine(engine)
    while not engine.done:
        engine.begin_tick()
        engine.end_tick(*policy.act(view))


@dataclass
class EpisodeResults:
    """Results of a list of runs: one entry per seed.

    config: the run settings (world fields, scenario, noise_std, w, algorithm and its params);
    metrics: name -> float64[n_runs] (SPEC section 5 metrics and diagnostics);
    series: float64[n_runs, 4, T] of F, L, G, xbar per tick (when recorded);
    genomes: float64[n_runs, T, N] trajectories (when recorded);
    final_genomes: float64[n_runs, N], every genome at the end of each run (when asked for);
    path: the loop path that ran (``"fused"``, ``"engine"`` or ``"pettingzoo"``).
    """

    config: dict[str, Any]
    seeds: list[int]
    metrics: dict[str, np.ndarray]
    series: np.ndarray | None = None
    genomes: np.ndarray | None = None
    times_s: np.ndarray = field(default_factory=lambda: np.zeros(0))
    final_genomes: np.ndarray | None = None
    path: str = ""

    def rows(self) -> list[dict[str, Any]]:
        """One dict per run: seed, every metric, every config field."""
        return [{"seed": s, **{k: float(v[i]) for k, v in self.metrics.items()}, **self.config}
                for i, s in enumerate(self.seeds)]

    def summary(self) -> dict[str, dict[str, float]]:
        """Mean and 95% t confidence interval of each SPEC metric over the runs."""
        return {k: mean_ci(self.metrics[k]) for k in SUMMARY_METRICS if k in self.metrics}


def mean_ci(values: np.ndarray, level: float = 0.95) -> dict[str, float]:
    """Mean with a two-sided Student-t confidence interval (NaN width for a single run)."""
    v = np.asarray(values, dtype=np.float64)
    mean = float(v.mean())
    if v.size < 2:
        return {"mean": mean, "ci_low": math.nan, "ci_high": math.nan}
    from scipy.special import stdtrit  # the t quantile (what stats.t.ppf calls) without scipy.stats

    half = float(stdtrit(v.size - 1, 0.5 + level / 2) * v.std(ddof=1) / math.sqrt(v.size))
    return {"mean": mean, "ci_low": mean - half, "ci_high": mean + half}


def ci_columns(rows: Sequence[dict[str, Any]], metrics: Iterable[str]) -> dict[str, float]:
    """``{m: mean, m_ci_low, m_ci_high}`` (:func:`mean_ci` over ``rows``) for every metric ``m``
    of ``metrics`` that the rows carry."""
    out: dict[str, float] = {}
    for m in metrics:
        if rows and m in rows[0]:
            ci = mean_ci(np.array([r[m] for r in rows]))
            out.update({m: ci["mean"], f"{m}_ci_low": ci["ci_low"], f"{m}_ci_high": ci["ci_high"]})
    return out


def _seed_list(seeds: int | Iterable[int], seed_offset: int) -> list[int]:
    if isinstance(seeds, (int, np.integer)):
        check_range("seeds", int(seeds), 1, integer=True)
        return list(range(seed_offset, seed_offset + int(seeds)))
    out = [int(s) for s in seeds]
    if not out:
        raise ValueError("seeds must name at least one seed")
    return out


def run_episodes(algorithm: str | Policy, scenario: str | Scenario = "scenario1", w: float = 0.5,
                 seeds: int | Sequence[int] = 20, world: WorldConfig | None = None, *,
                 seed_offset: int = 0, policy_kwargs: dict[str, Any] | None = None,
                 path: str = "auto", batch_size: int = 512, record_series: bool = False,
                 record_genomes: bool = False, optimality_gap: bool = True,
                 progress: bool = False, final_genomes: bool = False) -> EpisodeResults:
    """Run ``algorithm`` on ``scenario`` at weight ``w`` for each seed and collect metrics.

    Args:
        algorithm: a policy name (see :func:`agents.registry.make_policy`) or a Policy.
        scenario: name or Scenario. w: weight of g, in [0, 1].
        seeds: a count K (seeds seed_offset .. seed_offset + K - 1) or explicit seeds.
        world: the world (default :class:`WorldConfig`()).
        policy_kwargs: options of the policy (e.g. ``{"sigma_exp": 0.05}``).
        path: "auto", "fused", "engine" or "pettingzoo" (see the module docstring).
        batch_size: environments stepped together (memory ~ batch_size x N x inbox slots).
        record_series / record_genomes: keep F, L, G, xbar and every genome per tick.
        optimality_gap: add F*(w) - peak_total using the cached exact Pareto front.
        progress: show a tqdm bar over batches.
        final_genomes: keep every robot's final genome (B x N floats, unlike record_genomes).
    """
    check_choice("path", path, PATHS)
    check_range("batch_size", batch_size, 1, integer=True)
    world = world if world is not None else WorldConfig()
    scen = make_scenario(scenario)
    seed_list = _seed_list(seeds, seed_offset)
    policy = make_policy(algorithm, **(policy_kwargs or {}))
    fusable = scen.compiled and policy.compiled() is not None
    if path == "auto":
        path = "fused" if fusable else "engine"
    if path == "fused" and not fusable:
        raise ValueError("path 'fused' needs a policy with a compiled form (Policy.compiled() not "
                         "None) and a GaussianMixture scenario")
    chunks = [seed_list[i:i + batch_size] for i in range(0, len(seed_list), batch_size)]
    if path == "pettingzoo":
        chunks = [[s] for s in seed_list]
    parts: list[tuple[dict[str, np.ndarray], np.ndarray | None, np.ndarray | None]] = []
    finals: list[np.ndarray] = []
    engine: SwarmEngine | None = None
    iterator: Iterable[list[int]] = chunks
    if progress:
        from tqdm import tqdm

        iterator = tqdm(chunks, desc=f"{policy.name} w={w:g}", unit="batch")
    for chunk in iterator:
        if path == "pettingzoo":
            engine = _run_pettingzoo(policy, scen, w, world, chunk[0], record_series, record_genomes)
        else:
            if engine is None or engine.n_envs != len(chunk):
                engine = SwarmEngine(world, scen, w, len(chunk), record_series=record_series,
                                     record_genomes=record_genomes)
            engine.reset(chunk)
            policy.reset(engine.n_envs, engine.n_robots, chunk)
            if path == "fused":
                run_fused(engine, policy)
            else:
                run_engine(engine, policy)
        parts.append((engine.episode_metrics(),
                      engine.state.series.copy() if record_series else None,
                      engine.state.traj.copy() if record_genomes else None))
        if final_genomes:
            finals.append(np.array(engine.genomes, dtype=np.float64))
    assert engine is not None
    metrics = {k: np.concatenate([p[0][k] for p in parts]) for k in parts[0][0]}
    if optimality_gap:
        _add_optimality_gap(metrics, scen, w, world.n_robots)
    describe = getattr(policy, "describe", lambda: {"algorithm": policy.name})
    config = {**engine.config_dict(), **describe()}
    return EpisodeResults(
        config=config, seeds=seed_list, metrics=metrics,
        series=np.concatenate([p[1] for p in parts]) if record_series else None,
        genomes=np.concatenate([p[2] for p in parts]) if record_genomes else None,
        times_s=np.arange(world.n_ticks + 1) * world.dt_s,
        final_genomes=np.concatenate(finals) if final_genomes else None, path=path)


def _add_optimality_gap(metrics: dict[str, np.ndarray], scen: Scenario, w: float, n: int) -> None:
    from swarm_ta_env.pareto import optimality_gap  # the exact front: loaded only when asked for

    metrics["optimality_gap"] = optimality_gap(scen, w, metrics["peak_total"], n)


def view_from_observations(obs: dict[str, np.ndarray], agents: Sequence[str]) -> LoopView:
    """A batch-of-one :class:`LoopView` rebuilt from PettingZoo observations alone
    (layout of :func:`swarm_ta_env.swarm_task_allocation_v0.decode_observation`)."""
    from swarm_ta_env.envs.encoding import N_OWN, N_SLOT, OWN_FIELDS

    rows = np.stack([obs[a] for a in agents])
    n = len(agents)
    own = {name: rows[None, :, k].copy() for k, name in enumerate(OWN_FIELDS)}
    slots = rows[:, N_OWN:].reshape(n, (rows.shape[1] - N_OWN) // N_SLOT, N_SLOT)
    inbox = slots[:, :, :N_SLOT - 1]  # (x_m, Pi_m, y_m, rho_m); the last field is "valid"
    return LoopView(fires=own["acting"] > 0.5, genomes=own["x"], pi=own["pi"], msg_y=own["y"],
                    msg_rho=own["rho"], inbox_count=own["n_neighbours"].astype(np.int32),
                    inbox_messages=np.ascontiguousarray(inbox[None]))


def _run_pettingzoo(policy: Policy, scen: Scenario, w: float, world: WorldConfig, seed: int,
                    record_series: bool, record_genomes: bool) -> SwarmEngine:
    from swarm_ta_env.swarm_task_allocation_v0 import parallel_env

    # float64 raw actions: the policy's (x, y, rho) reach the engine exactly as computed
    env = parallel_env(world=world, scenario=scen, w=w, dtype=np.float64, action_mode="raw",
                       record_series=record_series, record_genomes=record_genomes)
    obs, _ = env.reset(seed=seed)
    agents = list(env.possible_agents)
    policy.reset(1, len(agents), [seed])
    while env.agents:
        x, y, rho = policy.act(view_from_observations(obs, agents))
        actions = {a: np.array([x[0, i], y[0, i], rho[0, i]]) for i, a in enumerate(agents)}
        obs, _, _, _, _ = env.step(actions)
    return env.unwrapped.engine
