"""Decision rules of the paper's Algorithms 1-4 (SPEC section 4) on hand-built inboxes.

Every test calls the one implementation, :func:`agents.rule_based.act_env`, on crafted arrays
of one environment. Unused inbox slots (s >= M) are filled with a message that would win every
comparison if it were read (x = 0.999, Pi = rho = 1e6), so every test also checks that only the
M valid slots are read. Random draws are compared with :func:`swarm_ta_env.sim.rng.truncated_normal`
run on a copy of the same policy stream (each mutation uses exactly one word of it).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import pytest
from scipy import stats

from agents.base import LoopView
from agents.registry import make_policy
from agents.rule_based import (
    CODES,
    N_PS,
    PS_PIMEAN_PRIME,
    PS_PIPRIME,
    PS_STATE,
    PS_XPRIME,
    RuleBasedPolicy,
    act_env,
    act_firing,
    reset_policy_state,
)
from agents.rule_params import rule_params_of
from swarm_ta_env.sim.rng import seed_states, truncated_normal, uniform_open

pytestmark = pytest.mark.usefixtures("one_numba_thread")

STALE = (0.999, 1e6, 1.0, 1e6)  # would win every comparison if a slot >= M were read
Message = tuple[float, float, float, float]  # (x_m, Pi_m, y_m, rho_m)


def policy_rng(seed: int = 0) -> np.ndarray:
    """A fresh policy stream (uint64[4]) as the engine seeds it."""
    return seed_states([seed])[1][0].copy()


def decide(name: str, x: Sequence[float], pi: Sequence[float], *, y: Sequence[float] | None = None,
           rho: Sequence[float] | None = None, inbox: Sequence[Sequence[Message]] | None = None,
           fires: Sequence[bool] | None = None, ps: np.ndarray | None = None,
           rng: np.ndarray | None = None, capacity: int | None = None,
           **policy_kwargs: float | str) -> dict[str, np.ndarray]:
    """Run ``act_env`` once for N robots; returns outputs and the (mutated) ps and rng."""
    n = len(x)
    inbox = inbox if inbox is not None else [[] for _ in range(n)]
    cap = capacity or max(1, max(len(m) for m in inbox) + 2)
    box = np.tile(np.array(STALE), (n, cap, 1))
    counts = np.zeros(n, dtype=np.int32)
    for i, msgs in enumerate(inbox):
        counts[i] = len(msgs)
        for s, msg in enumerate(msgs):
            box[i, s] = msg
    if ps is None:
        ps = np.zeros((N_PS, n))
        reset_policy_state(ps)
    rng = policy_rng() if rng is None else rng
    out = {k: np.full(n, np.nan) for k in ("x", "y", "rho")}
    act_env(RuleBasedPolicy(name, **policy_kwargs).params,
            np.ones(n, dtype=np.bool_) if fires is None else np.asarray(fires, dtype=np.bool_),
            np.asarray(x, dtype=np.float64), np.asarray(pi, dtype=np.float64),
            np.ones(n) if y is None else np.asarray(y, dtype=np.float64),
            np.zeros(n) if rho is None else np.asarray(rho, dtype=np.float64),
            counts, box, ps, rng, out["x"], out["y"], out["rho"])
    return {**out, "ps": ps, "rng": rng}


def fresh_ps(n: int, **fields: float) -> np.ndarray:
    """Policy state after reset, with some fields (xprime, piprime, state, pimean) overridden."""
    ps = np.zeros((N_PS, n))
    reset_policy_state(ps)
    index = {"xprime": PS_XPRIME, "piprime": PS_PIPRIME, "state": PS_STATE, "pimean": PS_PIMEAN_PRIME}
    for k, v in fields.items():
        ps[index[k]] = v
    return ps


def draw(centre: float, sigma: float, lo: float = 0.0, hi: float = 1.0, seed: int = 0) -> float:
    """The first truncated-normal draw of a fresh policy stream."""
    return truncated_normal(policy_rng(seed), centre, sigma, lo, hi, False)


# --------------------------------------------------------------- Algorithm 1
def test_random_walk_keeps_new_genome_when_fitness_did_not_drop():
    # first loop: Pi' = -inf, so Pi >= Pi' holds and x' = x, Pi' = Pi, mutate around x
    r = decide("individual_random_walk", [0.3], [0.7])
    assert r["ps"][PS_XPRIME, 0] == 0.3 and r["ps"][PS_PIPRIME, 0] == 0.7
    assert r["x"][0] == draw(0.3, 0.05)
    # Pi == Pi' counts as "not worse" (line 5 uses >=)
    r = decide("individual_random_walk", [0.4], [0.7], ps=fresh_ps(1, xprime=0.9, piprime=0.7))
    assert r["ps"][PS_XPRIME, 0] == 0.4 and r["x"][0] == draw(0.4, 0.05)


def test_random_walk_reverts_to_previous_genome_when_fitness_dropped():
    r = decide("individual_random_walk", [0.2], [0.5], ps=fresh_ps(1, xprime=0.7, piprime=0.9))
    assert r["ps"][PS_XPRIME, 0] == 0.7 and r["ps"][PS_PIPRIME, 0] == 0.9  # kept
    assert r["x"][0] == draw(0.7, 0.05)
    assert abs(r["x"][0] - 0.7) < 0.05 * 5  # around x', not around x = 0.2


def test_random_walk_reads_no_messages():
    wild = [[(0.01, 99.0, -1.0, 50.0), (0.99, 1e3, 1.0, -7.0)]] * 2
    args = dict(y=[1.0, -1.0], rho=[0.25, -3.0], ps=None)
    quiet = decide("individual_random_walk", [0.3, 0.8], [0.6, 0.2], **args)
    loud = decide("individual_random_walk", [0.3, 0.8], [0.6, 0.2], inbox=wild, **args)
    for k in ("x", "y", "rho", "ps", "rng"):
        assert np.array_equal(quiet[k], loud[k]), k
    assert np.array_equal(quiet["y"], [1.0, -1.0]) and np.array_equal(quiet["rho"], [0.25, -3.0])


# --------------------------------------------------------------- Algorithm 2
def test_baseline_copies_strictly_better_best_neighbour_then_mutates():
    inbox = [[(0.1, 0.4, 1.0, 0.0), (0.8, 0.9, 1.0, 0.0), (0.6, 0.7, 1.0, 0.0)]]
    r = decide("baseline_ee", [0.3], [0.5], inbox=inbox, sigma_exp=1e-9)
    assert abs(r["x"][0] - 0.8) < 1e-6
    # default sigma: the draw is exactly the mutation around the copied genome
    r = decide("baseline_ee", [0.3], [0.5], y=[-1.0], rho=[2.5], inbox=inbox)
    assert r["x"][0] == draw(0.8, 0.02) and r["x"][0] != 0.8
    assert r["y"][0] == -1.0 and r["rho"][0] == 2.5  # message fields are left alone


@pytest.mark.parametrize("own_pi", [0.9, 0.95])  # equal to, then above, the best neighbour
def test_baseline_keeps_own_genome_unless_beaten(own_pi):
    inbox = [[(0.1, 0.4, 1.0, 0.0), (0.8, 0.9, 1.0, 0.0)]]
    r = decide("baseline_ee", [0.3], [own_pi], inbox=inbox)
    assert r["x"][0] == draw(0.3, 0.02)


def test_baseline_with_empty_inbox_mutates_own_genome():
    r = decide("baseline_ee", [0.3], [-5.0], inbox=[[]])  # stale slots hold Pi = 1e6
    assert r["x"][0] == draw(0.3, 0.02)


def test_baseline_argmax_tie_goes_to_earliest_slot():
    inbox = [[(0.2, 0.5, 1.0, 0.0), (0.6, 0.9, 1.0, 0.0), (0.9, 0.9, 1.0, 0.0)]]
    r = decide("baseline_ee", [0.4], [0.1], inbox=inbox, sigma_exp=1e-9)
    assert abs(r["x"][0] - 0.6) < 1e-6


# --------------------------------------------------------------- Algorithm 3
def affinity_choice(x_n: float, msgs: Sequence[Message], scale: float = 1.0) -> float:
    """argmax_m Pi_m exp(-|x_n - x_m| / scale), the paper's line 7-8 (first index on ties)."""
    scores = [m[1] * math.exp(-abs(x_n - m[0]) / scale) for m in msgs]
    return msgs[int(np.argmax(scores))][0]


def test_affinity_prefers_a_close_genome_over_a_fitter_far_one():
    msgs = [(0.9, 0.9, 1.0, 0.0), (0.15, 0.8, 1.0, 0.0)]  # 0.9*e^-0.8 = 0.40 < 0.8*e^-0.05 = 0.76
    r = decide("affinity_ee", [0.1], [0.5], inbox=[msgs], sigma_exp=1e-9)
    assert affinity_choice(0.1, msgs) == 0.15 and abs(r["x"][0] - 0.15) < 1e-6
    base = decide("baseline_ee", [0.1], [0.5], inbox=[msgs], sigma_exp=1e-9)
    assert abs(base["x"][0] - 0.9) < 1e-6  # baseline picks the fitter one


def test_affinity_copy_condition_uses_raw_best_fitness():
    msgs = [(0.9, 0.9, 1.0, 0.0), (0.15, 0.8, 1.0, 0.0)]
    # own Pi 0.85 is above every affinity score (0.40, 0.76) but below the raw max 0.9: copy
    r = decide("affinity_ee", [0.1], [0.85], inbox=[msgs], sigma_exp=1e-9)
    assert abs(r["x"][0] - 0.15) < 1e-6
    # own Pi above the raw max: no copy, mutate around its own genome
    r = decide("affinity_ee", [0.1], [0.95], inbox=[msgs])
    assert r["x"][0] == draw(0.1, 0.02)


@pytest.mark.parametrize("far_first", [True, False])
def test_affinity_scale_moves_the_choice_where_the_formula_says(far_first):
    # near (d = 0.05, Pi 0.6) vs far (d = 0.5, Pi 0.9): the near one wins iff
    # scale < (0.5 - 0.05) / ln(0.9 / 0.6)
    msgs = [(0.6, 0.9, 1.0, 0.0), (0.15, 0.6, 1.0, 0.0)][:: 1 if far_first else -1]
    switch = 0.45 / math.log(0.9 / 0.6)
    for scale, expected in ((0.9 * switch, 0.15), (1.1 * switch, 0.6), (0.01, 0.15), (100.0, 0.6)):
        r = decide("affinity_ee", [0.1], [0.2], inbox=[msgs], sigma_exp=1e-9, affinity_scale=scale)
        assert affinity_choice(0.1, msgs, scale) == expected
        assert abs(r["x"][0] - expected) < 1e-6, scale


def test_affinity_tie_goes_to_earliest_slot():
    msgs = [(0.3, 0.8, 1.0, 0.0), (0.7, 0.8, 1.0, 0.0)]  # equal distance and fitness
    r = decide("affinity_ee", [0.5], [0.1], inbox=[msgs], sigma_exp=1e-9)
    assert abs(r["x"][0] - 0.3) < 1e-6


# --------------------------------------------------------------- Algorithm 4, state 0
def test_biobjective_state_alternates():
    ps = fresh_ps(1)
    states = []
    for _ in range(4):
        decide("biobjective_ee", [0.5], [0.5], inbox=[[(0.2, 0.1, 1.0, 0.0)]], ps=ps)
        states.append(ps[PS_STATE, 0])
    assert states == [1.0, 0.0, 1.0, 0.0]


@pytest.mark.parametrize("y, lo, hi", [(-1.0, 0.0, 0.45), (1.0, 0.45, 1.0)])
def test_biobjective_state0_walk_truncated_in_preferred_direction(y, lo, hi):
    n = 4000  # one draw per robot, consecutive words of one stream
    r = decide("biobjective_ee", [0.45] * n, [0.5] * n, y=[y] * n, sigma_exp=0.05)
    assert np.all(r["ps"][PS_XPRIME] == 0.45) and np.all(r["ps"][PS_PIPRIME] == 0.5)
    assert np.all((r["x"] >= lo) & (r["x"] <= hi))
    # conditioned on the interval (SPEC: truncated normal), not clipped: no mass at the centre
    # and the draws follow the half-normal of N(0.45, 0.05^2) truncated to [lo, hi]
    assert np.mean(r["x"] == 0.45) < 0.001
    law = stats.truncnorm((lo - 0.45) / 0.05, (hi - 0.45) / 0.05, loc=0.45, scale=0.05)
    assert stats.kstest(r["x"], law.cdf).pvalue > 1e-3


@pytest.mark.parametrize("y, lo, hi", [(-1.0, 0.0, 0.6), (1.0, 0.6, 1.0)])
def test_biobjective_state0_reverts_around_previous_genome(y, lo, hi):
    n = 2000  # x = 0.2 but Pi dropped: the walk starts from x' = 0.6 and the interval is x''s
    r = decide("biobjective_ee", [0.2] * n, [0.1] * n, y=[y] * n, sigma_exp=0.05,
               ps=fresh_ps(n, xprime=0.6, piprime=0.9))
    assert np.all(r["ps"][PS_XPRIME] == 0.6) and np.all(r["ps"][PS_PIPRIME] == 0.9)
    assert np.all((r["x"] >= lo) & (r["x"] <= hi))
    assert abs(np.median(np.abs(r["x"] - 0.6)) - 0.05 * stats.halfnorm.median()) < 0.005


def test_biobjective_state0_ignores_messages_and_keeps_message_fields():
    wild = [[(0.01, 99.0, -1.0, 50.0), (0.99, 1e3, 1.0, -7.0)]]
    quiet = decide("biobjective_ee", [0.3], [0.6], y=[-1.0], rho=[0.7])
    loud = decide("biobjective_ee", [0.3], [0.6], y=[-1.0], rho=[0.7], inbox=wild)
    for k in ("x", "y", "rho", "ps", "rng"):
        assert np.array_equal(quiet[k], loud[k]), k
    assert quiet["y"][0] == -1.0 and quiet["rho"][0] == 0.7
    assert quiet["x"][0] == draw(0.3, 0.02, 0.0, 0.3)


# --------------------------------------------------------------- Algorithm 4, state 1
def state1(x: float, pi: float, y: float, msgs: Sequence[Message], pimean: float,
           rho: float = 0.0, **kw) -> dict[str, np.ndarray]:
    """One state-1 loop of a single robot with Pi'_mean = ``pimean``."""
    return decide("biobjective_ee", [x], [pi], y=[y], rho=[rho], inbox=[msgs],
                  ps=fresh_ps(1, state=1.0, pimean=pimean, xprime=0.123, piprime=0.456), **kw)


def test_biobjective_rho_formula():
    msgs = [(0.6, 0.5, 1.0, -9.0), (0.7, 0.7, 1.0, -9.0), (0.8, 0.9, -1.0, -9.0)]
    r = state1(0.4, 0.3, 1.0, msgs, pimean=0.4)
    pi_mean = (0.5 + 0.7 + 0.9 + 0.3) / 4
    # y_Mode over (+1, +1, -1) and own +1 is +1; Delta = Pi_mean - Pi'_mean; M = 3
    assert r["rho"][0] == pytest.approx((pi_mean - 0.4) * 1 * 1 * 3, rel=1e-12)
    assert r["ps"][PS_PIMEAN_PRIME, 0] == pytest.approx(pi_mean, rel=1e-12)
    assert r["y"][0] == 1.0  # Delta > 0: no flip; no neighbour rho beats rho_n
    # own y = -1: (+1, +1, -1, -1) is a tie, which goes to own y, so the mode is -1 too
    r = state1(0.4, 0.3, -1.0, msgs, pimean=0.4)
    assert r["rho"][0] == pytest.approx((pi_mean - 0.4) * -1 * -1 * 3, rel=1e-12)
    # own y disagreeing with the mode turns the sign: (+1, +1, +1) against own -1
    msgs = [(m[0], m[1], 1.0, m[3]) for m in msgs]
    r = state1(0.4, 0.3, -1.0, msgs, pimean=0.4)
    assert r["rho"][0] == pytest.approx((pi_mean - 0.4) * -1 * 1 * 3, rel=1e-12)


def test_biobjective_first_state1_loop_has_zero_delta():
    msgs = [(0.6, 0.5, 1.0, -9.0), (0.7, 0.9, 1.0, -9.0)]
    r = state1(0.4, 0.3, 1.0, msgs, pimean=-math.inf)
    assert r["rho"][0] == 0.0 and r["y"][0] == 1.0  # Delta = 0: rho 0, no flip
    assert r["ps"][PS_PIMEAN_PRIME, 0] == pytest.approx((0.5 + 0.9 + 0.3) / 3, rel=1e-12)


@pytest.mark.parametrize("own_y, inbox_y, mode", [
    (-1.0, [1.0], -1.0), (1.0, [-1.0], 1.0),  # 1:1 ties go to the robot's own y
    (1.0, [-1.0, -1.0, 1.0], 1.0), (-1.0, [1.0, 1.0], 1.0), (1.0, [-1.0, -1.0, -1.0, 1.0], -1.0),
    (1.0, [1.0, -1.0, -1.0, 1.0], 1.0)])
def test_biobjective_y_mode_majority_with_ties_to_own(own_y, inbox_y, mode):
    msgs = [(0.5, 0.8, yy, -99.0) for yy in inbox_y]  # Pi 0.8 everywhere: Delta = 0.8 - 0.5 > 0
    r = state1(0.5, 0.8, own_y, msgs, pimean=0.5)
    assert r["rho"][0] == pytest.approx(0.3 * own_y * mode * len(msgs), rel=1e-12)


def test_biobjective_adopts_y_of_neighbour_with_best_rho():
    # ys (+1, -1, +1) and own +1: mode +1; Pi_mean = 0.5, Delta = 0.2, rho_n = 0.2 * 3 = 0.6;
    # the neighbour with the best rho (0.9 > 0.6, y = -1) is followed, not the majority
    msgs = [(0.6, 0.5, 1.0, 0.1), (0.7, 0.5, -1.0, 0.9), (0.8, 0.5, 1.0, 0.5)]
    r = state1(0.4, 0.5, 1.0, msgs, pimean=0.3)
    assert r["rho"][0] == pytest.approx(0.6) and r["y"][0] == -1.0


@pytest.mark.parametrize("best_rho, adopted", [(0.41, True), (0.4, False), (0.39, False)])
def test_biobjective_adoption_needs_a_strictly_better_rho(best_rho, adopted):
    # ys (+1, -1) and own +1: mode +1 (plus 2, minus 1); rho_n = 0.2 * 1 * 1 * 2 = 0.4
    msgs = [(0.6, 0.5, 1.0, 0.1), (0.7, 0.5, -1.0, best_rho)]
    r = state1(0.4, 0.5, 1.0, msgs, pimean=0.3)
    assert r["rho"][0] == pytest.approx(0.4, rel=1e-12)
    assert r["y"][0] == (-1.0 if adopted else 1.0)


def test_biobjective_rho_tie_among_neighbours_goes_to_earliest_slot():
    # ys (-1, +1, +1) and own +1: mode +1, Delta 0.05, rho_n = 0.15 < 0.4 = every neighbour's
    msgs = [(0.6, 0.5, -1.0, 0.4), (0.7, 0.5, 1.0, 0.4), (0.7, 0.5, 1.0, 0.4)]
    r = state1(0.4, 0.5, 1.0, msgs, pimean=0.45)  # the earliest (y = -1) is followed
    assert r["rho"][0] == pytest.approx(0.15) and r["y"][0] == -1.0


@pytest.mark.parametrize("own_y, inbox_y", [(1.0, [1.0, 1.0]), (-1.0, [-1.0]), (1.0, [-1.0, -1.0]),
                                            (-1.0, [1.0, 1.0, 1.0])])
def test_biobjective_flip_rule(own_y, inbox_y):
    # Delta < 0; neighbour rho very low so no adoption: y flips iff it equals y_Mode
    msgs = [(0.5, 0.2, yy, -1e9) for yy in inbox_y]
    plus = (own_y > 0) + sum(v > 0 for v in inbox_y)
    minus = 1 + len(inbox_y) - plus
    mode = own_y if plus == minus else (1.0 if plus > minus else -1.0)
    r = state1(0.5, 0.2, own_y, msgs, pimean=0.6)
    assert r["y"][0] == (-own_y if own_y == mode else own_y)
    assert r["rho"][0] == pytest.approx((0.2 - 0.6) * own_y * mode * len(msgs), rel=1e-12)


@pytest.mark.parametrize("own_y, inbox, expected_y", [
    # own -1, mode +1, rho_n = -0.4 * -1 * 1 * 3 = 1.2; the neighbour with rho 5 (y = +1) is
    # adopted, which equals the mode, so Delta < 0 flips it back to -1 (a flip judged on the
    # y before adoption would leave +1)
    (-1.0, [(0.9, 0.2, 1.0, 5.0), (0.8, 0.2, 1.0, 0.0), (0.1, 0.2, 1.0, 0.0)], -1.0),
    # own +1 = mode +1, rho_n = -0.4 * 3 < 0; the neighbour with rho 5 (y = -1) is adopted,
    # which differs from the mode: no flip (judged before adoption it would flip to +1)
    (1.0, [(0.9, 0.2, 1.0, 0.0), (0.8, 0.2, -1.0, 5.0), (0.1, 0.2, 1.0, 0.0)], -1.0)])
def test_biobjective_flip_and_candidates_use_y_after_adoption(own_y, inbox, expected_y):
    r = state1(0.5, 0.2, own_y, inbox, pimean=0.6)
    assert r["y"][0] == expected_y
    assert r["x"][0] == 0.1  # the only genome below x_n = 0.5: the set follows the final y


@pytest.mark.parametrize("y, allowed", [(-1.0, {0.1, 0.3}), (1.0, {0.7, 0.9})])
def test_biobjective_candidate_set_follows_direction(y, allowed):
    msgs = [(0.1, 0.5, y, -9.0), (0.7, 0.5, y, -9.0), (0.5, 0.5, y, -9.0), (0.3, 0.5, y, -9.0),
            (0.9, 0.5, y, -9.0)]  # 0.5 == x_n is in neither set
    for seed in range(30):
        r = state1(0.5, 0.5, y, msgs, pimean=0.5, rng=policy_rng(seed))
        assert r["y"][0] == y and r["x"][0] in allowed
        assert r["ps"][PS_XPRIME, 0] == 0.5 and r["ps"][PS_PIPRIME, 0] == 0.5  # x' = x, Pi' = Pi
        assert r["ps"][PS_STATE, 0] == 0.0


@pytest.mark.parametrize("y, msgs", [(-1.0, [(0.6, 0.5, -1.0, -9.0), (0.5, 0.5, -1.0, -9.0)]),
                                     (1.0, [(0.4, 0.5, 1.0, -9.0)]), (1.0, [])])
def test_biobjective_empty_candidate_set_keeps_genome_and_memory(y, msgs):
    rng = policy_rng()
    r = state1(0.5, 0.7, y, msgs, pimean=0.5, rng=rng)
    assert r["x"][0] == 0.5 and r["y"][0] == y
    assert r["ps"][PS_XPRIME, 0] == 0.123 and r["ps"][PS_PIPRIME, 0] == 0.456  # untouched
    assert r["ps"][PS_STATE, 0] == 0.0
    assert np.array_equal(rng, policy_rng())  # no random choice was drawn


def test_biobjective_candidates_chosen_uniformly():
    n = 6000  # robots with the same inbox: 3 candidates above x = 0.5, interleaved with others
    msgs = [(0.2, 0.5, 1.0, -9.0), (0.6, 0.5, 1.0, -9.0), (0.4, 0.5, 1.0, -9.0),
            (0.8, 0.5, 1.0, -9.0), (0.95, 0.5, 1.0, -9.0)]
    r = decide("biobjective_ee", [0.5] * n, [0.5] * n, y=[1.0] * n, inbox=[msgs] * n,
               ps=fresh_ps(n, state=1.0, pimean=0.5))
    counts = np.array([np.sum(r["x"] == v) for v in (0.6, 0.8, 0.95)])
    assert counts.sum() == n
    # chi-square against equal frequencies (2 dof); p > 1e-3 fails a correct rule 0.1% of
    # the time for a fresh seed (this one is fixed)
    assert stats.chisquare(counts).pvalue > 1e-3


# --------------------------------------------------------------- sanity baselines, masks
def test_random_gives_new_uniform_genomes():
    n = 4000
    r = decide("random", [0.5] * n, [0.0] * n, y=[-1.0] * n, rho=[3.0] * n)
    assert np.all((r["x"] > 0) & (r["x"] < 1)) and np.all(r["x"] != 0.5)
    assert stats.kstest(r["x"], "uniform").pvalue > 1e-3
    assert np.all(r["y"] == -1.0) and np.all(r["rho"] == 3.0)
    rng = policy_rng()
    assert r["x"][0] == uniform_open(rng)


def test_static_changes_nothing():
    inbox = [[(0.9, 9.0, -1.0, 9.0)], []]
    r = decide("static", [0.3, 0.7], [0.1, 0.2], y=[1.0, -1.0], rho=[0.5, 0.0], inbox=inbox)
    assert np.array_equal(r["x"], [0.3, 0.7]) and np.array_equal(r["y"], [1.0, -1.0])
    assert np.array_equal(r["rho"], [0.5, 0.0])
    assert np.array_equal(r["ps"], fresh_ps(2)) and np.array_equal(r["rng"], policy_rng())


@pytest.mark.parametrize("name", list(CODES))
def test_robots_that_do_not_fire_are_untouched(name):
    n = 6
    fires = [True, False, True, False, False, True]
    inbox = [[(0.9, 0.9, -1.0, 5.0), (0.1, 0.8, -1.0, 4.0)]] * n
    for state in (0.0, 1.0):
        ps = fresh_ps(n, state=state, pimean=0.1, xprime=0.2, piprime=0.3)
        before = ps.copy()
        x = np.linspace(0.2, 0.7, n)
        r = decide(name, x, [0.05] * n, y=[1.0] * n, rho=[0.25] * n, inbox=inbox, fires=fires, ps=ps)
        idle = ~np.array(fires)
        assert np.array_equal(r["x"][idle], x[idle]) and np.all(r["y"][idle] == 1.0)
        assert np.all(r["rho"][idle] == 0.25)
        assert np.array_equal(r["ps"][:, idle], before[:, idle])


def test_policy_act_matches_act_env_on_a_loop_view():
    n = 5
    x = np.linspace(0.1, 0.9, n)
    pi = np.array([0.2, 0.9, 0.1, 0.5, 0.3])
    inbox = [[(0.8, 0.95, 1.0, 0.0)], [], [(0.3, 0.5, -1.0, 0.0), (0.6, 0.6, 1.0, 0.0)], [], []]
    ref = decide("baseline_ee", x, pi, inbox=inbox, capacity=3)
    box = np.tile(np.array(STALE), (1, n, 3, 1))
    for i, msgs in enumerate(inbox):
        for s, msg in enumerate(msgs):
            box[0, i, s] = msg
    view = LoopView(fires=np.ones((1, n), dtype=np.bool_), genomes=x[None].copy(), pi=pi[None].copy(),
                    msg_y=np.ones((1, n)), msg_rho=np.zeros((1, n)),
                    inbox_count=np.array([[len(m) for m in inbox]], dtype=np.int32), inbox_messages=box)
    policy = RuleBasedPolicy("baseline_ee")
    policy.reset(1, n, [0])
    out_x, out_y, out_rho = policy.act(view)
    assert np.array_equal(out_x[0], ref["x"]) and np.array_equal(out_y[0], ref["y"])
    assert np.array_equal(out_rho[0], ref["rho"]) and np.array_equal(policy.state[0], ref["ps"])
    with pytest.raises(RuntimeError, match="reset for 1 x 5"):
        policy.act(LoopView(*(a[:, :4] for a in (view.fires, view.genomes, view.pi, view.msg_y,
                                                  view.msg_rho, view.inbox_count)),
                            box[:, :4]))


def test_clip_mutation_puts_mass_on_the_bound():
    n = 2000  # centre at the edge: clipping lands exactly on 0 about half the time
    clip = decide("individual_random_walk", [0.0] * n, [0.5] * n, mutation="clip", sigma_exp=0.1)
    trunc = decide("individual_random_walk", [0.0] * n, [0.5] * n, sigma_exp=0.1)
    assert 0.4 < np.mean(clip["x"] == 0.0) < 0.6
    assert np.all(trunc["x"] > 0.0)


# --------------------------------------------------------------- bad input
def test_unknown_algorithm_lists_known_names():
    with pytest.raises(ValueError, match="nonsense") as err:
        RuleBasedPolicy("nonsense")
    assert all(name in str(err.value) for name in CODES)
    with pytest.raises(ValueError, match="biobjective_ee"):
        make_policy("nonsense")


@pytest.mark.parametrize("kwargs, word", [
    ({"sigma_exp": 0.0}, "sigma_exp"), ({"sigma_exp": -0.1}, "sigma_exp"),
    ({"sigma_exp": math.nan}, "sigma_exp"), ({"mutation": "reflect"}, "mutation"),
    ({"affinity_scale": 0.0}, "affinity_scale"), ({"affinity_scale": -1.0}, "affinity_scale"),
    ({"affinity_scale": math.inf}, "affinity_scale")])
def test_bad_parameters_raise_naming_the_value(kwargs, word):
    with pytest.raises(ValueError, match=word) as err:
        RuleBasedPolicy("affinity_ee", **kwargs)
    assert repr(next(iter(kwargs.values()))) in str(err.value)


def test_policy_reset_needs_one_seed_per_env():
    with pytest.raises(ValueError, match="2 seeds"):
        RuleBasedPolicy("baseline_ee").reset(2, 5, [0])


def test_one_table_of_rule_based_algorithms():
    """RULES is the one table: codes are distinct, the paper's four (SPEC section 4, in the
    paper's order) carry Table 2's sigma_exp, and the registry offers exactly these names."""
    from agents.registry import PAPER_ALGORITHMS, POLICIES
    from agents.rule_based import CODES, DEFAULT_SIGMA_EXP, RULES

    assert len({r.code for r in RULES.values()}) == len(RULES)
    assert PAPER_ALGORITHMS == ("individual_random_walk", "baseline_ee", "affinity_ee", "biobjective_ee")
    assert {a: DEFAULT_SIGMA_EXP[a] for a in PAPER_ALGORITHMS} == {
        "individual_random_walk": 0.05, "baseline_ee": 0.02, "affinity_ee": 0.02, "biobjective_ee": 0.02}
    assert set(POLICIES) == set(RULES) == set(CODES)
    for name in RULES:
        assert POLICIES[name]().params[0] == CODES[name]  # the factory runs that rule


@pytest.mark.parametrize("name", sorted(CODES))
def test_fused_variant_decides_the_firing_robots_as_act_env_and_leaves_the_rest(name):
    n, cap = 12, 4
    g = np.random.default_rng(7)
    fires = g.random(n) < 0.5
    x, pi = g.random(n), g.random(n)
    y, rho = np.where(g.random(n) < 0.5, -1.0, 1.0), g.random(n)
    counts = g.integers(0, cap + 1, n).astype(np.int32)
    box = np.tile(np.array(STALE), (n, cap, 1))
    box[..., :2] = g.random((n, cap, 2))
    box[..., 2] = np.where(g.random((n, cap)) < 0.5, -1.0, 1.0)
    for state in (0.0, 1.0):
        ps0 = fresh_ps(n, state=state, pimean=0.3, xprime=0.4, piprime=0.2)
        params = RuleBasedPolicy(name).params
        runs = []
        for fused in (False, True):
            ps, rng = ps0.copy(), policy_rng(3)
            out = np.full((3, n), -7.0)  # the fused variant must not touch idle robots' entries
            if fused:
                act_firing(rule_params_of(params), fires, x, pi, y, rho, counts, box, ps, rng,
                           out[0], out[1], out[2])
            else:
                act_env(params, fires, x, pi, y, rho, counts, box, ps, rng, out[0], out[1], out[2])
            runs.append((out, ps, rng))
        (ref, ps_ref, rng_ref), (got, ps_got, rng_got) = runs
        assert np.array_equal(got[:, fires], ref[:, fires]) and np.all(got[:, ~fires] == -7.0)
        assert np.array_equal(ref[:, ~fires], np.stack([x, y, rho])[:, ~fires])
        assert np.array_equal(ps_got, ps_ref) and np.array_equal(rng_got, rng_ref)
