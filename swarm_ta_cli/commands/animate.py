"""``swarm-ta animate``: one episode as an animated GIF or MP4.

Runs one environment and draws a frame every K ticks (:mod:`agents.animation`): the arena with
robots coloured by genome and their links, and xbar(t) against the optimum of g.
"""

from __future__ import annotations

import argparse

from swarm_ta_cli import options

SUMMARY = "write an animated GIF or MP4 of one episode"


def register(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add ``swarm-ta animate``."""
    from agents.animation import FRAMES_PER_SIM_SECOND, MAX_FRAMES

    p = sub.add_parser(
        "animate", help=SUMMARY,
        description="Run one episode and write an animation (GIF, or MP4 when ffmpeg is on PATH): "
                    "the arena with robots coloured by genome and their links, and xbar(t) "
                    "against the optimum of g.")
    options.add_cell(p)
    options.add_seed(p, "seed of the episode")
    p.add_argument("--fps", type=float, default=10.0,
                   help="playback frames per second of wall-clock time (default 10)")
    p.add_argument("--every", type=int, default=None, metavar="K",
                   help=f"keep a frame every K ticks (default: {FRAMES_PER_SIM_SECOND:g} frames per "
                        f"simulated second, at most {MAX_FRAMES} frames)")
    options.add_out(p, metavar="FILE.gif|FILE.mp4",
                    help="the animation to write; its suffix picks the format (.mp4 needs ffmpeg)")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Validate, run the episode and write its animation atomically."""
    from pathlib import Path

    from agents.animation import ANIMATION_FORMATS, check_animation_output, write_animation
    from agents.command import check_output
    from swarm_ta_env.config import check_range
    from swarm_ta_env.files import atomic_path

    check_range("--w", args.w, 0, 1)
    check_range("--seed", args.seed, 0, integer=True)
    check_range("--fps", args.fps, 0, lo_open=True)
    if args.every is not None:
        check_range("--every", args.every, 1, integer=True)
    out = check_output("--out", args.out, ANIMATION_FORMATS)
    check_animation_output("--out", out)
    world = options.world_from_args(args)
    scen = options.scenario_from_args(args)
    policy = options.policy_from_args(args)
    with atomic_path(out) as tmp:
        n_frames = write_animation(policy, scen, args.w, world, args.seed, Path(tmp), fps=args.fps,
                                   every=args.every)
    print(f"wrote {n_frames} frames to {out}")
    return 0
