"""Ablation 6, the measurement noise (``abl_noise``): numbers and verdict."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from benchmarks.experiments.ablations.stats import mean_half, pm
from benchmarks.experiments.ablations.verdict import AFF, BASE, BI, CONFIRMED, IRW, OPEN, REFUTED, Verdict
from benchmarks.experiments.tables import label


def noise_numbers(df: pd.DataFrame) -> dict[tuple[str, float], dict[str, tuple[float, float]]]:
    """(scenario, noise std > 0) -> algorithm -> drop (%) of the mean total (over w) from the
    noise-free cell, with a 95% half-width by error propagation."""
    df = df.assign(scenario=df["cell_id"].str.split("/").str[0])  # the grid's name, not "_noisy"
    s = {k: mean_half(g["mean_total"]) for k, g in df.groupby(["scenario", "noise_std", "algorithm", "w"])}
    out: dict[tuple[str, float], dict[str, tuple[float, float]]] = {}
    for scen in sorted(df["scenario"].unique()):
        for noise in sorted(v for v in df["noise_std"].unique() if v > 0):
            row = {}
            for a in df["algorithm"].unique():
                ws = sorted(df["w"].unique())
                clean = [s[(scen, 0.0, a, w)] for w in ws]
                noisy = [s[(scen, noise, a, w)] for w in ws]
                c, nz = np.mean([m for m, _ in clean]), np.mean([m for m, _ in noisy])
                hc = math.sqrt(sum(h * h for _, h in clean)) / len(ws)
                hn = math.sqrt(sum(h * h for _, h in noisy)) / len(ws)
                row[a] = (float(100 * (c - nz) / c), float(100 * math.hypot(hn, nz / c * hc) / c))
            out[(scen, float(noise))] = row
    return out


def paper_ranking(drops: dict[str, tuple[float, float]]) -> bool:
    """The paper's ranking: random walk loses most; bi-objective EE more than the two others."""
    d = {a: v[0] for a, v in drops.items()}
    return max(d, key=d.get) == IRW and d[BI] > max(d[BASE], d[AFF])


def noise_verdict(n: dict[tuple[str, float], dict[str, tuple[float, float]]], paper_noise: float = 0.1,
                  eid: str = "abl_noise") -> Verdict:
    """Confirmed if the paper's ranking holds at the paper's noise in some reconstructed
    scenario and fails in another; refuted if it fails in all (better: the noise level at
    which it holds in every scenario, if any)."""
    scen = sorted({s for s, _ in n})
    levels = sorted({v for _, v in n})
    at = {s: paper_ranking(n[(s, paper_noise)]) for s in scen if (s, paper_noise) in n}
    ev = (f"drop of the mean total at noise {paper_noise:g} (%): "
          + "; ".join(f"{s}: " + ", ".join(f"{label(a)} {pm(v, 1)}" for a, v in n[(s, paper_noise)].items())
                      for s in at)
          + ". Paper's ranking (random walk loses most, bi-objective EE more than the other two) at "
            "noise " + ", ".join(f"{v:g}: {sum(paper_ranking(n[(s, v)]) for s in scen)}/{len(scen)} scenarios"
                                  for v in levels) + ".")
    reason = "Scenarios 3.x are reconstructions"
    if any(at.values()) and not all(at.values()):
        return Verdict("noise", eid, reason, CONFIRMED, ev)
    if at and all(at.values()):
        return Verdict("noise", eid, reason, OPEN,
                       ev + " The paper's ranking holds in every reconstruction here.")
    everywhere = [v for v in levels if all(paper_ranking(n[(s, v)]) for s in scen)]
    if everywhere:
        return Verdict("noise", eid, reason, REFUTED, ev,
                       f"the noise scale: the paper's ranking holds in every scenario at noise "
                       f"{', '.join(f'{v:g}' for v in everywhere)}")
    worst = {s: max(n[(s, paper_noise)], key=lambda a, s=s: n[(s, paper_noise)][a][0]) for s in at}
    return Verdict("noise", eid, reason, REFUTED, ev,
                   "the ranking is the same kind of failure in all three reconstructions (largest drop: "
                   + ", ".join(f"{s} {label(a)}" for s, a in worst.items())
                   + "), so it belongs to the algorithms as SPEC section 4 reads them, not to one landscape")
