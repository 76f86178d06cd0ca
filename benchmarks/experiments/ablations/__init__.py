"""Ablations: for each difference between our reproduction and the paper's section 5, an
experiment that tests its stated reason (``defs/abl_*.toml``, ``sigma_sweep_clip``), and the
verdict computed from its numbers: "confirmed", "refuted" (with the better explanation when
the ablation finds one) or "open".

Each ablation has a ``*_numbers`` function (results table -> the few numbers the verdict
needs) and a ``*_verdict`` function (numbers -> :class:`Verdict`), so the rules are tested on
hand-built numbers. The rules were written down before the runs, in each definition's header.
One module per ablation (:mod:`.messages`, :mod:`.mutation`, :mod:`.convergence`,
:mod:`.affinity`, :mod:`.initial`, :mod:`.noise`, :mod:`.churn`), the shared statistics in
:mod:`.stats` and the :class:`Verdict` record in :mod:`.verdict`; a new ablation is a module
here plus its line in :func:`all_verdicts`. "Significantly above" means the difference of two
means exceeds the root sum of squares of their 95% CI half-widths; proportions use Wilson 95%
intervals and Fisher's exact test.
"""

from __future__ import annotations

from typing import Any

from benchmarks.experiments.ablations.affinity import (
    READING_ARMS,
    SCALE_ARMS,
    affinity_verdict,
    split_numbers,
)
from benchmarks.experiments.ablations.churn import STEP_OF_ARM, churn_finding, churn_numbers, churn_verdict
from benchmarks.experiments.ablations.convergence import (
    CONVERGENCE_DEFS,
    convergence_numbers,
    convergence_verdict,
)
from benchmarks.experiments.ablations.initial import MOVED_ARMS, SMALL_W, initial_numbers, initial_verdict
from benchmarks.experiments.ablations.messages import messages_numbers, messages_verdict
from benchmarks.experiments.ablations.mutation import mutation_numbers, mutation_verdict
from benchmarks.experiments.ablations.noise import noise_numbers, noise_verdict, paper_ranking
from benchmarks.experiments.ablations.stats import (
    Z95,
    above,
    fisher_greater,
    frac_text,
    mean_half,
    pm,
    wilson,
)
from benchmarks.experiments.ablations.verdict import (
    ABLATION_IDS,
    AFF,
    BASE,
    BI,
    CONFIRMED,
    IRW,
    OPEN,
    REFUTED,
    Verdict,
)

__all__ = [
    "ABLATION_IDS", "AFF", "BASE", "BI", "CONFIRMED", "CONVERGENCE_DEFS", "IRW", "MOVED_ARMS", "OPEN",
    "READING_ARMS", "REFUTED", "SCALE_ARMS", "SMALL_W", "STEP_OF_ARM", "Z95", "Verdict", "above",
    "affinity_verdict", "all_verdicts", "churn_finding", "churn_numbers", "churn_verdict",
    "convergence_numbers", "convergence_verdict", "fisher_greater", "frac_text", "initial_numbers",
    "initial_verdict", "mean_half", "messages_numbers", "messages_verdict", "mutation_numbers",
    "mutation_verdict", "noise_numbers", "noise_verdict", "paper_ranking", "pm", "split_numbers", "wilson",
]


def all_verdicts(results: dict[str, Any]) -> list[Verdict]:
    """Every verdict whose experiments are present (keyed by experiment id; values have .df)."""
    out = []
    if "abl_messages" in results:
        out.append(messages_verdict(messages_numbers(results["abl_messages"].df)))
    if "sigma_sweep" in results and "sigma_sweep_clip" in results:
        out.append(mutation_verdict(mutation_numbers(results["sigma_sweep"].df,
                                                     results["sigma_sweep_clip"].df)))
    if "abl_convergence" in results:
        out.append(convergence_verdict(convergence_numbers(results["abl_convergence"].df)))
    if "abl_affinity" in results:
        out.append(affinity_verdict(split_numbers(results["abl_affinity"].df, "arm")))
    if "abl_initial" in results:
        out.append(initial_verdict(initial_numbers(results["abl_initial"].df)))
    if "abl_noise" in results:
        out.append(noise_verdict(noise_numbers(results["abl_noise"].df)))
    if "abl_biobjective" in results:
        out.append(churn_verdict(churn_numbers(results["abl_biobjective"].df)))
    return out
