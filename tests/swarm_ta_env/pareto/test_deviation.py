"""The analytic one-robot deviation answer (swarm_ta_env/pareto/deviation.py, unilateral.py),
checked against brute-force recomputations on hand-built swarms."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from swarm_ta_cli.cli import main
from swarm_ta_env import GaussianMixture, Scenario
from swarm_ta_env.pareto import deviation as dev
from swarm_ta_env.pareto.deviation import (
    GAIN_TOL,
    allocation,
    best_split,
    consensus_point,
    deviation_cell,
    deviation_table,
    expected_in_range,
    individual_equilibria,
    markdown_table,
    mean_field_change,
    one_robot_change,
)
from swarm_ta_env.scenarios import make_scenario

S2 = make_scenario("scenario2")


# ------------------------------------------------------------------ brute force on explicit swarms
def local_means(x: np.ndarray, hears: list[set[int]]) -> np.ndarray:
    """xbar_m: mean genome of the robots in range of m (hears[m] includes m)."""
    return np.array([np.mean([x[j] for j in sorted(h)]) for h in hears])


def rewards(scen: Scenario, w: float, x: np.ndarray, hears: list[set[int]]) -> np.ndarray:
    """Pi_m = (1 - w) f(x_m) + w g(xbar_m), robot by robot."""
    return (1 - w) * scen.f(x) + w * scen.g(local_means(x, hears))


def team_objective(scen: Scenario, w: float, x: np.ndarray, hears: list[set[int]]) -> float:
    return float(rewards(scen, w, x, hears).sum())


def without(n: int, x: np.ndarray, hears: list[set[int]]) -> tuple[np.ndarray, list[set[int]]]:
    """The swarm with robot n removed (indices above n shift down by one)."""
    keep = [m for m in range(len(x)) if m != n]
    index = {m: i for i, m in enumerate(keep)}
    return x[keep], [{index[j] for j in hears[m] if j != n} for m in keep]


def difference_reward(scen: Scenario, w: float, x: np.ndarray, hears: list[set[int]], n: int) -> float:
    """D_n = G - G_{-n}, both recomputed from scratch."""
    x_minus, hears_minus = without(n, x, hears)
    return team_objective(scen, w, x, hears) - team_objective(scen, w, x_minus, hears_minus)


# seven robots, explicit symmetric neighbour sets (self included), uneven degrees
HEARS = [{0, 1, 2}, {0, 1, 3, 4}, {0, 2}, {1, 3, 5, 6}, {1, 4, 5}, {3, 4, 5, 6}, {3, 5, 6}]
GENOMES = np.array([0.91, 0.35, 0.72, 0.05, 0.98, 0.50, 0.27])


def test_neighbour_sets_are_symmetric_and_include_self() -> None:
    for m, h in enumerate(HEARS):
        assert m in h
        assert all(m in HEARS[j] for j in h)


@pytest.mark.parametrize("w", [0.2, 0.5, 0.8])
@pytest.mark.parametrize(("n", "x_new"), [(1, 0.97), (3, 0.6), (5, 0.0)])
def test_one_robot_change_equals_brute_force_on_a_heterogeneous_swarm(w: float, n: int, x_new: float) -> None:
    x = GENOMES.copy()
    moved = x.copy()
    moved[n] = x_new
    means = local_means(x, HEARS)
    hearers = [n, *sorted(HEARS[n] - {n})]  # entry 0: the deviator itself
    ch = one_robot_change(S2, w, x[n], x_new, means[hearers], [len(HEARS[m]) for m in hearers], len(x))
    g0, g1 = team_objective(S2, w, x, HEARS), team_objective(S2, w, moved, HEARS)
    pi0, pi1 = rewards(S2, w, x, HEARS), rewards(S2, w, moved, HEARS)
    assert ch.team_objective == pytest.approx(g1 - g0, abs=1e-12)
    assert ch.own == pytest.approx(pi1[n] - pi0[n], abs=1e-12)
    assert ch.team == pytest.approx(pi1.mean() - pi0.mean(), abs=1e-12)  # team reward: mean of Pi
    d0 = difference_reward(S2, w, x, HEARS, n)
    d1 = difference_reward(S2, w, moved, HEARS, n)
    assert ch.difference == pytest.approx(d1 - d0, abs=1e-12)  # factored: Delta D_n = Delta G


@pytest.mark.parametrize("n", range(7))
def test_difference_reward_formula_of_the_brief(n: int) -> None:
    """D_n = Pi_n + w sum_{m != n hears n} [g(xbar_m) - g(xbar_m without n)] (the env's formula)."""
    w = 0.5
    x = GENOMES
    means = local_means(x, HEARS)
    pi = rewards(S2, w, x, HEARS)
    formula = pi[n] + w * sum(
        S2.g(np.array([means[m]]))[0] - S2.g(np.array([np.mean([x[j] for j in HEARS[m] if j != n])]))[0]
        for m in HEARS[n] - {n})
    assert difference_reward(S2, w, x, HEARS, n) == pytest.approx(formula, abs=1e-12)


def ring(n_robots: int, reach: int) -> list[set[int]]:
    """Each robot hears itself and ``reach`` robots on each side: k = 2 reach + 1 in range."""
    return [{(m + d) % n_robots for d in range(-reach, reach + 1)} for m in range(n_robots)]


@pytest.mark.parametrize(("n_robots", "reach"), [(12, 2), (9, 1), (8, 4)])  # (8, 4): complete graph
@pytest.mark.parametrize("x_new", [0.0, 0.3, 0.75, 1.0])
def test_mean_field_is_exact_at_a_consensus_on_a_regular_graph(n_robots: int, reach: int,
                                                               x_new: float) -> None:
    w = 0.5
    hears = ring(n_robots, reach)
    k = len(hears[0])
    x_c, _ = consensus_point(S2, w)
    x = np.full(n_robots, x_c)
    moved = x.copy()
    moved[0] = x_new
    ch = mean_field_change(S2, w, x_c, x_new, x_c, k, n_robots)
    assert ch.team_objective == pytest.approx(
        team_objective(S2, w, moved, hears) - team_objective(S2, w, x, hears), abs=1e-12)
    assert ch.own == pytest.approx(rewards(S2, w, moved, hears)[0] - rewards(S2, w, x, hears)[0], abs=1e-12)
    if k == n_robots:  # well-mixed: G is the metric F (true mean)
        def metric(v: np.ndarray) -> float:
            return float((1 - w) * S2.f(v).sum() + w * n_robots * S2.g(np.array([v.mean()]))[0])
        assert ch.team_objective == pytest.approx(metric(moved) - metric(x), abs=1e-12)


# ------------------------------------------------------------------ consensus, payments, split
@pytest.mark.parametrize("name", ["scenario1", "scenario2", "scenario3_2"])
@pytest.mark.parametrize("w", [0.0, 0.2, 0.5, 0.8, 1.0])
def test_consensus_is_the_grid_argmax(name: str, w: float) -> None:
    scen = make_scenario(name)
    x = np.linspace(0.0, 1.0, 200_001)
    c = (1 - w) * scen.f(x) + w * scen.g(x)
    x_c, value = consensus_point(scen, w)
    assert value >= c.max() - 1e-12
    assert abs(x_c - x[int(np.argmax(c))]) <= 1e-4


@pytest.mark.parametrize("model", dev.MODELS)
def test_payments_of_the_best_jump(model: str) -> None:
    r = deviation_cell("scenario2", 0.5, model)
    assert r.paid_team == pytest.approx(r.jump_gain / r.n_robots, rel=1e-12)
    assert r.paid_difference == pytest.approx(r.jump_gain, rel=1e-12)
    # brute force with N explicit genomes: all at x_c, one robot at x'*, the metric with the true mean
    n, w = r.n_robots, r.w
    x = np.full(n, r.consensus_genome)
    moved = x.copy()
    moved[0] = r.best_jump

    def metric(v: np.ndarray) -> float:
        return float((1 - w) * S2.f(v).sum() + w * n * S2.g(np.array([v.mean()]))[0])

    assert r.jump_metric_gain == pytest.approx(metric(moved) - metric(x), abs=1e-10)
    assert r.consensus_total == pytest.approx(metric(x), abs=1e-10)
    if model == "well-mixed":
        assert r.jump_gain == pytest.approx(r.jump_metric_gain, abs=1e-12)
        assert r.k == n


@pytest.mark.parametrize("name", dev.default_scenarios())
@pytest.mark.parametrize("w", [0.2, 0.5, 0.8])
def test_split_between_consensus_and_exact_optimum(name: str, w: float) -> None:
    """consensus <= best two-group split <= F*(w) + the exact front's error bound; and the split is
    within 1e-6 below the grid DP's F*(w) (it is a continuous search, the DP a grid lower bound;
    for the built-in landscapes the optimum has two genomes)."""
    scen = make_scenario(name)
    split = best_split(scen, w, 20)
    f_star, err, _ = dev._exact_optimum(scen, w, 20)
    assert 20 * consensus_point(scen, w)[1] <= split.total + 1e-12
    assert f_star - 1e-6 <= split.total <= f_star + err
    assert sum(split.counts) == 20 and len(split.counts) <= 2


def test_a_shared_optimum_makes_consensus_the_global_one_robot_optimum() -> None:
    """f and g both peak at 0.5: every term of Delta G = (1-w) [f(x') - f(x_c)] + w k [g(x_c +
    (x'-x_c)/k) - g(x_c)] is <= 0 at x_c = 0.5, so no one-robot move gains and no split beats it."""
    bump = GaussianMixture.of((0.5, 0.2, 1.0))
    scen = Scenario("shared", f=bump, g=bump)
    for w in (0.2, 0.5, 0.8):
        for model in dev.MODELS:
            r = deviation_cell(scen, w, model)
            assert r.consensus_genome == pytest.approx(0.5, abs=1e-8)
            assert r.small_step_optimum and r.jump_gain == 0.0 and r.min_gaining_step is None
            assert len(r.split.counts) == 1 and r.split_gain <= GAIN_TOL
            assert r.consensus_total == pytest.approx(20.0, abs=1e-9)


def test_scenario1_does_not_share_its_optimum() -> None:
    """Scenario 1: f peaks at 0.6, g at 0.8. At w = 0.5, c(x) = (f + g) / 2 peaks at x_c = 0.7 by
    symmetry; small steps lose (the one-robot curvature (1-w) f'' + w g'' / N < 0 at 0.7), but a
    robot at 1.0 gains: Delta G = 0.5 [e^-4 - e^-0.25] + 10 [exp(-(0.085/0.2)^2) - e^-0.25] = +0.18."""
    r = deviation_cell("scenario1", 0.5, "well-mixed")
    assert r.consensus_genome == pytest.approx(0.7, abs=1e-8)
    assert r.small_step_optimum
    by_hand = 0.5 * (math.exp(-4) - math.exp(-0.25)) + 10 * (math.exp(-(0.085 / 0.2) ** 2) - math.exp(-0.25))
    assert r.best_jump == pytest.approx(1.0) and r.jump_gain == pytest.approx(by_hand, abs=1e-12)
    assert by_hand > 0.17 and r.paid_individual < 0  # the robot itself loses Pi_n
    for w in (0.0, 1.0):  # one objective only: a consensus at its peak is optimal
        r = deviation_cell("scenario1", w, "well-mixed")
        assert r.jump_gain == 0.0 and len(r.split.counts) == 1


# ------------------------------------------------------------------ the issue's scenario-2 numbers
def test_issue_scenario2_numbers() -> None:
    w, n = 0.5, 20
    x_c, value = consensus_point(S2, w)
    assert round(x_c, 3) == 0.889 and round(n * value, 2) == 14.82
    ch = mean_field_change(S2, w, x_c, 0.3, x_c, n, n)
    assert round(float(ch.team_objective), 2) == 1.12 and round(float(ch.own), 2) == 0.22
    split = best_split(S2, w, n)
    assert split.counts == (6, 14) and split.genomes[1] == pytest.approx(1.0)
    assert 0.30 < split.genomes[0] < 0.32 and split.total == pytest.approx(19.28, abs=0.005)


def brute_force_best_gain(scen: Scenario, w: float, x: np.ndarray, grid: np.ndarray) -> float:
    """Well-mixed: the best Pi_n gain of any one robot moving to any grid genome."""
    n = x.size
    best = -np.inf
    for i in np.unique(x, return_index=True)[1]:
        pi = (1 - w) * scen.f(x[i:i + 1])[0] + w * scen.g(np.array([x.mean()]))[0]
        means = x.mean() + (grid - x[i]) / n
        best = max(best, float(np.max((1 - w) * scen.f(grid) + w * scen.g(means) - pi)))
    return best


def test_individual_game_has_a_two_group_equilibrium_and_the_optimal_split_is_not_one() -> None:
    w, n = 0.5, 20
    grid = np.linspace(0.0, 1.0, 100_001)
    nash = individual_equilibria(S2, w, n)
    labels = {a.counts: a for a in nash}
    assert (8, 12) in labels and (20,) in labels
    for a in nash:
        x = np.repeat(a.genomes, a.counts)
        assert brute_force_best_gain(S2, w, x, grid) <= 1e-7
    split = best_split(S2, w, n)
    x = np.repeat(split.genomes, split.counts)
    gain = brute_force_best_gain(S2, w, x, grid)
    assert gain == pytest.approx(0.029, abs=0.001)
    r = deviation_cell("scenario2", w, "well-mixed")
    assert not r.split_stable_individual and r.split_individual_gain == pytest.approx(gain, abs=1e-6)
    assert r.split_stable_team and r.nash[0].counts == (8, 12)


# ------------------------------------------------------------------ helpers, table, errors, CLI
def test_expected_in_range_of_the_paper_world() -> None:
    assert expected_in_range(20) == pytest.approx(1 + 19 * math.pi * 0.25 / 4)
    assert expected_in_range(80) == pytest.approx(1 + 79 * math.pi * 0.25 / 16)  # density kept
    assert expected_in_range(20, comm_range_m=10.0) == 20


def test_allocation_merges_equal_genomes() -> None:
    a = allocation(S2, 0.5, [3, 0, 2], [0.4, 0.9, 0.4])
    assert a.counts == (5,) and a.genomes == (0.4,) and a.mean == pytest.approx(0.4)


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"w": 1.5}, "w must be"), ({"model": "ring"}, "model must be one of"),
    ({"delta": 0.0}, "delta must be"), ({"model": "local", "k_local": 30.0}, "k_local must be"),
    ({"n_robots": 1}, "n_robots must be")])
def test_bad_values_name_themselves(kwargs: dict, message: str) -> None:
    args = {"scenario": "scenario2", "w": 0.5} | kwargs
    with pytest.raises(ValueError, match=message):
        deviation_cell(**args)


def test_markdown_table_has_one_row_per_cell() -> None:
    rows = deviation_table(["scenario2"], [0.5])
    lines = markdown_table(rows).splitlines()
    assert len(lines) == 2 + len(rows) == 4
    assert len({line.count("|") for line in lines}) == 1
    assert [r.model for r in rows] == list(dev.MODELS)


def test_cli_prints_json_and_markdown(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["deviation", "--scenarios", "scenario2", "--w", "0.5", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert [r["model"] for r in report["rows"]] == list(dev.MODELS)
    assert report["rows"][0]["split"]["counts"] == [6, 14]
    assert main(["deviation", "--scenarios", "scenario1", "--w", "0,1", "--delta", "0.1"]) == 0
    assert capsys.readouterr().out.count("| scenario1 |") == 4
    assert main(["deviation", "--w", "1.5"]) == 2
    assert "w must be" in capsys.readouterr().err


def test_report_section(monkeypatch: pytest.MonkeyPatch) -> None:
    from benchmarks.experiments import deviation_report

    monkeypatch.setattr(deviation_report, "REPORT_WS", (0.5,))
    blocks = deviation_report.deviation_blocks()
    assert [b.kind for b in blocks] == ["h2", "p", "md"]
    assert len(blocks[2].text.splitlines()) == 2 + 2 * len(dev.default_scenarios())
