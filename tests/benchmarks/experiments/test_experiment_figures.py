"""Each figure draws from a small table, and what it draws is the table's values and means."""

from __future__ import annotations

from types import SimpleNamespace

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import pytest

from agents.loop import mean_ci
from benchmarks.experiments import figures as F
from benchmarks.experiments.tables import label, paper_table1

ALGS = ["individual_random_walk", "baseline_ee", "affinity_ee", "biobjective_ee"]


def _table(scenarios=("scenario1",), ws=(0.0, 0.5, 1.0), seeds=3, sigmas=(0.02,), models=("inbox",)):
    rng = np.random.default_rng(1)
    rows, cell = [], 0
    for scen in scenarios:
        for alg in ALGS:
            for w in ws:
                for s in sigmas:
                    for mm in models:
                        for seed in range(seeds):
                            rows.append({"scenario": scen, "algorithm": alg, "w": w, "sigma_exp": s,
                                         "message_model": mm, "seed": seed, "cell_index": cell,
                                         "n_robots": 20, "comm_range_m": 0.5, "sigma_exp_setting": str(s),
                                         "noise_std_setting": "scenario",
                                         **{k: rng.uniform(0, 20) for k in
                                            ("peak_local", "peak_global", "mean_total", "convergence_time")}})
                        cell += 1
    return pd.DataFrame(rows)


def _panel(fig, alg):
    return next(ax for ax in fig.axes if ax.get_title() == label(alg))


def _by_gid(items, gid):
    return [a for a in items if a.get_gid() == gid]


def _ci(values):
    c = mean_ci(np.asarray(values))
    return c["mean"], c["ci_low"], c["ci_high"]


def test_peak_scatter_plots_every_run_coloured_by_w(tmp_path):
    df = _table()
    front = SimpleNamespace(local=np.array([5.0, 10.0, 20.0]), global_=np.array([20.0, 15.0, 2.0]))
    fig = F.fig_peak_scatter(df, front, tmp_path / "s.png")
    assert (tmp_path / "s.png").stat().st_size > 0
    for alg in ALGS:
        ax, d = _panel(fig, alg), df[df["algorithm"] == alg]
        (runs,) = _by_gid(ax.collections, "runs")
        np.testing.assert_array_equal(runs.get_offsets(), d[["peak_local", "peak_global"]].to_numpy())
        np.testing.assert_array_equal(runs.get_array(), d["w"].to_numpy())
        (line,) = _by_gid(ax.lines, "front")
        np.testing.assert_array_equal(line.get_xdata(), front.local)
        np.testing.assert_array_equal(line.get_ydata(), front.global_)
    assert any(ax.get_label() == "<colorbar>" for ax in fig.axes)
    plt.close(fig)


def test_peak_means_are_cell_means_with_ci():
    df = _table()
    fig = F.fig_peak_means(df, None)
    for alg in ALGS:
        ax = _panel(fig, alg)
        (pts,) = _by_gid(ax.collections, "means")
        assert not _by_gid(ax.lines, "front")  # no front given, none drawn
        for k, w in enumerate(sorted(df["w"].unique())):
            d = df[(df["algorithm"] == alg) & (df["w"] == w)]
            lx, ly = _ci(d["peak_local"]), _ci(d["peak_global"])
            np.testing.assert_allclose(pts.get_offsets()[k], [lx[0], ly[0]])
            assert pts.get_array()[k] == w
        # the error bars span exactly the intervals: collect every bar segment end
        segs = np.concatenate([c.get_segments() for c in ax.collections if c.get_gid() != "means"
                               and hasattr(c, "get_segments")])
        d = df[(df["algorithm"] == alg) & (df["w"] == 0.5)]
        lx, ly = _ci(d["peak_local"]), _ci(d["peak_global"])
        ends = {tuple(np.round(s.ravel(), 9)) for s in segs}
        assert tuple(np.round([lx[1], ly[0], lx[2], ly[0]], 9)) in ends
        assert tuple(np.round([lx[0], ly[1], lx[0], ly[2]], 9)) in ends
    plt.close(fig)


@pytest.mark.parametrize(("func", "metric"), [(F.fig_mean_total, "mean_total"),
                                              (F.fig_convergence_time, "convergence_time")])
def test_metric_vs_w_lines_and_bands(func, metric):
    df = _table(scenarios=("scenario3_1", "scenario3_2"))
    fig = func(df)
    titles = [ax.get_title() for ax in fig.axes]
    assert titles == ["scenario3_1 (reconstruction)", "scenario3_2 (reconstruction)"]
    for ax, scen in zip(fig.axes, ("scenario3_1", "scenario3_2"), strict=True):
        for alg in ALGS:
            (line,) = _by_gid(ax.lines, f"mean|{alg}")
            (band,) = _by_gid(ax.collections, f"band|{alg}")
            ws = sorted(df["w"].unique())
            cis = [_ci(df[(df["scenario"] == scen) & (df["algorithm"] == alg) & (df["w"] == w)][metric])
                   for w in ws]
            np.testing.assert_array_equal(line.get_xdata(), ws)
            np.testing.assert_allclose(line.get_ydata(), [c[0] for c in cis])
            verts = band.get_paths()[0].vertices
            for w, (_, lo, hi) in zip(ws, cis, strict=True):
                ys = verts[np.isclose(verts[:, 0], w), 1]
                assert np.isclose(ys.min(), lo) and np.isclose(ys.max(), hi)
    plt.close(fig)


def test_table1_figure_plots_our_means_and_the_papers():
    df = _table(ws=(0.5,), sigmas=(0.01, 0.05), models=("inbox", "snapshot"))
    fig = F.fig_table1(df)
    paper = paper_table1()
    for ax, metric in zip(fig.axes, ("peak_global", "peak_local", "mean_total"), strict=True):
        for alg in ALGS:
            (ours,) = _by_gid(ax.lines, f"{alg}|snapshot")
            d = df[(df["algorithm"] == alg) & (df["message_model"] == "snapshot")]
            np.testing.assert_allclose(ours.get_ydata(), [_ci(d[d["sigma_exp"] == s][metric])[0]
                                                          for s in (0.01, 0.05)])
            (theirs,) = _by_gid(ax.lines, f"{alg}|paper")
            np.testing.assert_allclose(theirs.get_ydata(), paper[paper["algorithm"] == alg][metric])
    plt.close(fig)


def _genomes(n_cells=4, T=50, N=20, seeds=3):
    rng = np.random.default_rng(2)
    return {i: {"genomes": rng.uniform(0, 1, (1, T, N)).astype(np.float32), "genome_seeds": np.array([7]),
                "times_s": np.arange(T) * 0.01, "xbar": rng.uniform(0, 1, (seeds, T)).astype(np.float32),
                "seeds": np.arange(seeds)} for i in range(n_cells)}


def test_genome_figures_draw_the_stored_trajectories():
    df = _table(scenarios=("scenario2",), ws=(0.5,))
    gen = _genomes()
    alg_of = df.drop_duplicates("cell_index").set_index("cell_index")["algorithm"]
    fig = F.fig_genomes(df, gen)
    for i, g in gen.items():
        ax = _panel_prefix(fig, label(alg_of[i]))
        robots = _by_gid(ax.lines, "robots")
        assert len(robots) == 20
        np.testing.assert_array_equal(np.column_stack([ln.get_ydata() for ln in robots]), g["genomes"][0])
        (xbar,) = _by_gid(ax.lines, "xbar")
        np.testing.assert_allclose(xbar.get_ydata(), g["genomes"][0].mean(axis=1), rtol=1e-6)
    plt.close(fig)
    fig = F.fig_xbar(df, gen)
    ax = fig.axes[0]
    for i, g in gen.items():
        (run,) = _by_gid(ax.lines, f"run|{alg_of[i]}")
        np.testing.assert_allclose(run.get_ydata(), g["genomes"][0].mean(axis=1), rtol=1e-6)
        (band,) = _by_gid(ax.collections, f"band|{alg_of[i]}")
        lo, hi = zip(*[_ci(g["xbar"][:, t].astype(float))[1:] for t in (0, 10)], strict=True)
        verts = band.get_paths()[0].vertices
        for k, t in enumerate((0.0, 0.1)):
            ys = verts[np.isclose(verts[:, 0], t), 1]
            assert np.isclose(ys.min(), lo[k], atol=1e-6) and np.isclose(ys.max(), hi[k], atol=1e-6)
    plt.close(fig)


def _panel_prefix(fig, text):
    return next(ax for ax in fig.axes if ax.get_title().startswith(text + " ("))


def test_draw_figures_splits_by_the_axes_a_figure_does_not_show(tmp_path):
    df = _table(models=("inbox", "snapshot"))
    spec = SimpleNamespace(figures=(("figA", "peak_means"), ("figB", "mean_total")))
    paths = F.draw_figures(spec, df, tmp_path)
    assert sorted(p.name for p in paths) == [f"fig{k}_message_model-{mm}.png" for k in "AB"
                                             for mm in ("inbox", "snapshot")]
    assert all(p.stat().st_size > 1000 for p in paths)


def test_every_figure_kind_names_a_drawer_and_its_data():
    """FIGURE_KINDS is the one table: each entry's drawer exists in figures.py and takes the
    data its entry says; the grouping axes it shows are grouping axes."""
    import inspect

    from benchmarks.experiments import figures
    from benchmarks.experiments.figure_kinds import DATA_KINDS, FIGURE_KINDS, GROUP_AXES

    for kind, spec in FIGURE_KINDS.items():
        drawer = getattr(figures, spec.drawer)
        assert spec.data in DATA_KINDS, kind
        n_inputs = len([p for p in inspect.signature(drawer).parameters.values()
                        if p.name != "path"])
        assert n_inputs == (1 if spec.data == "rows" else 2), kind
        assert set(spec.inside) <= set(GROUP_AXES), kind
