"""The results store heals (benchmarks/experiments/store.py): damaged parts are detected by
their recorded checksum (or, unrecorded, by reading them), named, moved aside and recomputed;
``swarm-ta experiment --verify DIR`` reports the same without changing anything."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest

from benchmarks.experiments.definitions import load_definition
from benchmarks.experiments.runner import run_experiment, run_in_memory
from benchmarks.experiments.store import (
    DAMAGED_DIR,
    MANIFEST_FILE,
    RESULTS_FILE,
    canonical,
    read_results,
    verify_folder,
)
from swarm_ta_cli.cli import main


def _truncate(path: Path) -> None:
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])


def _flip(path: Path) -> None:
    """Invert 4 bytes in the middle of the file (the size and the Parquet magic stay intact)."""
    data = bytearray(path.read_bytes())
    mid = len(data) // 2
    data[mid:mid + 4] = bytes(b ^ 0xFF for b in data[mid:mid + 4])
    path.write_bytes(bytes(data))


@pytest.fixture
def stored(write_definition, tmp_path):
    """A finished 8-cell experiment in 4 parts of 2 cells, and its uninterrupted table."""
    d = load_definition(write_definition())
    out = tmp_path / "out"
    run_experiment(d, out, workers=1, progress=False, cells_per_task=2)
    return d, out, run_in_memory(d)


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {str(f.relative_to(folder)): f.read_bytes() for f in sorted(folder.rglob("*"))
            if f.is_file() and f.name != ".lock"}


def test_truncated_and_flipped_parts_are_named_moved_and_recomputed(stored, capsys):
    d, out, full = stored
    parts = sorted((out / "parts").glob("part-*.parquet"))
    assert len(parts) == 4
    truncated, flipped = parts[0], parts[2]
    _truncate(truncated)
    _flip(flipped)

    before = _snapshot(out)
    assert main(["experiment", "--verify", str(out)]) == 1
    report = capsys.readouterr().out
    assert f"parts/{truncated.name}" in report and f"parts/{flipped.name}" in report
    assert f"parts/{parts[1].name}" not in report  # the healthy ones are not named
    assert _snapshot(out) == before  # --verify changed nothing

    summary = run_experiment(d, out, workers=1, progress=False, cells_per_task=2)
    err = capsys.readouterr().err
    for part in (truncated, flipped):
        assert f"damaged parts/{part.name}" in err
        assert (out / DAMAGED_DIR / part.name).exists()
    assert summary.cells_run == 4 and summary.cells_skipped == 4  # 2 parts x 2 cells redone
    _, table = read_results(out)
    pd.testing.assert_frame_equal(canonical(table), full)
    assert verify_folder(out) == []
    assert main(["experiment", "--verify", str(out)]) == 0


def test_an_unrecorded_part_is_read_and_adopted_or_rejected(stored, capsys):
    """A run killed between writing a part and the manifest leaves a part without a recorded
    checksum: read in full, a healthy one is kept (not recomputed), a truncated one is not."""
    d, out, full = stored
    manifest = json.loads((out / MANIFEST_FILE).read_text())
    parts = sorted((out / "parts").glob("part-*.parquet"))
    for p in parts[:2]:
        del manifest["checksums"][p.name]
    (out / MANIFEST_FILE).write_text(json.dumps(manifest))
    _truncate(parts[1])
    damaged = verify_folder(out)
    assert [x.file for x in damaged] == [f"parts/{parts[1].name}"]
    assert "unreadable" in damaged[0].reason
    summary = run_experiment(d, out, workers=1, progress=False, cells_per_task=2)
    assert summary.cells_run == 2 and summary.cells_skipped == 6
    assert json.loads((out / MANIFEST_FILE).read_text())["checksums"].keys() == {
        p.name for p in (out / "parts").glob("part-*.parquet")}
    _, table = read_results(out)
    pd.testing.assert_frame_equal(canonical(table), full)


def test_a_damaged_results_file_and_manifest_are_named_and_rewritten(stored, capsys):
    d, out, full = stored
    _flip(out / RESULTS_FILE)
    assert [x.file for x in verify_folder(out)] == [RESULTS_FILE]
    with pytest.raises(ValueError, match=f"damaged {RESULTS_FILE}"):
        read_results(out)  # a report never reads a damaged table
    summary = run_experiment(d, out, workers=1, progress=False)
    assert summary.cells_run == 0  # the parts are intact: nothing to recompute
    assert f"damaged {RESULTS_FILE}" in capsys.readouterr().err
    _, table = read_results(out)
    pd.testing.assert_frame_equal(canonical(table), full)
    assert verify_folder(out) == []

    (out / MANIFEST_FILE).write_text("{ truncated")
    assert [x.file for x in verify_folder(out)] == [MANIFEST_FILE]  # the parts still read fine
    assert run_experiment(d, out, workers=1, progress=False).cells_run == 0
    assert f"damaged {MANIFEST_FILE}" in capsys.readouterr().err
    assert verify_folder(out) == []  # rewritten, with every checksum


def test_verify_reads_a_reproduction_folder_and_refuses_other_input(stored, tmp_path, capsys):
    _, out, _ = stored
    assert main(["experiment", "--verify", str(tmp_path)]) == 0  # tmp_path/out is a subfolder
    assert f"{out}: 4 parts, ok" in capsys.readouterr().out
    empty = tmp_path / "empty"
    empty.mkdir()
    assert main(["experiment", "--verify", str(empty)]) == 2
    assert "holds no results folder" in capsys.readouterr().err
    assert main(["experiment", "--verify", str(out), "--out", str(out)]) == 2
    assert main(["experiment", "tiny"]) == 2
    assert "--out" in capsys.readouterr().err
