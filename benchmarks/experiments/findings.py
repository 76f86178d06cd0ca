"""What the claim checks share: the algorithm names, the Finding record, and small helpers.

Imported by :mod:`benchmarks.experiments.claims` and
:mod:`benchmarks.experiments.claims_table1` (neither imports the other).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import pandas as pd

from benchmarks.experiments.tables import label, summarize

# the paper's algorithms by name (agents.rule_based.IRW etc. are their integer codes)
IRW_NAME, BASE_NAME = "individual_random_walk", "baseline_ee"
AFF_NAME, BI_NAME = "affinity_ee", "biobjective_ee"
EE = (BASE_NAME, AFF_NAME)
PAPER4 = (IRW_NAME, BASE_NAME, AFF_NAME, BI_NAME)
WORDING = ("SPEC section 8: where the paper describes emergent behaviour in words this model need "
           "not agree; the algorithms follow SPEC section 4's readings of the pseudo-code")
RECON = "Scenarios 3.x are reconstructions (SPEC section 3): the paper's Table 3 is missing"


@dataclass
class Finding:
    """One checked claim: what the paper says, what we measured, the verdict, a reason."""

    experiment: str
    topic: str
    paper: str
    ours: str
    agrees: bool | None
    reason: str = ""

    def markdown(self) -> str:
        """One list item."""
        verdict = {True: "agrees", False: "**differs**", None: "not checked"}[self.agrees]
        text = f"**{self.experiment} — {self.topic}** ({verdict}). Paper: {self.paper} Ours: {self.ours}"
        if self.agrees is False and self.reason:
            text += f" Likely reason: {self.reason}."
        return text


def means_by(df: pd.DataFrame, metric: str, by: list[str]) -> pd.DataFrame:
    """Mean and CI of ``metric`` per group ``by`` (:func:`tables.summarize`)."""
    return summarize(df, [metric], by)


def alg_text(d: dict[str, float], digits: int = 2) -> str:
    """``label value, ...`` of a per-algorithm dict, ``digits`` decimals."""
    return ", ".join(f"{label(a)} {v:.{digits}f}" for a, v in d.items())


def quick_note(res: Any) -> str:
    """A remark appended to the findings of a quick variant, else empty."""
    return " (quick variant: few seeds, short runs)" if res.definition.variant == "quick" else ""
