"""Versioned task suites of ``swarm-ta leaderboard``, as data (``suites/<name>.toml``).

A *task* is one environment (a scenario and a communication range) at one weight w; the
suite's tasks are every environment at every w of the suite. Every policy runs every task on
the same seeds ``0 .. seeds - 1``. Format (every key but ``suite``, ``version``, ``w`` and at
least one ``[[environment]]`` is optional; defaults shown)::

    suite = "suite_v0"          # [A-Za-z0-9_-]+; names the results
    version = 0                 # integer >= 0; bump (in a new file) whenever a task changes
    title = ""
    w = [0.2, 0.5, 0.8]         # weights of g, each in [0, 1]
    seeds = 20                  # runs per task
    duration_s = 60.0           # simulated seconds per run

    [quick]                     # what --quick changes: fewer seeds, shorter runs, same tasks
    seeds = 5
    duration_s = 20.0

    [[environment]]
    id = "scenario2_sparse"     # [A-Za-z0-9_-]+, unique; tasks are named "<id>/w=<w>"
    scenario = "scenario2"      # a swarm_ta_env.scenarios name (``*_noisy`` twins too)
    comm_range_m = 0.1          # communication range in m (default 0.5)

The runs go through the experiment store (:mod:`benchmarks.experiments`): per algorithm, one
:class:`ExperimentDefinition` per communication range (the store's grids are Cartesian
products), keyed by the algorithm string, so adding a policy to a leaderboard reuses every
stored run of the others.
"""

from __future__ import annotations

import re
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

from benchmarks.experiments.definitions import TABLE2, ExperimentDefinition
from swarm_ta_env.config import check_range
from swarm_ta_env.scenarios import scenario_names

DEFAULT_SUITE = "suite_v0"
DEFAULT_COMM_RANGE_M = 0.5
_NAME_RE = re.compile(r"^[A-Za-z0-9_-]+$")
_TOP_KEYS = {"suite", "version", "title", "w", "seeds", "duration_s", "quick", "environment"}
_ENV_KEYS = {"id", "scenario", "comm_range_m"}
_QUICK_KEYS = {"seeds", "duration_s"}


@dataclass(frozen=True)
class Environment:
    """A scenario (noise included in its name) under a communication range (m)."""

    id: str
    scenario: str
    comm_range_m: float = DEFAULT_COMM_RANGE_M


@dataclass(frozen=True)
class Task:
    """One environment at one weight w."""

    environment: Environment
    w: float

    @property
    def task_id(self) -> str:
        """``"<environment id>/w=<w>"``, e.g. ``"scenario2_sparse/w=0.5"``."""
        return f"{self.environment.id}/w={self.w:g}"


@dataclass(frozen=True)
class Suite:
    """A validated task suite (see the module docstring for the TOML form)."""

    name: str
    version: int
    environments: tuple[Environment, ...]
    w: tuple[float, ...]
    seeds: int = 20
    duration_s: float = 60.0
    quick_seeds: int = 5
    quick_duration_s: float = 20.0
    title: str = ""

    def tasks(self) -> list[Task]:
        """Every task, environment outermost, in file order."""
        return [Task(e, w) for e in self.environments for w in self.w]

    def groups(self) -> dict[float, list[Environment]]:
        """Environments by communication range (m), in order of first appearance."""
        out: dict[float, list[Environment]] = {}
        for e in self.environments:
            out.setdefault(e.comm_range_m, []).append(e)
        return out

    def settings(self, quick: bool = False, seeds: int | None = None) -> tuple[str, int, float]:
        """(variant, seeds per task, duration in s) of a run: ``--quick`` takes the [quick]
        values; an explicit ``seeds`` overrides either."""
        variant = "quick" if quick else "full"
        n = self.quick_seeds if quick else self.seeds
        if seeds is not None:
            check_range("--seeds", seeds, 1, integer=True)
            n = int(seeds)
        return variant, n, self.quick_duration_s if quick else self.duration_s

    def definitions(self, algorithm: str, quick: bool = False,
                    seeds: int | None = None) -> list[tuple[str, ExperimentDefinition]]:
        """(group name, experiment definition) per communication range for one algorithm."""
        variant, n, duration = self.settings(quick, seeds)
        out = []
        for comm, envs in self.groups().items():
            group = group_name(comm)
            out.append((group, ExperimentDefinition(
                id=f"{self.name}-{group}", scenario=tuple(e.scenario for e in envs),
                algorithm=(algorithm,), w=self.w, sigma_exp=(TABLE2,), comm_range_m=(comm,),
                seeds=n, duration_s=duration, variant=variant,
                title=f"{self.name} v{self.version}, {algorithm}, {variant}")))
        return out

    def task_of(self, scenario: str, comm_range_m: float, w: float) -> Task:
        """The task of a stored cell (its scenario, communication range and w)."""
        for e in self.environments:
            if e.scenario == scenario and e.comm_range_m == comm_range_m and w in self.w:
                return Task(e, w)
        raise ValueError(f"no task of {self.name} has scenario {scenario!r}, comm_range_m "
                         f"{comm_range_m:g} and w {w:g}")


def group_name(comm_range_m: float) -> str:
    """Folder-safe name of a communication range: 0.5 -> ``"comm0p5"``."""
    return f"comm{comm_range_m:g}".replace(".", "p").replace("-", "m")


def shipped_suites() -> list[str]:
    """Names of the suites shipped in ``benchmarks/leaderboard/suites``."""
    folder = resources.files("benchmarks.leaderboard").joinpath("suites")
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".toml"))


def load_suite(name_or_path: str | Path = DEFAULT_SUITE) -> Suite:
    """A shipped suite by name (``"suite_v0"``) or a TOML file path."""
    name = str(name_or_path)
    if _NAME_RE.match(name) and name in shipped_suites():
        text = resources.files("benchmarks.leaderboard").joinpath(f"suites/{name}.toml").read_text()
        source = name
    else:
        path = Path(name)
        if not path.is_file():
            raise ValueError(f"--suite: {name!r} is neither a shipped suite "
                             f"({', '.join(shipped_suites())}) nor an existing TOML file")
        text, source = path.read_text(), str(path)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{source}: not valid TOML ({exc})") from None
    return parse_suite(data, source)


def parse_suite(data: dict[str, Any], source: str = "suite") -> Suite:
    """A validated :class:`Suite` from the TOML structure; ``source`` names it in errors."""
    def fail(msg: str) -> ValueError:
        return ValueError(f"{source}: {msg}")

    unknown = set(data) - _TOP_KEYS
    if unknown:
        raise fail(f"unknown keys {sorted(unknown)}; allowed: {sorted(_TOP_KEYS)}")
    for k in ("suite", "version", "w", "environment"):
        if k not in data:
            raise fail(f"missing key {k!r}")
    name = data["suite"]
    if not isinstance(name, str) or not _NAME_RE.match(name):
        raise fail(f"suite must match [A-Za-z0-9_-]+, got {name!r}")
    version = data["version"]
    if isinstance(version, bool) or not isinstance(version, int) or version < 0:
        raise fail(f"version must be an integer >= 0, got {version!r}")
    w = data["w"]
    if not isinstance(w, list) or not w:
        raise fail(f"w must be a non-empty list of weights in [0, 1], got {w!r}")
    for v in w:
        _check(source, "w", v, 0.0, 1.0)
    if len(set(w)) != len(w):
        raise fail(f"w has repeated values: {w}")
    quick = data.get("quick", {})
    if not isinstance(quick, dict) or set(quick) - _QUICK_KEYS:
        raise fail(f"[quick] may hold only {sorted(_QUICK_KEYS)}, got {quick!r}")
    kw: dict[str, Any] = {"seeds": data.get("seeds", 20), "duration_s": data.get("duration_s", 60.0),
                          "quick_seeds": quick.get("seeds", 5),
                          "quick_duration_s": quick.get("duration_s", 20.0)}
    for k in ("seeds", "quick_seeds"):
        _check(source, k.replace("quick_", "quick."), kw[k], 1, None, integer=True)
    for k in ("duration_s", "quick_duration_s"):
        _check(source, k.replace("quick_", "quick."), kw[k], 0.0, None, lo_open=True)
    envs = _parse_environments(data["environment"], source)
    return Suite(name=name, version=version, environments=envs, w=tuple(float(v) for v in w),
                 seeds=int(kw["seeds"]), duration_s=float(kw["duration_s"]),
                 quick_seeds=int(kw["quick_seeds"]), quick_duration_s=float(kw["quick_duration_s"]),
                 title=str(data.get("title", "")))


def _check(source: str, name: str, value: Any, lo: float, hi: float | None, **kw: Any) -> None:
    try:
        check_range(name, value, lo, hi, **kw)
    except ValueError as exc:
        raise ValueError(f"{source}: {exc}") from None


def _parse_environments(raw: Any, source: str) -> tuple[Environment, ...]:
    if not isinstance(raw, list) or not raw:
        raise ValueError(f"{source}: [[environment]] must hold at least one environment")
    known = scenario_names()
    envs: list[Environment] = []
    for i, e in enumerate(raw):
        where = f"{source}: environment {i + 1}"
        if not isinstance(e, dict):
            raise ValueError(f"{where} must be a table, got {e!r}")
        bad = set(e) - _ENV_KEYS
        if bad:
            raise ValueError(f"{where}: unknown keys {sorted(bad)}; allowed: {sorted(_ENV_KEYS)}")
        for k in ("id", "scenario"):
            if k not in e:
                raise ValueError(f"{where}: missing key {k!r}")
        if not isinstance(e["id"], str) or not _NAME_RE.match(e["id"]):
            raise ValueError(f"{where}: id must match [A-Za-z0-9_-]+, got {e['id']!r}")
        if e["scenario"] not in known:
            raise ValueError(f"{where} ({e['id']}): unknown scenario {e['scenario']!r}; "
                             f"known: {', '.join(known)}")
        comm = e.get("comm_range_m", DEFAULT_COMM_RANGE_M)
        _check(f"{where} ({e['id']})", "comm_range_m", comm, 0.0, None)
        env = Environment(e["id"], e["scenario"], float(comm))
        for other in envs:
            if other.id == env.id:
                raise ValueError(f"{where}: id {env.id!r} is used twice")
            if (other.scenario, other.comm_range_m) == (env.scenario, env.comm_range_m):
                raise ValueError(f"{where}: {env.id!r} is the same task as {other.id!r} "
                                 f"({env.scenario}, comm_range_m {env.comm_range_m:g})")
        envs.append(env)
    return tuple(envs)
