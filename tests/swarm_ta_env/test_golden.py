"""Golden outputs: every pinned run (tests/golden/cases.py) still gives the same bits.

The digests in tests/golden/golden.json were recorded from the code before the named-state
refactor (tests/golden/record.py); they pin behaviour, they are not derived from the model.
A failure means a change altered some run's numbers: either a bug, or a change meant to
alter results, in which case rerun record.py in that commit and say so.
"""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest

GOLDEN_DIR = Path(__file__).resolve().parents[1] / "golden"
GOLDEN = json.loads((GOLDEN_DIR / "golden.json").read_text())
_spec = importlib.util.spec_from_file_location("golden_cases", GOLDEN_DIR / "cases.py")
cases = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(cases)

pytestmark = pytest.mark.usefixtures("one_numba_thread")


def test_every_case_is_pinned() -> None:
    assert sorted(GOLDEN) == sorted(cases.CASES)


@pytest.mark.parametrize("name", sorted(cases.CASES))
def test_golden(name: str) -> None:
    got = cases.digest(cases.CASES[name]())
    want = GOLDEN[name]
    assert got["sums"].keys() == want["sums"].keys()
    for key, value in want["sums"].items():  # readable first: which array moved, and by how much
        assert np.isclose(got["sums"][key], value, rtol=0, atol=0, equal_nan=True), \
            f"{name}: sum of {key} is {got['sums'][key]!r}, pinned {value!r}"
    assert got["sha256"] == want["sha256"], f"{name}: bytes differ from the pinned run"
