"""``swarm-ta animate`` rows of ``swarm-ta bench``: the wall time of one 60 s episode of 20
robots written as a GIF in a fresh process (issue 25's target: at most 10 s; it took 84 s when
every frame redrew the whole figure), and the cost of a frame at 20 and at 2,000 robots in
process (drawing only grows with the robots and links drawn; :mod:`agents.animation`).
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from benchmarks.throughput.harness import result_row
from benchmarks.throughput.startup import _wall_of

TARGET_ANIMATE_S_MAX = 10.0  # one 60 s episode of 20 robots as a GIF, fresh process (issue 25)
ANIMATE_CELL = ("--algorithm", "biobjective_ee", "--scenario", "scenario2", "--w", "0.5")


def measure_animate_command(duration_s: float = 60.0, timeout_s: float = 600.0) -> dict[str, Any]:
    """Wall time (s) of ``swarm-ta animate`` for one ``duration_s`` episode of 20 robots
    (bi-objective EE, Scenario 2, default frame spacing) in a fresh process, after one untimed
    run that fills numba's cache; the target applies to the issue's 60 s episode only."""
    with tempfile.TemporaryDirectory(prefix="swarm-ta-bench-") as tmp:
        out = Path(tmp) / "episode.gif"
        args = [sys.executable, "-m", "swarm_ta_cli", "animate", *ANIMATE_CELL,
                "--duration", f"{duration_s:g}", "--out", str(out)]
        _wall_of([*args[:-1], str(Path(tmp) / "warm.gif")], timeout_s)
        wall, cpu = _wall_of(args, timeout_s)
        from PIL import Image

        with Image.open(out) as im:
            frames = im.n_frames
    return result_row(f"animate/N20/{duration_s:g}s", f"swarm-ta animate, 20 robots x {duration_s:g} s, GIF",
                      path="cli", B=1, N=20, rate=wall, unit="s", wall_s=wall, cpu_s=cpu,
                      target=TARGET_ANIMATE_S_MAX if duration_s == 60.0 else None, target_max=True,
                      frames=frames)


def measure_frame_cost(n_robots: int, duration_s: float = 10.0) -> dict[str, Any]:
    """Milliseconds per frame of :func:`agents.animation.write_animation` in this process (the
    episode simulated and drawn, the GIF encoded) for ``n_robots`` robots at the paper's
    density (``arena_side_m="auto"``), after an untimed 1 s episode (kernels, fonts)."""
    from agents.animation import write_animation
    from agents.registry import make_policy
    from swarm_ta_env.config import WorldConfig, resolve_arena_side
    from swarm_ta_env.scenarios import make_scenario

    side = resolve_arena_side("auto", n_robots)
    scen = make_scenario("scenario2")
    with tempfile.TemporaryDirectory(prefix="swarm-ta-bench-") as tmp:
        warm = WorldConfig(n_robots=n_robots, duration_s=1.0, arena_side_m=side)
        write_animation(make_policy("biobjective_ee"), scen, 0.5, warm, 0, Path(tmp) / "w.gif",
                        progress=False)
        world = WorldConfig(n_robots=n_robots, duration_s=duration_s, arena_side_m=side)
        t0 = time.perf_counter()
        c0 = time.process_time()
        frames = write_animation(make_policy("biobjective_ee"), scen, 0.5, world, 0,
                                 Path(tmp) / "episode.gif", progress=False)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    return result_row(f"animate/frame/N{n_robots}", f"animate in process, {n_robots} robots, ms per frame",
                      path="animate", B=1, N=n_robots, rate=1e3 * wall / frames, unit="ms/frame",
                      wall_s=wall, cpu_s=cpu, frames=frames)


def measure_animation(*, quick: bool = False) -> list[dict[str, Any]]:
    """Full: the fresh-process 60 s / 20-robot GIF against its target, and ms per frame at 20
    and 2,000 robots. Quick: ms per frame at 20 robots over a 2 s episode."""
    if quick:
        return [measure_frame_cost(20, duration_s=2.0)]
    return [measure_animate_command(60.0), measure_frame_cost(20), measure_frame_cost(2000)]
