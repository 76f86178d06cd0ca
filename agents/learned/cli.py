"""``swarm-ta train``: train a shared PPO / SAC policy on the sync-mode SB3 adapter.

    swarm-ta train --algo ppo --scenario scenario1 --w 0.5 --timesteps 2000000 --out s1.zip
    swarm-ta train --algo ppo --landscapes random --timesteps 8000000 --out any.zip
    swarm-ta run --algorithm sb3:s1.zip --scenario scenario1 --w 0.5   # async evaluation

Writes MODEL.zip (settings inside), MODEL.json (the same settings and timings, to read),
MODEL.monitor.csv (VecMonitor episode log) and MODEL.png (learning curve). The PPO vs EE
benchmark is a separate entry point: ``python -m benchmarks.experiments.rl_vs_ee --out DIR``.
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from agents.learned.landscapes import LANDSCAPE_FAMILIES
from agents.learned.model_file import ALGORITHM_NAMES
from agents.learned.observation import ACTION_MODES, ActionSettings, ObservationSettings
from swarm_ta_env.config import check_range
from swarm_ta_env.scenarios import scenario_names


def register_train(subparsers: Any) -> argparse.ArgumentParser:
    """Add the ``train`` subcommand to the ``swarm-ta`` dispatcher."""
    p = subparsers.add_parser("train", help="train a learned (SB3) swarm policy",
                              description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--algo", choices=ALGORITHM_NAMES, default="ppo", help="ppo (default) or sac")
    p.add_argument("--scenario", default="scenario1", metavar="NAME",
                   help=f"training landscape, one of {', '.join(scenario_names())} (default scenario1)")
    p.add_argument("--w", type=float, default=0.5, help="weight of g in Pi, in [0, 1] (default 0.5)")
    p.add_argument("--landscapes", choices=tuple(LANDSCAPE_FAMILIES), default=None,
                   help="draw f, g and w per environment and episode instead of --scenario/--w")
    p.add_argument("--timesteps", type=int, default=2_000_000,
                   help="robot transitions to train on (default 2e6, about a minute of PPO here)")
    p.add_argument("--seed", type=int, default=0, help="seed of SB3, torch and the episodes")
    p.add_argument("--n-envs", type=int, default=16,
                   help="environments B; the VecEnv has B x 20 robot slots (default 16)")
    p.add_argument("--duration", type=float, default=60.0, help="training episode length in s")
    p.add_argument("--history", type=int, default=2, help="own earlier loops in the observation")
    p.add_argument("--action-mode", choices=ACTION_MODES, default="delta",
                   help="delta (x += 0.1 a, default) or absolute (x = (a + 1) / 2)")
    p.add_argument("--sampled-eval", action="store_true",
                   help="the saved model acts by sampling its Gaussian when evaluated (PPO; "
                        "recommended with --landscapes random), not by its mean action")
    p.add_argument("--out", required=True, metavar="MODEL.zip", help="where to save the model")
    p.add_argument("--no-plot", action="store_true", help="skip the learning-curve figure")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--json", action="store_true", help="print the result as one JSON object")
    p.set_defaults(func=_train_command)
    return p


def _train_command(args: argparse.Namespace) -> int:
    from agents.learned.train import train
    from agents.learned.vec_env import TRAIN_WORLD

    check_range("--timesteps", args.timesteps, 1, integer=True)
    check_range("--n-envs", args.n_envs, 1, integer=True)
    check_range("--seed", args.seed, 0, integer=True)
    check_range("--w", args.w, 0, 1)
    world = TRAIN_WORLD.replace(duration_s=args.duration)
    result = train(args.algo, args.scenario, args.w, out=args.out, timesteps=args.timesteps,
                   seed=args.seed, n_envs=args.n_envs, landscapes=args.landscapes, world=world,
                   observation=ObservationSettings(history=args.history),
                   action=ActionSettings(mode=args.action_mode),
                   deterministic_eval=not args.sampled_eval, progress=not args.no_progress,
                   plot=not args.no_plot)
    summary = {"model": str(result.model_path),
               "figure": str(result.figure_path) if result.figure_path else None,
               "monitor": str(result.monitor_path), "timesteps": result.timesteps,
               "wall_s": round(result.wall_s, 2),
               "rollout_transitions_per_s": round(result.rollout_transitions_per_s)}
    if args.json:
        print(json.dumps(summary))
    else:
        for k, v in summary.items():
            print(f"{k:>26}: {v}")
        print(f"evaluate: swarm-ta run --algorithm sb3:{result.model_path} --scenario "
              f"{args.scenario} --w {args.w:g}", file=sys.stderr)
    return 0
