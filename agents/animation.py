"""One episode as an animation: the engine loop of ``swarm-ta animate`` and its GIF / MP4 writers.

:func:`episode_frames` runs one environment of :class:`SwarmEngine` and yields the RGB frame of
every K-th tick (and of the last one), drawn by :class:`swarm_ta_env.envs.render.SwarmRenderer`,
which updates its moving artists over a background rendered once (blitting). Between two
frames a rule-based policy on a compiled scenario runs inside one compiled kernel
(:meth:`SwarmEngine.run`, the fused path); any other policy runs tick by tick through
:meth:`Policy.act`; both give the same episode (the loop paths are bit-identical, tested).

:func:`write_animation` writes the frames by the output's suffix: ``.gif`` through Pillow,
each frame mapped onto one fixed 256-colour palette built from the colour map (nearest colour,
no dithering: 2 ms a frame, against 35-40 ms for a median-cut palette per frame); ``.mp4``
through an ``ffmpeg`` process found on PATH (H.264 when that ffmpeg has it), frames streamed
to its standard input.
"""

from __future__ import annotations

import itertools
import math
import shutil
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from agents.base import LoopView, Policy
from swarm_ta_env.config import WorldConfig, check_range
from swarm_ta_env.scenarios import Scenario
from swarm_ta_env.sim import layout as L
from swarm_ta_env.sim.engine import SwarmEngine

ANIMATION_FORMATS = (".gif", ".mp4")
FRAMES_PER_SIM_SECOND = 10.0  # default frame spacing: one frame per 0.1 s simulated
MAX_FRAMES = 200  # default cap on the frames of one animation (the spacing grows for long episodes)


def default_frame_every(n_ticks: int, dt_s: float) -> int:
    """Ticks between frames: 1 / FRAMES_PER_SIM_SECOND s of simulated time, spaced further
    apart when that would give more than MAX_FRAMES frames."""
    every = max(1, round(1.0 / (FRAMES_PER_SIM_SECOND * dt_s)))
    return max(every, math.ceil(n_ticks / (MAX_FRAMES - 2)))


def frame_ticks(n_ticks: int, every: int) -> list[int]:
    """The ticks drawn: 0, every, 2 every, ... and the episode's last tick ``n_ticks``."""
    check_range("every", every, 1, integer=True)
    ticks = list(range(0, n_ticks + 1, int(every)))
    return ticks if ticks[-1] == n_ticks else [*ticks, n_ticks]


def ffmpeg_path() -> str | None:
    """The ``ffmpeg`` executable on PATH, or None."""
    return shutil.which("ffmpeg")


def check_animation_output(option: str, path: Path) -> None:
    """Raise ValueError unless ``path`` ends in a writable animation suffix (``.gif``, or
    ``.mp4`` when ffmpeg is on PATH), naming the suffix given and the allowed ones."""
    suffix = path.suffix.lower()
    if suffix not in ANIMATION_FORMATS:
        raise ValueError(f"{option} must end in {' or '.join(ANIMATION_FORMATS)}, got suffix "
                         f"{path.suffix or '(none)'!r} in {str(path)!r}")
    if suffix == ".mp4" and ffmpeg_path() is None:
        raise ValueError(f"{option}: writing {path.suffix!r} needs ffmpeg on PATH, and none was "
                         "found; install ffmpeg or write a .gif")


def episode_frames(policy: Policy, scenario: Scenario, w: float, world: WorldConfig, seed: int,
                   every: int) -> Iterator[np.ndarray]:
    """Run one episode (seed ``seed``) and yield the uint8[H, W, 4] RGBA frame of each tick of
    :func:`frame_ticks` (every ``every`` ticks and the last). Each frame is the renderer's
    own buffer, valid until the next one is drawn: encode or copy it before advancing."""
    from swarm_ta_env.envs.render import SwarmRenderer

    engine = SwarmEngine(world, scenario, w, 1, record_series=True)
    engine.reset([seed])
    policy.reset(1, engine.n_robots, [seed])
    fused = engine.compiled and policy.compiled() is not None  # any compiled policy, plug-ins too
    view = None if fused else LoopView.from_engine(engine)
    renderer = SwarmRenderer("rgb_array", world, engine.scenario)
    try:
        for k in frame_ticks(engine.n_ticks, every):
            if fused:
                if k > engine.tick:
                    engine.run(policy.compiled(), until=k)
            else:
                while engine.tick < k:
                    engine.begin_tick()
                    engine.end_tick(*policy.act(view))
            yield renderer.draw_rgba(engine.positions[0], engine.headings[0], engine.genomes[0],
                                     engine.state.series[0, L.S_XBAR, : k + 1], engine.time_s)
    finally:
        renderer.close()


def gif_palette(cmap: str = "viridis") -> Any:
    """A Pillow "P" image holding the 256-colour palette of every frame: 64 greys (text, axes,
    links, outlines and their antialiasing on white), the colour map at 96 levels and blended
    half with white (40) and with black (40) for the robots' antialiased edges, and matplotlib's
    C0 / C3 (the xbar line, the optimum) with their blends towards white."""
    from matplotlib import colormaps
    from matplotlib.colors import to_rgb
    from PIL import Image

    grey = np.linspace(0.0, 1.0, 64)[:, None].repeat(3, axis=1)
    cm = colormaps[cmap]
    full = cm(np.linspace(0.0, 1.0, 96))[:, :3]
    blend = cm(np.linspace(0.0, 1.0, 40))[:, :3]
    lines = [np.asarray(to_rgb(c)) * (1 - t) + t for c in ("C0", "C3") for t in (0.0, 0.25, 0.5, 0.75)]
    colours = np.vstack([grey, full, 0.5 * blend + 0.5, 0.5 * blend, np.array(lines)])
    table = np.zeros((256, 3), dtype=np.uint8)
    table[: len(colours)] = np.round(colours * 255).astype(np.uint8)
    table[len(colours):] = 255  # unused entries: white
    pal = Image.new("P", (1, 1))
    pal.putpalette(table.ravel().tolist())
    return pal


def write_animation(policy: Policy, scenario: Scenario, w: float, world: WorldConfig, seed: int,
                    path: Path, fps: float = 10.0, every: int | None = None,
                    progress: bool = True) -> int:
    """Run one episode and write it to ``path`` (``.gif`` or ``.mp4``, by its suffix); return
    the number of frames.

    Frames show ticks 0, every, 2 every, ... and the episode's last tick (``every`` default:
    :func:`default_frame_every`); ``fps`` is the playback rate (frames per second of wall-clock
    time, > 0). Raises ValueError for another suffix, or ``.mp4`` without ffmpeg on PATH."""
    import numba

    path = Path(path)
    check_animation_output("path", path)
    check_range("fps", fps, 0, lo_open=True)
    every = default_frame_every(world.n_ticks, world.dt_s) if every is None else every
    check_range("every", every, 1, integer=True)
    threads = numba.get_num_threads()
    numba.set_num_threads(1)  # one environment: parallel kernel launches only cost wake-ups
    try:
        frames = episode_frames(policy, scenario, w, world, seed, int(every))
        n_frames = len(frame_ticks(world.n_ticks, int(every)))
        if progress:
            from tqdm import tqdm

            frames = tqdm(frames, total=n_frames, desc=f"{policy.name} frames", unit="frame",
                          file=sys.stderr)
        if path.suffix.lower() == ".mp4":
            return _write_mp4(frames, path, fps)
        return _write_gif(frames, path, fps)
    finally:
        numba.set_num_threads(threads)


def _write_gif(frames: Iterator[np.ndarray], path: Path, fps: float) -> int:
    from PIL import Image

    pal = gif_palette()  # the renderer's default colour map
    images = [Image.frombuffer("RGBA", (rgba.shape[1], rgba.shape[0]), rgba, "raw", "RGBA", 0, 1)
              .convert("RGB").quantize(palette=pal, dither=Image.Dither.NONE) for rgba in frames]
    images[0].save(path, format="GIF", save_all=True, append_images=images[1:],
                   duration=max(10, round(1000.0 / fps)), loop=0, disposal=1)
    return len(images)


def _write_mp4(frames: Iterator[np.ndarray], path: Path, fps: float) -> int:
    exe = ffmpeg_path()
    if exe is None:
        raise ValueError("writing '.mp4' needs ffmpeg on PATH, and none was found")
    it = iter(frames)
    first = next(it)
    h, w = first.shape[:2]
    cmd = [exe, "-y", "-loglevel", "error", "-f", "rawvideo", "-pix_fmt", "rgba",
           "-s", f"{w}x{h}", "-r", f"{fps:g}", "-i", "-", "-an",
           "-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2", "-pix_fmt", "yuv420p", "-f", "mp4", str(path)]
    proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stderr=subprocess.PIPE)
    n = 0
    try:
        assert proc.stdin is not None
        for frame in itertools.chain([first], it):
            proc.stdin.write(np.ascontiguousarray(frame).data)
            n += 1
        proc.stdin.close()
    except BrokenPipeError:  # ffmpeg stopped early: its exit status and message say why
        pass
    err = proc.stderr.read().decode(errors="replace") if proc.stderr is not None else ""
    if proc.wait() != 0:
        raise RuntimeError(f"ffmpeg failed writing {str(path)!r} (exit {proc.returncode}): "
                           f"{err.strip()[-500:]}")
    return n
