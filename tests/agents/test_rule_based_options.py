"""The named policy options for other readings of the pseudo-code (ablations), on hand-built
inboxes through the one implementation ``act_env`` (helpers from test_rule_based)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from agents.rule_based import OPTIONS, PS_PIPRIME, PS_XPRIME, RuleBasedPolicy
from tests.agents.test_rule_based import decide, draw, policy_rng, state1

pytestmark = pytest.mark.usefixtures("one_numba_thread")

READINGS = {"abs": lambda xn, xm, s: math.exp(-abs(xn - xm) / s),
            "squared": lambda xn, xm, s: math.exp(-((xn - xm) / s) ** 2),
            "literal": lambda xn, xm, s: math.exp(-(xn + xm) / s)}


def expected_choice(reading: str, xn: float, msgs: list, scale: float = 1.0) -> float:
    """argmax_m Pi_m * factor(x_n, x_m) by the reading's formula (first slot on ties)."""
    scores = [m[1] * READINGS[reading](xn, m[0], scale) for m in msgs]
    return msgs[int(np.argmax(scores))][0]


def test_defaults_are_the_spec_readings():
    p = RuleBasedPolicy("biobjective_ee")
    assert p.options == {k: v[0] for k, v in OPTIONS.items()}
    assert list(p.params[4:]) == [0.0] * len(OPTIONS)
    assert not set(OPTIONS) & set(p.describe())  # only non-default options reach results tables


@pytest.mark.parametrize("reading", ["squared", "literal"])
def test_affinity_distance_readings_pick_by_their_formula(reading):
    # x_n = 0.1: |d| picks (0.2, Pi 0.55); squared picks (0.5, Pi 0.7); literal picks (0.05, Pi 0.5)
    msgs = [(0.5, 0.7, 1.0, 0.0), (0.2, 0.55, 1.0, 0.0), (0.05, 0.5, 1.0, 0.0)]
    want = expected_choice(reading, 0.1, msgs)
    assert want != expected_choice("abs", 0.1, msgs)  # the data separates the readings
    r = decide("affinity_ee", [0.1], [0.2], inbox=[msgs], sigma_exp=1e-9, affinity_distance=reading)
    assert abs(r["x"][0] - want) < 1e-6
    spec = decide("affinity_ee", [0.1], [0.2], inbox=[msgs], sigma_exp=1e-9)
    assert abs(spec["x"][0] - expected_choice("abs", 0.1, msgs)) < 1e-6


def test_affinity_biased_condition_compares_the_biased_score_with_own_fitness():
    msgs = [(0.9, 0.9, 1.0, 0.0), (0.15, 0.8, 1.0, 0.0)]  # biased scores 0.40 and 0.76
    # own Pi 0.85: above both biased scores, below the raw max 0.9: "raw" copies, "biased" not
    raw = decide("affinity_ee", [0.1], [0.85], inbox=[msgs], sigma_exp=1e-9)
    assert abs(raw["x"][0] - 0.15) < 1e-6
    biased = decide("affinity_ee", [0.1], [0.85], inbox=[msgs], affinity_condition="biased")
    assert biased["x"][0] == draw(0.1, 0.02)  # mutates around its own genome
    # own Pi 0.5 is below the best biased score: both copy the genome-near neighbour
    biased = decide("affinity_ee", [0.1], [0.5], inbox=[msgs], sigma_exp=1e-9, affinity_condition="biased")
    assert abs(biased["x"][0] - 0.15) < 1e-6


def test_affinity_biased_literal_uses_own_factor():
    # literal factor of the robot itself: exp(-2 x_n); x_n = 0.5, own Pi 0.5 -> 0.184; the
    # neighbour (0.6, Pi 0.6) scores 0.6 exp(-1.1) = 0.200 > 0.184: copy; own Pi 0.55 -> 0.202: no
    msgs = [(0.6, 0.6, 1.0, 0.0)]
    r = decide("affinity_ee", [0.5], [0.5], inbox=[msgs], sigma_exp=1e-9,
               affinity_distance="literal", affinity_condition="biased")
    assert abs(r["x"][0] - 0.6) < 1e-6
    r = decide("affinity_ee", [0.5], [0.55], inbox=[msgs], affinity_distance="literal",
               affinity_condition="biased")
    assert r["x"][0] == draw(0.5, 0.02)


@pytest.mark.parametrize("choice, want", [("nearest", 0.6), ("best", 0.8)])
def test_biobjective_choice_nearest_and_best_take_no_draw(choice, want):
    # y = +1 at x = 0.5: candidates 0.6 (Pi 0.3), 0.8 (Pi 0.9), 0.95 (Pi 0.5); 0.2 is not one
    msgs = [(0.2, 2.0, 1.0, -9.0), (0.95, 0.5, 1.0, -9.0), (0.8, 0.9, 1.0, -9.0), (0.6, 0.3, 1.0, -9.0)]
    rng = policy_rng()
    r = state1(0.5, 0.5, 1.0, msgs, pimean=0.5, rng=rng, biobjective_choice=choice)
    assert r["x"][0] == want and r["y"][0] == 1.0
    assert r["ps"][PS_XPRIME, 0] == 0.5 and r["ps"][PS_PIPRIME, 0] == 0.5
    assert np.array_equal(rng, policy_rng())


def test_biobjective_flip_off_keeps_y():
    # Delta = 0.2 - 0.6 < 0 and own y = y_Mode = +1, no neighbour rho beats rho_n: SPEC flips
    msgs = [(0.5, 0.2, 1.0, -1e9), (0.5, 0.2, 1.0, -1e9)]
    assert state1(0.5, 0.2, 1.0, msgs, pimean=0.6)["y"][0] == -1.0
    assert state1(0.5, 0.2, 1.0, msgs, pimean=0.6, biobjective_flip="off")["y"][0] == 1.0


@pytest.mark.parametrize("own_y, tie, mode", [
    (-1.0, "own", -1.0), (-1.0, "first", 1.0), (-1.0, "lowest", -1.0),
    (1.0, "own", 1.0), (1.0, "first", -1.0), (1.0, "lowest", -1.0)])
def test_mode_tie_rules(own_y, tie, mode):
    # one neighbour with the other y: a 1:1 tie; rho_n = Delta * y_n * y_Mode * M shows y_Mode
    msgs = [(0.5, 0.8, -own_y, -99.0)]
    r = state1(0.5, 0.8, own_y, msgs, pimean=0.5, mode_tie=tie)
    assert r["rho"][0] == pytest.approx(0.3 * own_y * mode * 1, rel=1e-12)


def test_mode_tie_rule_does_not_touch_a_majority():
    msgs = [(0.5, 0.8, 1.0, -99.0), (0.5, 0.8, 1.0, -99.0)]  # +1 majority against own -1
    for tie in OPTIONS["mode_tie"]:
        r = state1(0.5, 0.8, -1.0, msgs, pimean=0.5, mode_tie=tie)
        assert r["rho"][0] == pytest.approx(0.3 * -1.0 * 1.0 * 2, rel=1e-12)


@pytest.mark.parametrize("kwargs, words", [
    ({"affinity_reading": "abs"}, ["affinity_reading", "mode_tie"]),
    ({"biobjective_choice": "random"}, ["biobjective_choice", "'uniform'", "'random'"])])
def test_bad_options_raise_naming_them(kwargs, words):
    with pytest.raises(ValueError) as err:
        RuleBasedPolicy("biobjective_ee", **kwargs)
    assert all(w in str(err.value) for w in words)
