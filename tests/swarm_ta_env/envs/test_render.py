"""Tests of the drawing (swarm_ta_env/envs/render.py) through the env's render()."""

from __future__ import annotations

import pickle

import matplotlib
import numpy as np
import pytest
from pettingzoo.test import render_test

from swarm_ta_env import WorldConfig, make_scenario
from swarm_ta_env import swarm_task_allocation_v0 as stav0
from swarm_ta_env.envs.render import DPI, FIGSIZE_IN, SwarmRenderer, column_envelope, comm_links

FRAME_SHAPE = (int(FIGSIZE_IN[1] * DPI), int(FIGSIZE_IN[0] * DPI), 3)


@pytest.fixture(autouse=True)
def _agg_backend():
    previous = matplotlib.get_backend()
    matplotlib.pyplot.switch_backend("Agg")  # "human" mode without a display
    yield
    matplotlib.pyplot.close("all")
    matplotlib.pyplot.switch_backend(previous)


def test_pettingzoo_render_test_on_the_aec_env():
    def is_frame(frame):
        return frame.shape == FRAME_SHAPE and frame.dtype == np.uint8 and frame.std() > 0

    render_test(lambda render_mode=None: stav0.env(n_robots=6, duration_s=0.3, render_mode=render_mode),
                custom_tests={"rgb_array": is_frame, "human": lambda frame: frame is None})


def test_rgb_frames_keep_the_figure_and_change_with_the_state():
    env = stav0.parallel_env(n_robots=10, duration_s=1.0, render_mode="rgb_array")
    env.reset(seed=0)
    first = env.render()
    fig = env._renderer.fig
    rng = np.random.default_rng(0)
    for _ in range(20):
        env.step({a: rng.uniform([0, -1, 0], [1, 1, 0]) for a in env.agents})
    second = env.render()
    assert env._renderer.fig is fig
    assert first.shape == second.shape == FRAME_SHAPE and second.dtype == np.uint8
    assert not np.array_equal(first, second)
    env.close()
    assert env._renderer is None


def test_render_without_mode_warns_and_returns_none():
    env = stav0.parallel_env(n_robots=3, duration_s=0.1)
    env.reset(seed=0)
    with pytest.warns(UserWarning, match="render_mode"):
        assert env.render() is None


def test_renderer_draws_links_only_within_comm_range_and_the_g_optimum():
    p = np.array([[0.0, 0.0], [0.3, 0.4], [1.5, 1.5]])  # 0-1 at 0.5 m exactly, 2 far away
    links = comm_links(p, 0.5)
    assert links.shape == (1, 2, 2) and links[0].tolist() == [[0.0, 0.0], [0.3, 0.4]]
    assert comm_links(p, 0.49).shape == (0, 2, 2)
    world = WorldConfig(n_robots=3)
    r = SwarmRenderer("rgb_array", world, make_scenario("scenario3_3"))
    frame = r.draw(p, np.zeros(3), np.array([0.0, 0.5, 1.0]), np.array([0.5, 0.6]), 0.01)
    assert frame.shape == FRAME_SHAPE
    assert r._links.get_path().vertices.tolist() == [[0.0, 0.0], [0.3, 0.4]]
    xbar_ax = r._xbar_line.axes
    assert [line.get_ydata()[0] for line in xbar_ax.lines if line is not r._xbar_line] == [0.68]
    assert r._xbar_line.get_xdata().tolist() == [0.0, 0.01]
    with pytest.raises(ValueError, match="mode"):
        SwarmRenderer("ansi", world, make_scenario("scenario1"))


def test_comm_links_are_every_pair_within_range_once_in_index_order():
    rng = np.random.default_rng(1)
    p = rng.uniform(0.0, 3.0, (300, 2))
    d2 = ((p[:, None] - p[None]) ** 2).sum(-1)
    i, j = np.nonzero(np.triu(d2 <= 0.5**2, k=1))  # the obvious O(N^2) reference
    np.testing.assert_array_equal(comm_links(p, 0.5), np.stack([p[i], p[j]], axis=1))
    assert comm_links(p[:1], 0.5).shape == comm_links(p, 0.0).shape == (0, 2, 2)


def test_column_envelope_keeps_every_bucket_extreme_and_short_series():
    x = np.arange(10) * 0.5
    y = np.sin(x)
    ex, ey = column_envelope(x, y, 3)
    assert ex is x and ey is y  # at most 4 points per bucket: unchanged
    rng = np.random.default_rng(0)
    x, y = np.arange(1000) * 0.01, rng.normal(size=1000)
    ex, ey = column_envelope(x, y, 7)
    assert ex.size == ey.size == 28 and np.all(np.diff(ex) >= 0)
    assert ey.min() == y.min() and ey.max() == y.max()
    assert (ey[0], ey[-1]) == (y[0], y[-1])
    for b, lo in enumerate(np.unique((np.arange(7) * 1000) // 7)):
        hi = (b + 1) * 1000 // 7 if b < 6 else 1000
        assert ey[4 * b + 1] == y[lo:hi].min() and ey[4 * b + 2] == y[lo:hi].max()


def test_blitted_frame_matches_a_full_redraw_of_the_same_state():
    world = WorldConfig(n_robots=12)
    rng = np.random.default_rng(2)
    p, h, g = rng.uniform(0, world.arena_side_m, (12, 2)), rng.uniform(0, 6, 12), rng.uniform(size=12)
    r = SwarmRenderer("rgb_array", world, make_scenario("scenario2"))
    r.draw(rng.uniform(0, 2, (12, 2)), np.zeros(12), np.zeros(12), np.zeros(3), 0.02)  # another frame first
    frame = r.draw(p, h, g, np.linspace(0.5, 0.9, 300), 2.99)
    for artist in r._dynamic:
        artist.set_animated(False)
    r.fig.canvas.draw()
    full = np.asarray(r.fig.canvas.buffer_rgba())[:, :, :3]
    differ = (np.abs(frame.astype(int) - full) > 64).any(axis=-1)
    assert differ.mean() < 1e-3  # the same picture, up to drawing order at a few edge pixels


def test_renderer_pickles_without_its_figure_and_draws_the_same_frame_after():
    world = WorldConfig(n_robots=5)
    r = SwarmRenderer("rgb_array", world, make_scenario("scenario1"))
    args = (np.full((5, 2), 0.5) + np.arange(5)[:, None] * 0.2, np.zeros(5), np.linspace(0, 1, 5),
            np.array([0.5, 0.6]), 0.01)
    first = r.draw(*args)
    again = pickle.loads(pickle.dumps(r))
    assert again.fig is None and r.fig is not None
    np.testing.assert_array_equal(again.draw(*args), first)
