"""THE table of figure kinds an experiment definition may ask for (``[figures]`` in its TOML).

Light (no matplotlib): :mod:`~benchmarks.experiments.definitions` validates kinds with it,
:mod:`~benchmarks.experiments.figures` draws them with the function each entry names. A new
kind is one entry here and one drawing function there.
"""

from __future__ import annotations

from dataclasses import dataclass

# the axes results are grouped by: a figure shows the axes its kind lists in ``inside`` and one
# figure is drawn per combination of the other axes that vary in the results
GROUP_AXES = ("scenario", "w", "sigma_exp_setting", "comm_range_m", "noise_std_setting", "message_model",
              "n_robots")


@dataclass(frozen=True)
class FigureKind:
    """One figure kind: ``drawer`` is the function of :mod:`benchmarks.experiments.figures`
    that draws it from the rows of one group, plus, by ``data``, nothing (``"rows"``), the
    scenario's Pareto front (``"front"``) or the stored genome trajectories (``"genomes"``);
    ``inside`` the grouping axes one figure shows; ``paper`` and ``what`` describe it."""

    drawer: str
    inside: tuple[str, ...]
    paper: str
    what: str
    data: str = "rows"


FIGURE_KINDS: dict[str, FigureKind] = {
    "table1": FigureKind("table1_figure_and_files", GROUP_AXES, "Table 1",
                         "peak G, peak L, mean total vs sigma_exp: ours (CI) and the paper's; "
                         "also writes table1.csv and table1.md"),
    "peak_scatter": FigureKind("fig_peak_scatter", ("w",), "Fig. 2, 6",
                               "peak L vs peak G of every run, a panel per algorithm, colour = w",
                               data="front"),
    "peak_means": FigureKind("fig_peak_means", ("w",), "Fig. 3, 7, 10",
                             "mean peak L vs mean peak G per w, CI bars both ways", data="front"),
    "convergence_time": FigureKind("fig_convergence_time", ("w", "scenario"), "Fig. 4a",
                                   "convergence time (s) vs w, a panel per scenario"),
    "mean_total": FigureKind("fig_mean_total", ("w", "scenario"), "Fig. 4b, 12, 13",
                             "mean total fitness per second vs w, a panel per scenario"),
    "genomes": FigureKind("fig_genomes", (), "Fig. 8",
                          "x_n(t) of every robot in one run, a panel per algorithm", data="genomes"),
    "scaling": FigureKind("fig_scaling", ("n_robots",), "beyond the paper",
                          "per robot vs N (log): optimality gap, convergence time, final genome "
                          "std, share of runs split in two groups; a line per algorithm"),
    "xbar": FigureKind("fig_xbar", (), "Fig. 9",
                       "xbar(t) of that run, and the mean over seeds with a 95% band", data="genomes"),
}
DATA_KINDS = ("rows", "front", "genomes")
