"""Summaries of a results table: means with 95% confidence intervals, Table 1 beside the
paper's, optimality gaps by w range, and a small markdown formatter.

All fitness values are the SPEC section 5 metrics (dimensionless, summed over the N robots);
times are in seconds.
"""

from __future__ import annotations

import io
import itertools
from collections.abc import Sequence
from importlib import resources

import numpy as np
import pandas as pd
from scipy import stats

TABLE1_METRICS = ("peak_global", "peak_local", "mean_total")
ALGORITHM_LABELS = {"individual_random_walk": "Individual random walk", "baseline_ee": "Baseline EE",
                    "affinity_ee": "EE with affinity bias", "biobjective_ee": "Bi-objective EE"}
GAP_BINS = (0.0, 0.3, 0.7, 1.0)


def label(algorithm: str) -> str:
    """Display name of an algorithm (its registry name when not a paper algorithm)."""
    return ALGORITHM_LABELS.get(algorithm, algorithm)


def algorithm_order(names: Sequence[str]) -> list[str]:
    """The paper's four algorithms first (paper order), then the others sorted."""
    present = set(names)
    return [a for a in ALGORITHM_LABELS if a in present] + sorted(present - set(ALGORITHM_LABELS))


def summarize(df: pd.DataFrame, metrics: Sequence[str], by: Sequence[str],
              level: float = 0.95) -> pd.DataFrame:
    """Per group of ``by``: n, and for each metric ``<m>_mean``, ``<m>_lo``, ``<m>_hi`` (a
    two-sided Student-t interval of the mean; NaN bounds for a single run)."""
    g = df.groupby(list(by), sort=True, dropna=False)
    out = g.size().rename("n").to_frame()
    n = out["n"].to_numpy(dtype=np.float64)
    tq = np.where(n > 1, stats.t.ppf(0.5 + level / 2, np.maximum(n - 1, 1)), np.nan)
    for m in metrics:
        if m not in df.columns:
            continue
        mean = g[m].mean().to_numpy()
        half = tq * g[m].std(ddof=1).to_numpy() / np.sqrt(n)
        out[f"{m}_mean"], out[f"{m}_lo"], out[f"{m}_hi"] = mean, mean - half, mean + half
    return out.reset_index()


def paper_table1() -> pd.DataFrame:
    """The paper's Table 1 (algorithm, sigma_exp, peak_global, peak_local, mean_total)."""
    text = resources.files("swarm_ta_env").joinpath("data/paper_table1.csv").read_text()
    return pd.read_csv(io.StringIO(text))


def table1(df: pd.DataFrame) -> pd.DataFrame:
    """Ours beside the paper's Table 1: per algorithm, sigma_exp and message model, for each
    metric ``<m>`` the columns ``<m>`` (our mean), ``<m>_ci`` (95% half-width), ``<m>_paper``
    and ``<m>_diff`` (ours - paper)."""
    s = summarize(df, TABLE1_METRICS, ["message_model", "algorithm", "sigma_exp"])
    paper = paper_table1()
    paper["key"] = paper["sigma_exp"].round(6)
    s["key"] = s["sigma_exp"].round(6)
    merged = s.merge(paper.drop(columns="sigma_exp"), on=["algorithm", "key"], how="left",
                     suffixes=("", "_paper"))
    out = merged[["message_model", "algorithm", "sigma_exp", "n"]].copy()
    for m in TABLE1_METRICS:
        out[m] = merged[f"{m}_mean"]
        out[f"{m}_ci"] = merged[f"{m}_hi"] - merged[f"{m}_mean"]
        out[f"{m}_paper"] = merged[m]
        out[f"{m}_diff"] = merged[f"{m}_mean"] - merged[m]
    order = {a: i for i, a in enumerate(algorithm_order(out["algorithm"].unique()))}
    out["_o"] = out["algorithm"].map(order)
    return out.sort_values(["message_model", "_o", "sigma_exp"]).drop(columns="_o").reset_index(drop=True)


def table1_markdown(t1: pd.DataFrame, message_model: str) -> str:
    """One message model's Table 1 as markdown: rows = algorithm x metric, columns = sigma,
    cells "ours +- ci (paper; diff)"."""
    sub = t1[t1["message_model"] == message_model]
    sigmas = sorted(sub["sigma_exp"].unique())
    header = ["algorithm", "metric", *[f"sigma {s:g}" for s in sigmas]]
    rows = []
    for alg in algorithm_order(sub["algorithm"].unique()):
        a = sub[sub["algorithm"] == alg].set_index("sigma_exp")
        for m in TABLE1_METRICS:
            cells = []
            for s in sigmas:
                if s not in a.index:
                    cells.append("")
                    continue
                r = a.loc[s]
                cell = f"{r[m]:.2f} ± {r[m + '_ci']:.2f}"
                if np.isfinite(r[m + "_paper"]):
                    cell += f" ({r[m + '_paper']:.2f}; {r[m + '_diff']:+.2f})"
                cells.append(cell)
            rows.append([label(alg), m.replace("_", " "), *cells])
    return markdown(header, rows)


def w_bin_labels(bins: Sequence[float] = GAP_BINS) -> list[str]:
    """"[0, 0.3)", ..., the last bin closed: "[0.7, 1]"."""
    labels = [f"[{lo:g}, {hi:g})" for lo, hi in itertools.pairwise(bins)]
    labels[-1] = labels[-1][:-1] + "]"
    return labels


def gap_by_w_bin(df: pd.DataFrame, bins: Sequence[float] = GAP_BINS) -> pd.DataFrame:
    """Mean optimality gap F*(w) - F(t*) with 95% CI per scenario, algorithm and w bin
    (bins [b0, b1), ..., [b_{k-1}, b_k], the last one closed); empty if no gap column."""
    if "optimality_gap" not in df.columns:
        return pd.DataFrame()
    d = df.copy()
    edges = np.asarray(bins, dtype=np.float64)
    idx = np.clip(np.searchsorted(edges, d["w"].to_numpy(), side="right") - 1, 0, len(edges) - 2)
    d["w_bin"] = np.asarray(w_bin_labels(bins))[idx]
    return summarize(d, ["optimality_gap"], ["scenario", "comm_range_m", "algorithm", "w_bin"])


def markdown(header: Sequence[str], rows: Sequence[Sequence[object]]) -> str:
    """A GitHub markdown table."""
    def fmt(v: object) -> str:
        return f"{v:.3f}" if isinstance(v, float) else str(v)
    lines = ["| " + " | ".join(map(str, header)) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(fmt(v) for v in r) + " |" for r in rows]
    return "\n".join(lines)
