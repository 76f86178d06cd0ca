"""swarm_ta_env.files: the one atomic writer keeps the old file on an error and leaves no
temporary behind."""

from __future__ import annotations

import os
import stat
from pathlib import Path

import pytest

from swarm_ta_env.files import atomic_path, stale_temporaries, write_bytes_atomic


def test_the_new_file_appears_only_when_the_block_ends(tmp_path: Path) -> None:
    target = tmp_path / "table.csv"
    target.write_text("old")
    with atomic_path(target) as tmp:
        assert tmp.endswith(".csv") and Path(tmp).parent == tmp_path  # format by extension
        Path(tmp).write_text("new")
        assert target.read_text() == "old"
    assert target.read_text() == "new"
    assert stat.S_IMODE(os.stat(target).st_mode) == 0o644
    assert sorted(p.name for p in tmp_path.iterdir()) == ["table.csv"]


def test_an_error_keeps_the_old_file_and_removes_the_temporary(tmp_path: Path) -> None:
    target = tmp_path / "front.npz"
    write_bytes_atomic(target, b"old")
    with pytest.raises(KeyboardInterrupt), atomic_path(target) as tmp:
        Path(tmp).write_bytes(b"half")
        raise KeyboardInterrupt
    assert target.read_bytes() == b"old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["front.npz"]


def test_stale_temporaries_finds_what_a_killed_writer_left(tmp_path: Path) -> None:
    gen = atomic_path(tmp_path / "part-00001.parquet")
    tmp = Path(gen.__enter__())  # a process killed here never runs the clean-up
    (tmp_path / "part-00002.parquet").write_bytes(b"done")
    (tmp_path / ".hidden").write_bytes(b"")  # not one of ours
    assert stale_temporaries(tmp_path) == [tmp]
