"""The units of work of ``rl_vs_ee`` (:mod:`.rl_vs_ee_marl`): train one model, test one policy
on one cell. Each is a top-level function of plain arguments, so a process pool can run them
(one torch and one numba thread per worker); a trained model is saved next to the settings it
was trained with and reused when they match.

A learned policy is described by a :class:`Variant`: trainer (``sb3``, ``marl``, ``cmaes``),
algorithm, whether it acts on the message fields, its per-robot code
(:mod:`agents.learned.codes`), its training reward (:mod:`swarm_ta_env.envs.rewards`) and whether
the robots share one parameter set.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

PEAK_RADIUS = 0.1  # a robot is "near" a peak of f when its final genome is within this distance
CMAES_EPISODES = 1  # episodes per CMA-ES candidate and generation (the same seeds for every candidate)


@dataclass(frozen=True)
class Variant:
    """One learned policy's set-up (see the module docstring)."""

    trainer: str
    algo: str
    messages: bool = False
    code: str = "none"
    reward: str = "individual"
    share: bool = True

    @property
    def symmetry(self) -> str:
        """How robots that share a policy are told apart: none, random, even, onehot or unshared."""
        return "unshared" if not self.share else self.code


@dataclass(frozen=True)
class Budget:
    """Training sizes shared by every model of a run (robot transitions = robot control loops)."""

    marl_iterations: int
    n_envs: int
    rollout_steps: int
    train_duration_s: float
    n_robots: int
    cmaes_popsize: int
    cmaes_episode_s: float
    cmaes_hidden: int
    seed: int

    @property
    def transitions(self) -> int:
        """Robot transitions of one MARL model: iterations x envs x steps x robots."""
        return self.marl_iterations * self.n_envs * self.rollout_steps * self.n_robots


def model_path(models: Path, name: str, cell: tuple[str, float] | None, suffix: str) -> Path:
    """Where the model of variant ``name`` trained on ``cell`` (None: random landscapes) lives."""
    tag = "random" if cell is None else f"{cell[0]}_w{cell[1]:g}"
    return models / f"{name}_{tag}{suffix}"


def policy_name(v: Variant, path: Path) -> str:
    """The name ``agents.registry.make_policy`` loads the model by."""
    return f"{ {'sb3': 'sb3', 'marl': 'torchrl', 'cmaes': 'cmaes'}[v.trainer] }:{path}"


def train_job(
    name: str, v: Variant, cell: tuple[str, float] | None, budget: Budget, models: str, retrain: bool
) -> tuple[str, str, dict[str, Any]]:
    """Train (or reuse) one model; returns (name, model path, training summary)."""
    from swarm_ta_env.sim.threaded.limit import thread_limit

    with thread_limit(1):
        if v.trainer == "marl":
            path, info = _marl(v, cell, budget, Path(models), name, retrain)
        elif v.trainer == "cmaes":
            path, info = _cmaes(v, cell, budget, Path(models), name, retrain)
        else:
            path, info = _sb3(cell, budget, Path(models), retrain)
    info.update({"variant": name, **asdict(v)})
    return name, str(path), info


def _marl(
    v: Variant, cell: tuple[str, float] | None, b: Budget, models: Path, name: str, retrain: bool
) -> tuple[Path, dict[str, Any]]:
    from agents.learned.codes import code_length
    from agents.learned.marl.features import FeatureSettings
    from agents.learned.marl.policy import read_checkpoint
    from agents.learned.marl.train import PPOSettings, train_marl
    from swarm_ta_env.config import WorldConfig

    ppo = PPOSettings(
        n_envs=b.n_envs,
        rollout_steps=b.rollout_steps,
        iterations=b.marl_iterations,
        minibatch_frames=max(b.n_envs * b.rollout_steps // 8, 1),
    )
    kind = "random" if v.code == "none" else v.code
    feats = FeatureSettings(messages=v.messages, code_dim=code_length(v.code, b.n_robots), code_kind=kind)
    path = model_path(models, name, cell, ".pt")
    if path.is_file() and not retrain:
        ck = read_checkpoint(path)
        if (
            ck["ppo"] == ppo.to_dict()
            and ck["seed"] == b.seed
            and ck.get("reward", "individual") == v.reward
            and ck["features"].get("code_kind", "random") == kind
            and ck["features"]["code_dim"] == feats.code_dim
            and ck["net"].get("share_params", True) == v.share
        ):
            return path, marl_summary(ck)
    world = WorldConfig(
        control="sync", control_period_s=0.1, duration_s=b.train_duration_s, n_robots=b.n_robots
    )
    res = train_marl(
        v.algo,
        cell[0] if cell else "scenario1",
        cell[1] if cell else 0.5,
        out=path,
        ppo=ppo,
        seed=b.seed,
        features=feats,
        landscapes="random" if cell is None else None,
        world=world,
        reward=v.reward,
        share_params=v.share,
        threads=None,
    )
    return path, marl_summary(res.checkpoint)


def marl_summary(ck: dict[str, Any]) -> dict[str, Any]:
    """Training summary of a MARL checkpoint."""
    steps = ck["ppo"]["iterations"] * ck["ppo"]["n_envs"] * ck["ppo"]["rollout_steps"] * ck["n_robots"]
    return {
        "trainer": "torchrl",
        "algo": ck["algo"],
        "trained_on": ck["trained_on"],
        "timesteps": steps,
        "wall_s": ck["wall_s"],
        "transitions_per_s": ck["robot_transitions_per_s"],
        "backend": ck["backend"],
        "curve": ck["curve"],
    }


def _cmaes(
    v: Variant, cell: tuple[str, float] | None, b: Budget, models: Path, name: str, retrain: bool
) -> tuple[Path, dict[str, Any]]:
    from agents.learned.neuroevo.model_file import read_model
    from agents.learned.neuroevo.train import train_cmaes
    from swarm_ta_env.config import WorldConfig

    if cell is None:
        raise ValueError("CMA-ES trains on one cell (no random-landscape regime)")
    path = model_path(models, name, cell, ".npz")
    world = WorldConfig(duration_s=b.cmaes_episode_s, n_robots=b.n_robots)
    want = {"code": v.code, "budget_transitions": b.transitions, "popsize": b.cmaes_popsize,
            "hidden": b.cmaes_hidden, "seed": b.seed, "episodes_per_candidate": CMAES_EPISODES,
            "duration_s": b.cmaes_episode_s}
    if path.is_file() and not retrain:
        model = read_model(path)
        have = _flat(model["settings"])
        if all(have.get(k) == val for k, val in want.items()):
            return path, cmaes_summary(model, cell)
    train_cmaes(cell[0], cell[1], code=v.code, budget_transitions=b.transitions, popsize=b.cmaes_popsize,
                episodes_per_candidate=CMAES_EPISODES, hidden=b.cmaes_hidden, seed=b.seed, world=world,
                out=path, threads=None)
    return path, cmaes_summary(read_model(path), cell)


def _flat(d: dict[str, Any]) -> dict[str, Any]:
    """A nested settings dict flattened to its leaves."""
    out: dict[str, Any] = {}
    for k, val in d.items():
        out.update(_flat(val) if isinstance(val, dict) else {k: val})
    return out


def cmaes_summary(model: dict[str, Any], cell: tuple[str, float]) -> dict[str, Any]:
    """Training summary of a CMA-ES model (its curve's reward: mean team fitness per robot)."""
    c = model["curve"]
    settings = _flat(model["settings"])
    n = float(settings.get("n_robots", 20))
    trans = [float(t) for t in c["robot_transitions"]]
    walls = c.get("wall_s")
    wall = float(walls[-1]) if walls is not None and len(walls) else float("nan")
    fitness = c.get("mean_fitness", c.get("fitness_mean", []))
    return {"trainer": "cmaes", "algo": "cmaes", "trained_on": f"{cell[0]} w={cell[1]:g}",
            "timesteps": int(trans[-1]) if trans else 0, "wall_s": wall,
            "transitions_per_s": (trans[-1] / wall) if trans and wall > 0 else float("nan"),
            "backend": "SwarmEngine (common loop)",
            "curve": {"robot_transitions": trans, "reward": [float(f) / n for f in fitness]}}


def _sb3(
    cell: tuple[str, float] | None, b: Budget, models: Path, retrain: bool
) -> tuple[Path, dict[str, Any]]:
    from agents.learned.train import learning_curve
    from benchmarks.experiments.rl_vs_ee import BenchmarkConfig, ensure_model

    old = BenchmarkConfig(
        seeds=2,
        timesteps_fixed=b.transitions,
        timesteps_random=b.transitions,
        n_envs=b.n_envs,
        train_seed=b.seed,
        duration_s=b.train_duration_s,
    )
    path, meta = ensure_model(
        models, old, cell[0] if cell else None, cell[1] if cell else None, retrain, False
    )
    monitor = path.with_name(path.stem + ".monitor.csv")
    curve: dict[str, list[float]] = {"robot_transitions": [], "reward": []}
    if monitor.is_file():
        lc = learning_curve(monitor, meta["n_envs"] * b.n_robots)
        steps_per_loop = max(round(b.train_duration_s / 0.1) - 1, 1)
        curve = {
            "robot_transitions": [float(t) for t in lc["timesteps"]],
            "reward": [float(r) / steps_per_loop for r in lc["reward"]],
        }
    return path, {
        "trainer": "sb3",
        "algo": "ppo",
        "trained_on": meta["trained_on"],
        "timesteps": meta["timesteps"],
        "wall_s": meta["wall_s"],
        "transitions_per_s": meta["rollout_transitions_per_s"],
        "backend": "SwarmVecEnv",
        "curve": curve,
    }


def eval_job(
    label: str,
    mode: str,
    regime: str,
    algorithm: str,
    kwargs: dict[str, Any],
    scenario: str,
    w: float,
    seeds: int,
    duration_s: float,
    info: dict[str, Any] | None = None,
) -> list[dict[str, Any]]:
    """Test one policy on one cell through the common loop (async, ``seeds`` runs); one row per
    run with the metrics, the two-group flag and the share of robots near each peak of f."""
    from agents.loop import run_episodes
    from benchmarks.experiments import rl_vs_ee_marl_report as R
    from swarm_ta_env.config import WorldConfig
    from swarm_ta_env.pareto.unilateral import f_peaks
    from swarm_ta_env.sim.metrics import two_groups
    from swarm_ta_env.sim.threaded.limit import thread_limit

    with thread_limit(1):
        res = run_episodes(
            algorithm,
            scenario,
            w,
            seeds,
            WorldConfig(duration_s=duration_s),
            policy_kwargs=kwargs,
            record_genomes=True,
        )
    final = res.genomes[:, -1, :]
    split = two_groups(final)
    peaks = f_peaks(scenario)[:2]  # f's two highest peaks (genome units)
    extra = {k: (info or {}).get(k) for k in ("trainer", "algo", "code", "reward", "share", "symmetry")}
    rows = []
    for i, seed in enumerate(res.seeds):
        row = {
            "algorithm": label,
            "mode": mode,
            "regime": regime,
            "scenario": scenario,
            "w": w,
            "seed": seed,
            "two_groups": float(split[i]),
            **extra,
            **{m: float(res.metrics[m][i]) for m in R.METRICS if m in res.metrics},
        }
        for k, p in enumerate(peaks):
            row[f"near_peak_{k + 1}"] = float(np.mean(np.abs(final[i] - p) <= PEAK_RADIUS))
        rows.append(row)
    return rows
