"""``swarm-ta train-marl``: train MAPPO or IPPO (TorchRL).

    swarm-ta train-marl --algo mappo --scenario scenario2 --w 0.5 --out s2.pt
    swarm-ta train-marl --algo ippo --landscapes random --genome-only --out any.pt
    swarm-ta train-marl --reward difference --code even --genome-only --out s2_diff.pt
    swarm-ta run --algorithm torchrl:s2.pt --scenario scenario2 --w 0.5    # async evaluation

Writes MODEL.pt (actor, critic, settings, learning curve; see :mod:`agents.learned.marl.train`)
and prints a one-line summary (``--json``: one JSON object).
"""

from __future__ import annotations

import argparse

from agents.learned.codes import CODE_KINDS
from swarm_ta_cli import options
from swarm_ta_env.envs.rewards import REWARD_MODES

SUMMARY = "train a MAPPO / IPPO swarm policy (TorchRL)"


def register(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add ``swarm-ta train-marl``."""
    p = sub.add_parser("train-marl", help=SUMMARY, description=__doc__,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--algo", choices=("mappo", "ippo"), default="mappo",
                   help="mappo (critic on local features + global state, default) or ippo (local critic)")
    options.add_scenario(p, options.scenario_choices())
    options.add_w(p)
    options.add_landscapes(p, "train on random landscapes instead of --scenario / --w")
    p.add_argument("--genome-only", action="store_true", help="act on x only (y = +1, rho = 0)")
    p.add_argument("--code", choices=CODE_KINDS, default="none",
                   help="per-robot code: none, random (uniform, --code-dim long), even ((k + 0.5) / N over a "
                        "random permutation) or onehot (the robot index)")
    p.add_argument("--code-dim", type=int, default=None,
                   help="length of a random code (default 1; given alone, it implies --code random)")
    p.add_argument("--reward", choices=REWARD_MODES, default="individual",
                   help="training reward: individual (Pi_n, default), team (swarm mean) or difference "
                        "(D_n = G - G without n)")
    p.add_argument("--unshared", action="store_true",
                   help="one actor parameter set per robot instead of one shared network")
    p.add_argument("--iterations", type=int, default=100, help="PPO iterations (default 100)")
    options.add_n_envs(p, 16, "environments (x 20 robots, default 16)")
    p.add_argument("--rollout-steps", type=int, default=50, help="control loops per iteration")
    options.add_duration(p, 60.0, "training episode length in s")
    options.add_seed(p, "seed of torch and the episodes")
    options.add_model_outputs(p, "MODEL.pt")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Train and print the summary (model, algo, what it trained on, wall s, rates, final reward)."""
    from agents.command import print_summary
    from agents.learned.codes import code_length
    from agents.learned.marl.features import FeatureSettings
    from agents.learned.marl.train import PPOSettings, train_marl
    from swarm_ta_env.config import WorldConfig, check_range

    check_range("--w", args.w, 0, 1)
    check_range("--duration", args.duration, 0.2)
    ppo = PPOSettings(n_envs=args.n_envs, rollout_steps=args.rollout_steps, iterations=args.iterations,
                      minibatch_frames=max(args.n_envs * args.rollout_steps // 8, 1))
    world = WorldConfig(control="sync", control_period_s=0.1, duration_s=args.duration)
    code = "random" if args.code == "none" and args.code_dim else args.code
    feats = FeatureSettings(messages=not args.genome_only,
                            code_dim=code_length(code, world.n_robots, args.code_dim or 1),
                            code_kind="random" if code == "none" else code)
    res = train_marl(args.algo, args.scenario, args.w, out=args.out, ppo=ppo, seed=args.seed, features=feats,
                     landscapes=args.landscapes, world=world, reward=args.reward,
                     share_params=not args.unshared, progress=not args.no_progress)
    ck = res.checkpoint
    summary = {"model": str(res.model_path), "algo": ck["algo"], "trained_on": ck["trained_on"],
               "wall_s": round(res.wall_s, 2),
               "robot_transitions_per_s": round(ck["robot_transitions_per_s"]),
               "final_mean_reward": ck["curve"]["reward"][-1]}
    print_summary(summary, args.json)
    return 0
