"""agents/animation.py: the frames of one episode, the GIF and MP4 writers (frame count, size,
frames that change; wall time goes to ``swarm-ta bench``, not here)."""

from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from agents import animation
from agents.base import Policy
from agents.registry import make_policy
from swarm_ta_env import WorldConfig, make_scenario
from swarm_ta_env.config import resolve_arena_side
from swarm_ta_env.envs.render import DPI, FIGSIZE_IN

FRAME_WH = (int(FIGSIZE_IN[0] * DPI), int(FIGSIZE_IN[1] * DPI))


class TickByTick(Policy):
    """Bi-objective EE that is not a RuleBasedPolicy: the animation steps it tick by tick."""

    name = "tick_by_tick"

    def __init__(self) -> None:
        self.inner = make_policy("biobjective_ee")

    def reset(self, n_envs, n_robots, seeds):
        self.inner.reset(n_envs, n_robots, seeds)

    def act(self, view):
        return self.inner.act(view)


def gif_frames(path: Path) -> list[np.ndarray]:
    with Image.open(path) as im:
        assert im.format == "GIF"
        out = []
        for i in range(im.n_frames):
            im.seek(i)
            out.append(np.asarray(im.convert("RGB")))
        return out


def write(tmp_path: Path, name: str, policy: Policy | None = None, *, n_robots: int = 20,
          duration_s: float = 1.0, every: int | None = 10, fps: float = 10.0, **world) -> Path:
    path = tmp_path / name
    w = WorldConfig(n_robots=n_robots, duration_s=duration_s, **world)
    animation.write_animation(policy or make_policy("biobjective_ee"), make_scenario("scenario2"),
                              0.5, w, 3, path, fps=fps, every=every, progress=False)
    return path


def test_frame_ticks_are_every_k_and_the_last():
    assert animation.frame_ticks(100, 25) == [0, 25, 50, 75, 100]
    assert animation.frame_ticks(100, 30) == [0, 30, 60, 90, 100]
    assert animation.frame_ticks(5, 10) == [0, 5]
    with pytest.raises(ValueError, match="every"):
        animation.frame_ticks(100, 0)


def test_default_frame_spacing_caps_the_frame_count():
    assert animation.default_frame_every(100, 0.01) == 10  # 10 frames per simulated second
    for n_ticks, dt in ((6000, 0.01), (60000, 0.01), (3000, 0.02)):
        every = animation.default_frame_every(n_ticks, dt)
        assert every * dt >= 0.1 - 1e-12
        assert len(animation.frame_ticks(n_ticks, every)) <= animation.MAX_FRAMES


def test_gif_has_one_frame_per_drawn_tick_of_the_figure_size_and_frames_change(tmp_path):
    path = write(tmp_path, "run.gif", every=10, fps=4)
    frames = gif_frames(path)
    assert len(frames) == 11  # ticks 0, 10, ..., 100
    assert {f.shape for f in frames} == {(FRAME_WH[1], FRAME_WH[0], 3)}
    assert not np.array_equal(frames[0], frames[1])  # robots moved, the clock and xbar(t) grew
    assert not np.array_equal(frames[5], frames[10])
    with Image.open(path) as im:
        assert im.info["duration"] == 250  # 4 fps
    # the frames show the arena: the robots' genome colours (viridis) are in the image
    assert len(np.unique(frames[-1].reshape(-1, 3), axis=0)) > 20


def test_fused_and_tick_by_tick_episodes_draw_the_same_frames(tmp_path):
    fused = write(tmp_path, "fused.gif", duration_s=0.5, every=7)
    stepped = write(tmp_path, "stepped.gif", TickByTick(), duration_s=0.5, every=7)
    assert fused.read_bytes() == stepped.read_bytes()


def test_two_thousand_robots_draw_frames_of_the_same_size(tmp_path):
    side = resolve_arena_side("auto", 2000)
    path = write(tmp_path, "big.gif", n_robots=2000, duration_s=0.1, every=5, arena_side_m=side)
    frames = gif_frames(path)
    assert len(frames) == 3 and frames[0].shape == (FRAME_WH[1], FRAME_WH[0], 3)
    assert not np.array_equal(frames[0], frames[-1])


def test_other_suffixes_and_mp4_without_ffmpeg_are_refused_naming_the_suffix(tmp_path, monkeypatch):
    with pytest.raises(ValueError, match=r"must end in \.gif or \.mp4, got suffix '\.avi'"):
        write(tmp_path, "run.avi")
    monkeypatch.setattr(animation, "ffmpeg_path", lambda: None)
    with pytest.raises(ValueError, match=r"'\.mp4' needs ffmpeg on PATH"):
        write(tmp_path, "run.mp4")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.skipif(animation.ffmpeg_path() is None, reason="ffmpeg is not on PATH")
def test_mp4_has_every_frame_at_the_figure_size(tmp_path):
    path = write(tmp_path, "run.mp4", every=10, fps=5)
    raw = subprocess.run([animation.ffmpeg_path(), "-v", "error", "-i", str(path), "-f", "rawvideo",
                          "-pix_fmt", "rgb24", "-"], capture_output=True, check=True).stdout
    w, h = FRAME_WH
    assert len(raw) % (w * h * 3) == 0
    frames = np.frombuffer(raw, dtype=np.uint8).reshape(-1, h, w, 3)
    assert frames.shape[0] == 11
    assert np.abs(frames[0].astype(int) - frames[-1]).max() > 64  # not just coding noise
