"""Regenerate ``tests/golden/golden.json`` from the current code.

    PYTHONPATH=. python tests/golden/record.py

The golden digests are regression pins recorded from the code as it stood, NOT expected
values derived from the model: ``tests/swarm_ta_env/test_golden.py`` checks that a refactor
keeps every run bit for bit. Rerun this script ONLY in a commit whose change is MEANT to
change results (and say so in that commit message); never to make a failing golden test pass.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from cases import CASES, digest  # noqa: E402

GOLDEN = HERE / "golden.json"


def main() -> None:
    """Run every case and write the digests, sorted by case name."""
    out = {}
    for name in sorted(CASES):
        out[name] = digest(CASES[name]())
        print(f"{name}: {out[name]['sha256'][:16]}")
    GOLDEN.write_text(json.dumps(out, indent=1, sort_keys=True) + "\n")


if __name__ == "__main__":
    main()
