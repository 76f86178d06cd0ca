"""``rl_vs_ee``: learned policies against the paper's four EE algorithms, set up as cooperative
MARL is done.

    swarm-ta rl-vs-ee --out DIR/rl_vs_ee [--quick] [--retrain] [--workers 2]

Three parts (defaults: :class:`MarlBenchmarkConfig`):

- **The grid** on scenario 2 at w = 0.5: MAPPO and IPPO (TorchRL) trained on each training
  reward {individual Pi_n, team T, difference D_n} (:mod:`swarm_ta_env.envs.rewards`) x each
  symmetry breaker {no code, a random per-robot code, an evenly spaced code, one parameter set
  per robot} (:mod:`agents.learned.codes`), plus CMA-ES neuroevolution of one shared MLP on team
  fitness, without and with the evenly spaced code (:mod:`agents.learned.neuroevo`). Every model
  gets the same budget in robot transitions (one robot control loop each; an ES generation
  counts popsize x episode loops x N). The grid's policies act on the genome only (y = +1,
  rho = 0): the question is whether a learned controller splits the swarm's genomes.
- **The control cell**, scenario 1 at w = 0.5 (one genome is nearly optimal there): MAPPO with
  the three rewards, without and with the even code, and both CMA-ES variants.
- **Regime (b)**: models trained on random landscapes only (:mod:`agents.learned.landscapes`),
  tested on the six paper cells beside EE, which adapts online.

Every model is tested like the EE algorithms, through :func:`agents.loop.run_episodes` in the
paper's async mode (60 s, 20 seeds, the same seeds for every policy), with its mean action and
with actions sampled from its Gaussian (``mode``; CMA-ES policies are deterministic). The
analytic answer (:mod:`swarm_ta_env.pareto.deviation`: is the consensus a local optimum under a
one-robot deviation, and what each reward pays the deviating robot) heads the section.

Training and testing run in a pool of ``workers`` processes, one torch and one numba thread each.
Outputs in DIR: ``rl_vs_ee.md`` (the section ``swarm-ta report`` includes when DIR is
``RESULTS/rl_vs_ee``), ``rl_vs_ee.png``, ``rl_vs_ee_curves.png``, ``rl_vs_ee_runs.csv``,
``rl_vs_ee_summary.csv``, ``rl_vs_ee_training.json`` and the models under ``DIR/models``
(reused while their settings match, unless ``--retrain``: an interrupted run resumes).
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass
from multiprocessing import get_context
from pathlib import Path
from typing import Any

from agents.registry import PAPER_ALGORITHMS
from benchmarks.experiments import rl_vs_ee_marl_report as R
from benchmarks.experiments.rl_vs_ee_jobs import Budget, Variant, eval_job, policy_name, train_job
from swarm_ta_env.config import check_range
from swarm_ta_env.envs.rewards import REWARD_MODES

CELLS: tuple[tuple[str, float], ...] = tuple(
    (s, w) for s in ("scenario1", "scenario2") for w in (0.2, 0.5, 0.8)
)
SYMMETRIES = ("none", "random", "even", "unshared")


def _grid_variant(algo: str, reward: str, symmetry: str) -> Variant:
    code = "none" if symmetry == "unshared" else symmetry
    return Variant("marl", algo, False, code, reward, symmetry != "unshared")


VARIANTS: dict[str, Variant] = {
    # the earlier set-up (individual reward, one shared network), kept by name
    "sb3_ppo": Variant("sb3", "ppo"),
    "mappo_msg": Variant("marl", "mappo", True),
    "mappo_genome": Variant("marl", "mappo", False),
    "ippo_msg": Variant("marl", "ippo", True),
    "ippo_genome": Variant("marl", "ippo", False),
    "mappo_code": Variant("marl", "mappo", True, "random"),
    # the cooperative grid
    **{
        f"{a}_{r}_{s}": _grid_variant(a, r, s)
        for a in ("mappo", "ippo")
        for r in REWARD_MODES
        for s in SYMMETRIES
    },
    "cmaes_team_none": Variant("cmaes", "cmaes", False, "none", "team"),
    "cmaes_team_even": Variant("cmaes", "cmaes", False, "even", "team"),
}
GRID = tuple(n for n in VARIANTS if n.startswith(("mappo_", "ippo_", "cmaes_")) and n.count("_") == 2)
CONTROL = (
    *(f"mappo_{r}_{s}" for r in REWARD_MODES for s in ("none", "even")),
    "cmaes_team_none",
    "cmaes_team_even",
)
RANDOM = ("mappo_individual_none", "mappo_difference_even")
MODES = ("mean", "sampled")


@dataclass(frozen=True)
class MarlBenchmarkConfig:
    """Sizes of the benchmark (defaults: the full run, about 40 min on 2 cores). Budgets are
    robot transitions; a MARL iteration is n_envs x rollout_steps x n_robots of them."""

    seeds: int = 20
    duration_s: float = 60.0
    train_duration_s: float = 60.0
    marl_iterations_fixed: int = 100
    marl_iterations_random: int = 200
    n_envs: int = 16
    rollout_steps: int = 50
    n_robots: int = 20
    cmaes_popsize: int = 12
    cmaes_episode_s: float = 20.0
    cmaes_hidden: int = 16
    train_seed: int = 0
    grid_cells: tuple[tuple[str, float], ...] = (("scenario2", 0.5),)
    grid_variants: tuple[str, ...] = GRID
    control_cells: tuple[tuple[str, float], ...] = (("scenario1", 0.5),)
    control_variants: tuple[str, ...] = CONTROL
    random_variants: tuple[str, ...] = RANDOM
    random_cells: tuple[tuple[str, float], ...] = CELLS
    workers: int = 2

    def __post_init__(self) -> None:
        check_range("seeds", self.seeds, 2, integer=True)
        for name in (
            "marl_iterations_fixed",
            "marl_iterations_random",
            "n_envs",
            "rollout_steps",
            "cmaes_popsize",
            "cmaes_hidden",
            "workers",
        ):
            check_range(name, getattr(self, name), 1, integer=True)
        check_range("n_robots", self.n_robots, 2, integer=True)
        check_range("duration_s", self.duration_s, 1.0)
        check_range("train_duration_s", self.train_duration_s, 1.0)
        check_range("cmaes_episode_s", self.cmaes_episode_s, 1.0)
        for v in (*self.grid_variants, *self.control_variants, *self.random_variants):
            if v not in VARIANTS:
                raise ValueError(f"unknown variant {v!r}; known: {', '.join(VARIANTS)}")
        for v in self.random_variants:
            if VARIANTS[v].trainer == "cmaes":
                raise ValueError(f"variant {v!r} trains on one cell; random landscapes need MARL or SB3")

    def budget(self, random: bool) -> Budget:
        """The training sizes of a cell model (``random``: a random-landscape model)."""
        return Budget(
            self.marl_iterations_random if random else self.marl_iterations_fixed,
            self.n_envs,
            self.rollout_steps,
            self.train_duration_s,
            self.n_robots,
            self.cmaes_popsize,
            self.cmaes_episode_s,
            self.cmaes_hidden,
            self.train_seed,
        )


QUICK = MarlBenchmarkConfig(
    seeds=4,
    duration_s=20.0,
    train_duration_s=20.0,
    marl_iterations_fixed=4,
    marl_iterations_random=4,
    n_envs=4,
    rollout_steps=25,
    cmaes_popsize=6,
    cmaes_episode_s=10.0,
    grid_variants=("mappo_individual_none", "mappo_team_even", "ippo_difference_unshared", "cmaes_team_even"),
    control_variants=("mappo_difference_even",),
    random_variants=("mappo_msg",),
    random_cells=(("scenario2", 0.5),),
)


def _jobs(cfg: MarlBenchmarkConfig) -> list[tuple[str, tuple[str, float] | None]]:
    """(variant, cell) of every model to train (cell None: random landscapes)."""
    jobs = [(v, c) for c in cfg.grid_cells for v in cfg.grid_variants]
    jobs += [(v, c) for c in cfg.control_cells for v in cfg.control_variants if (v, c) not in jobs]
    return jobs + [(v, None) for v in cfg.random_variants]


def _key(variant: str, cell: tuple[str, float] | None) -> tuple[str, str]:
    return variant, "random" if cell is None else f"{cell[0]} w={cell[1]:g}"


def _pool(workers: int) -> ProcessPoolExecutor:
    return ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn"))


def _completed(futures: dict[Any, Any], what: str, progress: bool) -> Iterator[tuple[Any, Any]]:
    """(tag, result) of each future of ``futures`` (future -> tag) as it completes, with a bar."""
    from tqdm import tqdm

    for fut in tqdm(as_completed(futures), total=len(futures), desc=f"rl-vs-ee: {what}", unit=what[:-1],
                    disable=not progress):
        yield futures[fut], fut.result()


def run_rl_vs_ee_marl(
    out: str | Path,
    config: MarlBenchmarkConfig | None = None,
    *,
    retrain: bool = False,
    progress: bool = True,
) -> dict[str, Any]:
    """Train (or reuse) every model, test everything, write the outputs (module docstring)."""
    cfg = config or MarlBenchmarkConfig()
    out = Path(out)
    models = out / "models"
    models.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    jobs = _jobs(cfg)
    trained: dict[tuple[str, str], tuple[str, dict[str, Any]]] = {}
    with _pool(cfg.workers) as pool:
        futures = {
            pool.submit(train_job, v, VARIANTS[v], c, cfg.budget(c is None), str(models), retrain): (v, c)
            for v, c in jobs
        }
        for (v, c), (_, path, info) in _completed(futures, "models", progress):
            trained[_key(v, c)] = (path, info)
        train_wall = time.perf_counter() - t0
        trained = {_key(v, c): trained[_key(v, c)] for v, c in jobs}  # the config's order, not completion's
        evals = []
        cells = list(dict.fromkeys([*cfg.grid_cells, *cfg.control_cells, *cfg.random_cells]))
        for scen, w in cells:
            for a in PAPER_ALGORITHMS:
                evals.append((a, "-", "EE (no training)", a, {}, scen, w, None))
            for (v, key), (path, info) in trained.items():
                if key not in ("random", f"{scen} w={w:g}"):
                    continue
                regime = "(b) random landscapes" if key == "random" else "(a) this cell"
                var = VARIANTS[v]
                modes = ("mean",) if var.trainer == "cmaes" else MODES
                for mode in modes:
                    kw = {} if var.trainer == "cmaes" else {"deterministic": mode == "mean"}
                    info_v = {**info, "symmetry": var.symmetry}
                    evals.append((v, mode, regime, policy_name(var, Path(path)), kw, scen, w, info_v))
        futures2 = {pool.submit(eval_job, *e[:7], cfg.seeds, cfg.duration_s, e[7]): i
                    for i, e in enumerate(evals)}
        rows: list[dict[str, Any]] = []
        for _, result in _completed(futures2, "tests", progress):
            rows.extend(result)
    order = {(e[0], e[1], e[2], e[5], e[6]): i for i, e in enumerate(evals)}
    rows.sort(
        key=lambda r: (order[(r["algorithm"], r["mode"], r["regime"], r["scenario"], r["w"])], r["seed"])
    )
    wall = time.perf_counter() - t0
    training = {f"{v} / {k}": info for (v, k), (_, info) in trained.items()}
    paths = R.write_outputs(out, rows, training, asdict(cfg), wall, train_wall)
    return {"rows": rows, "training": training, "paths": paths, "wall_s": wall}
