"""What an ablation concludes: the :class:`Verdict` record, its three outcomes and the algorithm names."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

IRW, BASE, AFF, BI = "individual_random_walk", "baseline_ee", "affinity_ee", "biobjective_ee"
ABLATION_IDS = ("abl_messages", "sigma_sweep_clip", "abl_convergence", "abl_affinity",
                "abl_split_reference", "abl_initial", "abl_noise", "abl_biobjective",
                "spec8_reference")
CONFIRMED, REFUTED, OPEN = "confirmed", "refuted", "still open"


@dataclass
class Verdict:
    """What one ablation showed about one difference's stated reason."""

    key: str  # the difference: messages, mutation, convergence, affinity, initial, noise, churn
    experiment: str
    reason: str  # the stated reason that was tested
    verdict: str  # CONFIRMED / REFUTED / OPEN
    evidence: str  # the key numbers
    better: str = ""  # a better explanation, when the ablation found one
    header: list[str] = field(default_factory=list)  # its table in the Ablations section
    rows: list[list[Any]] = field(default_factory=list)

    def text(self) -> str:
        """One sentence for the report."""
        out = f"Ablation {self.experiment}: stated reason ({self.reason}) **{self.verdict}**. {self.evidence}"
        return out + (f" Better explanation: {self.better}" if self.better else "")
