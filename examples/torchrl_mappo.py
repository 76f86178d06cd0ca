"""TorchRL's multi-agent PPO tutorial (MAPPO / IPPO), run on the native swarm env.

The training loop follows TorchRL's tutorial "Multi-Agent Reinforcement Learning (PPO) with
TorchRL" (tutorials/sphinx-tutorials/multiagent_ppo.py in pytorch/rl) step by step: shared
MultiAgentMLP policy with a TanhNormal head, a centralised (MAPPO) or local (IPPO) critic,
SyncDataCollector, a replay buffer sampled without replacement, ClipPPOLoss with GAE. Only the
env construction differs: ``VmasEnv(...)`` becomes :func:`swarm_ta_env.torchrl.make_env`, with
``group="agents"`` because the tutorial's keys say ``"agents"`` (the env's default group is
``"robots"``). One step is one control loop of every robot (``control="sync"``,
``ticks_per_step=10``), so an episode of ``max_steps`` steps lasts ``max_steps / 10`` seconds.

    python examples/torchrl_mappo.py --iterations 10          # the tutorial's sizes
    python examples/torchrl_mappo.py --iterations 2 --frames-per-batch 400 --epochs 2
"""

from __future__ import annotations

import argparse
import math

import torch
from tensordict.nn import TensorDictModule
from tensordict.nn.distributions import NormalParamExtractor

try:  # the tutorial's SyncDataCollector: TorchRL 0.11 renamed it Collector, 0.15 has no old name
    from torchrl.collectors import Collector as SyncDataCollector
except ImportError:  # TorchRL < 0.11
    from torchrl.collectors import SyncDataCollector
from torchrl.data.replay_buffers import ReplayBuffer
from torchrl.data.replay_buffers.samplers import SamplerWithoutReplacement
from torchrl.data.replay_buffers.storages import LazyTensorStorage
from torchrl.envs import RewardSum, TransformedEnv
from torchrl.envs.utils import check_env_specs
from torchrl.modules import MultiAgentMLP, ProbabilisticActor, TanhNormal
from torchrl.objectives import ClipPPOLoss, ValueEstimators

from swarm_ta_env.torchrl import make_env


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--iterations", type=int, default=10, help="sampling + training iterations")
    p.add_argument("--frames-per-batch", type=int, default=6000, help="team frames per iteration")
    p.add_argument("--max-steps", type=int, default=100, help="steps (control loops) per episode")
    p.add_argument("--epochs", type=int, default=30, help="optimisation passes per iteration")
    p.add_argument("--minibatch-size", type=int, default=400)
    p.add_argument("--n-robots", type=int, default=20)
    p.add_argument("--scenario", default="scenario1")
    p.add_argument("--w", type=float, default=0.5)
    p.add_argument("--ippo", action="store_true", help="local critics (IPPO) instead of MAPPO")
    p.add_argument("--seed", type=int, default=0)
    return p.parse_args(argv)


def main(argv: list[str] | None = None) -> list[float]:
    """Train; return the mean episode reward (sum over the episode of each robot's rewards,
    averaged over robots and finished episodes) of every iteration (nan if none finished)."""
    a = parse_args(argv)
    torch.manual_seed(a.seed)
    device = "cpu"
    frames_per_batch, n_iters = a.frames_per_batch, a.iterations
    total_frames = frames_per_batch * n_iters
    lr, max_grad_norm = 3e-4, 1.0
    clip_epsilon, gamma, lmbda, entropy_eps = 0.2, 0.9, 0.9, 1e-4

    # ---- the only change from the tutorial: the environment
    num_envs = max(1, frames_per_batch // a.max_steps)
    env = make_env(num_envs, n_robots=a.n_robots, scenario=a.scenario, w=a.w, seed=a.seed,
                   device=device, group="agents", control="sync", ticks_per_step=10,
                   duration_s=a.max_steps * 0.1)
    env = TransformedEnv(env, RewardSum(in_keys=[env.reward_key], out_keys=[("agents", "episode_reward")]))
    check_env_specs(env)

    # ---- policy: shared decentralised MLP -> (loc, scale) -> TanhNormal in the action bounds
    n_obs = env.observation_spec["agents", "observation"].shape[-1]
    n_act = env.full_action_spec[env.action_key].shape[-1]
    policy_net = torch.nn.Sequential(
        MultiAgentMLP(n_agent_inputs=n_obs, n_agent_outputs=2 * n_act, n_agents=env.n_agents,
                      centralised=False, share_params=True, device=device, depth=2, num_cells=256,
                      activation_class=torch.nn.Tanh),
        NormalParamExtractor())
    policy_module = TensorDictModule(policy_net, in_keys=[("agents", "observation")],
                                     out_keys=[("agents", "loc"), ("agents", "scale")])
    action_space = env.full_action_spec_unbatched[env.action_key].space
    policy = ProbabilisticActor(
        module=policy_module, spec=env.full_action_spec_unbatched,
        in_keys=[("agents", "loc"), ("agents", "scale")], out_keys=[env.action_key],
        distribution_class=TanhNormal,
        distribution_kwargs={"low": action_space.low, "high": action_space.high},
        return_log_prob=True, log_prob_key=("agents", "sample_log_prob"))

    # ---- critic: centralised over all observations (MAPPO) or local (IPPO), shared params
    critic_net = MultiAgentMLP(n_agent_inputs=n_obs, n_agent_outputs=1, n_agents=env.n_agents,
                               centralised=not a.ippo, share_params=True, device=device, depth=2,
                               num_cells=256, activation_class=torch.nn.Tanh)
    critic = TensorDictModule(critic_net, in_keys=[("agents", "observation")],
                              out_keys=[("agents", "state_value")])

    collector = SyncDataCollector(env, policy, device=device, storing_device=device,
                                  frames_per_batch=frames_per_batch, total_frames=total_frames)
    replay_buffer = ReplayBuffer(storage=LazyTensorStorage(frames_per_batch, device=device),
                                 sampler=SamplerWithoutReplacement(), batch_size=a.minibatch_size)
    loss_module = ClipPPOLoss(actor_network=policy, critic_network=critic, clip_epsilon=clip_epsilon,
                              entropy_coeff=entropy_eps, normalize_advantage=False)
    loss_module.set_keys(reward=env.reward_key, action=env.action_key,
                         sample_log_prob=("agents", "sample_log_prob"),
                         value=("agents", "state_value"), done=("agents", "done"),
                         terminated=("agents", "terminated"))
    loss_module.make_value_estimator(ValueEstimators.GAE, gamma=gamma, lmbda=lmbda)
    gae = loss_module.value_estimator
    optim = torch.optim.Adam(loss_module.parameters(), lr)

    history = []
    for data in collector:
        shape = data.get_item_shape(("next", env.reward_key))
        for flag in ("done", "terminated"):  # per-agent copies of the shared flags, for GAE
            data.set(("next", "agents", flag), data.get(("next", flag)).unsqueeze(-1).expand(shape))
        with torch.no_grad():
            gae(data, params=loss_module.critic_network_params,
                target_params=loss_module.target_critic_network_params)
        replay_buffer.extend(data.reshape(-1))
        for _ in range(a.epochs):
            for _ in range(max(1, frames_per_batch // a.minibatch_size)):
                loss_vals = loss_module(replay_buffer.sample())
                loss = loss_vals["loss_objective"] + loss_vals["loss_critic"] + loss_vals["loss_entropy"]
                loss.backward()
                torch.nn.utils.clip_grad_norm_(loss_module.parameters(), max_grad_norm)
                optim.step()
                optim.zero_grad()
        collector.update_policy_weights_()
        done = data.get(("next", "agents", "done"))
        ep = data.get(("next", "agents", "episode_reward"))[done]
        history.append(ep.mean().item() if ep.numel() else math.nan)
        print(f"iteration {len(history)}: episode_reward_mean = {history[-1]:.4f}", flush=True)
    collector.shutdown()
    return history


if __name__ == "__main__":
    main()
