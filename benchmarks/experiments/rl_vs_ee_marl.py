"""``rl_vs_ee`` v2: every learned policy against the paper's four EE algorithms, two regimes.

    python -m benchmarks.experiments.rl_vs_ee_marl --out DIR/rl_vs_ee [--quick] [--retrain]

Learned policies (:data:`VARIANTS`), all one network shared by every robot, trained in sync
mode (one decision per control loop) and tested like the EE algorithms in async mode through
:func:`agents.loop.run_episodes`:

- ``sb3_ppo``: today's stable-baselines3 PPO (17 hand-made features, genome only);
- ``mappo_msg`` / ``ippo_msg``: MAPPO (critic on local features + the global state) and IPPO
  (local critic) acting on the whole action [x, y, rho] and seeing the neighbours' (y, rho);
- ``mappo_genome`` / ``ippo_genome``: the same acting on x only (y = +1, rho = 0);
- ``mappo_code``: ``mappo_msg`` plus a per-robot random code drawn at reset (agent-conditioned:
  robots with the same observation may act differently, so a shared policy can split).

Regime (a): one model per cell, trained on that scenario and w. Regime (b): one model per
variant trained on random landscapes (:mod:`agents.learned.landscapes`), tested on every
cell. Every model is tested with its mean action and with actions sampled from its Gaussian
(the ``mode`` column). Same test seeds for everything. Outputs in DIR: ``rl_vs_ee.md`` (the
section ``swarm-ta report`` includes when DIR is ``RESULTS/rl_vs_ee``), ``rl_vs_ee.png``,
``rl_vs_ee_curves.png`` (learning curves), ``rl_vs_ee_runs.csv``, ``rl_vs_ee_summary.csv``,
``rl_vs_ee_training.json`` and the models under ``DIR/models`` (reused unless ``--retrain``).
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from agents.command import run_standalone
from agents.loop import run_episodes
from agents.registry import PAPER_ALGORITHMS
from benchmarks.experiments import rl_vs_ee_marl_report as R
from swarm_ta_env.config import WorldConfig, check_range

CELLS: tuple[tuple[str, float], ...] = tuple((s, w) for s in ("scenario1", "scenario2")
                                             for w in (0.2, 0.5, 0.8))
# variant -> (trainer, algo, messages, code_dim)
VARIANTS: dict[str, tuple[str, str, bool, int]] = {
    "sb3_ppo": ("sb3", "ppo", False, 0),
    "mappo_msg": ("marl", "mappo", True, 0),
    "mappo_genome": ("marl", "mappo", False, 0),
    "ippo_msg": ("marl", "ippo", True, 0),
    "ippo_genome": ("marl", "ippo", False, 0),
    "mappo_code": ("marl", "mappo", True, 1),
}
MODES = ("mean", "sampled")


@dataclass(frozen=True)
class MarlBenchmarkConfig:
    """Sizes of the benchmark (defaults: the full run). Budgets are robot transitions; a MARL
    iteration is n_envs x rollout_steps x 20 of them."""

    seeds: int = 20
    duration_s: float = 60.0
    train_duration_s: float = 60.0
    marl_iterations_fixed: int = 100
    marl_iterations_random: int = 300
    sb3_timesteps_fixed: int = 2_000_000
    sb3_timesteps_random: int = 8_000_000
    n_envs: int = 16
    rollout_steps: int = 50
    train_seed: int = 0
    cells: tuple[tuple[str, float], ...] = CELLS
    variants: tuple[str, ...] = tuple(VARIANTS)

    def __post_init__(self) -> None:
        check_range("seeds", self.seeds, 2, integer=True)
        for name in ("marl_iterations_fixed", "marl_iterations_random", "sb3_timesteps_fixed",
                     "sb3_timesteps_random", "n_envs", "rollout_steps"):
            check_range(name, getattr(self, name), 1, integer=True)
        check_range("duration_s", self.duration_s, 1.0)
        check_range("train_duration_s", self.train_duration_s, 1.0)
        for v in self.variants:
            if v not in VARIANTS:
                raise ValueError(f"unknown variant {v!r}; known: {', '.join(VARIANTS)}")


QUICK = MarlBenchmarkConfig(seeds=5, duration_s=20.0, train_duration_s=20.0, marl_iterations_fixed=10,
                            marl_iterations_random=10, sb3_timesteps_fixed=80_000,
                            sb3_timesteps_random=80_000, n_envs=8, cells=(("scenario2", 0.5),))


def _marl_model(models: Path, cfg: MarlBenchmarkConfig, variant: str, cell: tuple[str, float] | None,
                retrain: bool, progress: bool) -> tuple[Path, dict[str, Any]]:
    """Train (or reuse) one MAPPO / IPPO model; returns its path and training summary."""
    from agents.learned.marl.features import FeatureSettings
    from agents.learned.marl.policy import read_checkpoint
    from agents.learned.marl.train import PPOSettings, train_marl

    _, algo, messages, code_dim = VARIANTS[variant]
    iters = cfg.marl_iterations_random if cell is None else cfg.marl_iterations_fixed
    ppo = PPOSettings(n_envs=cfg.n_envs, rollout_steps=cfg.rollout_steps, iterations=iters,
                      minibatch_frames=max(cfg.n_envs * cfg.rollout_steps // 8, 1))
    path = models / (f"{variant}_random.pt" if cell is None else f"{variant}_{cell[0]}_w{cell[1]:g}.pt")
    if path.is_file() and not retrain:
        ck = read_checkpoint(path)
        if ck["ppo"] == ppo.to_dict() and ck["seed"] == cfg.train_seed:
            return path, _summary(ck)
    world = WorldConfig(control="sync", control_period_s=0.1, duration_s=cfg.train_duration_s)
    res = train_marl(algo, cell[0] if cell else "scenario1", cell[1] if cell else 0.5, out=path, ppo=ppo,
                     seed=cfg.train_seed, features=FeatureSettings(messages=messages, code_dim=code_dim),
                     landscapes="random" if cell is None else None, world=world, progress=progress)
    return path, _summary(res.checkpoint)


def _summary(ck: dict[str, Any]) -> dict[str, Any]:
    steps = ck["ppo"]["iterations"] * ck["ppo"]["n_envs"] * ck["ppo"]["rollout_steps"] * ck["n_robots"]
    return {"trainer": "torchrl", "algo": ck["algo"], "trained_on": ck["trained_on"], "timesteps": steps,
            "wall_s": ck["wall_s"], "transitions_per_s": ck["robot_transitions_per_s"],
            "backend": ck["backend"], "curve": ck["curve"]}


def _sb3_model(models: Path, cfg: MarlBenchmarkConfig, cell: tuple[str, float] | None, retrain: bool,
               progress: bool) -> tuple[Path, dict[str, Any]]:
    """Train (or reuse) today's SB3 PPO model (agents.learned.rl_vs_ee's own cache rules)."""
    from agents.learned.train import learning_curve
    from benchmarks.experiments.rl_vs_ee import BenchmarkConfig, ensure_model

    old = BenchmarkConfig(seeds=cfg.seeds, timesteps_fixed=cfg.sb3_timesteps_fixed,
                          timesteps_random=cfg.sb3_timesteps_random, n_envs=cfg.n_envs,
                          train_seed=cfg.train_seed, duration_s=cfg.train_duration_s)
    path, meta = ensure_model(models, old, cell[0] if cell else None, cell[1] if cell else None,
                               retrain, progress)
    monitor = path.with_name(path.stem + ".monitor.csv")
    curve: dict[str, list[float]] = {"robot_transitions": [], "reward": []}
    if monitor.is_file():
        lc = learning_curve(monitor, meta["n_envs"] * 20)
        steps_per_loop = max(round(cfg.train_duration_s / 0.1) - 1, 1)
        curve = {"robot_transitions": [float(t) for t in lc["timesteps"]],
                 "reward": [float(r) / steps_per_loop for r in lc["reward"]]}
    return path, {"trainer": "sb3", "algo": "ppo", "trained_on": meta["trained_on"],
                  "timesteps": meta["timesteps"], "wall_s": meta["wall_s"],
                  "transitions_per_s": meta["rollout_transitions_per_s"], "backend": "SwarmVecEnv",
                  "curve": curve}


def _policy_name(variant: str, path: Path) -> str:
    return f"{'sb3' if VARIANTS[variant][0] == 'sb3' else 'torchrl'}:{path}"


def run_rl_vs_ee_marl(out: str | Path, config: MarlBenchmarkConfig | None = None, *,
                      retrain: bool = False, progress: bool = True) -> dict[str, Any]:
    """Train (or reuse) every model, test everything on every cell, write the outputs. Runs on
    one torch and one numba thread (:func:`agents.learned.marl.train.thread_limit`)."""
    from agents.learned.marl.train import thread_limit

    with thread_limit(1):
        return _run_all(out, config, retrain, progress)


def _run_all(out: str | Path, config: MarlBenchmarkConfig | None, retrain: bool,
             progress: bool) -> dict[str, Any]:
    cfg = config or MarlBenchmarkConfig()
    out = Path(out)
    models = out / "models"
    models.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    trained: dict[tuple[str, str], tuple[Path, dict[str, Any]]] = {}  # (variant, regime key)
    for variant in cfg.variants:
        for cell in [None, *cfg.cells]:
            key = (variant, "random" if cell is None else f"{cell[0]} w={cell[1]:g}")
            if VARIANTS[variant][0] == "sb3":
                trained[key] = _sb3_model(models, cfg, cell, retrain, progress)
            else:
                trained[key] = _marl_model(models, cfg, variant, cell, retrain, progress)
            if progress:
                print(f"model {key}: {trained[key][1]['wall_s']:.0f} s ({time.perf_counter() - t0:.0f} s "
                      "so far)", file=sys.stderr)
    train_wall = time.perf_counter() - t0
    world = WorldConfig(duration_s=cfg.duration_s)
    rows: list[dict[str, Any]] = []
    for scen, w in cfg.cells:
        runs: list[tuple[str, str, str, str, dict[str, Any]]] = [
            (a, "EE", "EE (no training)", a, {}) for a in PAPER_ALGORITHMS]
        for variant in cfg.variants:
            for regime, key in (("(a) this cell", f"{scen} w={w:g}"), ("(b) random landscapes", "random")):
                path = trained[(variant, key)][0]
                for mode in MODES:
                    runs.append((variant, mode, regime, _policy_name(variant, path),
                                 {"deterministic": mode == "mean"}))
        for name, mode, regime, algorithm, kwargs in runs:
            res = run_episodes(algorithm, scen, w, cfg.seeds, world, policy_kwargs=kwargs,
                               record_genomes=True)
            final = res.genomes[:, -1, :]
            for i, seed in enumerate(res.seeds):
                rows.append({"algorithm": name, "mode": mode if regime != "EE (no training)" else "-",
                             "regime": regime, "scenario": scen, "w": w, "seed": seed,
                             "two_groups": float(R.two_groups(final[i])),
                             **{m: float(res.metrics[m][i]) for m in R.METRICS if m in res.metrics}})
        if progress:
            print(f"tested {scen} w={w:g} ({time.perf_counter() - t0:.0f} s so far)", file=sys.stderr)
    wall = time.perf_counter() - t0
    training = {f"{v} / {k}": info for (v, k), (_, info) in trained.items()}
    paths = R.write_outputs(out, rows, training, asdict(cfg), wall, train_wall)
    return {"rows": rows, "training": training, "paths": paths, "wall_s": wall}


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """``swarm-ta rl-vs-ee`` (v2): the options of :func:`main`."""
    p = sub.add_parser("rl-vs-ee", help="learned policies (SB3 PPO, MAPPO, IPPO, with and without "
                                         "messages) vs the four EE algorithms, two regimes",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    _add_arguments(p)
    p.set_defaults(func=_run)
    return p


def _add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", required=True, metavar="DIR",
                   help="output folder (RESULTS/rl_vs_ee for the report)")
    p.add_argument("--quick", action="store_true", help="smoke-run sizes: scenario 2 at w = 0.5, 5 seeds, "
                                                        "20 s episodes, short training (< 10 min)")
    p.add_argument("--seeds", type=int, default=None, help="test seeds per cell (default 20)")
    p.add_argument("--variants", nargs="+", choices=tuple(VARIANTS), default=None, help="learned policies")
    p.add_argument("--retrain", action="store_true", help="train even where a matching model exists")
    p.add_argument("--no-progress", action="store_true")


def _run(args: argparse.Namespace) -> int:
    cfg = QUICK if args.quick else MarlBenchmarkConfig()
    if args.seeds is not None:
        cfg = replace(cfg, seeds=args.seeds)
    if args.variants:
        cfg = replace(cfg, variants=tuple(args.variants))
    result = run_rl_vs_ee_marl(args.out, cfg, retrain=args.retrain, progress=not args.no_progress)
    print(Path(result["paths"]["markdown"]).read_text())
    print(f"wrote {', '.join(result['paths'].values())} in {result['wall_s']:.0f} s", file=sys.stderr)
    return 0


def main(argv: list[str] | None = None) -> int:
    """``python -m benchmarks.experiments.rl_vs_ee_marl --out DIR [--quick] ...``"""
    return run_standalone("python -m benchmarks.experiments.rl_vs_ee_marl", __doc__, _add_arguments, _run,
                          argv)


if __name__ == "__main__":
    np.seterr(all="ignore")
    sys.exit(main())
