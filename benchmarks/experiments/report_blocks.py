"""The pieces a report is made of, shared by the report and the modules that add sections to it
(ablations, rl_vs_ee), so that none of them imports the report itself."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any


@dataclass
class Block:
    """One piece of the report: kind "h1" / "h2" / "h3" / "p" / "list" / "table" / "img" /
    "md" (pre-rendered markdown table text)."""

    kind: str
    text: str = ""
    items: list[str] = field(default_factory=list)
    header: list[str] = field(default_factory=list)
    rows: list[list[Any]] = field(default_factory=list)
    path: Path | None = None
