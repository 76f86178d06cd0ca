"""The results folder of one experiment: incremental, atomic, resumable.

Layout of ``DIR``::

    definition.json        the definition (to_dict) and its hash; a folder made with another
                           definition is refused (ValueError naming both hashes)
    parts/part-AAAAA-BBBBB.parquet   rows of the cells of one finished task (cells AAAAA..BBBBB)
    genomes/cell-AAAAA.npz genome trajectories of a cell (definitions with record.genome_runs)
    manifest.json          progress (cells done, part files); informational, rebuilt on start
    results.parquet        every row, sorted by (cell_index, seed), written when the grid is done
    .lock                  held (flock) by the one process writing the folder

Every file is written under a temporary name and moved into place with ``os.replace``; a
cell's genome file is written before its part, and the parts are the record of what is done.
So killing the run at any moment loses at most the tasks in flight, and a restart runs exactly
the cells that have no part (no row is repeated or lost).
"""

from __future__ import annotations

import fcntl
import json
import os
import time
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from benchmarks.experiments.definitions import ExperimentDefinition, from_dict

SORT_KEYS = ["cell_index", "seed"]
DEFINITION_FILE = "definition.json"
RESULTS_FILE = "results.parquet"


def _atomic_write_bytes(path: Path, data: bytes) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    with open(tmp, "wb") as fh:
        fh.write(data)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def _atomic_write_parquet(path: Path, df: pd.DataFrame) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    pq.write_table(pa.Table.from_pandas(df, preserve_index=False), tmp)
    os.replace(tmp, path)


def canonical(df: pd.DataFrame) -> pd.DataFrame:
    """Rows sorted by (cell_index, seed), fresh index, columns in their stored order."""
    return df.sort_values(SORT_KEYS, kind="stable").reset_index(drop=True)


class ResultsStore:
    """One experiment's results folder (see the module docstring).

    Use as a context manager to hold the folder's lock while writing; read-only use (
    :func:`read_results`) needs no lock.
    """

    def __init__(self, path: str | Path, definition: ExperimentDefinition) -> None:
        self.path = Path(path)
        self.definition = definition
        self.hash = definition.hash()
        self._lock_fh: Any = None

    # ----- opening
    def __enter__(self) -> ResultsStore:
        self.open()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def open(self) -> None:
        """Create the folder, take its lock, and check or record the definition."""
        self.path.mkdir(parents=True, exist_ok=True)
        fh = open(self.path / ".lock", "a+")
        try:
            fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            fh.close()
            raise ValueError(f"{self.path} is being written by another running experiment "
                             "(its .lock is held); wait for it or use another --out folder") from None
        self._lock_fh = fh
        try:
            check_definition(self.path, self.definition)
        except ValueError:
            self.close()
            raise
        if not (self.path / DEFINITION_FILE).exists():
            record = {"hash": self.hash, "definition": self.definition.to_dict()}
            _atomic_write_bytes(self.path / DEFINITION_FILE, json.dumps(record, indent=1).encode())
        (self.path / "parts").mkdir(exist_ok=True)
        for stale in [*self.path.glob("parts/.*.tmp"), *self.path.glob("genomes/.*.tmp"),
                      *self.path.glob(".*.tmp")]:
            stale.unlink(missing_ok=True)

    def close(self) -> None:
        """Release the lock."""
        if self._lock_fh is not None:
            fcntl.flock(self._lock_fh.fileno(), fcntl.LOCK_UN)
            self._lock_fh.close()
            self._lock_fh = None

    # ----- progress
    def part_files(self) -> list[Path]:
        """Finished part files, sorted by name."""
        return sorted((self.path / "parts").glob("part-*.parquet"))

    def done_cells(self) -> set[int]:
        """Indices of the cells that have a part file."""
        done: set[int] = set()
        for part in self.part_files():
            done.update(int(i) for i in pq.read_table(part, columns=["cell_index"]).column(0).to_pylist())
        return done

    def write_part(self, rows: pd.DataFrame, genomes: dict[int, dict[str, np.ndarray]]) -> Path:
        """Store one finished task: its genome files first, then its rows (one part file)."""
        if self._lock_fh is None:
            raise RuntimeError("open the ResultsStore before writing")
        if genomes:
            (self.path / "genomes").mkdir(exist_ok=True)
        for index, arrays in sorted(genomes.items()):
            target = self.path / "genomes" / f"cell-{index:05d}.npz"
            tmp = target.with_name(f".{target.name}.{os.getpid()}.tmp")
            with open(tmp, "wb") as fh:
                np.savez_compressed(fh, **arrays)
            os.replace(tmp, target)
        cells = rows["cell_index"]
        part = self.path / "parts" / f"part-{int(cells.min()):05d}-{int(cells.max()):05d}.parquet"
        if part.exists():
            raise RuntimeError(f"{part} exists already: a cell would be stored twice")
        _atomic_write_parquet(part, canonical(rows))
        return part

    def write_manifest(self, n_done: int, elapsed_s: float, complete: bool,
                       compute_s: float = 0.0) -> None:
        """Record progress for humans (the parts remain the record of what is done);
        ``compute_s`` is the time the tasks of this session took where they ran (s)."""
        manifest = {"experiment": self.definition.id, "variant": self.definition.variant,
                    "definition_hash": self.hash, "n_cells": len(self.definition.cells()),
                    "cells_done": n_done, "seeds_per_cell": self.definition.seeds,
                    "parts": [p.name for p in self.part_files()], "complete": complete,
                    "last_session_s": round(elapsed_s, 3), "last_session_task_s": round(compute_s, 3),
                    "updated": time.strftime("%Y-%m-%dT%H:%M:%S")}
        _atomic_write_bytes(self.path / "manifest.json", json.dumps(manifest, indent=1).encode())

    def finalize(self) -> pd.DataFrame:
        """Write results.parquet (all rows, canonical order) and return the table."""
        table = load_parts(self.path)
        n_cells = len(self.definition.cells())
        if table["cell_index"].nunique() != n_cells or len(table) != n_cells * self.definition.seeds:
            raise RuntimeError(f"{self.path}: {table['cell_index'].nunique()} of {n_cells} cells stored")
        _atomic_write_parquet(self.path / RESULTS_FILE, table)
        return table


def check_definition(path: Path, definition: ExperimentDefinition) -> None:
    """Raise ValueError if ``path`` holds results of a different definition."""
    f = Path(path) / DEFINITION_FILE
    if not f.exists():
        return
    stored = json.loads(f.read_text())
    new_hash = definition.hash()
    if stored.get("hash") != new_hash:
        old = stored.get("definition", {})
        raise ValueError(
            f"results folder {path} was made with definition {stored.get('hash')} "
            f"({old.get('id', '?')}, {old.get('variant', '?')}, {old.get('seeds', '?')} seeds, "
            f"{old.get('duration_s', '?')} s) but this run's definition is {new_hash} "
            f"({definition.id}, {definition.variant}, {definition.seeds} seeds, "
            f"{definition.duration_s:g} s); results are never mixed: use another --out folder "
            "or delete that one")


def load_parts(path: str | Path) -> pd.DataFrame:
    """Every stored row of a results folder, canonical order (empty frame if none)."""
    parts = sorted((Path(path) / "parts").glob("part-*.parquet"))
    if not parts:
        return pd.DataFrame(columns=SORT_KEYS)
    return canonical(pd.concat([pq.read_table(p).to_pandas() for p in parts], ignore_index=True))


def read_definition(path: str | Path) -> ExperimentDefinition:
    """The definition recorded in a results folder."""
    f = Path(path) / DEFINITION_FILE
    if not f.exists():
        raise ValueError(f"{path} is not a results folder (no {DEFINITION_FILE})")
    return from_dict(json.loads(f.read_text())["definition"])


def read_results(path: str | Path) -> tuple[ExperimentDefinition, pd.DataFrame]:
    """(definition, rows) of a results folder: results.parquet when complete, else the parts."""
    path = Path(path)
    definition = read_definition(path)
    final = path / RESULTS_FILE
    table = pq.read_table(final).to_pandas() if final.exists() else load_parts(path)
    return definition, table


def read_genomes(path: str | Path) -> dict[int, dict[str, np.ndarray]]:
    """Stored genome trajectories by cell index: ``genomes`` float32[runs, T, N],
    ``genome_seeds``, ``times_s`` float64[T], ``xbar`` float32[seeds, T], ``seeds``."""
    out: dict[int, dict[str, np.ndarray]] = {}
    for f in sorted((Path(path) / "genomes").glob("cell-*.npz")):
        with np.load(f) as z:
            out[int(f.stem.split("-")[1])] = {k: z[k] for k in z.files}
    return out
