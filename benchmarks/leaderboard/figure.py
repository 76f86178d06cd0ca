"""The leaderboard figure: heat maps of mean_score and peak_score, policies by tasks.

Rows are the policies (ranked by overall mean_score, best on top); columns are "overall" and
then the tasks, grouped by environment (one column per w inside a group). Each cell shows the
mean score over seeds; one colour scale (fraction of F*(w)) serves both panels.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from benchmarks.leaderboard.scoring import METRICS, OVERALL, RANK_METRIC, ranked
from benchmarks.leaderboard.suite import Suite

FIGURE_DPI = 150


def score_matrix(board: pd.DataFrame, metric: str, algorithms: list[str],
                 columns: list[str]) -> np.ndarray:
    """float64[len(algorithms), len(columns)] of mean scores."""
    d = board[board["metric"] == metric].pivot(index="algorithm", columns="task", values="mean")
    return d.loc[algorithms, columns].to_numpy(dtype=np.float64)


def draw_leaderboard(board: pd.DataFrame, suite: Suite, paths: Path | Sequence[Path],
                     title: str = "") -> list[Path]:
    """Draw the figure once and write it to each path (format from the extension: .png, .pdf,
    .svg)."""
    paths = [paths] if isinstance(paths, Path) else list(paths)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    algorithms = ranked(board)
    tasks = suite.tasks()
    columns = [OVERALL, *(t.task_id for t in tasks)]
    metrics = (RANK_METRIC, *(m for m in METRICS if m != RANK_METRIC))
    mats = {m: score_matrix(board, m, algorithms, columns) for m in metrics}
    lo = float(np.floor(min(np.nanmin(v) for v in mats.values()) * 20) / 20)
    hi = max(1.0, float(np.ceil(max(np.nanmax(v) for v in mats.values()) * 20) / 20))
    n_rows, n_cols = len(algorithms), len(columns)
    fig_w = min(24.0, 3.0 + 0.36 * n_cols)
    fig_h = 1.6 + 2 * (0.9 + 0.32 * n_rows)
    fig, axes = plt.subplots(len(metrics), 1, figsize=(fig_w, fig_h), squeeze=False,
                             constrained_layout=True)
    image = None
    for ax, metric in zip(axes[:, 0], metrics, strict=True):
        m = mats[metric]
        image = ax.imshow(m, cmap="viridis", vmin=lo, vmax=hi, aspect="auto", interpolation="nearest")
        for i in range(n_rows):
            for j in range(n_cols):
                v = m[i, j]
                colour = "black" if (v - lo) / max(hi - lo, 1e-9) > 0.6 else "white"
                ax.text(j, i, f"{v:.2f}", ha="center", va="center", fontsize=6.5, color=colour)
        ax.set_yticks(range(n_rows), algorithms, fontsize=8)
        ax.set_xticks(range(n_cols), [OVERALL, *(f"{t.w:g}" for t in tasks)], fontsize=7)
        ax.tick_params(length=0)
        # environment groups: a separator, and the environment's name on a top axis
        centres, names, j = [], [], 1
        for env in suite.environments:
            k = sum(1 for t in tasks if t.environment is env)
            centres.append(j + (k - 1) / 2)
            names.append(env.id.replace("scenario", "S"))
            j += k
            ax.axvline(j - 0.5, color="white", lw=1.5)
        ax.axvline(0.5, color="white", lw=3)
        top = ax.secondary_xaxis("top")
        top.set_xticks(centres, names, fontsize=7)
        top.tick_params(length=0)
        ax.set_ylim(n_rows - 0.5, -0.5)
        ax.set_title(f"{metric} (fraction of F*(w)); bottom labels: w", fontsize=9, loc="left")
    assert image is not None
    fig.colorbar(image, ax=axes[:, 0].tolist(), shrink=0.8, label="score")
    if title:
        fig.suptitle(title, fontsize=10)
    for path in paths:
        fig.savefig(path, dpi=FIGURE_DPI, format=path.suffix.lstrip(".").lower() or None)
    plt.close(fig)
    return paths
