"""Experiments run the way ``swarm-ta experiment`` and ``swarm-ta reproduce`` run them: a session
summary on stderr, the figures drawn, the report written, results folders verified.

:func:`run_and_draw` runs (or resumes) one definition into a folder and draws its figures there;
:func:`reproduce` runs the seven experiments of SPEC section 7 and the ablations
(:data:`benchmarks.experiments.ablations.ABLATION_IDS`, unless ``ablations=False``) into
OUT/<id>/ as one sweep, then writes OUT/report.md and OUT/report.html; :func:`verify_folders`
only checks. A results folder made with another definition is refused (ValueError); a damaged
part found on resuming is named, moved to DIR/damaged/ and its cells recomputed.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from benchmarks.experiments.definitions import (
    EXPERIMENT_IDS,
    ExperimentDefinition,
    builtin_definitions,
    load_definition,
)
from benchmarks.experiments.runner import Job, RunSummary


@dataclass(frozen=True)
class Reproduction:
    """What :func:`reproduce` wrote and how long it took (wall seconds)."""

    markdown: Path
    html: Path
    runs_s: float
    total_s: float


def variant(definition: ExperimentDefinition, *, quick: bool = False,
            seeds: int | None = None) -> ExperimentDefinition:
    """``definition``, or its smoke variant (``quick``), with ``seeds`` seeds per cell if given."""
    if quick:
        definition = definition.quick_variant()
    if seeds is not None:
        definition = definition.with_seeds(seeds)
    return definition


def run_reporting(jobs: Sequence[Job], *, workers: int | None = None, scheduler: str | None = None,
                  cells_per_task: int | None = None, progress: bool = True,
                  intro: str | None = None) -> RunSummary:
    """:func:`benchmarks.experiments.runner.run_jobs`, with what it will do (``intro``, or the
    count of experiments, cells and episodes) and what it did on stderr (cells, episodes, wall
    seconds, episodes per second)."""
    from benchmarks.experiments.runner import run_jobs

    n_runs = sum(j.definition.n_runs for j in jobs)
    print(intro or f"{len(jobs)} experiment(s), {sum(len(j.definition.cells()) for j in jobs)} cells, "
          f"{n_runs} episodes", file=sys.stderr)
    s = run_jobs(jobs, workers=workers, scheduler=scheduler, cells_per_task=cells_per_task,
                 progress=progress)
    print(f"ran {s.cells_run} cells ({s.runs} episodes) in {s.wall_s:.1f} s "
          f"({s.runs_per_s:.0f} episodes/s); {s.cells_skipped} cells were already stored; "
          f"tasks took {s.task_s:.1f} s where they ran", file=sys.stderr)
    return s


def draw(out: Path, quiet: bool = False) -> list[Path]:
    """Draw the figures of the results folder ``out`` into it; print its table1.md unless
    ``quiet``. Returns the figure files."""
    from benchmarks.experiments.figures import draw_figures
    from benchmarks.experiments.store import read_genomes, read_results

    definition, df = read_results(out)
    paths = draw_figures(definition, df, out, read_genomes(out))
    table = out / "table1.md"
    if table.exists() and not quiet:
        print(table.read_text())
    return paths


def run_and_draw(definition: ExperimentDefinition, out: str | Path, *, workers: int | None = None,
                 scheduler: str | None = None, cells_per_task: int | None = None,
                 progress: bool = True) -> list[Path]:
    """Run (or resume) ``definition`` into ``out`` and draw its figures there; returns them."""
    out = Path(out)
    run_reporting([Job(definition, str(out))], workers=workers, scheduler=scheduler,
                  cells_per_task=cells_per_task, progress=progress)
    return draw(out)


def verify_folders(root: Path) -> int:
    """Print the verdict on every results folder at ``root`` or directly under it (checksums and
    readability of every part); returns how many are damaged."""
    from benchmarks.experiments.store import DEFINITION_FILE, verify_folder

    folders = [root] if (root / DEFINITION_FILE).exists() else sorted(
        d for d in root.glob("*") if (d / DEFINITION_FILE).exists())
    if not folders:
        raise ValueError(f"--verify: {str(root)!r} holds no results folder (no {DEFINITION_FILE} "
                         "in it or in its subfolders)")
    bad = 0
    for folder in folders:
        damaged = verify_folder(folder)
        n_parts = len(list((folder / "parts").glob("part-*.parquet")))
        print(f"{folder}: {n_parts} parts, " + (f"{len(damaged)} damaged" if damaged else "ok"))
        for damage in damaged:
            print(f"  {damage.describe()}")
        bad += bool(damaged)
    return bad


def reproduction_definitions(only: Sequence[str] | None = None,
                             ablations: bool = True) -> list[ExperimentDefinition]:
    """The seven experiments of the paper, then (``ablations``) the ablations; ``only``: just
    these ids (an unknown id raises ValueError listing the known ones)."""
    from benchmarks.experiments.ablations import ABLATION_IDS

    definitions = builtin_definitions()
    if ablations:
        definitions += [load_definition(i) for i in ABLATION_IDS]
    if only is not None:
        known = [*EXPERIMENT_IDS, *ABLATION_IDS]
        bad = [w for w in only if w not in known]
        if bad:
            raise ValueError(f"--only: unknown experiment ids {bad}; known: {', '.join(known)}")
        definitions = [d for d in definitions if d.id in only]
    return definitions


def reproduce(out: str | Path, *, only: Sequence[str] | None = None, ablations: bool = True,
              quick: bool = False, seeds: int | None = None, workers: int | None = None,
              scheduler: str | None = None, cells_per_task: int | None = None,
              progress: bool = True) -> Reproduction:
    """Run the reproduction (:func:`reproduction_definitions`, each :func:`variant`) into
    OUT/<id>/ as one sweep, draw every figure and write OUT/report.md and OUT/report.html."""
    from benchmarks.experiments.report import write_report

    start = time.perf_counter()
    out = Path(out)
    jobs = [Job(variant(d, quick=quick, seeds=seeds), str(out / d.id))
            for d in reproduction_definitions(only, ablations)]
    run_reporting(jobs, workers=workers, scheduler=scheduler, cells_per_task=cells_per_task,
                  progress=progress)
    t_runs = time.perf_counter() - start
    for job in jobs:
        draw(Path(job.out), quiet=True)
    md, html = write_report(out)
    return Reproduction(Path(md), Path(html), t_runs, time.perf_counter() - start)
