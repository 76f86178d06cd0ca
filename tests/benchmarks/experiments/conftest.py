"""Tiny experiment definitions for the reproduction tests (2 seeds, short runs, 2 w values)."""

from __future__ import annotations

from pathlib import Path

import pytest

TINY = """
id = "tiny"
seeds = 2
duration_s = 2.0

[grid]
scenario = ["scenario2"]
algorithm = ["baseline_ee", "biobjective_ee"]
w = [0.2, 0.8]
message_model = ["inbox", "snapshot"]
"""


@pytest.fixture
def write_definition(tmp_path: Path):
    """Write TOML text to a file and return its path."""
    def write(text: str = TINY, name: str = "def.toml") -> Path:
        path = tmp_path / name
        path.write_text(text)
        return path
    return write
