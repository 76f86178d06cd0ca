"""The fitness landscapes of SPEC section 3, and Pi as the engine measures it (section 2)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from swarm_ta_env import Scenario, SwarmEngine, WorldConfig, make_scenario, scenario_names
from swarm_ta_env.scenarios import GaussianMixture, mixture_value
from swarm_ta_env.sim import layout as L


def bump(x: float, c: float, s: float = 0.2) -> float:
    """The paper's Gaussian bump G(x; c, s) = exp(-((x - c) / s)^2)."""
    return math.exp(-(((x - c) / s) ** 2))


S3_G_CENTRE = {"scenario3_1": 0.5, "scenario3_2": 0.2 + 0.6 * 5 / 7, "scenario3_3": 0.68}
HAND_VALUES = {  # name: ([(x, f(x)) by hand], [(xbar, g(xbar)) by hand])
    "scenario1": ([(0.6, 1.0), (0.4, math.exp(-1.0)), (1.0, math.exp(-4.0)), (0.0, math.exp(-9.0))],
                  [(0.8, 1.0), (0.5, math.exp(-2.25)), (1.0, math.exp(-1.0))]),
    "scenario2": ([(1.0, 0.9 + math.exp(-12.25)), (0.3, 1.0 + 0.9 * math.exp(-12.25)),
                   (0.65, 1.9 * math.exp(-3.0625)), (0.0, 0.9 * math.exp(-25.0) + math.exp(-2.25))],
                  [(0.8, 1.0), (0.6, math.exp(-1.0))]),
    **{name: ([(0.2, 1.0 + math.exp(-9.0)), (0.8, 1.0 + math.exp(-9.0)), (0.5, 2.0 * math.exp(-2.25)),
               (0.0, math.exp(-1.0) + math.exp(-16.0))],
              [(c, 1.0), (c + 0.2, math.exp(-1.0)), (c - 0.1, math.exp(-0.25))])
       for name, c in S3_G_CENTRE.items()},
}


@pytest.mark.parametrize("name", scenario_names())
def test_landscapes_match_section_3(name: str) -> None:
    scen = make_scenario(name)
    base = name.removesuffix("_noisy")
    f_points, g_points = HAND_VALUES[base]
    for x, want in f_points:
        assert scen.f(np.array([x]))[0] == pytest.approx(want, rel=1e-13, abs=1e-300), f"f({x})"
        assert mixture_value(scen.f.table, x) == pytest.approx(want, rel=1e-13, abs=1e-300)
    for xbar, want in g_points:
        assert scen.g(np.array([xbar]))[0] == pytest.approx(want, rel=1e-13, abs=1e-300), f"g({xbar})"
    assert scen.compiled
    assert scen.noise_std == (0.1 if name.endswith("_noisy") else 0.0)
    assert scen.reconstructed == base.startswith("scenario3")


@pytest.mark.parametrize("name, optimum", [("scenario1", 0.8), ("scenario2", 0.8),
                                           *S3_G_CENTRE.items()])
def test_g_optima(name: str, optimum: float) -> None:
    for scen in (make_scenario(name), make_scenario(name + "_noisy")):
        assert scen.g_optimum == pytest.approx(optimum, abs=1e-12)
        grid = np.linspace(0.0, 1.0, 100_001)
        assert grid[np.argmax(scen.g(grid))] == pytest.approx(optimum, abs=1e-5)


def test_scenario3_proportions_put_xbar_on_the_g_optimum() -> None:
    # SPEC section 3: a:b of the robots at the optima 0.2 and 0.8 puts xbar at g's optimum
    for name, (a, b) in {"scenario3_1": (1, 1), "scenario3_2": (2, 5), "scenario3_3": (1, 4)}.items():
        assert (0.2 * a + 0.8 * b) / (a + b) == pytest.approx(make_scenario(name).g_optimum, abs=1e-12)


def test_noise_override_and_names() -> None:
    assert make_scenario("scenario2", noise_std=0.1).name == "scenario2_noisy"
    assert make_scenario("scenario2_noisy", noise_std=0.0).noise_std == 0.0
    assert make_scenario("scenario1", noise_std=0.3).name == "scenario1_noise0.3"
    mine = Scenario("mine", GaussianMixture.of((0.5, 0.2, 1.0)), GaussianMixture.of((0.5, 0.2, 1.0)))
    assert make_scenario(mine) is mine


def user_scenario(noise_std: float = 0.0) -> Scenario:
    """A user-defined landscape from plain numpy callables (not compiled)."""
    return Scenario("user", f=lambda x: 1.0 - (x - 0.3) ** 2,
                    g=lambda xb: np.exp(-(((xb - 0.7) / 0.3) ** 2)), noise_std=noise_std)


pytestmark = pytest.mark.usefixtures("one_numba_thread")


@pytest.mark.parametrize("scenario", ["user", "user_noisy", "scenario2", "scenario3_2_noisy"])
def test_engine_pi_is_the_weighted_local_measurement(scenario: str) -> None:
    users = {"user": user_scenario(), "user_noisy": user_scenario(0.1)}
    scen = users[scenario] if scenario in users else make_scenario(scenario)
    w = 0.3
    world = WorldConfig(duration_s=3.0)
    engine = SwarmEngine(world, scen, w=w, n_envs=2, record_series=True)
    engine.reset([8, 9])
    rng = np.random.default_rng(0)  # the test's own policy: random genomes
    noise_f = []
    loops = 0
    while not engine.done:
        fires = engine.begin_tick()
        R = engine.state.robots
        P = engine.positions
        for b, i in zip(*np.nonzero(fires), strict=True):
            d = np.hypot(*(P[b] - P[b, i]).T)
            near = d <= world.comm_range_m
            xbar = R[b, L.GENOME][near].mean()  # SPEC: current genomes in range, itself included
            assert R[b, L.XBAR_LOCAL, i] == pytest.approx(xbar, rel=1e-13)
            assert R[b, L.N_IN_RANGE, i] == near.sum()
            f_value = scen.f(np.array([R[b, L.GENOME, i]]))[0] + R[b, L.NOISE_F, i]
            g_value = scen.g(np.array([R[b, L.XBAR_LOCAL, i]]))[0] + R[b, L.NOISE_G, i]
            assert engine.pi[b, i] == pytest.approx((1 - w) * f_value + w * g_value, rel=1e-13, abs=1e-15)
            noise_f.append((R[b, L.NOISE_F, i], R[b, L.NOISE_G, i]))
            loops += 1
        x = engine.genomes.copy()
        x[fires] = rng.uniform(0.0, 1.0, int(fires.sum()))
        engine.end_tick(x, engine.msg_y, engine.msg_rho)
        # recorded L, G, F: noise-free, with the true mean of all genomes (SPEC section 5)
        k = engine.tick
        g = engine.genomes
        for b in range(2):
            s = engine.state.series[b]
            assert s[L.S_L, k] == pytest.approx(scen.f(g[b]).sum(), rel=1e-13)
            assert s[L.S_G, k] == pytest.approx(20 * scen.g(np.array([g[b].mean()]))[0], rel=1e-13)
            assert s[L.S_F, k] == pytest.approx((1 - w) * s[L.S_L, k] + w * s[L.S_G, k], rel=1e-13)
    noise = np.array(noise_f)
    assert loops > 1000
    if scen.noise_std == 0:
        assert np.all(noise == 0.0)
    else:
        # two independent N(0, 0.1^2) draws per loop: the sd of a sample sd over n > 1000
        # loops is 0.1 / sqrt(2 n) < 0.0023; 4 sd. f and g noises uncorrelated (sd 1/sqrt(n)).
        assert np.all(np.abs(noise.std(axis=0) - 0.1) < 4 * 0.1 / math.sqrt(2 * loops))
        assert abs(np.corrcoef(noise.T)[0, 1]) < 4 / math.sqrt(loops)
