"""``swarm-ta train``: train a shared PPO / SAC policy on the sync-mode SB3 adapter.

    swarm-ta train --algo ppo --scenario scenario1 --w 0.5 --timesteps 2000000 --out s1.zip
    swarm-ta train --algo ppo --landscapes random --timesteps 8000000 --out any.zip
    swarm-ta run --algorithm sb3:s1.zip --scenario scenario1 --w 0.5   # async evaluation

Writes MODEL.zip (settings inside), MODEL.json (the same settings and timings, to read),
MODEL.monitor.csv (VecMonitor episode log) and MODEL.png (learning curve). Learned policies
against the EE algorithms: ``swarm-ta rl-vs-ee --out DIR``.
"""

from __future__ import annotations

import argparse

from agents.learned.model_file import ALGORITHM_NAMES
from agents.learned.observation import ACTION_MODES
from swarm_ta_cli import options

SUMMARY = "train a learned (SB3) swarm policy"


def register(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add the ``train`` subcommand."""
    p = sub.add_parser("train", help=SUMMARY, description=__doc__,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--algo", choices=ALGORITHM_NAMES, default="ppo", help="ppo (default) or sac")
    options.add_scenario(p, f"training landscape, {options.scenario_choices()} (default scenario1)")
    options.add_w(p)
    options.add_landscapes(p, "draw f, g and w per environment and episode instead of --scenario/--w")
    p.add_argument("--timesteps", type=int, default=2_000_000,
                   help="robot transitions to train on (default 2e6, about a minute of PPO here)")
    options.add_seed(p, "seed of SB3, torch and the episodes")
    options.add_n_envs(p, 16, "environments B; the VecEnv has B x 20 robot slots (default 16)")
    options.add_duration(p, 60.0, "training episode length in s")
    p.add_argument("--history", type=int, default=2, help="own earlier loops in the observation")
    p.add_argument("--action-mode", choices=ACTION_MODES, default="delta",
                   help="delta (x += 0.1 a, default) or absolute (x = (a + 1) / 2)")
    p.add_argument("--sampled-eval", action="store_true",
                   help="the saved model acts by sampling its Gaussian when evaluated (PPO; "
                        "recommended with --landscapes random), not by its mean action")
    options.add_out(p, metavar="MODEL.zip", help="where to save the model")
    p.add_argument("--no-plot", action="store_true", help="skip the learning-curve figure")
    options.add_no_progress(p)
    options.add_json(p, "print the result as one JSON object")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Train and print where the model went, how long it took and how to evaluate it."""
    import json
    import sys

    from agents.learned.observation import ActionSettings, ObservationSettings
    from agents.learned.train import train
    from agents.learned.vec_env import TRAIN_WORLD
    from swarm_ta_env.config import check_range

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
