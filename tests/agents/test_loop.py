"""The common loop (agents/loop.py): its three paths agree bit for bit, batching does not
change results, user-defined scenarios run, result tables are complete, bad input fails."""

from __future__ import annotations

import inspect
import math

import numpy as np
import pytest

from agents.loop import mean_ci, run_episodes
from agents.registry import POLICIES
from swarm_ta_env import GaussianMixture, Scenario, WorldConfig, make_scenario, scenario_names
from swarm_ta_env.sim.metrics import METRIC_NAMES

pytestmark = pytest.mark.usefixtures("one_numba_thread")

SHORT = WorldConfig(duration_s=3.0)  # 300 ticks, ~30 loops per robot: enough to copy, flip, split


def assert_same_metrics(a, b) -> None:
    assert a.metrics.keys() == b.metrics.keys()
    for k in a.metrics:
        assert np.array_equal(a.metrics[k], b.metrics[k]), k


@pytest.mark.parametrize("scenario", scenario_names())
@pytest.mark.parametrize("algorithm", list(POLICIES))
def test_fused_and_engine_paths_agree(algorithm, scenario):
    kw = dict(seeds=[4, 11], world=SHORT, optimality_gap=False)
    fused = run_episodes(algorithm, scenario, 0.5, path="fused", **kw)
    engine = run_episodes(algorithm, scenario, 0.5, path="engine", **kw)
    assert_same_metrics(fused, engine)
    assert fused.config == engine.config


@pytest.mark.parametrize("message_model", ["inbox", "snapshot"])
def test_fused_and_engine_paths_agree_on_series_and_genomes(message_model):
    kw = dict(seeds=3, world=SHORT.replace(message_model=message_model), optimality_gap=False,
              record_series=True, record_genomes=True)
    fused = run_episodes("biobjective_ee", "scenario2", 0.3, path="fused", **kw)
    engine = run_episodes("biobjective_ee", "scenario2", 0.3, path="engine", **kw)
    assert_same_metrics(fused, engine)
    assert np.array_equal(fused.series, engine.series)
    assert np.array_equal(fused.genomes, engine.genomes)


@pytest.mark.parametrize("scenario", ["scenario1", "scenario2_noisy"])
@pytest.mark.parametrize("algorithm", ["individual_random_walk", "baseline_ee", "affinity_ee",
                                       "biobjective_ee"])
def test_pettingzoo_path_agrees_with_fused(algorithm, scenario, request):
    v0 = pytest.importorskip("swarm_ta_env.swarm_task_allocation_v0")
    accepted = inspect.signature(v0.SwarmTaskAllocationEnv.__init__).parameters
    if not {"record_series", "record_genomes"} <= accepted.keys():
        request.applymarker(pytest.mark.xfail(
            strict=True, raises=TypeError,
            reason="agents/loop.py _run_pettingzoo passes record_series / record_genomes to "
                   "parallel_env, which does not accept them (yet): lead to decide which side changes"))
    kw = dict(seeds=[2, 9], world=SHORT.replace(duration_s=1.5), optimality_gap=False,
              record_series=True, record_genomes=True)
    fused = run_episodes(algorithm, scenario, 0.5, path="fused", **kw)
    pz = run_episodes(algorithm, scenario, 0.5, path="pettingzoo", **kw)
    assert_same_metrics(fused, pz)
    assert np.array_equal(fused.series, pz.series) and np.array_equal(fused.genomes, pz.genomes)


def mixture_by_callback(mix: GaussianMixture):
    """The same values as ``mix``, as a plain callable the engine must evaluate in Python."""
    return lambda x: mix(np.asarray(x))


def test_callable_scenario_runs_on_engine_path_and_matches_compiled_twin():
    base = make_scenario("scenario2")
    mine = Scenario("scenario2_by_callback", f=mixture_by_callback(base.f), g=mixture_by_callback(base.g))
    assert not mine.compiled
    kw = dict(seeds=3, world=SHORT, optimality_gap=False, record_series=True, record_genomes=True)
    ours = run_episodes("biobjective_ee", mine, 0.5, **kw)  # path "auto" -> engine
    twin = run_episodes("biobjective_ee", base, 0.5, path="fused", **kw)
    # same f values, so the same decisions: genomes identical; L, G recomputed in numpy may
    # differ from the compiled sums in the last bits only
    assert np.array_equal(ours.genomes, twin.genomes)
    for k in METRIC_NAMES:
        np.testing.assert_allclose(ours.metrics[k], twin.metrics[k], rtol=1e-12, atol=1e-12)
    with pytest.raises(ValueError, match="fused"):
        run_episodes("biobjective_ee", mine, 0.5, path="fused", **kw)


def test_callable_scenario_metrics_follow_from_its_genomes():
    # a landscape no GaussianMixture can express: piecewise linear f, quadratic g
    mine = Scenario("tent", f=lambda x: 1.0 - np.abs(np.asarray(x) - 0.25) * 2.0,
                    g=lambda xbar: 1.0 - (np.asarray(xbar) - 0.7) ** 2)
    w, n = 0.4, SHORT.n_robots
    res = run_episodes("baseline_ee", mine, w, seeds=[1, 5], world=SHORT, optimality_gap=False,
                       record_series=True, record_genomes=True)
    g = res.genomes  # [runs, T, N]
    local = mine.f(g).sum(axis=2)
    glob = n * mine.g(g.mean(axis=2))
    np.testing.assert_allclose(res.series[:, 1], local, rtol=1e-12)
    np.testing.assert_allclose(res.series[:, 2], glob, rtol=1e-12)
    total = (1 - w) * local + w * glob
    t_star = np.argmax(total, axis=1)
    rows = np.arange(len(t_star))
    np.testing.assert_allclose(res.metrics["peak_total"], total[rows, t_star], rtol=1e-12)
    np.testing.assert_allclose(res.metrics["peak_local"], local[rows, t_star], rtol=1e-12)
    np.testing.assert_allclose(res.metrics["peak_global"], glob[rows, t_star], rtol=1e-12)
    np.testing.assert_allclose(res.metrics["mean_total"], total[:, 1:].mean(axis=1), rtol=1e-12)
    np.testing.assert_allclose(res.metrics["final_xbar"], g[:, -1].mean(axis=1), rtol=1e-12)
    # the swarm climbs towards f's optimum 0.25 pulled by g's 0.7: it must have moved
    assert np.all(res.metrics["peak_total"] > total[:, 0])


@pytest.mark.parametrize("path", ["fused", "engine"])
def test_batch_size_does_not_change_results(path):
    kw = dict(seeds=20, world=SHORT.replace(duration_s=2.0), optimality_gap=False, path=path)
    runs = [run_episodes("biobjective_ee", "scenario2_noisy", 0.5, batch_size=b, **kw) for b in (7, 1, 20)]
    for other in runs[1:]:
        assert_same_metrics(runs[0], other)


def test_seed_count_and_offset_equal_explicit_seeds():
    kw = dict(world=SHORT, optimality_gap=False)
    a = run_episodes("affinity_ee", "scenario1", 0.5, seeds=4, seed_offset=10, **kw)
    b = run_episodes("affinity_ee", "scenario1", 0.5, seeds=[10, 11, 12, 13], **kw)
    assert a.seeds == b.seeds == [10, 11, 12, 13]
    assert_same_metrics(a, b)
    c = run_episodes("affinity_ee", "scenario1", 0.5, seeds=[12], **kw)
    assert all(c.metrics[k][0] == b.metrics[k][2] for k in b.metrics)  # runs are independent


def test_rows_have_one_row_per_seed_with_every_field():
    res = run_episodes("baseline_ee", "scenario1", 0.3, seeds=[3, 8, 1], world=SHORT,
                       policy_kwargs={"sigma_exp": 0.05}, optimality_gap=False)
    rows = res.rows()
    assert [r["seed"] for r in rows] == [3, 8, 1]
    for i, row in enumerate(rows):
        for k in (*METRIC_NAMES, "loop_rate_hz"):
            assert row[k] == res.metrics[k][i]
        for k, v in res.config.items():
            assert row[k] == v
        assert row["sigma_exp"] == 0.05 and row["w"] == 0.3 and row["scenario"] == "scenario1"
        assert row["duration_s"] == 3.0 and row["algorithm"] == "baseline_ee"


def test_series_genomes_and_times_have_documented_shapes():
    res = run_episodes("static", "scenario1", 0.5, seeds=2, world=SHORT, optimality_gap=False,
                       record_series=True, record_genomes=True)
    t = SHORT.n_ticks + 1
    assert res.series.shape == (2, 4, t) and res.genomes.shape == (2, t, SHORT.n_robots)
    np.testing.assert_allclose(res.times_s, np.arange(t) * SHORT.dt_s)
    assert np.all(res.genomes == res.genomes[:, :1])  # static never changes a genome
    plain = run_episodes("static", "scenario1", 0.5, seeds=2, world=SHORT, optimality_gap=False)
    assert plain.series is None and plain.genomes is None


def test_summary_ci_contains_mean_and_shrinks_with_more_seeds():
    kw = dict(world=SHORT.replace(duration_s=5.0), optimality_gap=False)
    few = run_episodes("individual_random_walk", "scenario1", 0.5, seeds=5, **kw).summary()
    many = run_episodes("individual_random_walk", "scenario1", 0.5, seeds=60, **kw).summary()
    for k in METRIC_NAMES:
        for s in (few, many):
            assert s[k]["ci_low"] <= s[k]["mean"] <= s[k]["ci_high"]
    # width ~ t(n-1) sd / sqrt(n): from 5 to 60 seeds about 4.3x narrower
    width = {n: s["mean_total"]["ci_high"] - s["mean_total"]["ci_low"] for n, s in ((5, few), (60, many))}
    assert width[60] < 0.5 * width[5]


def test_mean_ci_matches_the_t_interval():
    v = np.array([1.0, 2.0, 4.0, 7.0])
    ci = mean_ci(v)
    half = 3.182446305284263 * v.std(ddof=1) / 2.0  # t_{0.975, 3}
    assert ci["mean"] == 3.5
    assert ci["ci_low"] == pytest.approx(3.5 - half) and ci["ci_high"] == pytest.approx(3.5 + half)
    one = mean_ci(np.array([2.0]))
    assert one["mean"] == 2.0 and math.isnan(one["ci_low"]) and math.isnan(one["ci_high"])


@pytest.mark.parametrize("kwargs, word", [
    ({"path": "warp"}, "path"), ({"seeds": 0}, "seeds"), ({"seeds": -3}, "seeds"),
    ({"seeds": []}, "seeds"), ({"batch_size": 0}, "batch_size"), ({"batch_size": 2.5}, "batch_size"),
    ({"w": 1.5}, "w"), ({"scenario": "scenario9"}, "scenario9"), ({"algorithm": "nope"}, "nope")])
def test_bad_arguments_raise_value_error(kwargs, word):
    args = {"algorithm": "baseline_ee", "scenario": "scenario1", "w": 0.5, "seeds": 2, "world": SHORT,
            **kwargs}
    with pytest.raises(ValueError, match=word):
        run_episodes(args.pop("algorithm"), args.pop("scenario"), args.pop("w"), **args)
