"""``swarm-ta run`` and ``swarm-ta animate``: one experiment cell, or one episode as a GIF / MP4.

``run`` calls :func:`agents.loop.run_episodes` for K seeds and prints each metric's mean and
95% confidence interval (or, with ``--json``, one JSON object and nothing else on stdout);
``--out`` saves the per-run rows (CSV / Parquet), ``--trajectory`` re-runs the first seed
recording every genome and draws the paper's Fig. 8-9 (:mod:`agents.plots`).

``animate`` runs one environment and draws a frame every K ticks into a GIF or an MP4
(:mod:`agents.animation`).

Bad input raises ``ValueError`` naming the option, the value and the allowed range; the
``swarm-ta`` dispatcher prints it on one line and exits with status 2.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

from agents.animation import (
    ANIMATION_FORMATS,
    FRAMES_PER_SIM_SECOND,
    MAX_FRAMES,
    check_animation_output,
    write_animation,
)
from agents.base import Policy
from agents.loop import EpisodeResults, run_episodes
from agents.registry import SB3_PREFIX, make_policy, policy_names
from swarm_ta_env.config import (
    AUTO_ARENA,
    CONTROL_MODES,
    MESSAGE_MODELS,
    WorldConfig,
    check_range,
    resolve_arena_side,
)
from swarm_ta_env.files import atomic_path
from swarm_ta_env.scenarios import Scenario, make_scenario, scenario_names
from swarm_ta_env.sim import layout as L
from swarm_ta_env.sim.metrics import METRIC_NAMES

ROW_FORMATS = (".csv", ".parquet")
FIGURE_FORMATS = (".png", ".pdf", ".svg")
# option dest -> WorldConfig field
WORLD_OPTIONS = {"n_robots": "n_robots", "comm_range": "comm_range_m", "dt": "dt_s",
                 "duration": "duration_s", "message_model": "message_model", "control": "control"}


# ---------------------------------------------------------------------------- shared options
def _add_cell_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--algorithm", required=True, metavar="NAME",
                   help=f"one of {', '.join(policy_names())}, sb3:MODEL.zip, a plug-in "
                        "package.module:factory or an installed swarm_ta.policies name "
                        "(plug-ins and models run code: load only what you trust)")
    p.add_argument("--scenario", required=True, metavar="NAME",
                   help=f"one of {', '.join(scenario_names())}")
    p.add_argument("--w", type=float, required=True, help="weight of the global objective, in [0, 1]")
    p.add_argument("--sigma-exp", type=float, default=None,
                   help="mutation std (default: the paper's Table 2 value of the algorithm)")
    p.add_argument("--noise", type=float, default=None,
                   help="measurement-noise std (default: the scenario's, 0.1 for *_noisy)")
    p.add_argument("--duration", type=float, default=None, help="episode length in s (default 60)")
    p.add_argument("--n-robots", type=int, default=None, help="robots per swarm (default 20)")
    p.add_argument("--comm-range", type=float, default=None,
                   help="communication range in m (default 0.5)")
    p.add_argument("--arena-side", default=None, metavar="M",
                   help=f"side of the square arena in m (default 2), or {AUTO_ARENA!r}: "
                        "2 sqrt(N / 20) m, the paper's density of 5 robots per m^2 at any N")
    p.add_argument("--dt", type=float, default=None, help="physics tick in s (default 0.01)")
    p.add_argument("--message-model", choices=MESSAGE_MODELS, default=None,
                   help="inbox (default) or snapshot (SPEC section 2)")
    p.add_argument("--control", choices=CONTROL_MODES, default=None,
                   help="async (default: Exp(0.1 s) loops) or sync")


def world_from_args(args: argparse.Namespace) -> WorldConfig:
    """The :class:`WorldConfig` of the given options (unset options keep the defaults); a bad
    value raises ValueError naming the option."""
    changes = {field: getattr(args, dest) for dest, field in WORLD_OPTIONS.items()
               if getattr(args, dest, None) is not None}
    side = getattr(args, "arena_side", None)
    if side is not None:
        n = changes.get("n_robots", WorldConfig.n_robots)
        check_range("--n-robots", n, 1, integer=True)
        changes["arena_side_m"] = resolve_arena_side(side, int(n), "--arena-side")
    try:
        return WorldConfig(**changes)
    except ValueError as exc:
        msg = str(exc)
        for dest, field in WORLD_OPTIONS.items():
            if msg.startswith(field):
                raise ValueError(f"--{dest.replace('_', '-')}: {msg}") from None
        raise


def scenario_from_args(args: argparse.Namespace) -> Scenario:
    """The scenario by name, with ``--noise`` applied."""
    if args.noise is not None:
        check_range("--noise", args.noise, 0)
    return make_scenario(args.scenario, noise_std=args.noise)


def policy_from_args(args: argparse.Namespace) -> Policy:
    """The policy by name (``sb3:MODEL.zip`` is passed to the registry as is)."""
    kwargs = {} if args.sigma_exp is None else {"sigma_exp": args.sigma_exp}
    if kwargs and args.algorithm not in policy_names():  # sb3: models and plug-ins take none
        raise ValueError(f"--sigma-exp applies to the rule-based algorithms only, not {args.algorithm!r}")
    try:
        return make_policy(args.algorithm, **kwargs)
    except (ImportError, OSError, zipfile.BadZipFile) as exc:
        raise ValueError(f"cannot load algorithm {args.algorithm!r}: {exc}") from None
    except ValueError as exc:
        if str(exc).startswith("sigma_exp"):
            raise ValueError(f"--sigma-exp: {exc}") from None
        raise


def check_output(option: str, path: str, allowed: tuple[str, ...]) -> Path:
    """``path`` as a Path, after checking its extension and that its directory exists."""
    p = Path(path)
    if p.suffix.lower() not in allowed:
        raise ValueError(f"{option} must end in {' or '.join(allowed)}, got {path!r}")
    if not p.parent.is_dir():
        raise ValueError(f"{option}: directory {str(p.parent)!r} does not exist")
    return p


# ---------------------------------------------------------------------------- run
def register_run(subparsers: argparse._SubParsersAction) -> None:
    """Add ``swarm-ta run``."""
    p = subparsers.add_parser(
        "run", help="run K seeded episodes of one algorithm and print mean and 95%% CI per metric",
        description="Run K seeded episodes (seeds S .. S+K-1) of one algorithm on one scenario "
                    "and print each metric's mean and 95% t confidence interval.")
    _add_cell_options(p)
    p.add_argument("--seeds", type=int, default=20, help="number of runs K (default 20)")
    p.add_argument("--seed-offset", type=int, default=0, help="first seed S (default 0)")
    p.add_argument("--out", default=None, metavar="FILE",
                   help="write one row per run (.csv or .parquet)")
    p.add_argument("--json", action="store_true",
                   help="print one JSON object {config, runs, summary} and nothing else on stdout")
    p.add_argument("--trajectory", default=None, metavar="FILE.png",
                   help="re-run the first seed and draw x_n(t) and xbar(t) (paper Fig. 8-9)")
    p.set_defaults(func=run_command)


def run_command(args: argparse.Namespace) -> int:
    """Body of ``swarm-ta run``: validate everything, run, then print and write."""
    check_range("--w", args.w, 0, 1)
    check_range("--seeds", args.seeds, 1, integer=True)
    check_range("--seed-offset", args.seed_offset, 0, integer=True)
    out = check_output("--out", args.out, ROW_FORMATS) if args.out else None
    traj = check_output("--trajectory", args.trajectory, FIGURE_FORMATS) if args.trajectory else None
    world = world_from_args(args)
    scen = scenario_from_args(args)
    policy = policy_from_args(args)
    results = run_episodes(policy, scen, args.w, args.seeds, world, seed_offset=args.seed_offset,
                           progress=True)
    if args.algorithm not in policy_names() and not args.algorithm.startswith(SB3_PREFIX):
        # a plug-in: the algorithm string names the run, the policy's own name is kept beside it
        results.config = {**results.config, "algorithm": args.algorithm,
                          "policy_name": results.config.get("algorithm")}
    note: Callable[[str], None] = (lambda s: print(s, file=sys.stderr)) if args.json else print
    if args.json:
        print(json.dumps(json_payload(results, args.seed_offset), allow_nan=False))
    else:
        print(format_table(results))
    if out is not None:
        write_rows(results, out)
        note(f"wrote {len(results.seeds)} rows to {out}")
    if traj is not None:
        first = run_episodes(policy, scen, args.w, [results.seeds[0]], world, record_series=True,
                             record_genomes=True, optimality_gap=False)
        assert first.genomes is not None and first.series is not None
        title = (f"{results.config['algorithm']} on {scen.name}, w = {args.w:g}, "
                 f"seed {first.seeds[0]}")
        with atomic_path(traj) as tmp:
            from agents.plots import plot_genome_trajectories  # matplotlib: only here

            plot_genome_trajectories(first.times_s, first.genomes[0], first.series[0, L.S_XBAR],
                                     scen.g_optimum, title, path=tmp)
        note(f"wrote genome trajectories of seed {first.seeds[0]} to {traj}")
    return 0


def run_metric_names(results: EpisodeResults) -> list[str]:
    """The metrics reported per run: SPEC section 5 metrics, plus optimality_gap if present."""
    return [k for k in (*METRIC_NAMES, "optimality_gap") if k in results.metrics]


def _finite_or_none(v: float) -> float | None:
    v = float(v)
    return v if math.isfinite(v) else None


def json_payload(results: EpisodeResults, seed_offset: int) -> dict[str, Any]:
    """``{"config", "runs", "summary"}`` with every NaN / inf replaced by None."""
    names = run_metric_names(results)
    config = {k: (_finite_or_none(v) if isinstance(v, float) else v)
              for k, v in results.config.items()}
    config.update(n_seeds=len(results.seeds), seed_offset=int(seed_offset))
    runs = [{"seed": int(s), **{k: _finite_or_none(results.metrics[k][i]) for k in names}}
            for i, s in enumerate(results.seeds)]
    summary = {k: {q: _finite_or_none(v) for q, v in ci.items()}
               for k, ci in results.summary().items()}
    return {"config": config, "runs": runs, "summary": summary}


def format_table(results: EpisodeResults) -> str:
    """A header line naming the settings, then one line per metric: mean and 95% CI."""
    c = results.config
    seeds = results.seeds
    header = (f"{c['algorithm']} on {c['scenario']} | w = {c['w']:g} | {len(seeds)} seeds "
              f"({seeds[0]}..{seeds[-1]}) | {c['duration_s']:g} s, dt {c['dt_s']:g} s | "
              f"N = {c['n_robots']} | comm {c['comm_range_m']:g} m | {c['message_model']}, "
              f"{c['control']} | noise {c['noise_std']:g}")
    if "sigma_exp" in c:
        header += f" | sigma_exp {c['sigma_exp']:g}"
    lines = [header, f"{'metric':<20}{'mean':>11}   95% CI"]
    for name, s in results.summary().items():
        lines.append(f"{name:<20}{s['mean']:>11.4f}   [{s['ci_low']:.4f}, {s['ci_high']:.4f}]")
    return "\n".join(lines)


def write_rows(results: EpisodeResults, path: Path) -> None:
    """One row per run (seed, metrics, settings) as CSV or Parquet, by ``path``'s extension,
    written to a temporary file and moved into place."""
    import pandas as pd

    check_output("--out", str(path), ROW_FORMATS)
    df = pd.DataFrame(results.rows())
    with atomic_path(path) as tmp:
        if path.suffix.lower() == ".csv":
            df.to_csv(tmp, index=False)
        else:
            df.to_parquet(tmp, index=False)


# ---------------------------------------------------------------------------- animate
def register_animate(subparsers: argparse._SubParsersAction) -> None:
    """Add ``swarm-ta animate``."""
    p = subparsers.add_parser(
        "animate", help="write an animated GIF or MP4 of one episode",
        description="Run one episode and write an animation (GIF, or MP4 when ffmpeg is on PATH): "
                    "the arena with robots coloured by genome and their links, and xbar(t) "
                    "against the optimum of g.")
    _add_cell_options(p)
    p.add_argument("--seed", type=int, default=0, help="seed of the episode (default 0)")
    p.add_argument("--fps", type=float, default=10.0,
                   help="playback frames per second of wall-clock time (default 10)")
    p.add_argument("--every", type=int, default=None, metavar="K",
                   help=f"keep a frame every K ticks (default: {FRAMES_PER_SIM_SECOND:g} frames per "
                        f"simulated second, at most {MAX_FRAMES} frames)")
    p.add_argument("--out", required=True, metavar="FILE.gif|FILE.mp4",
                   help="the animation to write; its suffix picks the format (.mp4 needs ffmpeg)")
    p.set_defaults(func=animate_command)


def animate_command(args: argparse.Namespace) -> int:
    """Body of ``swarm-ta animate``."""
    check_range("--w", args.w, 0, 1)
    check_range("--seed", args.seed, 0, integer=True)
    check_range("--fps", args.fps, 0, lo_open=True)
    if args.every is not None:
        check_range("--every", args.every, 1, integer=True)
    out = check_output("--out", args.out, ANIMATION_FORMATS)
    check_animation_output("--out", out)
    world = world_from_args(args)
    scen = scenario_from_args(args)
    policy = policy_from_args(args)
    with atomic_path(out) as tmp:
        n_frames = write_animation(policy, scen, args.w, world, args.seed, Path(tmp), fps=args.fps,
                                   every=args.every)
    print(f"wrote {n_frames} frames to {out}")
    return 0
