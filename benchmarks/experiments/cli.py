"""``swarm-ta experiment``, ``swarm-ta reproduce`` and ``swarm-ta report``.

    swarm-ta experiment ID|FILE --out DIR [--seeds K] [--workers J] [--scheduler ADDRESS] [--quick]
    swarm-ta experiment --verify DIR
    swarm-ta reproduce --out DIR [--quick] [--workers J] [--scheduler ADDRESS]
    swarm-ta report DIR

``experiment`` runs (or resumes) one definition into DIR and draws its figures there;
``reproduce`` runs all seven experiments of SPEC section 7 and the ablations
(:data:`benchmarks.experiments.ablations.ABLATION_IDS`, unless ``--no-ablations``) into
DIR/<id>/ as one sweep, then writes DIR/report.md and DIR/report.html. A results folder made
with another definition is refused (exit status 2). A damaged part found on resuming is named,
moved to DIR/damaged/ and its cells recomputed; ``experiment --verify DIR`` only checks (DIR or
every DIR/<id>/) and exits with status 1 if anything is damaged.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from benchmarks.experiments.definitions import (
    EXPERIMENT_IDS,
    ExperimentDefinition,
    builtin_definitions,
    load_definition,
    shipped_ids,
)


def _add_run_options(p: argparse.ArgumentParser, out_required: bool = True) -> None:
    p.add_argument("--out", required=out_required, metavar="DIR",
                   help="results folder (created; resumed if present)")
    p.add_argument("--quick", action="store_true",
                   help="the definition's smoke variant: fewer seeds, coarser w step, shorter runs")
    p.add_argument("--seeds", type=int, metavar="K", help="seeds per cell (default: the definition's)")
    p.add_argument("--workers", type=int, metavar="J",
                   help="local worker processes (default: every core; 1 = in this process)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="run the tasks on this Dask distributed scheduler (e.g. tcp://host:8786)")
    p.add_argument("--cells-per-task", type=int, metavar="C",
                   help="cells per task (default: about 200 runs, >= 4 tasks per worker)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def register_experiment(sub: argparse._SubParsersAction) -> None:
    """Add ``swarm-ta experiment``."""
    p = sub.add_parser("experiment", help="run one experiment (resumable) and draw its figures",
                       description=f"Run one experiment: an id ({', '.join(shipped_ids())}) or a TOML "
                                   "definition file (see benchmarks/experiments/definitions.py).")
    p.add_argument("definition", metavar="ID|FILE", nargs="?")
    _add_run_options(p, out_required=False)
    p.add_argument("--verify", metavar="DIR",
                   help="only check the results folder DIR (or each DIR/<id>/): checksums and "
                        "readability of every part; exit status 1 if one is damaged")
    p.set_defaults(func=_experiment)


def register_reproduce(sub: argparse._SubParsersAction) -> None:
    """Add ``swarm-ta reproduce``."""
    p = sub.add_parser("reproduce",
                       help="run the seven experiments of the paper and the ablations; write the report",
                       description="Run every experiment of SPEC section 7 and the ablations into "
                                   "DIR/<id>/, draw the figures and write DIR/report.md and "
                                   "DIR/report.html.")
    _add_run_options(p)
    p.add_argument("--only", metavar="ID[,ID...]", help="run only these experiment ids")
    p.add_argument("--no-ablations", action="store_true",
                   help="only the seven experiments of the paper, not the ablations")
    p.set_defaults(func=_reproduce)


def register_report(sub: argparse._SubParsersAction) -> None:
    """Add ``swarm-ta report``."""
    p = sub.add_parser("report", help="write report.md and report.html of a results folder",
                       description="Write DIR/report.md and DIR/report.html from the results of "
                                   "`swarm-ta reproduce` (or of one `swarm-ta experiment` folder).")
    p.add_argument("dir", metavar="DIR")
    p.set_defaults(func=_report)


def _variant(d: ExperimentDefinition, args: argparse.Namespace) -> ExperimentDefinition:
    if args.quick:
        d = d.quick_variant()
    if args.seeds is not None:
        d = d.with_seeds(args.seeds)
    return d


def _run(jobs: list, args: argparse.Namespace) -> None:
    from benchmarks.experiments.runner import run_jobs

    n_runs = sum(j.definition.n_runs for j in jobs)
    print(f"{len(jobs)} experiment(s), {sum(len(j.definition.cells()) for j in jobs)} cells, "
          f"{n_runs} episodes", file=sys.stderr)
    s = run_jobs(jobs, workers=args.workers, scheduler=args.scheduler,
                 cells_per_task=args.cells_per_task, progress=not args.no_progress)
    print(f"ran {s.cells_run} cells ({s.runs} episodes) in {s.wall_s:.1f} s "
          f"({s.runs_per_s:.0f} episodes/s); {s.cells_skipped} cells were already stored; "
          f"tasks took {s.task_s:.1f} s where they ran", file=sys.stderr)


def _draw(out: Path, quiet: bool = False) -> list[Path]:
    from benchmarks.experiments.figures import draw_figures
    from benchmarks.experiments.store import read_genomes, read_results

    definition, df = read_results(out)
    paths = draw_figures(definition, df, out, read_genomes(out))
    table = out / "table1.md"
    if table.exists() and not quiet:
        print(table.read_text())
    return paths


def _experiment(args: argparse.Namespace) -> int:
    from benchmarks.experiments.runner import Job

    if args.verify is not None:
        if args.definition is not None or args.out is not None:
            raise ValueError("--verify DIR takes no ID|FILE and no --out: it runs nothing")
        return _verify(Path(args.verify))
    if args.definition is None or args.out is None:
        raise ValueError("experiment needs ID|FILE and --out DIR (or --verify DIR)")
    definition = _variant(load_definition(args.definition), args)
    out = Path(args.out)
    _run([Job(definition, str(out))], args)
    paths = _draw(out)
    print(f"results: {out / 'results.parquet'}; figures: {', '.join(p.name for p in paths) or 'none'}")
    return 0


def _verify(root: Path) -> int:
    """Print the verdict on every results folder at or under ``root``; 1 if one is damaged."""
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
    return 1 if bad else 0


def _reproduce(args: argparse.Namespace) -> int:
    from benchmarks.experiments.report import write_report
    from benchmarks.experiments.runner import Job

    start = time.perf_counter()
    from benchmarks.experiments.ablations import ABLATION_IDS

    definitions = builtin_definitions()
    if not args.no_ablations:
        definitions += [load_definition(i) for i in ABLATION_IDS]
    if args.only:
        wanted = [s.strip() for s in args.only.split(",") if s.strip()]
        known = [*EXPERIMENT_IDS, *ABLATION_IDS]
        bad = [w for w in wanted if w not in known]
        if bad:
            raise ValueError(f"--only: unknown experiment ids {bad}; known: {', '.join(known)}")
        definitions = [d for d in definitions if d.id in wanted]
    out = Path(args.out)
    jobs = [Job(_variant(d, args), str(out / d.id)) for d in definitions]
    _run(jobs, args)
    t_runs = time.perf_counter() - start
    for job in jobs:
        _draw(Path(job.out), quiet=True)
    md, html = write_report(out)
    total = time.perf_counter() - start
    table = out / "sigma_sweep" / "table1.md"
    if table.exists():
        print(table.read_text())
    print(f"report: {md} and {html}; wall time {total:.1f} s (runs {t_runs:.1f} s, figures and "
          f"report {total - t_runs:.1f} s)")
    return 0


def _report(args: argparse.Namespace) -> int:
    from benchmarks.experiments.report import write_report

    md, html = write_report(Path(args.dir))
    print(f"report: {md} and {html}")
    return 0
