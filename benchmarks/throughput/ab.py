"""Old code against new in ONE process, run by run: the speed of a change on a noisy machine.

On a shared machine the speed of the same code drifts by 2x or more within minutes, so two
separate runs cannot judge a change of a few per cent. This runs the working tree's engine and
the engine of a git revision side by side in one process, alternating (A B B A A B ...), and
reports the median of the per-pair time ratios (new / old), which the drift cancels out of.
It also checks that both end in the same state, bit for bit (a speed change must not change
results)::

    python -m benchmarks.throughput.ab HEAD --n-robots 100000 --ticks 150 --runs 12

The revision's ``swarm_ta_env`` and ``agents`` are copied out of git into a cache folder
(``~/.cache/swarm-ta/ab/<commit>``) under the names ``swarm_ta_env_<commit>`` and
``agents_<commit>`` (imports rewritten), so both versions import together; numba caches their
kernels there, so only the first comparison with a revision compiles it.
"""

from __future__ import annotations

import argparse
import importlib
import io
import re
import statistics
import subprocess
import sys
import tarfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from swarm_ta_env.config import check_range

PACKAGES = ("swarm_ta_env", "agents")
CACHE = Path.home() / ".cache" / "swarm-ta" / "ab"
REPO = Path(__file__).resolve().parents[2]


def rename_imports(source: str, suffix: str) -> str:
    """``source`` with the project's packages renamed: ``swarm_ta_env`` -> ``swarm_ta_env_<suffix>``
    wherever it is a whole name, and ``agents`` where it is a package (``agents.`` or
    ``agents import``), so that a word such as "the agents" or ``my_agents`` stays."""
    source = re.sub(r"\bswarm_ta_env\b", f"swarm_ta_env_{suffix}", source)
    return re.sub(r"(?<![\w.])agents(?=\.\w|\s+import\b)", f"agents_{suffix}", source)


def export_revision(rev: str, repo: Path = REPO, cache: Path | None = None) -> tuple[Path, str]:
    """Copy the packages of git revision ``rev`` (renamed by :func:`rename_imports`) into
    ``cache/<commit>`` (default :data:`CACHE`), once; return that folder (for ``sys.path``)
    and the commit's suffix."""
    cache = CACHE if cache is None else cache
    commit = subprocess.run(["git", "-C", str(repo), "rev-parse", "--verify", f"{rev}^{{commit}}"],
                            capture_output=True, text=True)
    if commit.returncode != 0:
        raise ValueError(f"not a git revision of {repo}: {rev!r}")
    suffix = commit.stdout.strip()[:12]
    root = cache / suffix
    if (root / "done").exists():
        return root, suffix
    blob = subprocess.run(["git", "-C", str(repo), "archive", "--format=tar", suffix, *PACKAGES],
                          capture_output=True, check=True).stdout
    with tarfile.open(fileobj=io.BytesIO(blob)) as tar:
        for member in tar.getmembers():
            if not member.isfile():
                continue
            top, _, rest = member.name.partition("/")
            target = root / f"{top}_{suffix}" / rest
            target.parent.mkdir(parents=True, exist_ok=True)
            data = tar.extractfile(member).read()  # type: ignore[union-attr]
            if member.name.endswith(".py"):
                data = rename_imports(data.decode(), suffix).encode()
            target.write_bytes(data)
    (root / "done").write_text(suffix + "\n")
    return root, suffix


def engine_module(package: str) -> Any:
    """The module that defines ``SwarmEngine`` in ``package`` (a version of ``swarm_ta_env``):
    ``sim.engine`` since the engine moved there, ``engine`` in older revisions."""
    for name in (f"{package}.sim.engine", f"{package}.engine"):
        try:
            return importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name is None or not name.startswith(exc.name):
                raise  # the module exists but one of its own imports is missing
    raise ModuleNotFoundError(f"no SwarmEngine module in {package} (sim/engine.py or engine.py)")


def _runner(prefix: str, algorithm: str, n_robots: int, n_envs: int,
            ticks: int) -> tuple[Callable[[], float], Any]:
    """A function that resets and runs one engine of package set ``prefix`` for ``ticks``
    ticks (fused path, :meth:`WorldConfig.at_density`) and returns its wall time in s."""
    cfg = importlib.import_module(f"swarm_ta_env{prefix}.config")
    eng = engine_module(f"swarm_ta_env{prefix}")
    reg = importlib.import_module(f"agents{prefix}.registry")
    world = cfg.WorldConfig.at_density(n_robots, duration_s=60.0)
    engine = eng.SwarmEngine(world, "scenario1", 0.5, n_envs)
    if ticks > engine.n_ticks:
        raise ValueError(f"ticks must be at most {engine.n_ticks} (a 60 s episode), got {ticks}")
    policy = reg.make_policy(algorithm)
    seeds = list(range(n_envs))

    def run() -> float:
        engine.reset(seeds)
        policy.reset(n_envs, n_robots, seeds)
        start = time.perf_counter()
        engine.run(policy.compiled(), ticks)
        return time.perf_counter() - start

    return run, engine


def state_differences(old: dict[str, np.ndarray],
                      new: dict[str, np.ndarray]) -> dict[str, list[str]]:
    """Two engine states (``EngineState._asdict()``) compared field by field, by name: the
    fields whose values differ (``differ``; NaN equals NaN, a shape change differs), and those
    only one version has (``only_old``, ``only_new``: a revision with another state layout,
    e.g. before the grid kept a cell-ordered copy of the positions). The scratch fields
    (:data:`swarm_ta_env.sim.state.SCRATCH_FIELDS`) are left out: they hold no state, and the
    serial and the parallel path leave different values in them."""
    from swarm_ta_env.sim.state import SCRATCH_FIELDS

    old, new = ({k: v for k, v in d.items() if k not in SCRATCH_FIELDS} for d in (old, new))
    differ = [k for k in new if k in old and (old[k].shape != new[k].shape or not np.array_equal(
        old[k], new[k], equal_nan=old[k].dtype.kind in "fc"))]
    return {"differ": differ, "only_old": [k for k in old if k not in new],
            "only_new": [k for k in new if k not in old]}


def compare(rev: str = "HEAD", *, algorithm: str = "biobjective_ee", n_robots: int = 100_000,
            n_envs: int = 1, ticks: int = 150, runs: int = 12,
            progress: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Time the working tree's code (new) against revision ``rev`` (old), alternating run by
    run in this process. Returns the median ratio new / old of paired run times (< 1: new is
    faster), both medians and minima in ms per tick, and whether the two final states are
    equal bit for bit in every field both versions have (:func:`state_differences`, whose
    lists it includes)."""
    check_range("runs", runs, 2, integer=True)
    check_range("ticks", ticks, 1, integer=True)
    root, suffix = export_revision(rev)
    if str(root) not in sys.path:
        sys.path.insert(0, str(root))
    note = progress or (lambda _m: None)
    note(f"loading (the first comparison with {suffix} compiles it)")
    old, old_engine = _runner(f"_{suffix}", algorithm, n_robots, n_envs, ticks)
    new, new_engine = _runner("", algorithm, n_robots, n_envs, ticks)
    old(), new()  # compile or load, and touch the pages
    times: dict[str, list[float]] = {"old": [], "new": []}
    for r in range(runs):
        order = (("old", old), ("new", new)) if r % 2 == 0 else (("new", new), ("old", old))
        for name, fn in order:
            times[name].append(fn())
        note(f"run {r + 1}/{runs}")
    ratios = [a / b for a, b in zip(times["new"], times["old"], strict=True)]
    diff = state_differences(old_engine.state._asdict(), new_engine.state._asdict())
    ms = {k: [t / ticks * 1e3 for t in v] for k, v in times.items()}
    return {"revision": suffix, "algorithm": algorithm, "N": n_robots, "B": n_envs,
            "ticks": ticks, "runs": runs, "ratio_new_old": statistics.median(ratios),
            "ratio_spread": (min(ratios), max(ratios)),
            "old_ms_per_tick": (statistics.median(ms["old"]), min(ms["old"])),
            "new_ms_per_tick": (statistics.median(ms["new"]), min(ms["new"])),
            "identical_state": not diff["differ"], **diff}


def main(argv: list[str] | None = None) -> int:
    """Command line: print :func:`compare`'s result."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("revision", nargs="?", default="HEAD", help="git revision to compare with")
    ap.add_argument("--algorithm", default="biobjective_ee")
    ap.add_argument("--n-robots", type=int, default=100_000)
    ap.add_argument("--n-envs", type=int, default=1)
    ap.add_argument("--ticks", type=int, default=150)
    ap.add_argument("--runs", type=int, default=12)
    a = ap.parse_args(argv)
    try:
        res = compare(a.revision, algorithm=a.algorithm, n_robots=a.n_robots, n_envs=a.n_envs,
                      ticks=a.ticks, runs=a.runs, progress=lambda m: print(m, file=sys.stderr))
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    (om, omin), (nm, nmin) = res["old_ms_per_tick"], res["new_ms_per_tick"]
    lo, hi = res["ratio_spread"]
    print(f"{res['algorithm']}, B = {res['B']}, N = {res['N']:,}, {res['ticks']} ticks x "
          f"{res['runs']} runs each")
    print(f"old ({res['revision']}): median {om:.3f} ms/tick, min {omin:.3f}")
    print(f"new (working tree): median {nm:.3f} ms/tick, min {nmin:.3f}")
    print(f"median time ratio new / old: {res['ratio_new_old']:.3f} (pairs {lo:.3f}-{hi:.3f})")
    print("final states identical, bit for bit" if res["identical_state"]
          else "FINAL STATES DIFFER in " + ", ".join(res["differ"]) + ": the change alters results")
    for side, name in (("only_old", "the revision"), ("only_new", "the working tree")):
        if res[side]:
            print(f"fields only {name} has (not compared): {', '.join(res[side])}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
