"""``swarm-ta train-cmaes``: evolve a shared MLP by CMA-ES (neuroevolution).

    swarm-ta train-cmaes --scenario scenario2 --w 0.5 --code even --out s2_even.npz
    swarm-ta run --algorithm cmaes:s2_even.npz --scenario scenario2 --w 0.5 --seeds 20

Fitness is team fitness (the episode's mean total F); episodes are the paper's async world
(``--duration`` s, default 60). Writes MODEL.npz (weights, settings, learning curve; see
:mod:`agents.learned.neuroevo.model_file`) and prints a one-line summary (``--json``: one JSON
object).
"""

from __future__ import annotations

import argparse

from agents.learned.neuroevo.network import CODE_KINDS
from swarm_ta_cli import options

SUMMARY = "evolve a shared MLP swarm policy by CMA-ES on team fitness (neuroevolution)"
# train_cmaes argument -> option, so that an error names the option the user typed
OPTION_OF = {"w": "--w", "code": "--code", "budget_transitions": "--budget", "popsize": "--popsize",
             "episodes_per_candidate": "--episodes", "hidden": "--hidden", "sigma0": "--sigma0",
             "seed": "--seed"}


def register(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add ``swarm-ta train-cmaes``."""
    from agents.learned.neuroevo.train import DEFAULT_BUDGET

    p = sub.add_parser("train-cmaes", help=SUMMARY, description=__doc__,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    options.add_scenario(p, options.scenario_choices())
    options.add_w(p)
    p.add_argument("--code", choices=CODE_KINDS, default="none",
                   help="per-robot code input: none (default), even ((k + 0.5) / N over a random "
                        "permutation) or random (uniform in [-1, 1])")
    p.add_argument("--budget", type=int, default=DEFAULT_BUDGET, metavar="TRANSITIONS",
                   help=f"robot transitions (robot control loops) to spend (default {DEFAULT_BUDGET:,})")
    p.add_argument("--popsize", type=int, default=16, help="candidates per generation (default 16)")
    p.add_argument("--episodes", type=int, default=2,
                   help="episodes per candidate and generation (default 2)")
    p.add_argument("--hidden", type=int, default=16, help="tanh units of the hidden layer (default 16)")
    p.add_argument("--sigma0", type=float, default=0.1, help="initial CMA-ES step size (default 0.1)")
    options.add_duration(p, 60.0, "episode length in s (default 60)")
    options.add_seed(p, "seed of CMA-ES and the episodes")
    options.add_model_outputs(p, "MODEL.npz")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Evolve and print the summary (model, generations, transitions, wall s, fitness)."""
    from agents.command import print_summary
    from agents.learned.neuroevo.train import train_cmaes
    from swarm_ta_env.config import WorldConfig, check_range

    check_range("--duration", args.duration, 0.01)
    try:
        res = train_cmaes(args.scenario, args.w, code=args.code, budget_transitions=args.budget,
                          popsize=args.popsize, episodes_per_candidate=args.episodes, hidden=args.hidden,
                          sigma0=args.sigma0, seed=args.seed, world=WorldConfig(duration_s=args.duration),
                          out=args.out, progress=not args.no_progress)
    except ValueError as exc:
        name, _, rest = str(exc).partition(" ")
        if name in OPTION_OF:
            raise ValueError(f"{OPTION_OF[name]} {rest}") from None
        raise
    s = res.settings
    summary = {"model": str(res.model_path), "trained_on": s["trained_on"], "code": args.code,
               "generations": s["generations"], "robot_transitions": res.robot_transitions,
               "wall_s": round(res.wall_s, 2), "robot_transitions_per_s": round(s["robot_transitions_per_s"]),
               "final_mean_fitness": float(res.curve["mean_fitness"][-1]), "best_fitness": res.best_fitness}
    print_summary(summary, args.json)
    return 0
