"""Bad configuration fails early, with a message that names the field, the value and the range."""

from __future__ import annotations

import math

import numpy as np
import pytest

from swarm_ta_env import GaussianMixture, Scenario, SwarmEngine, WorldConfig, make_scenario, scenario_names

NAN = float("nan")

BAD_FIELDS = [  # (field, bad value, allowed range as printed)
    ("n_robots", 0, "[1, inf)"),
    ("n_robots", 2.5, "[1, inf)"),
    ("n_robots", True, "[1, inf)"),
    ("arena_side_m", 0.0, "(0, inf)"),
    ("arena_side_m", NAN, "(0, inf)"),
    ("arena_side_m", "2", "(0, inf)"),
    ("robot_radius_m", -0.01, "[0, inf)"),
    ("speed_m_s", -0.1, "[0, inf)"),
    ("speed_m_s", math.inf, "[0, inf)"),
    ("turn_rate_rad_s", 0.0, "(0, inf)"),
    ("sense_range_m", -0.1, "[0, inf)"),
    ("sense_half_angle_deg", 181.0, "[0, 180]"),
    ("sense_half_angle_deg", -1.0, "[0, 180]"),
    ("forward_mean_s", 0.0, "(0, inf)"),
    ("turn_max_s", -4.5, "[0, inf)"),
    ("comm_range_m", -0.5, "[0, inf)"),
    ("dt_s", 0.0, "(0, 1]"),
    ("dt_s", 1.5, "(0, 1]"),
    ("duration_s", 0.005, "[0.01, inf)"),
    ("loop_mean_s", 0.0, "(0, inf)"),
    ("control_period_s", 0.001, "[0.01, inf)"),
    ("inbox_capacity", 0, "[1, inf)"),
    ("inbox_capacity", 2.5, "[1, inf)"),
    ("init_genome_low", 1.0, "[0, 1)"),
    ("init_genome_low", -0.1, "[0, 1)"),
    ("init_genome_high", 0.0, "(0, 1]"),  # must exceed init_genome_low = 0
    ("init_genome_high", 1.5, "(0, 1]"),
]


@pytest.mark.parametrize("field, value, allowed", BAD_FIELDS,
                         ids=[f"{f}={v!r}" for f, v, _ in BAD_FIELDS])
def test_world_field_out_of_range(field: str, value: object, allowed: str) -> None:
    with pytest.raises(ValueError) as err:
        WorldConfig(**{field: value})
    msg = str(err.value)
    assert msg.startswith(field + " "), msg
    assert repr(value) in msg and allowed in msg, msg


def test_every_numeric_world_field_is_checked() -> None:
    numeric = {f for f, v in WorldConfig().to_dict().items() if not isinstance(v, str)}
    assert numeric == {f for f, _, _ in BAD_FIELDS}


def test_control_period_must_be_whole_ticks() -> None:
    with pytest.raises(ValueError, match=r"control_period_s must be a whole number of ticks.*0\.015"):
        WorldConfig(control_period_s=0.015)
    assert WorldConfig(control_period_s=0.05, dt_s=0.01).control_period_ticks == 5


@pytest.mark.parametrize("field, allowed", [("control", ("async", "sync")),
                                            ("message_model", ("inbox", "snapshot"))])
def test_unknown_choice_lists_the_allowed_values(field: str, allowed: tuple[str, ...]) -> None:
    with pytest.raises(ValueError) as err:
        WorldConfig(**{field: "bogus"})
    msg = str(err.value)
    assert field in msg and "'bogus'" in msg
    assert all(repr(a) in msg for a in allowed), msg


def test_replace_validates_again_and_valid_values_pass() -> None:
    world = WorldConfig()
    assert world.replace(comm_range_m=0.1).comm_range_m == 0.1
    with pytest.raises(ValueError, match="comm_range_m"):
        world.replace(comm_range_m=-1.0)
    assert WorldConfig(dt_s=1.0, duration_s=1.0, control_period_s=1.0).n_ticks == 1
    assert WorldConfig(sense_half_angle_deg=180.0, comm_range_m=0.0, speed_m_s=0.0).n_robots == 20


def test_resolved_inbox_capacity() -> None:
    assert WorldConfig(inbox_capacity=3).resolved_inbox_capacity == 3
    assert WorldConfig().resolved_inbox_capacity == 19  # N - 1 caps 3 E[neighbours] + 16
    assert WorldConfig(n_robots=1).resolved_inbox_capacity == 1
    big = WorldConfig(n_robots=1000, arena_side_m=20.0)
    expected = 999 * math.pi * 0.25 / 400.0
    assert big.resolved_inbox_capacity == math.ceil(3 * expected + 16)


@pytest.mark.parametrize("w", [-0.1, 1.5, NAN])
def test_engine_weight_out_of_range(w: float) -> None:
    with pytest.raises(ValueError, match=r"^w must be a number in \[0, 1\], got " + repr(w)):
        SwarmEngine(WorldConfig(duration_s=1.0), "scenario1", w=w)


@pytest.mark.parametrize("n_envs", [0, -2, 1.5])
def test_engine_batch_size_out_of_range(n_envs: float) -> None:
    with pytest.raises(ValueError, match=r"^n_envs must be an integer in \[1, inf\), got " + repr(n_envs)):
        SwarmEngine(WorldConfig(duration_s=1.0), "scenario1", n_envs=n_envs)


def test_engine_needs_one_seed_per_environment() -> None:
    engine = SwarmEngine(WorldConfig(duration_s=1.0), "scenario1", n_envs=3)
    with pytest.raises(ValueError, match=r"reset needs 3 seeds .* got 2"):
        engine.reset([1, 2])
    with pytest.raises(ValueError, match=r"reset needs 3 seeds .* got 1"):
        engine.reset(7)
    with pytest.raises(ValueError, match="non-negative"):
        engine.reset([1, -2, 3])


def test_engine_rejects_bad_world_and_bad_usage() -> None:
    with pytest.raises(ValueError, match="world must be a WorldConfig"):
        SwarmEngine({"n_robots": 3})  # type: ignore[arg-type]
    engine = SwarmEngine(WorldConfig(duration_s=0.02), "scenario1", n_envs=2)
    with pytest.raises(RuntimeError):
        engine.begin_tick()  # before reset
    engine.reset([0, 1])
    with pytest.raises(RuntimeError):
        engine.end_tick(engine.genomes, engine.msg_y, engine.msg_rho)  # before begin_tick
    engine.begin_tick()
    with pytest.raises(RuntimeError):
        engine.begin_tick()  # twice
    with pytest.raises(ValueError, match=r"shape \(2, 20\)"):
        engine.end_tick(np.zeros(20), np.zeros((2, 20)), np.zeros((2, 20)))
    x = engine.genomes.copy()
    engine.end_tick(x, x, x)
    engine.begin_tick()
    engine.end_tick(x, x, x)
    assert engine.done
    with pytest.raises(RuntimeError):
        engine.begin_tick()  # no ticks left


def test_unknown_scenario_lists_known_ones() -> None:
    with pytest.raises(ValueError) as err:
        make_scenario("scenario9")
    msg = str(err.value)
    assert "'scenario9'" in msg
    assert all(name in msg for name in scenario_names())
    assert len(scenario_names()) == 10
    with pytest.raises(ValueError, match="unknown scenario"):
        SwarmEngine(WorldConfig(duration_s=1.0), "nope")


@pytest.mark.parametrize("width", [0.0, -0.2, math.inf, NAN])
def test_gaussian_mixture_bad_width(width: float) -> None:
    with pytest.raises(ValueError, match=r"width must be a finite number > 0, got " + repr(width)):
        GaussianMixture.of((0.5, width, 1.0))


def test_gaussian_mixture_bad_shape_and_values() -> None:
    with pytest.raises(ValueError, match="at least one bump"):
        GaussianMixture((), (), ())
    with pytest.raises(ValueError, match=r"equally many .* got 2, 1, 2"):
        GaussianMixture((0.1, 0.2), (0.1,), (1.0, 1.0))
    with pytest.raises(ValueError, match="finite"):
        GaussianMixture.of((NAN, 0.2, 1.0))
    with pytest.raises(ValueError, match="finite"):
        GaussianMixture.of((0.5, 0.2, math.inf))


def test_scenario_bad_fields() -> None:
    f = GaussianMixture.of((0.5, 0.2, 1.0))
    with pytest.raises(ValueError, match="name"):
        Scenario("", f, f)
    with pytest.raises(ValueError, match="callables"):
        Scenario("s", f, 3.0)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"noise_std must be a finite number >= 0, got -0.1"):
        Scenario("s", f, f, noise_std=-0.1)
    with pytest.raises(ValueError, match=r"noise_std must be a finite number >= 0, got -1"):
        make_scenario("scenario1", noise_std=-1.0)


def test_initial_genomes_follow_the_configured_range() -> None:
    from swarm_ta_env.sim.layout import GENOME

    engine = SwarmEngine(WorldConfig(init_genome_low=0.3, init_genome_high=0.5), make_scenario("scenario1"),
                         0.5, 64)
    engine.reset(list(range(64)))
    x = engine.state.robots[:, GENOME, :]
    assert x.min() >= 0.3 and x.max() <= 0.5
    # U(0.3, 0.5) over 1280 genomes: mean 0.4, std of the mean 0.2 / sqrt(12 * 1280) = 0.0016
    assert abs(x.mean() - 0.4) < 0.01
    default = SwarmEngine(WorldConfig(), make_scenario("scenario1"), 0.5, 64)
    default.reset(list(range(64)))
    # same stream, same uniform draws: x = 0.3 + 0.2 u
    np.testing.assert_allclose(x, 0.3 + 0.2 * default.state.robots[:, GENOME, :], rtol=0, atol=1e-12)
