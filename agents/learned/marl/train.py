"""MAPPO and IPPO on the swarm env with TorchRL's own components.

The loop is TorchRL's multi-agent PPO tutorial: a ``Collector`` (the tutorial's
``SyncDataCollector``, renamed in TorchRL 0.11) -> GAE -> epochs of
minibatches of ``ClipPPOLoss``, with the actor and critics of :mod:`.networks`. Training runs
in sync mode, one step per control loop of every robot (:func:`.envs.make_train_env`); the
saved model is evaluated in the paper's async mode through the common loop
(:mod:`agents.learned.marl.policy`). A frame of the collector is one environment step; a
robot transition is one robot's loop, N per frame (``robot_transitions`` in the curves).

Why not BenchMARL's ``Experiment``: it runs (see the notes), but it owns the seeding of its
collectors, logs through its own loggers, checkpoints its whole experiment and evaluates on
its own env; here a run must be bit-for-bit reproducible from one seed, produce ONE small
file that the common loop loads as a policy, and train at a fixed budget in robot
transitions. :mod:`agents.learned.marl.benchmarl_task` still registers the swarm tasks as a
BenchMARL task family for users who want any BenchMARL algorithm.

Checkpoint ``MODEL.pt`` (``torch.load(weights_only=True)`` safe): ``format``, ``algo``,
``features`` / ``net`` / ``ppo`` settings, ``rho_scale``, ``obs_dim``, ``actor_net`` (the
:class:`~.networks.ActorNet`) and ``critic`` state dicts, ``trained_on``, ``curve`` (per
iteration) and timings.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
from tensordict.nn import TensorDictSequential
from torchrl.collectors import Collector
from torchrl.objectives import ClipPPOLoss, ValueEstimators

from agents.learned.landscapes import LANDSCAPE_FAMILIES, LandscapeFamily
from agents.learned.marl.envs import make_train_env
from agents.learned.marl.features import FeatureSettings
from agents.learned.marl.networks import (
    ACTION_KEY,
    LOG_PROB_KEY,
    POLICY_ACTION_KEY,
    STATE_KEY,
    VALUE_KEY,
    NetSettings,
    make_action_writer,
    make_actor,
    make_critic,
)
from swarm_ta_env.config import WorldConfig, check_choice, check_range
from swarm_ta_env.envs.rewards import check_reward_mode
from swarm_ta_env.scenarios import make_scenario
from swarm_ta_env.sim.threaded.limit import thread_limit

FORMAT = "swarm_ta_torchrl"
FORMAT_VERSION = 1
ALGOS = ("mappo", "ippo")


@dataclass(frozen=True)
class PPOSettings:
    """PPO sizes (frames are environment steps; each holds N robot transitions).

    gamma / lmbda as the SB3 path (a genome change shows in the next loop's Pi).
    """

    n_envs: int = 16
    rollout_steps: int = 50
    iterations: int = 100
    epochs: int = 4
    minibatch_frames: int = 100
    lr: float = 3e-4
    gamma: float = 0.9
    lmbda: float = 0.9
    clip_epsilon: float = 0.2
    critic_coeff: float = 0.5
    max_grad_norm: float = 1.0

    def __post_init__(self) -> None:
        for name in ("n_envs", "rollout_steps", "iterations", "epochs", "minibatch_frames"):
            check_range(name, getattr(self, name), 1, integer=True)
        check_range("lr", self.lr, 0, lo_open=True)
        check_range("gamma", self.gamma, 0, 1)
        check_range("lmbda", self.lmbda, 0, 1)

    @property
    def frames_per_batch(self) -> int:
        """Environment steps collected per iteration."""
        return self.n_envs * self.rollout_steps

    def to_dict(self) -> dict[str, Any]:
        """Plain dict (saved with a model)."""
        return asdict(self)


@dataclass
class MarlTrainResult:
    """What :func:`train_marl` produced."""

    model_path: Path | None
    checkpoint: dict[str, Any]
    curve: dict[str, list[float]] = field(default_factory=dict)
    wall_s: float = 0.0


def _expand_done(td: Any, n_robots: int) -> None:
    """Copy the env's per-env done flags into the robots group (as the TorchRL tutorial)."""
    for key in ("done", "terminated"):
        flag = td.get(("next", key))
        td.set(("next", "robots", key), flag.unsqueeze(-2).expand(*flag.shape[:-1], n_robots, 1))


def train_marl(algo: str = "mappo", scenario: Any = "scenario1", w: float = 0.5, *,
               out: str | Path | None = None, ppo: PPOSettings | None = None, seed: int = 0,
               features: FeatureSettings | None = None, hidden: tuple[int, ...] = (64, 64),
               landscapes: str | LandscapeFamily | None = None, world: WorldConfig | None = None,
               backend: str = "auto", threads: int | None = 1, reward: str = "individual",
               share_params: bool = True, progress: bool = False) -> MarlTrainResult:
    """Train MAPPO (critic on local features + global state) or IPPO (local critic).

    Args:
        algo: "mappo" or "ippo". scenario, w: the training cell (unused with ``landscapes``).
        out: where to save the checkpoint (``.pt`` appended when missing); None: not saved.
        ppo: sizes and PPO hyperparameters. seed: seeds torch, the env and the codes.
        features: what the actor sees (messages, code); hidden: network widths.
        landscapes: "random" or a family: regime (b), a fresh (f, g, w) per env and episode.
        world: sync world (default 60 s, loops every 0.1 s). backend: see make_train_env.
        reward: the env's reward mode, ``"individual"`` (Pi_n, the paper's), ``"team"`` or
            ``"difference"`` (:mod:`swarm_ta_env.envs.rewards`).
        share_params: one actor for every robot (True) or one parameter set per robot.
        threads: torch AND numba threads while training (restored after); None leaves them.
            Default 1: their two OpenMP pools contend for the cores otherwise (measured 10x
            slower on a loaded 2-core machine with 2 + 2 threads).
    """
    with thread_limit(threads):
        return _train(algo, scenario, w, out, ppo, seed, features, hidden, landscapes, world, backend,
                      progress, check_reward_mode(reward), bool(share_params))


def _train(algo: str, scenario: Any, w: float, out: str | Path | None, ppo: PPOSettings | None,
           seed: int, features: FeatureSettings | None, hidden: tuple[int, ...],
           landscapes: str | LandscapeFamily | None, world: WorldConfig | None, backend: str,
           progress: bool, reward: str = "individual", share_params: bool = True) -> MarlTrainResult:
    check_choice("algo", algo, ALGOS)
    check_range("seed", seed, 0, integer=True)
    ppo = ppo or PPOSettings()
    if isinstance(landscapes, str):
        check_choice("landscapes", landscapes, tuple(LANDSCAPE_FAMILIES))
        landscapes = LANDSCAPE_FAMILIES[landscapes]
    torch.manual_seed(seed)
    features = features or FeatureSettings()
    probe = make_train_env(1, scenario, w, world=world, landscapes=landscapes, seed=seed, backend=backend)
    rho_scale = float(getattr(probe, "rho_scale", 1.0))
    features = FeatureSettings(**{**features.to_dict(), "rho_scale": rho_scale})
    env = make_train_env(ppo.n_envs, scenario, w, world=world, landscapes=landscapes, seed=seed,
                         features=features, backend=backend, reward=reward)
    base = getattr(env, "base_env", env)
    obs_shape = env.observation_spec["robots", "observation"].shape
    n_robots, obs_dim = obs_shape[-2], obs_shape[-1]
    state_dim = env.observation_spec[STATE_KEY].shape[-1] if algo == "mappo" else 0
    net = NetSettings(hidden=hidden, state_dim=state_dim, share_params=share_params,
                      n_agents=0 if share_params else int(n_robots))
    actor = make_actor(features, net)
    critic = make_critic(algo, features, net)
    policy = TensorDictSequential(actor, make_action_writer())
    collector = Collector(env, policy, frames_per_batch=ppo.frames_per_batch,
                                  total_frames=ppo.frames_per_batch * ppo.iterations, device="cpu")
    loss = ClipPPOLoss(actor, critic, clip_epsilon=ppo.clip_epsilon, entropy_bonus=False,
                       critic_coeff=ppo.critic_coeff, loss_critic_type="l2", normalize_advantage=False)
    loss.set_keys(reward=("robots", "reward"), action=POLICY_ACTION_KEY, sample_log_prob=LOG_PROB_KEY,
                  value=VALUE_KEY, done=("robots", "done"), terminated=("robots", "terminated"))
    loss.make_value_estimator(ValueEstimators.GAE, gamma=ppo.gamma, lmbda=ppo.lmbda)
    optim = torch.optim.Adam(loss.parameters(), lr=ppo.lr)
    gen = torch.Generator().manual_seed(seed)
    curve: dict[str, list[float]] = {"robot_transitions": [], "reward": [], "episode_mean_total": [],
                                     "wall_s": []}
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=ppo.iterations, desc=f"{algo} {'random' if landscapes else scenario}", unit="it")
    t0 = time.perf_counter()
    frames = 0
    for data in collector:
        _expand_done(data, n_robots)
        with torch.no_grad():
            loss.value_estimator(data, params=loss.critic_network_params,
                                 target_params=loss.target_critic_network_params)
            adv = data.get("advantage")  # normalised once per batch, over robots and time
            data.set("advantage", (adv - adv.mean()) / adv.std().clamp(min=1e-8))
        flat = data.reshape(-1)
        n = flat.batch_size[0]
        for _ in range(ppo.epochs):
            perm = torch.randperm(n, generator=gen)
            for start in range(0, n, ppo.minibatch_frames):
                vals = loss(flat[perm[start:start + ppo.minibatch_frames]])
                total = vals["loss_objective"] + vals["loss_critic"]
                optim.zero_grad()
                total.backward()
                torch.nn.utils.clip_grad_norm_(loss.parameters(), ppo.max_grad_norm)
                optim.step()
        collector.update_policy_weights_()
        frames += n
        curve["robot_transitions"].append(float(frames * n_robots))
        curve["reward"].append(float(data.get(("next", "robots", "reward")).mean()))
        metrics = getattr(base, "last_metrics", {})
        ended = bool(data.get(("next", "done")).any())
        curve["episode_mean_total"].append(float(np.mean(metrics["mean_total"]))
                                           if ended and "mean_total" in metrics else float("nan"))
        curve["wall_s"].append(time.perf_counter() - t0)
        if bar is not None:
            bar.update(1)
            bar.set_postfix(reward=f"{curve['reward'][-1]:.3f}")
    wall = time.perf_counter() - t0
    collector.shutdown()
    if bar is not None:
        bar.close()
    scen_name = None if landscapes is not None else make_scenario(scenario).name
    checkpoint = {
        "format": FORMAT, "version": FORMAT_VERSION, "algo": algo, "reward": reward,
        "features": features.to_dict(), "net": net.to_dict(), "ppo": ppo.to_dict(),
        "rho_scale": rho_scale, "n_robots": int(n_robots), "obs_dim": int(obs_dim), "seed": int(seed),
        "trained_on": "random landscapes" if landscapes is not None else f"{scen_name} w={w:g}",
        "scenario": scen_name, "w": None if landscapes is not None else float(w),
        "backend": type(base).__name__, "world": (world.to_dict() if world else None),
        "actor_net": actor.module[0].module.state_dict(), "critic": critic.state_dict(), "curve": curve,
        "wall_s": wall, "robot_transitions_per_s": frames * n_robots / wall if wall > 0 else float("nan"),
    }
    path = None
    if out is not None:
        path = Path(out)
        if path.suffix != ".pt":
            path = path.with_name(path.name + ".pt")
        path.parent.mkdir(parents=True, exist_ok=True)
        torch.save(checkpoint, path)
    return MarlTrainResult(path, checkpoint, curve, wall)


__all__ = ["ACTION_KEY", "MarlTrainResult", "PPOSettings", "train_marl"]
