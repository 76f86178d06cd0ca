"""The rule-based options' one declaration (agents/rule_params.py, OPTION_SPECS) and the compiled
decision rules agree: every option sets its own named RuleParams field (one slot of the
policy's row), and a policy built with one option changed decides differently exactly where
that option's reading of the pseudo-code applies, on hand-built environments of several robots
(helpers from test_rule_based)."""

from __future__ import annotations

import numpy as np
import pytest

from agents.rule_based import N_PS, PS_PIMEAN_PRIME, PS_STATE, RuleBasedPolicy, reset_policy_state
from agents.rule_params import OPTION_SPECS, OPTIONS, RULE_FIELDS, RULE_SLOTS, RuleParams, rule_params_of
from swarm_ta_env.sim.rng import randint
from tests.agents.test_rule_based import decide, policy_rng

pytestmark = pytest.mark.usefixtures("one_numba_thread")

TOGGLES = [(name, reading) for name, readings in OPTIONS.items() for reading in readings[1:]]


def test_every_option_sets_its_own_named_field_and_slot():
    fields = [o.field for o in OPTION_SPECS.values()]
    assert RuleParams._fields == (*RULE_FIELDS, *fields)  # no field without an option, none twice
    slots = [getattr(RULE_SLOTS, f) for f in RuleParams._fields]
    assert sorted(slots) == list(range(len(RuleParams._fields)))
    for o in OPTION_SPECS.values():  # a bool field is named for the reading that sets it True
        if o.true_for is not None:
            assert len(o.readings) == 2 and o.true_for == o.readings[1]
    assert OPTION_SPECS["biobjective_flip"].field == "biobjective_no_flip"  # True means no flip
    assert OPTION_SPECS["affinity_condition"].field == "affinity_biased"


@pytest.mark.parametrize("option, reading", TOGGLES)
def test_an_option_changes_its_own_slot_only(option, reading):
    base = RuleBasedPolicy("biobjective_ee").params
    row = RuleBasedPolicy("biobjective_ee", **{option: reading}).params
    spec = OPTION_SPECS[option]
    slot = getattr(RULE_SLOTS, spec.field)
    assert [k for k in range(len(row)) if row[k] != base[k]] == [slot]
    want = 1.0 if spec.true_for is not None else float(spec.readings.index(reading))
    assert row[slot] == want


def test_the_compiled_reader_names_every_slot():
    options = {"affinity_distance": "literal", "affinity_condition": "biased",
               "biobjective_choice": "best", "biobjective_flip": "off", "mode_tie": "first"}
    p = RuleBasedPolicy("affinity_ee", sigma_exp=0.125, mutation="clip", affinity_scale=0.75, **options)
    back = rule_params_of(p.params)
    assert back == RuleParams(code=4, sigma=0.125, clip=True, affinity_scale=0.75, affinity_distance=2,
                              affinity_biased=True, biobjective_choice=2, biobjective_no_flip=True,
                              mode_tie=1)
    assert isinstance(back.code, int) and isinstance(back.biobjective_no_flip, bool)


# Hand-built environments: robot r's inbox makes exactly the options listed for it matter.
# affinity_ee (sigma ~ 0: the new genome is the centre copied):
#   robot 0, x = 0.1, Pi 0.2: |d| copies 0.2, squared 0.5, literal 0.05; the copy beats its own
#     Pi raw and biased alike (affinity_distance only);
#   robot 1, x = 0.1, Pi 0.85: every distance reading copies 0.15; the raw max 0.9 beats 0.85,
#     no biased score does (affinity_condition only).
AFFINITY = dict(x=[0.1, 0.1], pi=[0.2, 0.85], inbox=[
    [(0.5, 0.7, 1.0, 0.0), (0.2, 0.55, 1.0, 0.0), (0.05, 0.5, 1.0, 0.0)],
    [(0.9, 0.9, 1.0, 0.0), (0.15, 0.8, 1.0, 0.0)]])
# biobjective_ee, every robot in state 1, x = 0.5:
#   robot 0, y = +1, Pi 0.5, Pi'_mean 0.5: Delta > 0 (no flip), y_Mode +1 by 5 to 0, candidates
#     above 0.5 in slot order 0.8 (best Pi), 0.95, 0.6 (nearest): biobjective_choice only;
#   robot 1, y = +1, Pi 0.2, Pi'_mean 0.6: Delta < 0 and y = y_Mode: the SPEC flips y; no
#     candidate (every x_m = x_n): biobjective_flip only;
#   robot 2, y = +1, Pi 0.8, Pi'_mean 0.5: one neighbour with y = -1, a 1:1 tie, whose winner
#     sets the sign of rho_n; Delta > 0, no candidate: mode_tie only.
BIOBJECTIVE = dict(x=[0.5, 0.5, 0.5], pi=[0.5, 0.2, 0.8], y=[1.0, 1.0, 1.0], inbox=[
    [(0.2, 2.0, 1.0, -9.0), (0.8, 0.9, 1.0, -9.0), (0.95, 0.5, 1.0, -9.0), (0.6, 0.3, 1.0, -9.0)],
    [(0.5, 0.2, 1.0, -1e9), (0.5, 0.2, 1.0, -1e9)],
    [(0.5, 0.8, -1.0, -99.0)]])
GOVERNS = {("affinity_ee", "affinity_distance"): {0}, ("affinity_ee", "affinity_condition"): {1},
           ("biobjective_ee", "biobjective_choice"): {0}, ("biobjective_ee", "biobjective_flip"): {1},
           ("biobjective_ee", "mode_tie"): {2}}


def _state1(pimean: list[float]) -> np.ndarray:
    ps = np.zeros((N_PS, len(pimean)))
    reset_policy_state(ps)
    ps[PS_STATE] = 1.0
    ps[PS_PIMEAN_PRIME] = pimean
    return ps


def _run(algorithm: str, **options: str) -> dict[str, np.ndarray]:
    if algorithm == "affinity_ee":
        return decide("affinity_ee", sigma_exp=1e-9, **AFFINITY, **options)
    if algorithm == "biobjective_ee":
        return decide("biobjective_ee", ps=_state1([0.5, 0.6, 0.5]), **BIOBJECTIVE, **options)
    return decide(algorithm, **AFFINITY, **options)


def _changed(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> set[int]:
    """The robots whose new (x, y, rho) or policy state differ between two runs."""
    n = len(a["x"])
    return {i for i in range(n) if any(a[k][i] != b[k][i] for k in ("x", "y", "rho"))
            or not np.array_equal(a["ps"][:, i], b["ps"][:, i])}


def test_the_environments_separate_the_readings():
    bio = _run("biobjective_ee")
    pick = randint(policy_rng(), 3)  # the uniform choice's one draw, among the 3 candidates
    assert bio["x"][0] == [0.8, 0.95, 0.6][pick] == 0.95  # not nearest's 0.6, not best's 0.8
    assert list(bio["y"]) == [1.0, -1.0, 1.0] and bio["rho"][2] > 0.0  # flip; the tie to own +1
    aff = _run("affinity_ee")
    assert abs(aff["x"][0] - 0.2) < 1e-6 and abs(aff["x"][1] - 0.15) < 1e-6


@pytest.mark.parametrize("algorithm", ["affinity_ee", "biobjective_ee", "baseline_ee"])
@pytest.mark.parametrize("option, reading", TOGGLES)
def test_an_option_changes_exactly_the_decision_it_governs(algorithm, option, reading):
    spec, other = _run(algorithm), _run(algorithm, **{option: reading})
    governed = GOVERNS.get((algorithm, option), set())
    assert _changed(spec, other) == governed
    if not governed:  # nor a random draw
        assert np.array_equal(spec["rng"], other["rng"])
