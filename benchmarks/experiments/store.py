"""The results folder of one experiment: incremental, atomic, resumable.

Layout of ``DIR``::

    definition.json        the definition (to_dict) and its hash; a folder made with another
                           definition is refused (ValueError naming both hashes)
    parts/part-AAAAA-BBBBB.parquet   rows of the cells of one finished task (cells AAAAA..BBBBB)
    genomes/cell-AAAAA.npz genome trajectories of a cell (definitions with record.genome_runs)
    manifest.json          progress (cells done) and the SHA-256 of every part and of results.parquet
    results.parquet        every row, sorted by (cell_index, seed), written when the grid is done
    damaged/               parts (and a results.parquet) found damaged, moved aside, never read
    .lock                  held (flock) by the one process writing the folder

Every file is written under a temporary name and moved into place with ``os.replace``; a
cell's genome file is written before its part, and the parts are the record of what is done.
So killing the run at any moment loses at most the tasks in flight, and a restart runs exactly
the cells that have no part (no row is repeated or lost).

The store heals: on opening, every part is verified (:func:`check_part`) against the checksum
the manifest recorded for it; a part the manifest does not know yet (the run was killed between
writing the part and the manifest) is read in full and its cell indices checked instead, and
then adopted. A damaged part (truncated, flipped bytes, unreadable) is moved to ``damaged/`` and
named in :attr:`ResultsStore.damaged`; its cells then count as missing and are recomputed.
:func:`verify_folder` runs the same checks without changing anything (``swarm-ta experiment
--verify DIR``).
"""

from __future__ import annotations

import fcntl
import hashlib
import json
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from benchmarks.experiments.definitions import ExperimentDefinition, from_dict
from swarm_ta_env.files import atomic_path, stale_temporaries, write_bytes_atomic

SORT_KEYS = ["cell_index", "seed"]
DEFINITION_FILE = "definition.json"
RESULTS_FILE = "results.parquet"
MANIFEST_FILE = "manifest.json"
DAMAGED_DIR = "damaged"
_HASH_CHUNK = 1 << 20  # bytes read at a time when hashing a file


@dataclass(frozen=True)
class Damage:
    """One damaged file of a results folder: ``file`` relative to the folder, why, and where
    it was moved (None when only verified)."""

    file: str
    reason: str
    moved_to: str | None = None

    def describe(self) -> str:
        """One line for the user."""
        text = f"damaged {self.file}: {self.reason}"
        if self.moved_to is not None:
            text += f"; moved to {self.moved_to}, its cells will be recomputed"
        return text


def sha256_of(path: Path) -> str:
    """Hex SHA-256 of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        while chunk := fh.read(_HASH_CHUNK):
            h.update(chunk)
    return h.hexdigest()


def read_manifest(path: str | Path) -> tuple[dict[str, Any], str | None]:
    """(manifest, problem) of a results folder: ``({}, None)`` if there is none yet,
    ``({}, reason)`` if it cannot be read (then no part has a recorded checksum)."""
    f = Path(path) / MANIFEST_FILE
    if not f.exists():
        return {}, None
    try:
        manifest = json.loads(f.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        return {}, f"{MANIFEST_FILE} is unreadable ({exc}); every part is checked by reading it"
    if not isinstance(manifest, dict):
        return {}, f"{MANIFEST_FILE} is not a JSON object; every part is checked by reading it"
    return manifest, None


def _part_range(part: Path) -> tuple[int, int] | None:
    try:
        _, lo, hi = part.stem.split("-")
        return int(lo), int(hi)
    except ValueError:
        return None


def check_part(part: Path, recorded: str | None, seeds: int) -> str | None:
    """None if the part file is healthy, else why not. With a ``recorded`` SHA-256 the bytes
    must match it; without one the file must read in full as Parquet, hold ``cell_index`` and
    ``seed``, span exactly the cells its name says and hold ``seeds`` rows per cell."""
    if recorded is not None:
        digest = sha256_of(part)
        if digest == recorded:
            return None
        how = f"checksum {digest[:12]}... differs from the recorded {recorded[:12]}..."
        try:
            pq.read_table(part)
        except (pa.ArrowException, OSError) as exc:
            return f"unreadable ({str(exc).splitlines()[0]}); {how}"
        return f"altered bytes (it still reads as Parquet); {how}"
    span = _part_range(part)
    if span is None:
        return "its name is not part-FIRST-LAST.parquet"
    try:
        table = pq.read_table(part)
    except (pa.ArrowException, OSError) as exc:
        return f"unreadable ({str(exc).splitlines()[0]})"
    if not {"cell_index", "seed"} <= set(table.column_names):
        return "no cell_index / seed columns"
    counts = pd.Series(table.column("cell_index").to_numpy()).value_counts()
    if counts.empty or (int(counts.index.min()), int(counts.index.max())) != span:
        return f"its cells do not span {span[0]}..{span[1]} as its name says"
    if (counts != seeds).any():
        return f"a cell has other than {seeds} rows"
    return None


def _atomic_write_parquet(path: Path, df: pd.DataFrame) -> str:
    """Write ``df`` to ``path`` atomically; returns the file's SHA-256."""
    with atomic_path(path) as tmp:
        pq.write_table(pa.Table.from_pandas(df, preserve_index=False), tmp)
        digest = sha256_of(tmp)
    return digest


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
        self.checksums: dict[str, str] = {}  # part file name -> SHA-256, as in the manifest
        self.results_checksum: str | None = None
        self.damaged: list[Damage] = []  # what opening found damaged and moved aside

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
            write_bytes_atomic(self.path / DEFINITION_FILE, json.dumps(record, indent=1).encode())
        (self.path / "parts").mkdir(exist_ok=True)
        for folder in (self.path / "parts", self.path / "genomes", self.path):
            for stale in stale_temporaries(folder):
                stale.unlink(missing_ok=True)
        self.damaged = self._heal()

    def _heal(self) -> list[Damage]:
        """Verify every part (and results.parquet); move the damaged ones aside."""
        manifest, problem = read_manifest(self.path)
        recorded = _recorded(manifest)
        damaged = [] if problem is None else [Damage(MANIFEST_FILE, problem)]
        for part in self.part_files():
            reason = check_part(part, recorded.get(part.name), self.definition.seeds)
            if reason is None:
                self.checksums[part.name] = recorded.get(part.name) or sha256_of(part)
            else:
                damaged.append(self._move_aside(part, reason))
        final = self.path / RESULTS_FILE
        if final.exists():  # rewritten by finalize; a damaged one must not be read meanwhile
            reason = check_results(final, manifest.get("results_checksum"))
            if reason is None:
                self.results_checksum = sha256_of(final)
            else:
                damaged.append(self._move_aside(final, reason))
        return damaged

    def _move_aside(self, f: Path, reason: str) -> Damage:
        aside = self.path / DAMAGED_DIR
        aside.mkdir(exist_ok=True)
        target, k = aside / f.name, 1
        while target.exists():
            target, k = aside / f"{f.name}.{k}", k + 1
        os.replace(f, target)
        return Damage(str(f.relative_to(self.path)), reason, str(target.relative_to(self.path)))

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
            with atomic_path(target) as tmp, open(tmp, "wb") as fh:
                np.savez_compressed(fh, **arrays)
        cells = rows["cell_index"]
        part = self.path / "parts" / f"part-{int(cells.min()):05d}-{int(cells.max()):05d}.parquet"
        if part.exists():
            raise RuntimeError(f"{part} exists already: a cell would be stored twice")
        self.checksums[part.name] = _atomic_write_parquet(part, canonical(rows))
        return part

    def write_manifest(self, n_done: int, elapsed_s: float, complete: bool,
                       compute_s: float = 0.0) -> None:
        """Record progress and the checksum of every part (the parts remain the record of what
        is done); ``compute_s`` is the time the tasks of this session took where they ran (s)."""
        names = [p.name for p in self.part_files()]
        manifest = {"experiment": self.definition.id, "variant": self.definition.variant,
                    "definition_hash": self.hash, "n_cells": len(self.definition.cells()),
                    "cells_done": n_done, "seeds_per_cell": self.definition.seeds,
                    "parts": names, "complete": complete,
                    "checksums": {n: self.checksums[n] for n in names if n in self.checksums},
                    "results_checksum": self.results_checksum if complete else None,
                    "last_session_s": round(elapsed_s, 3), "last_session_task_s": round(compute_s, 3),
                    "updated": time.strftime("%Y-%m-%dT%H:%M:%S")}
        write_bytes_atomic(self.path / MANIFEST_FILE, json.dumps(manifest, indent=1).encode())

    def finalize(self) -> pd.DataFrame:
        """Write results.parquet (all rows, canonical order) and return the table."""
        table = load_parts(self.path)
        n_cells = len(self.definition.cells())
        if table["cell_index"].nunique() != n_cells or len(table) != n_cells * self.definition.seeds:
            raise RuntimeError(f"{self.path}: {table['cell_index'].nunique()} of {n_cells} cells stored")
        self.results_checksum = _atomic_write_parquet(self.path / RESULTS_FILE, table)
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
    """(definition, rows) of a results folder: results.parquet when complete, else the parts.
    Raises ValueError naming the first damaged file (:func:`verify_folder`; an unreadable
    manifest alone does not count, the data is checked by reading it then)."""
    path = Path(path)
    definition = read_definition(path)
    damaged = [d for d in verify_folder(path) if d.file != MANIFEST_FILE]
    if damaged:
        raise ValueError(f"{path}: {len(damaged)} damaged file(s), first {damaged[0].describe()}; "
                         "run the same experiment command again to recompute them")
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


def _recorded(manifest: dict[str, Any]) -> dict[str, str]:
    checksums = manifest.get("checksums")
    return checksums if isinstance(checksums, dict) else {}


def check_results(final: Path, recorded: Any) -> str | None:
    """None if results.parquet is healthy: its SHA-256 equals the recorded one or, with none
    recorded (a folder from before checksums), it reads in full."""
    if isinstance(recorded, str):
        return None if sha256_of(final) == recorded else "its checksum differs from the recorded one"
    try:
        pq.read_table(final)
    except (pa.ArrowException, OSError) as exc:
        return f"unreadable ({str(exc).splitlines()[0]})"
    return None


def verify_folder(path: str | Path) -> list[Damage]:
    """The damaged files of one results folder, found by the checks of opening a
    :class:`ResultsStore` but changing nothing (no lock, nothing moved, nothing written).
    Raises ValueError if ``path`` is not a results folder."""
    path = Path(path)
    definition = read_definition(path)
    manifest, problem = read_manifest(path)
    recorded = _recorded(manifest)
    damaged = [] if problem is None else [Damage(MANIFEST_FILE, problem)]
    for part in sorted((path / "parts").glob("part-*.parquet")):
        reason = check_part(part, recorded.get(part.name), definition.seeds)
        if reason is not None:
            damaged.append(Damage(str(part.relative_to(path)), reason))
    final = path / RESULTS_FILE
    if final.exists() and (reason := check_results(final, manifest.get("results_checksum"))):
        damaged.append(Damage(RESULTS_FILE, reason))
    return damaged
