"""CMA-ES on team fitness: evolve one MLP shared by every robot (:mod:`.policy`).

Each generation CMA-ES (the ``cma`` package, ask / tell) proposes ``popsize`` parameter
vectors; every candidate runs ``episodes_per_candidate`` episodes, and the whole population
runs in ONE batch of the common loop (:func:`agents.loop.run_episodes`, engine path): env b
is candidate b // episodes_per_candidate on episode seed ``seeds[b % episodes_per_candidate]``.

- Fitness = team fitness = the episode's ``mean_total`` (the noise-free F(t) = (1 - w) L(t) +
  w G(t) of :mod:`swarm_ta_env.sim.metrics`, averaged over the ticks), averaged over the
  candidate's episodes. CMA-ES minimises, so it is told -fitness. No robot's own reward plays
  any part: selection acts on the group's performance only (Ferrante et al. 2015).
- Common random numbers: all candidates of one generation see the same episode seeds (so the
  same initial genomes, motion and codes); every generation draws fresh seeds from ``seed``.
- Reproducible: CMA-ES samples from its own ``np.random.Generator`` seeded by ``seed`` (its
  ``randn`` option), not through its ``seed`` option, which would reseed numpy's *global*
  generator; the same seed gives the same weights bit for bit.
- The initial mean is the identity policy (every robot keeps its genome) with live hidden
  units: W1 ~ N(0, 1 / F) drawn from ``seed``, b1 = w2 = b2 = 0 (:func:`initial_mean`). At
  all-zero weights every hidden unit is 0, so only b2 (a drift of every genome, harmful) acts
  to first order and CMA-ES has to find the rest at second order; with random hidden features
  w2 acts linearly from the first generation. Measured on Scenario 1, w = 0 (N = 20, 10 s,
  popsize 16): population mean team fitness 4-8 instead of 1-3 in the first generations.
- sigma0 defaults to 0.1: a robot applies its network at every loop (~600 per 60 s episode)
  and the residual accumulates, so a constant output of 0.1 drives every genome to 0 or 1
  within seconds. Measured on the same cell after 10 generations: the mean policy reached
  16-19 (of 20) with sigma0 = 0.1, 9-10 with 0.5 (identity: 6.15).

Robot transitions (the budget's unit, comparable with MAPPO / IPPO's env steps x N): one
transition = one control loop of one robot (one decision of the network). A generation costs
the loops the engine counts (``loop_rate_hz`` x N x duration, summed over the popsize x
episodes_per_candidate episodes), about popsize x episodes_per_candidate x N x duration_s /
loop_mean_s in async mode (duration_s / control_period_s in sync mode). Generations run while
the transitions counted so far are below the budget minus half a generation's expected count,
so the run stops at the generation boundary nearest the budget.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from agents.learned.neuroevo.model_file import WEIGHT_KINDS, save_model
from agents.learned.neuroevo.network import NetworkSettings
from swarm_ta_env.config import WorldConfig, check_choice, check_range
from swarm_ta_env.scenarios import Scenario, make_scenario

if TYPE_CHECKING:
    from agents.learned.neuroevo.policy import NeuroevoPolicy

SEED_STREAM = 0x5EED  # second seed word of the episode-seed stream
CMA_STREAM = 0xC3A  # second seed word of CMA-ES's sampling stream
INIT_STREAM = 0x1417  # second seed word of the initial hidden weights
MAX_SEED = 2**31 - 1  # episode seeds are drawn in [0, MAX_SEED)
DEFAULT_BUDGET = 10_000_000  # robot transitions: 26 generations of 16 x 2 x 60 s episodes (N = 20)


@dataclass
class CMAESResult:
    """What :func:`train_cmaes` produced.

    Attributes:
        mean_weights, best_weights: float64[n_params], the final CMA-ES mean and the best
            candidate evaluated (its ``best_fitness`` is its own noisy 2-episode estimate).
        settings: everything saved with the model (network, cell, options, counts).
        curve: per generation, float64 arrays: ``generation``, ``robot_transitions``
            (cumulative, counted), ``mean_fitness`` and ``best_fitness`` of the population,
            ``best_so_far``, ``sigma`` (CMA-ES step size), ``wall_s`` (cumulative, s).
        wall_s: training wall time (s). robot_transitions: counted transitions in all.
        eval_wall_s: time spent evaluating populations (s). model_path: the file, if saved.
    """

    mean_weights: np.ndarray
    best_weights: np.ndarray
    best_fitness: float
    settings: dict[str, Any]
    curve: dict[str, np.ndarray] = field(default_factory=dict)
    wall_s: float = 0.0
    robot_transitions: int = 0
    eval_wall_s: float = 0.0
    model_path: Path | None = None

    @property
    def network(self) -> NetworkSettings:
        """The evolved network's settings."""
        return NetworkSettings(**self.settings["network"])

    def policy(self, weights: str = "best") -> NeuroevoPolicy:
        """The evolved network as a common-loop policy, with the ``"best"`` (default, as
        :func:`~agents.learned.neuroevo.policy.load_cmaes_policy`) or ``"mean"`` weights."""
        from agents.learned.neuroevo.policy import NeuroevoPolicy  # imports torch

        check_choice("weights", weights, WEIGHT_KINDS)
        theta = self.mean_weights if weights == "mean" else self.best_weights
        return NeuroevoPolicy(theta, self.network, name="cmaes", describe_extra={"weights": weights})


def initial_mean(network: NetworkSettings, seed: int) -> np.ndarray:
    """float64[n_params] CMA-ES start: W1 ~ N(0, 1 / F) (from ``seed``), b1 = w2 = b2 = 0; an
    identity policy (output 0) whose hidden units already respond to the features."""
    F, H = network.n_inputs, int(network.hidden)
    x0 = np.zeros(network.n_params)
    x0[:F * H] = np.random.default_rng([seed, INIT_STREAM]).normal(0.0, 1.0 / np.sqrt(F), F * H)
    return x0


def expected_loops_per_robot(world: WorldConfig) -> float:
    """Expected control loops of one robot in one episode of ``world`` (duration over the mean
    loop length in async mode, over the period in sync mode)."""
    period = world.loop_mean_s if world.control == "async" else world.control_period_s
    return world.n_ticks * world.dt_s / period


def evaluate_population(weights: np.ndarray, network: NetworkSettings, scenario: str | Scenario, w: float,
                        seeds: list[int], world: WorldConfig) -> tuple[np.ndarray, int]:
    """Team fitness float64[P] of P candidates (``weights`` float[P, n_params]), each on the
    episodes ``seeds`` (the same for all: common random numbers), all in one batch; and the
    robot transitions (control loops) the engine counted."""
    from agents.learned.neuroevo.policy import NeuroevoPolicy
    from agents.loop import run_episodes

    weights = np.atleast_2d(np.asarray(weights, dtype=np.float64))
    P, epc = weights.shape[0], len(seeds)
    policy = NeuroevoPolicy(weights, network, episodes_per_candidate=epc)
    env_seeds = [int(s) for s in seeds] * P  # env b -> candidate b // epc, seed seeds[b % epc]
    res = run_episodes(policy, scenario, w, env_seeds, world, batch_size=len(env_seeds),
                       path="engine", optimality_gap=False)
    fitness = res.metrics["mean_total"].reshape(P, epc).mean(axis=1)
    loops = res.metrics["loop_rate_hz"] * world.n_robots * world.n_ticks * world.dt_s
    return fitness, int(np.rint(loops).sum())


def _check(code: str, budget_transitions: int, popsize: int, episodes_per_candidate: int, hidden: int,
           sigma0: float, seed: int, w: float, world: Any) -> None:
    check_range("w", w, 0, 1)
    check_range("popsize", popsize, 2, 4096, integer=True)
    check_range("episodes_per_candidate", episodes_per_candidate, 1, 1024, integer=True)
    check_range("sigma0", sigma0, 0, lo_open=True)
    check_range("seed", seed, 0, integer=True)
    check_range("budget_transitions", budget_transitions, 1, integer=True)
    NetworkSettings(code, hidden)  # validates code and hidden
    if not isinstance(world, WorldConfig):
        raise ValueError(f"world must be a WorldConfig, got {type(world).__name__}")


def train_cmaes(scenario: str | Scenario = "scenario1", w: float = 0.5, *, code: str = "none",
                budget_transitions: int = DEFAULT_BUDGET, popsize: int = 16,
                episodes_per_candidate: int = 2, hidden: int = 16, sigma0: float = 0.1, seed: int = 0,
                world: WorldConfig | None = None, out: str | Path | None = None,
                threads: int | None = 1, progress: bool = False) -> CMAESResult:
    """Evolve one shared MLP by CMA-ES on team fitness (see the module docstring).

    Args:
        scenario, w: the training cell (a scenario name or :class:`Scenario`; w in [0, 1]).
        code: per-robot code input, "none", "even" or "random" (:mod:`agents.learned.codes`).
        budget_transitions: robot transitions (robot control loops) to spend, >= one
            generation's expected count; the run ends at the generation boundary nearest it.
        popsize: candidates per generation, in [2, 4096]. episodes_per_candidate: episodes per
            candidate and generation, in [1, 1024] (the same seeds for every candidate).
        hidden: tanh units of the hidden layer, in [1, 256]. sigma0: initial CMA-ES step size
            (> 0, in weight units, default 0.1; the initial mean is an identity policy).
        seed: seeds CMA-ES's sampling and the episode seeds (>= 0).
        world: the episode world (default: the paper's async world, 60 s, N = 20).
        out: save the model there (``.npz`` appended when missing); None: not saved.
        threads: torch and numba threads while training (restored after); None leaves them.
        progress: a tqdm bar over generations.
    """
    world = world if world is not None else WorldConfig()
    _check(code, budget_transitions, popsize, episodes_per_candidate, hidden, sigma0, seed, w, world)
    scen = make_scenario(scenario)
    network = NetworkSettings(code, hidden)
    per_generation = popsize * episodes_per_candidate * world.n_robots * expected_loops_per_robot(world)
    if budget_transitions < per_generation:
        raise ValueError(f"budget_transitions must be at least one generation, popsize x episodes x N x "
                         f"loops per robot = {per_generation:.0f}, got {budget_transitions}")
    from swarm_ta_env.sim.threaded.limit import thread_limit

    with thread_limit(threads):
        return _train(scen, float(w), network, int(budget_transitions), int(popsize),
                      int(episodes_per_candidate), float(sigma0), int(seed), world, per_generation, out,
                      progress)


def _train(scen: Scenario, w: float, network: NetworkSettings, budget: int, popsize: int, epc: int,
           sigma0: float, seed: int, world: WorldConfig, per_generation: float, out: str | Path | None,
           progress: bool) -> CMAESResult:
    import cma

    sampler = np.random.default_rng([seed, CMA_STREAM])
    episode_seeds = np.random.default_rng([seed, SEED_STREAM])
    opts = {"popsize": popsize, "seed": np.nan, "randn": lambda lam, n: sampler.standard_normal((lam, n)),
            "verbose": -9, "verb_log": 0, "verb_disp": 0}
    es = cma.CMAEvolutionStrategy(initial_mean(network, seed), sigma0, opts)
    curve: dict[str, list[float]] = {k: [] for k in ("generation", "robot_transitions", "mean_fitness",
                                                     "best_fitness", "best_so_far", "sigma", "wall_s")}
    best_w, best_f = initial_mean(network, seed), -np.inf
    used, eval_s, t0 = 0, 0.0, time.perf_counter()
    expected_generations = max(1, math.ceil(budget / per_generation - 0.5))  # the stopping rule below
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=expected_generations, desc=f"cmaes {scen.name} w={w:g} code={network.code}",
                   unit="gen")
    while used < budget - 0.5 * per_generation or not curve["generation"]:
        candidates = np.array(es.ask(), dtype=np.float64)
        seeds = episode_seeds.integers(0, MAX_SEED, size=epc).tolist()
        te = time.perf_counter()
        fitness, loops = evaluate_population(candidates, network, scen, w, seeds, world)
        eval_s += time.perf_counter() - te
        es.tell(list(candidates), (-fitness).tolist())
        used += loops
        k = int(np.argmax(fitness))
        if fitness[k] > best_f:
            best_w, best_f = candidates[k].copy(), float(fitness[k])
        for key, value in (("generation", len(curve["generation"]) + 1), ("robot_transitions", used),
                           ("mean_fitness", float(fitness.mean())), ("best_fitness", float(fitness[k])),
                           ("best_so_far", best_f), ("sigma", float(es.sigma)),
                           ("wall_s", time.perf_counter() - t0)):
            curve[key].append(float(value))
        if bar is not None:
            bar.update(1)
            bar.set_postfix(mean=f"{fitness.mean():.3f}", best=f"{best_f:.3f}")
    if bar is not None:
        bar.close()
    wall = time.perf_counter() - t0
    mean_w = np.array(es.result.xfavorite, dtype=np.float64)  # the distribution mean
    settings = {
        "network": network.to_dict(), "features": network.features().to_dict(),
        "feature_names": network.features().feature_names(), "n_params": network.n_params,
        "scenario": scen.name, "w": w, "n_robots": world.n_robots, "world": world.to_dict(),
        "trained_on": f"{scen.name} w={w:g}", "fitness": "team (episode mean_total)",
        "popsize": popsize, "episodes_per_candidate": epc, "sigma0": sigma0, "seed": seed,
        "budget_transitions": budget, "generations": len(curve["generation"]),
        "robot_transitions": used, "wall_s": wall, "eval_wall_s": eval_s,
        "robot_transitions_per_s": used / eval_s if eval_s > 0 else float("nan"),
        "best_fitness": best_f, "cma_version": cma.__version__,
    }
    arrays = {k: np.asarray(v, dtype=np.float64) for k, v in curve.items()}
    path = None
    if out is not None:
        path = save_model(out, mean_weights=mean_w, best_weights=best_w, settings=settings, curve=arrays)
    return CMAESResult(mean_w, best_w, best_f, settings, arrays, wall, used, eval_s, path)
