"""``swarm-ta train-cmaes`` / ``python -m agents.learned.neuroevo.cli``: evolve a shared MLP by CMA-ES.

    swarm-ta train-cmaes --scenario scenario2 --w 0.5 --code even --out s2_even.npz
    swarm-ta run --algorithm cmaes:s2_even.npz --scenario scenario2 --w 0.5 --seeds 20

Fitness is team fitness (the episode's mean total F); episodes are the paper's async world
(``--duration`` s, default 60). Writes MODEL.npz (weights, settings, learning curve; see
:mod:`.model_file`) and prints a one-line summary (``--json``: one JSON object).
"""

from __future__ import annotations

import argparse
import sys

from agents.command import print_summary, run_standalone
from agents.learned.neuroevo.network import CODE_KINDS
from swarm_ta_env.config import WorldConfig, check_range
from swarm_ta_env.scenarios import scenario_names

HELP = "evolve a shared MLP swarm policy by CMA-ES on team fitness (neuroevolution)"
# train_cmaes argument -> option, so that an error names the option the user typed
OPTION_OF = {"w": "--w", "code": "--code", "budget_transitions": "--budget", "popsize": "--popsize",
             "episodes_per_candidate": "--episodes", "hidden": "--hidden", "sigma0": "--sigma0",
             "seed": "--seed"}


def _add_arguments(p: argparse.ArgumentParser) -> None:
    from agents.learned.neuroevo.train import DEFAULT_BUDGET

    p.add_argument("--scenario", default="scenario1", help=f"one of {', '.join(scenario_names())}")
    p.add_argument("--w", type=float, default=0.5, help="weight of g in Pi, in [0, 1] (default 0.5)")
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
    p.add_argument("--duration", type=float, default=60.0, help="episode length in s (default 60)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", required=True, metavar="MODEL.npz")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--no-progress", action="store_true")


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """``swarm-ta train-cmaes``: the options of :func:`main`."""
    p = sub.add_parser("train-cmaes", help=HELP, description=__doc__,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    _add_arguments(p)
    p.set_defaults(func=_run)
    return p


def _run(args: argparse.Namespace) -> int:
    from agents.learned.neuroevo.train import train_cmaes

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


def main(argv: list[str] | None = None) -> int:
    """``python -m agents.learned.neuroevo.cli --out MODEL.npz [...]``; bad input: exit status 2."""
    return run_standalone("python -m agents.learned.neuroevo.cli", __doc__, _add_arguments, _run, argv)


if __name__ == "__main__":
    sys.exit(main())
