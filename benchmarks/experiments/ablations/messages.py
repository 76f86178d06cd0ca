"""Ablation 1, messages heard per loop (``abl_messages``): numbers and verdict."""

from __future__ import annotations

import pandas as pd

from benchmarks.experiments.ablations.stats import above, mean_half, pm
from benchmarks.experiments.ablations.verdict import CONFIRMED, OPEN, REFUTED, Verdict
from benchmarks.experiments.tables import TABLE1_METRICS


def messages_numbers(df: pd.DataFrame) -> dict[tuple[str, str], dict[str, tuple[float, float]]]:
    """(message model, arm) -> metric -> (mean, half) for peak G, peak L, mean total."""
    return {(mm, arm): {m: mean_half(g[m]) for m in TABLE1_METRICS}
            for (mm, arm), g in df.groupby(["message_model", "arm"])}


def messages_verdict(n: dict[tuple[str, str], dict[str, tuple[float, float]]],
                     eid: str = "abl_messages") -> Verdict:
    """Confirmed if peak G rises with the messages heard (cap 1 < inbox < sync and snapshot,
    each significantly); refuted if sync-inbox is not above inbox or cap 1 not below it."""
    g = {k: v["peak_global"] for k, v in n.items()}
    inbox, cap1 = g[("inbox", "default")], g[("inbox", "cap1")]
    sync, snap = g[("inbox", "sync")], g[("snapshot", "default")]
    ev = (f"Bi-objective EE peak G: inbox capped at 1 sender {pm(cap1)}, at 2 {pm(g[('inbox', 'cap2')])}, "
          f"default inbox {pm(inbox)}, sync control (hears every robot in range) {pm(sync)}, snapshot "
          f"{pm(snap)} (paper 15.70).")
    if above(inbox, cap1) and above(sync, inbox) and above(snap, inbox):
        return Verdict("messages", eid, "a loop hears about half of the robots in range", CONFIRMED,
                       ev + " Peak G rises with the number of messages heard.")
    better = ""
    if above(snap, inbox) and not above(sync, inbox):
        better = ("hearing every robot in range in sync does not help, snapshot does: what "
                  "matters is which messages a loop sees (their age), not how many")
    if not above(sync, inbox) or not above(inbox, cap1):
        return Verdict("messages", eid, "a loop hears about half of the robots in range", REFUTED, ev, better)
    return Verdict("messages", eid, "a loop hears about half of the robots in range", OPEN, ev)
