"""Scores of stored benchmark runs, normalised by the exact optimum, and the leaderboard tables.

For a run of task (scenario, w): ``peak_score = peak_total / F*(w)`` and
``mean_score = mean_total / F*(w)``, where peak_total = F(t*) is the best total fitness of the
episode, mean_total its time average, and F*(w) = max over the Pareto front of
(1 - w) L + w G (:func:`swarm_ta_env.pareto.best_total`, exact front of the noise-free
scenario: measurement noise changes what the robots see, never the fitness that is scored).
All three are dimensionless and summed over robots, so a score is a fraction of the best any
swarm could do; 1 is optimal. The exact front is a grid lower bound within about 0.05 / F* of
the true optimum, so a score may exceed 1 by at most ~0.003.

Per task, each score's mean and 95% Student-t interval are over the seeds
(:func:`agents.loop.mean_ci`). *Overall* is the mean of the per-task scores (every task
weighs the same), with its interval over the seeds of the per-seed mean across tasks: seed s
gives one number, the average of its scores on every task, and those numbers are independent
across seeds. The leaderboard ranks by overall mean_score (the time-averaged quality of the
allocation; peak_score rewards a single lucky tick).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from functools import lru_cache

import pandas as pd

from agents.loop import mean_ci
from benchmarks.experiments.definitions import ExperimentDefinition
from benchmarks.leaderboard.suite import Suite

METRICS = ("peak_score", "mean_score")
SOURCE_METRIC = {"peak_score": "peak_total", "mean_score": "mean_total"}
RANK_METRIC = "mean_score"
OVERALL = "overall"
CSV_COLUMNS = ["algorithm", "task", "metric", "mean", "ci_low", "ci_high"]


@lru_cache(maxsize=1024)
def optimum(scenario: str, w: float, n_robots: int) -> float:
    """F*(w) of a scenario (``_noisy`` twins share the noise-free front), dimensionless."""
    from swarm_ta_env.pareto import best_total

    best = float(best_total(scenario, w, n_robots=n_robots))
    if not best > 0:
        raise ValueError(f"F*(w) of {scenario} at w = {w:g} is {best:g}; scores need F* > 0")
    return best


def score_runs(suite: Suite, definition: ExperimentDefinition, rows: pd.DataFrame) -> pd.DataFrame:
    """One row per stored run: algorithm, task, seed, f_star, peak_total, mean_total and the
    two scores."""
    cells = {c.index: c for c in definition.cells()}
    out = []
    for index, group in rows.groupby("cell_index", sort=True):
        cell = cells[int(index)]
        task = suite.task_of(cell.scenario, cell.comm_range_m, cell.w)
        f_star = optimum(cell.scenario, cell.w, definition.world_config(cell).n_robots)
        d = pd.DataFrame({"algorithm": cell.algorithm, "task": task.task_id,
                          "seed": group["seed"].to_numpy(), "f_star": f_star,
                          "peak_total": group["peak_total"].to_numpy(),
                          "mean_total": group["mean_total"].to_numpy()})
        for metric, source in SOURCE_METRIC.items():
            d[metric] = d[source] / f_star
        out.append(d)
    return pd.concat(out, ignore_index=True)


def leaderboard(scores: pd.DataFrame, algorithms: Sequence[str], suite: Suite) -> pd.DataFrame:
    """The long table (CSV_COLUMNS): per algorithm, the overall scores then those of every
    task, each metric's mean and 95% CI over seeds. Raises ValueError if a run is missing."""
    task_ids = [t.task_id for t in suite.tasks()]
    records = []
    for alg in algorithms:
        d = scores[scores["algorithm"] == alg]
        tables = {m: d.pivot(index="seed", columns="task", values=m) for m in METRICS}
        for table in tables.values():
            missing = [t for t in task_ids if t not in table.columns]
            if missing or table[task_ids].isna().to_numpy().any():
                raise ValueError(f"{alg}: runs missing for tasks {missing or 'some seeds'}")
        for task in (OVERALL, *task_ids):
            for m, table in tables.items():
                values = table[task_ids].mean(axis=1) if task == OVERALL else table[task]
                records.append({"algorithm": alg, "task": task, "metric": m,
                                **mean_ci(values.to_numpy())})
    return pd.DataFrame.from_records(records, columns=CSV_COLUMNS)


def ranked(board: pd.DataFrame) -> list[str]:
    """Algorithms by overall RANK_METRIC, best first (ties keep the table's order)."""
    overall = board[(board["task"] == OVERALL) & (board["metric"] == RANK_METRIC)]
    order = overall.sort_values("mean", ascending=False, kind="stable")
    return list(order["algorithm"])


def _cell(board: pd.DataFrame, alg: str, task: str, metric: str) -> pd.Series:
    r = board[(board["algorithm"] == alg) & (board["task"] == task) & (board["metric"] == metric)]
    return r.iloc[0]


def _ci(r: pd.Series) -> str:
    if not math.isfinite(r["ci_low"]):
        return f"{r['mean']:.3f}"
    return f"{r['mean']:.3f} [{r['ci_low']:.3f}, {r['ci_high']:.3f}]"


def overall_table(board: pd.DataFrame, references: Sequence[str] = ()) -> str:
    """Markdown: rank, algorithm, overall mean_score and peak_score with 95% CIs."""
    lines = ["| rank | algorithm | mean_score (95% CI) | peak_score (95% CI) |",
             "|---:|---|---|---|"]
    for k, alg in enumerate(ranked(board), 1):
        label = f"{alg} (reference)" if alg in references else alg
        lines.append(f"| {k} | `{label}` | {_ci(_cell(board, alg, OVERALL, 'mean_score'))} | "
                     f"{_ci(_cell(board, alg, OVERALL, 'peak_score'))} |")
    return "\n".join(lines)


def task_table(board: pd.DataFrame, metric: str, suite: Suite) -> str:
    """Markdown: one row per algorithm (ranked), the overall ``metric`` then one column per task
    (means; the CIs are in leaderboard.csv)."""
    tasks = [t.task_id for t in suite.tasks()]
    head = ["algorithm", OVERALL, *tasks]
    lines = ["| " + " | ".join(head) + " |", "|---|" + "---:|" * (len(head) - 1)]
    for alg in ranked(board):
        vals = [f"{_cell(board, alg, t, metric)['mean']:.3f}" for t in (OVERALL, *tasks)]
        lines.append(f"| `{alg}` | " + " | ".join(vals) + " |")
    return "\n".join(lines)


def markdown(board: pd.DataFrame, suite: Suite, variant: str, seeds: int, duration_s: float,
             references: Sequence[str] = (), figure: str | None = None) -> str:
    """The whole leaderboard.md."""
    parts = [f"# Leaderboard: {suite.name} (version {suite.version}, {variant})", "",
             f"{suite.title}. {len(suite.tasks())} tasks, every policy on the same seeds "
             f"0..{seeds - 1} ({seeds} per task), {duration_s:g} s episodes."
             + (" The quick variant: shorter episodes than the full suite, so its scores are "
                "lower and not comparable with a full run." if variant == "quick" else ""),
             "",
             "Scores are fractions of the exact optimum F*(w): peak_score = F(t*) / F*(w), "
             "mean_score = mean total fitness / F*(w) (1 = optimal). Overall = mean over tasks; "
             "its 95% CI is over seeds of the per-seed mean across tasks. Ranked by overall "
             "mean_score.", "", "## Overall", "", overall_table(board, references), ""]
    if figure:
        parts += [f"![scores per task]({figure})", ""]
    for metric in (RANK_METRIC, *(m for m in METRICS if m != RANK_METRIC)):
        parts += [f"## {metric} per task", "", task_table(board, metric, suite), ""]
    return "\n".join(parts)
