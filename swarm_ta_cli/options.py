"""Options that several ``swarm-ta`` subcommands share, declared once.

Each ``add_*`` adds one option (or one group) to a subcommand's parser; the subcommand passes
the text that says what the option means for it where that differs (``--quick``). Units:
``--w`` is dimensionless in [0, 1], ``--duration`` simulated seconds, ``--comm-range`` and
``--arena-side`` metres, ``--dt`` seconds.

Three names mean different things per command and are therefore declared by each command:
``--algorithm`` (``run``/``animate``: the one policy of a cell; ``leaderboard``: extra policies,
repeatable), ``--algo`` (SB3 ppo/sac, or mappo/ippo) and ``--code`` (each trainer's own codes).

:func:`add_cell` is the experiment cell of ``run`` and ``animate``; :func:`world_from_args`,
:func:`scenario_from_args` and :func:`policy_from_args` read it back through the library
functions of :mod:`agents.command` (plain keyword parameters).
"""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from agents.base import Policy
    from swarm_ta_env.config import WorldConfig
    from swarm_ta_env.scenarios import Scenario


def add_out(p: argparse.ArgumentParser, required: bool = True,
            help: str = "results folder (created; resumed if present)", metavar: str | None = "DIR") -> None:
    """``--out DIR`` (or the file the command writes: ``metavar`` names it)."""
    p.add_argument("--out", required=required, default=None, metavar=metavar, help=help)


def add_quick(p: argparse.ArgumentParser, what: str) -> None:
    """``--quick``: the command's smoke variant; ``what`` says what it shrinks."""
    p.add_argument("--quick", action="store_true", help=what)


def add_seeds(p: argparse.ArgumentParser, per: str = "cell", default: str = "the definition's",
              value: int | None = None) -> None:
    """``--seeds K``: seeds per cell (or per task); ``value`` is the default number (None: the
    command's definition decides), ``default`` the text that says so."""
    p.add_argument("--seeds", type=int, default=value, metavar="K",
                   help=f"seeds per {per} (default: {default})")


def add_seed(p: argparse.ArgumentParser, what: str = "episode seed", default: int = 0) -> None:
    """``--seed S``: the one seed of an episode, a training run or a search."""
    p.add_argument("--seed", type=int, default=default, metavar="S", help=f"{what} (default {default})")


def add_workers(p: argparse.ArgumentParser, default: str = "every core", in_process: bool = True) -> None:
    """``--workers J``: local worker processes (checked >= 1 by the command); ``in_process``:
    1 runs in this process."""
    one = "; 1 = in this process" if in_process else ""
    p.add_argument("--workers", type=int, metavar="J",
                   help=f"local worker processes (default: {default}{one})")


def add_cluster(p: argparse.ArgumentParser, plugins_note: bool = False) -> None:
    """``--scheduler ADDRESS`` and ``--cells-per-task C``: a Dask cluster and the task size."""
    note = "; plug-in modules must be importable on its workers" if plugins_note else ""
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help=f"run the tasks on this Dask distributed scheduler (e.g. tcp://host:8786){note}")
    p.add_argument("--cells-per-task", type=int, metavar="C",
                   help="cells per task (default: about 200 runs, >= 4 tasks per worker)")


def add_no_progress(p: argparse.ArgumentParser) -> None:
    """``--no-progress``: no progress bar (bars are drawn on stderr, and only on a terminal)."""
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def add_json(p: argparse.ArgumentParser, what: str = "print one JSON object and nothing else") -> None:
    """``--json``: machine-readable output on stdout."""
    p.add_argument("--json", action="store_true", help=what)


def add_model_outputs(p: argparse.ArgumentParser, metavar: str) -> None:
    """A trainer's ``--out MODEL`` (required), ``--json`` and ``--no-progress``."""
    add_out(p, metavar=metavar, help="where to save the model")
    add_json(p, "print one JSON object")
    add_no_progress(p)


def add_scenario(p: argparse.ArgumentParser, help: str, default: str | None = "scenario1",
                 metavar: str = "NAME") -> None:
    """``--scenario NAME``: a landscape (``default`` None: the option is required)."""
    p.add_argument("--scenario", required=default is None, default=default, metavar=metavar, help=help)


def scenario_choices() -> str:
    """``one of scenario1, ...``: the built-in scenario names, for a help text."""
    from swarm_ta_env.scenarios import scenario_names

    return f"one of {', '.join(scenario_names())}"


def add_w(p: argparse.ArgumentParser, default: float | None = 0.5, required: bool = False,
          help: str | None = None) -> None:
    """``--w W``: the weight of the global objective g in Pi = (1 - w) f + w g, in [0, 1]."""
    text = help or "weight of g in Pi, in [0, 1]" + ("" if default is None else f" (default {default:g})")
    p.add_argument("--w", type=float, default=default, required=required, help=text)


def add_duration(p: argparse.ArgumentParser, default: float | None, help: str) -> None:
    """``--duration S``: an episode's length in simulated seconds."""
    p.add_argument("--duration", type=float, default=default, help=help)


def add_n_robots(p: argparse.ArgumentParser, default: int | None, help: str) -> None:
    """``--n-robots N``: robots per swarm."""
    p.add_argument("--n-robots", type=int, default=default, help=help)


def add_n_envs(p: argparse.ArgumentParser, default: int, help: str) -> None:
    """``--n-envs B``: environments trained on at once (each with its swarm of robots)."""
    p.add_argument("--n-envs", type=int, default=default, help=help)


def add_landscapes(p: argparse.ArgumentParser, help: str) -> None:
    """``--landscapes FAMILY``: train on random landscapes (:mod:`agents.learned.landscapes`)."""
    from agents.learned.landscapes import LANDSCAPE_FAMILIES

    p.add_argument("--landscapes", choices=tuple(LANDSCAPE_FAMILIES), default=None, help=help)


# ---------------------------------------------------------------------------- the cell of run / animate
def add_cell(p: argparse.ArgumentParser) -> None:
    """The options of one experiment cell: algorithm, scenario, w and the world."""
    from agents.registry import policy_names
    from swarm_ta_env.config import AUTO_ARENA, CONTROL_MODES, MESSAGE_MODELS

    p.add_argument("--algorithm", required=True, metavar="NAME",
                   help=f"one of {', '.join(policy_names())}, sb3:MODEL.zip, a plug-in "
                        "package.module:factory or an installed swarm_ta.policies name "
                        "(plug-ins and models run code: load only what you trust)")
    add_scenario(p, scenario_choices(), default=None)
    add_w(p, default=None, required=True, help="weight of the global objective, in [0, 1]")
    p.add_argument("--sigma-exp", type=float, default=None,
                   help="mutation std (default: the paper's Table 2 value of the algorithm)")
    p.add_argument("--noise", type=float, default=None,
                   help="measurement-noise std (default: the scenario's, 0.1 for *_noisy)")
    add_duration(p, None, "episode length in s (default 60)")
    add_n_robots(p, None, "robots per swarm (default 20)")
    p.add_argument("--comm-range", type=float, default=None,
                   help="communication range in m (default 0.5)")
    p.add_argument("--arena-side", default=None, metavar="M",
                   help=f"side of the square arena in m (default 2), or {AUTO_ARENA!r}: "
                        "2 sqrt(N / 20) m, the paper's density of 5 robots per m^2 at any N")
    p.add_argument("--dt", type=float, default=None, help="physics tick in s (default 0.01)")
    p.add_argument("--message-model", choices=tuple(MESSAGE_MODELS), default=None,
                   help="; ".join(f"{name}: {m.description}" for name, m in MESSAGE_MODELS.items())
                        + " (default inbox; SPEC section 2)")
    p.add_argument("--control", choices=CONTROL_MODES, default=None,
                   help="async (default: Exp(0.1 s) loops) or sync")


def world_from_args(args: argparse.Namespace) -> WorldConfig:
    """The world of :func:`add_cell`'s options (:func:`agents.command.world_from_options`)."""
    from agents.command import WORLD_OPTIONS, world_from_options

    return world_from_options(**{k: getattr(args, k, None) for k in (*WORLD_OPTIONS, "arena_side")})


def scenario_from_args(args: argparse.Namespace) -> Scenario:
    """The scenario of :func:`add_cell`'s options, ``--noise`` applied."""
    from agents.command import scenario_from_options

    return scenario_from_options(args.scenario, args.noise)


def policy_from_args(args: argparse.Namespace) -> Policy:
    """The policy of :func:`add_cell`'s options (:func:`agents.command.policy_from_options`)."""
    from agents.command import policy_from_options

    return policy_from_options(args.algorithm, args.sigma_exp)
