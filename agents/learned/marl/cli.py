"""``swarm-ta train-marl`` / ``python -m agents.learned.marl.cli``: train MAPPO or IPPO.

    python -m agents.learned.marl.cli --algo mappo --scenario scenario2 --w 0.5 --out s2.pt
    python -m agents.learned.marl.cli --algo ippo --landscapes random --genome-only --out any.pt
    swarm-ta train-marl --reward difference --code even --genome-only --out s2_diff.pt
    swarm-ta run --algorithm torchrl:s2.pt --scenario scenario2 --w 0.5    # async evaluation

Writes MODEL.pt (actor, critic, settings, learning curve; see :mod:`.train`) and prints a
one-line summary (``--json``: one JSON object).
"""

from __future__ import annotations

import argparse
import sys

from agents.command import print_summary, run_standalone
from agents.learned.codes import CODE_KINDS, code_length
from agents.learned.landscapes import LANDSCAPE_FAMILIES
from swarm_ta_env.config import WorldConfig, check_range
from swarm_ta_env.envs.rewards import REWARD_MODES
from swarm_ta_env.scenarios import scenario_names


def _add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--algo", choices=("mappo", "ippo"), default="mappo",
                   help="mappo (critic on local features + global state, default) or ippo (local critic)")
    p.add_argument("--scenario", default="scenario1", help=f"one of {', '.join(scenario_names())}")
    p.add_argument("--w", type=float, default=0.5, help="weight of g in Pi, in [0, 1] (default 0.5)")
    p.add_argument("--landscapes", choices=tuple(LANDSCAPE_FAMILIES), default=None,
                   help="train on random landscapes instead of --scenario / --w")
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
    p.add_argument("--n-envs", type=int, default=16, help="environments (x 20 robots, default 16)")
    p.add_argument("--rollout-steps", type=int, default=50, help="control loops per iteration")
    p.add_argument("--duration", type=float, default=60.0, help="training episode length in s")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", required=True, metavar="MODEL.pt")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--no-progress", action="store_true")


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """``swarm-ta train-marl``: the options of :func:`main`."""
    p = sub.add_parser("train-marl", help="train a MAPPO / IPPO swarm policy (TorchRL)", description=__doc__,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    _add_arguments(p)
    p.set_defaults(func=_run)
    return p


def _run(args: argparse.Namespace) -> int:
    from agents.learned.marl.features import FeatureSettings
    from agents.learned.marl.train import PPOSettings, train_marl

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


def main(argv: list[str] | None = None) -> int:
    """``python -m agents.learned.marl.cli --out MODEL.pt [...]``; bad input: exit status 2."""
    return run_standalone("python -m agents.learned.marl.cli", __doc__, _add_arguments, _run, argv)


if __name__ == "__main__":
    sys.exit(main())
