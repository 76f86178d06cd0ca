"""Train a shared-parameter SB3 policy (PPO or SAC) on the sync-mode adapter.

:func:`train` builds :class:`~agents.learned.vec_env.SwarmVecEnv` (B environments x N robots
as B * N slots), wraps it in ``VecMonitor`` (episode log ``MODEL.monitor.csv``), learns,
saves ``MODEL.zip`` with its settings inside (:func:`agents.learned.policy.write_metadata`)
and draws the learning curve ``MODEL.png``: mean episode reward (sum over a robot's
episode of the Pi it measured, i.e. 599 loops for 60 s) and the swarm's mean total fitness per
second, against timesteps (robot transitions). Timesteps count robot transitions: one VecEnv
step of B environments of N robots is B * N timesteps.

The progress bar is a tqdm callback of this module (SB3's own needs ``rich``, which the
project does not install).
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback, CallbackList
from stable_baselines3.common.logger import Logger
from stable_baselines3.common.vec_env import VecMonitor

from agents.learned.landscapes import LANDSCAPE_FAMILIES, LandscapeFamily
from agents.learned.model_file import ALGORITHM_NAMES, sb3_class, write_metadata
from agents.learned.observation import ActionSettings, ObservationSettings
from agents.learned.vec_env import TRAIN_WORLD, SwarmVecEnv
from swarm_ta_env.config import WorldConfig, check_choice, check_range
from swarm_ta_env.scenarios import make_scenario

# Defaults chosen for this problem (short credit assignment: a genome change shows in the
# next loop's Pi) and for a 2-core CPU: large rollouts, few epochs, small networks.
DEFAULT_HYPERPARAMS: dict[str, dict[str, Any]] = {
    "ppo": {"n_steps": 64, "batch_size": 2048, "n_epochs": 4, "learning_rate": 3e-4,
            "gamma": 0.9, "gae_lambda": 0.9, "clip_range": 0.2, "ent_coef": 0.0,
            "policy_kwargs": {"net_arch": [64, 64]}},
    "sac": {"buffer_size": 200_000, "batch_size": 512, "learning_starts": 5_000,
            "train_freq": 1, "gradient_steps": 2, "gamma": 0.9, "learning_rate": 3e-4,
            "policy_kwargs": {"net_arch": [64, 64]}},
}


class TqdmProgress(BaseCallback):
    """A tqdm bar over the timesteps of ``learn`` (SB3's ``progress_bar=True`` needs rich)."""

    def __init__(self, desc: str = "train") -> None:
        super().__init__()
        self.desc = desc
        self.bar: Any = None

    def _on_training_start(self) -> None:
        from tqdm import tqdm

        total = self.locals["total_timesteps"] - self.model.num_timesteps
        self.bar = tqdm(total=total, desc=self.desc, unit="step", unit_scale=True, smoothing=0.1)

    def _on_step(self) -> bool:
        self.bar.update(self.training_env.num_envs)
        return True

    def _on_training_end(self) -> None:
        self.bar.close()


class RolloutTimer(BaseCallback):
    """Wall time spent collecting rollouts (PPO: between rollout start and end)."""

    def __init__(self) -> None:
        super().__init__()
        self.seconds = 0.0
        self.transitions = 0
        self._t0 = 0.0
        self._n0 = 0

    def _on_rollout_start(self) -> None:
        self._t0 = time.perf_counter()
        self._n0 = self.model.num_timesteps

    def _on_rollout_end(self) -> None:
        self.seconds += time.perf_counter() - self._t0
        self.transitions += self.model.num_timesteps - self._n0

    def _on_step(self) -> bool:
        return True

    @property
    def transitions_per_s(self) -> float:
        """Robot transitions collected per second of rollout time."""
        return self.transitions / self.seconds if self.seconds > 0 else float("nan")


@dataclass
class TrainResult:
    """What :func:`train` produced: model path, learning-curve figure, monitor log, times."""

    model_path: Path
    figure_path: Path | None
    monitor_path: Path
    timesteps: int
    wall_s: float
    rollout_transitions_per_s: float
    metadata: dict[str, Any]


def build_model(algo: str, env: Any, seed: int, hyperparams: dict[str, Any] | None = None) -> Any:
    """An untrained SB3 model of ``algo`` ("ppo" or "sac") on ``env`` with this module's
    defaults updated by ``hyperparams``."""
    check_choice("algo", algo, ALGORITHM_NAMES)
    params = {**DEFAULT_HYPERPARAMS[algo], **(hyperparams or {})}
    if algo == "ppo":  # a minibatch larger than the rollout would only be truncated
        params["batch_size"] = min(params["batch_size"], params["n_steps"] * env.num_envs)
    model = sb3_class(algo)("MlpPolicy", env, seed=seed, device="cpu", verbose=0, **params)
    # verbose=0 still makes SB3 create an empty tempdir/SB3-<date> folder on every learn();
    # progress is reported by our own callbacks and the VecMonitor CSV instead
    model.set_logger(Logger(folder=None, output_formats=[]))
    return model


def train(algo: str = "ppo", scenario: str = "scenario1", w: float = 0.5, *,
          out: str | Path = "model.zip", timesteps: int = 2_000_000, seed: int = 0,
          n_envs: int = 16, landscapes: str | LandscapeFamily | None = None,
          world: WorldConfig | None = None, observation: ObservationSettings | None = None,
          action: ActionSettings | None = None, hyperparams: dict[str, Any] | None = None,
          deterministic_eval: bool = True, progress: bool = True, plot: bool = True) -> TrainResult:
    """Train ``algo`` for ``timesteps`` robot transitions and save it to ``out`` (a .zip).

    Args:
        algo: "ppo" or "sac". scenario, w: the training landscape (unused with ``landscapes``).
        out: model path (``.zip`` is appended when missing).
        timesteps: robot transitions to train on (>= 1). seed: seeds SB3, torch and the adapter.
        n_envs: environments B; the adapter has B * world.n_robots slots.
        landscapes: "random" (see :mod:`agents.learned.landscapes`) or a family: a fresh
            (f, g, w) per environment and episode instead of the fixed scenario.
        world: sync-mode world (default 60 s, 20 robots, loops every 0.1 s).
        observation / action: encoder and action settings (saved in the model).
        hyperparams: overrides of :data:`DEFAULT_HYPERPARAMS`.
        deterministic_eval: the saved default of :func:`~agents.learned.policy.load_sb3_policy`:
            mean action (True) or sampled from the trained Gaussian (False, PPO only).
        progress: tqdm bar. plot: draw the learning curve beside the model.
    """
    check_choice("algo", algo, ALGORITHM_NAMES)
    check_range("timesteps", timesteps, 1, integer=True)
    check_range("seed", seed, 0, integer=True)
    if not deterministic_eval and algo != "ppo":
        raise ValueError(f"deterministic_eval=False (sampled actions) needs algo 'ppo', got {algo!r}")
    if isinstance(landscapes, str):
        check_choice("landscapes", landscapes, tuple(LANDSCAPE_FAMILIES))
        landscapes = LANDSCAPE_FAMILIES[landscapes]
    out = Path(out)
    if out.suffix != ".zip":
        out = out.with_name(out.name + ".zip")
    out.parent.mkdir(parents=True, exist_ok=True)
    world = world or TRAIN_WORLD
    scen_name = make_scenario(scenario).name
    env = SwarmVecEnv(scenario, w, n_envs, world, observation=observation, action=action,
                      landscapes=landscapes, seed=seed)
    monitor_path = out.with_name(out.stem + ".monitor.csv")
    venv = VecMonitor(env, str(monitor_path), info_keywords=("mean_total",))
    model = build_model(algo, venv, seed, hyperparams)
    timer = RolloutTimer()
    callbacks: list[BaseCallback] = [timer]
    if progress:
        callbacks.append(TqdmProgress(f"{algo} {'random landscapes' if landscapes else scen_name}"))
    t0 = time.perf_counter()
    model.learn(total_timesteps=int(timesteps), callback=CallbackList(callbacks))
    wall = time.perf_counter() - t0
    venv.close()
    trained_on = "random landscapes" if landscapes is not None else f"{scen_name} w={w:g}"
    metadata = {
        "algo": algo, "trained_on": trained_on, "deterministic": bool(deterministic_eval),
        "observation": env.observation.to_dict(),
        "action": env.action.to_dict(), "scenario": None if landscapes else scen_name,
        "w": None if landscapes else float(w),
        "landscapes": landscapes.to_dict() if landscapes is not None else None,
        "world": world.to_dict(), "n_envs": env.n_envs, "seed": seed, "timesteps": int(timesteps),
        "wall_s": wall, "rollout_transitions_per_s": timer.transitions_per_s,
        "hyperparams": {**DEFAULT_HYPERPARAMS[algo], **(hyperparams or {})},
    }
    model.save(str(out))
    write_metadata(out, metadata)
    out.with_suffix(".json").write_text(json.dumps(metadata, indent=2, default=str))
    figure = None
    if plot:
        figure = out.with_suffix(".png")
        plot_learning_curve(monitor_path, figure, env.num_envs, title=f"{algo.upper()} on {trained_on}")
    return TrainResult(out, figure, monitor_path, int(timesteps), wall, timer.transitions_per_s, metadata)


def learning_curve(monitor_path: str | Path, slots: int) -> dict[str, np.ndarray]:
    """Per episode batch (``slots`` monitor rows end together): timesteps at its end, mean
    episode reward and mean total fitness per second (arrays)."""
    import pandas as pd

    df = pd.read_csv(monitor_path, skiprows=1)
    if df.empty:
        return {"timesteps": np.zeros(0), "reward": np.zeros(0), "mean_total": np.zeros(0)}
    steps = np.cumsum(df["l"].to_numpy())
    group = np.arange(len(df)) // max(int(slots), 1)
    frame = pd.DataFrame({"g": group, "t": steps, "r": df["r"], "m": df.get("mean_total", np.nan)})
    agg = frame.groupby("g").agg(t=("t", "max"), r=("r", "mean"), m=("m", "mean"))
    return {"timesteps": agg["t"].to_numpy(), "reward": agg["r"].to_numpy(),
            "mean_total": agg["m"].to_numpy()}


def plot_learning_curve(monitor_path: str | Path, figure_path: str | Path, slots: int,
                        title: str = "") -> Path:
    """Draw mean episode reward and swarm mean total fitness vs timesteps from a VecMonitor log."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    curve = learning_curve(monitor_path, slots)
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.4))
    axes[0].plot(curve["timesteps"], curve["reward"], marker=".")
    axes[0].set_ylabel("mean episode reward (sum of Pi)")
    axes[1].plot(curve["timesteps"], curve["mean_total"], marker=".", color="C1")
    axes[1].set_ylabel("swarm mean total fitness / s")
    for ax in axes:
        ax.set_xlabel("timesteps (robot transitions)")
        ax.grid(alpha=0.3)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(figure_path, dpi=110)
    plt.close(fig)
    return Path(figure_path)
