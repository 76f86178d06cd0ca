"""A batched TorchRL env whose step is one control loop of every robot (sync mode).

:class:`SwarmLoopEnv` is the training env of MAPPO / IPPO when the training landscape is
drawn at random per environment and episode (regime (b), :mod:`agents.learned.landscapes`),
and the fallback of :func:`agents.learned.marl.envs.make_train_env`. It steps the same
compiled per-environment kernels as the SB3 adapter (:class:`agents.learned.vec_env.SwarmVecEnv`
does the stepping) and exposes the native env's keys:

- ``("robots", "observation")`` float32[B, N, 6 + 5 S]: the PettingZoo layout
  ``[x, pi, y, rho, acting, M, S slots (x_m, Pi_m, y_m, rho_m, valid)]`` (:func:`raw_observation`);
- ``("robots", "action")`` float32[B, N, 3] in [-1, 1], the envs' ``"normalized"`` mode: x =
  (a0 + 1) / 2, y = +1 if a1 >= 0 else -1, rho = rho_scale a2
  (:func:`swarm_ta_env.envs.contract.normalized_to_raw`);
- ``("robots", "reward")`` [B, N, 1] = Pi measured at the robot's next loop;
- ``"state"`` float32[B, 9 N]: the native env's global state
  (:func:`swarm_ta_env.envs.encoding.encode_state`);
- ``done`` / ``terminated`` (always False) / ``truncated`` [B, 1]: the episode's last loop.

Every environment runs the same number of loops, so all end together and a reset restarts all.
"""

from __future__ import annotations

import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from agents.learned.landscapes import LandscapeFamily
from agents.learned.marl.features import N_OWN, N_SLOT
from swarm_ta_env.config import WorldConfig, check_range
from swarm_ta_env.envs.contract import DEFAULT_RHO_SCALE, normalized_to_raw
from swarm_ta_env.envs.encoding import encode_state, state_size
from swarm_ta_env.scenarios import Scenario


def raw_observation(fires: np.ndarray, genomes: np.ndarray, pi: np.ndarray, msg_y: np.ndarray,
                    msg_rho: np.ndarray, inbox_count: np.ndarray, inbox_messages: np.ndarray,
                    n_slots: int) -> np.ndarray:
    """float32[B, N, 6 + 5 n_slots] observations from the arrays of a LoopView (the PettingZoo
    layout); slots beyond M, or beyond the inbox capacity, are zero."""
    B, N = genomes.shape
    out = np.zeros((B, N, N_OWN + N_SLOT * n_slots), dtype=np.float32)
    out[..., 0], out[..., 1], out[..., 2], out[..., 3] = genomes, pi, msg_y, msg_rho
    out[..., 4] = fires
    out[..., 5] = inbox_count
    c = min(n_slots, inbox_messages.shape[2])
    slots = out[..., N_OWN:].reshape(B, N, n_slots, N_SLOT)
    valid = np.arange(c)[None, None, :] < inbox_count[..., None]
    slots[:, :, :c, :4] = np.where(valid[..., None], inbox_messages[:, :, :c, :], 0.0)
    slots[:, :, :c, 4] = valid
    return out


class SwarmLoopEnv(EnvBase):
    """B environments x N robots, one step per control loop (see the module docstring).

    Args:
        num_envs: environments B. scenario, w: a GaussianMixture scenario and weight (unused
            with ``landscapes``). world: a sync world (default 60 s, loops every 0.1 s).
        landscapes: draw (f, g, w) per environment and episode. seed: episode stream seed.
        rho_scale: rho of the action a2 = 1. n_slots: message slots per observation (N - 1).
        reward: ``"individual"`` (Pi_n), ``"team"`` or ``"difference"`` (:mod:`swarm_ta_env.envs.rewards`).
    """

    batch_locked = True

    def __init__(self, num_envs: int = 8, scenario: str | Scenario = "scenario1", w: float = 0.5,
                 world: WorldConfig | None = None, *, landscapes: LandscapeFamily | None = None,
                 seed: int = 0, rho_scale: float = DEFAULT_RHO_SCALE, n_slots: int | None = None,
                 reward: str = "individual") -> None:
        from agents.learned.vec_env import TRAIN_WORLD, SwarmVecEnv

        check_range("num_envs", num_envs, 1, integer=True)
        check_range("rho_scale", rho_scale, 0, lo_open=True)
        super().__init__(batch_size=torch.Size([num_envs]), device="cpu")
        self.inner = SwarmVecEnv(scenario, w, num_envs, world or TRAIN_WORLD, landscapes=landscapes,
                                 seed=seed, reward=reward)
        self.inner.seed(seed)
        self.n_robots = N = self.inner.n_robots
        self.n_slots = N - 1 if n_slots is None else int(n_slots)
        check_range("n_slots", self.n_slots, 0, N - 1, integer=True)
        self.rho_scale = float(rho_scale)
        self.world = self.inner.world
        B, D, S = num_envs, N_OWN + N_SLOT * self.n_slots, state_size(N)
        self.observation_spec = Composite(
            robots=Composite(observation=Unbounded((B, N, D), dtype=torch.float32), shape=(B, N)),
            state=Unbounded((B, S), dtype=torch.float32), shape=(B,))
        self.action_spec = Composite(
            robots=Composite(action=Bounded(-1.0, 1.0, (B, N, 3), dtype=torch.float32), shape=(B, N)),
            shape=(B,))
        self.reward_spec = Composite(
            robots=Composite(reward=Unbounded((B, N, 1), dtype=torch.float32), shape=(B, N)), shape=(B,))
        self.done_spec = Composite(**{k: Categorical(2, (B, 1), dtype=torch.bool)
                                      for k in ("done", "terminated", "truncated")}, shape=(B,))
        self.last_metrics: dict[str, np.ndarray] = {}

    # ------------------------------------------------------------------ helpers
    def _observe(self) -> TensorDict:
        e = self.inner.engine
        obs = raw_observation(e.state.fires, e.genomes, e.pi, e.msg_y, e.msg_rho, e.inbox_count,
                              e.inbox_messages, self.n_slots)
        B = self.batch_size[0]
        state = encode_state(e, e.state.fires, self.world.arena_side_m,
                             np.empty((B, state_size(self.n_robots)), dtype=np.float32))
        return TensorDict({"robots": TensorDict({"observation": torch.from_numpy(obs)}, [B, self.n_robots]),
                           "state": torch.from_numpy(state)}, [B])

    def _dones(self, value: bool) -> dict[str, torch.Tensor]:
        B = self.batch_size[0]
        flag = torch.full((B, 1), value, dtype=torch.bool)
        return {"done": flag, "terminated": torch.zeros((B, 1), dtype=torch.bool), "truncated": flag.clone()}

    # ------------------------------------------------------------------ EnvBase
    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs) -> TensorDictBase:
        if tensordict is not None and "_reset" in tensordict.keys():
            mask = tensordict.get("_reset")
            if not bool(mask.all()) and bool(mask.any()):
                raise RuntimeError("SwarmLoopEnv resets all environments together (equal episodes)")
        self.inner.reset()
        out = self._observe()
        out.update(self._dones(False))
        return out

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        inner = self.inner
        a = tensordict.get(("robots", "action")).detach().cpu().numpy()
        x, y, rho = normalized_to_raw(a, self.rho_scale)
        inner._y[:] = y
        inner._rho[:] = rho
        inner._run_to(inner.tick + inner.period, True, x)
        inner.loop_index += 1
        reward = torch.from_numpy(inner.loop_rewards().astype(np.float32)).unsqueeze(-1)
        out = self._observe()
        last = inner.loop_index >= inner.n_loops - 1
        if last:  # run the remaining ticks with the genomes kept, for the episode metrics
            e = inner.engine
            inner._run_to(inner.world.n_ticks, False, e.genomes.copy())
            self.last_metrics = inner.episode_metrics()
        out.set(("robots", "reward"), reward)
        out.update(self._dones(last))
        return out

    def _set_seed(self, seed: int | None) -> None:
        self.inner.seed(seed)
