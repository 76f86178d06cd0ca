"""Experiments as data: a declarative grid of runs, loaded from TOML.

An experiment is the Cartesian product of its grid axes (scenario x algorithm x w x sigma_exp
x comm range x noise x message model x swarm size); one point of the product is a *cell*, run for every
seed. The seven experiments of SPEC section 7 ship as ``defs/<id>.toml`` (with extras beyond
the paper, e.g. ``sigma_sweep_clip``); copy one, edit it and pass the file to
``swarm-ta experiment FILE --out DIR``. Format (every key but ``id`` and the
grid's ``scenario`` / ``algorithm`` is optional; defaults shown)::

    id = "my_sweep"                     # [A-Za-z0-9_-]+, names the results
    title = "Scenario 1, w from 0 to 1"
    paper = "Fig. 2, 3, 4"              # what it reproduces (free text)
    reproduce = 2                       # shipped definitions only: position in `swarm-ta
                                        # reproduce` (absent: not part of it); not in the hash
    seeds = 20                          # runs per cell: seeds seed_offset .. seed_offset+seeds-1
    seed_offset = 0
    duration_s = 60.0                   # simulated seconds per run

    [grid]
    scenario = ["scenario1"]            # names of swarm_ta_env.scenarios (``*_noisy`` twins too)
    algorithm = ["baseline_ee", "sb3:model.zip"]   # agents.registry.make_policy names
    w = { start = 0.0, stop = 1.0, step = 0.02 }   # or a list, e.g. [0.5]
    sigma_exp = ["table2"]              # numbers in (0, 1], or "table2" = DEFAULT_SIGMA_EXP
    comm_range_m = [0.5]
    noise_std = ["scenario"]            # numbers >= 0, or "scenario" = the scenario's own
    message_model = ["inbox"]           # "inbox" and/or "snapshot"
    n_robots = [20, 1000]               # swarm sizes (absent: the world's n_robots, 20)

    [world]                             # any other swarm_ta_env.config.WorldConfig field
    dt_s = 0.01
    arena_side_m = "auto"               # a side in m, or "auto": 2 sqrt(N / 20) m, the
                                        # paper's density at every N (SPEC section 9)

    [policy]                            # extra options of the rule-based policies
    mutation = "truncated"

    [record]
    genome_runs = 0                     # runs per cell whose x_n(t) are kept (Fig. 8/9)
    two_groups = false                  # add a 0/1 column: final genomes split in two groups
                                        # (swarm_ta_env.metrics.two_groups)

    [figures]                           # output file stem = figure kind (figure_kinds.FIGURE_KINDS)
    fig2_peak_scatter = "peak_scatter"

    [quick]                             # the --quick smoke variant
    seeds = 5
    w_step = 0.1                        # only when w is a range
    duration_s = 20.0

Learned policies (``sb3:PATH``) and user plug-ins (``package.module:factory`` or a
``swarm_ta.policies`` entry-point name, :mod:`agents.plugins`; each worker imports it by name)
take no sigma_exp and no [policy] options: give them ``sigma_exp = ["table2"]``. The
algorithm string keys the cells and the ``algorithm`` column of the results.
The definition hash (:meth:`ExperimentDefinition.hash`) covers every field that changes the
results table (not title, paper, figures or quick); a results folder records it.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import re
from dataclasses import asdict, dataclass, field, fields, replace
from typing import Any

from agents.plugins import is_plugin_name
from agents.registry import POLICIES, SB3_PREFIX
from agents.rule_based import DEFAULT_SIGMA_EXP
from benchmarks.experiments.figure_kinds import FIGURE_KINDS
from swarm_ta_env.config import MESSAGE_MODELS, WorldConfig, check_range, resolve_arena_side
from swarm_ta_env.scenarios import scenario_names

TABLE2 = "table2"
SCENARIO_NOISE = "scenario"
SCHEMA_VERSION = 1  # bump when the meaning of a results row changes
_ID_RE = re.compile(r"^[A-Za-z0-9_-]+$")
_TOP_KEYS = {"id", "title", "paper", "reproduce", "seeds", "seed_offset", "duration_s", "grid", "world",
             "policy", "record", "figures", "quick"}
_GRID_KEYS = ("scenario", "algorithm", "w", "sigma_exp", "comm_range_m", "noise_std",
              "message_model", "n_robots")
_WORLD_RESERVED = {"duration_s", "comm_range_m", "message_model"}


@dataclass(frozen=True)
class QuickSettings:
    """The ``--quick`` variant: fewer seeds, a coarser w step, shorter runs."""

    seeds: int = 5
    w_step: float = 0.1
    duration_s: float = 20.0


@dataclass(frozen=True)
class Cell:
    """One grid point, run for every seed of its experiment."""

    index: int
    scenario: str
    algorithm: str
    w: float
    sigma_exp: float | str
    comm_range_m: float
    noise_std: float | str
    message_model: str
    n_robots: int | None = None

    @property
    def cell_id(self) -> str:
        """Readable unique key, e.g.
        ``scenario1/baseline_ee/w=0.5/sigma=table2/comm=0.5/noise=scenario/inbox`` (plus
        ``/N=1000`` when the definition has a ``grid.n_robots`` axis)."""
        size = "" if self.n_robots is None else f"/N={self.n_robots}"
        return (f"{self.scenario}/{self.algorithm}/w={self.w:g}/sigma={_setting_text(self.sigma_exp)}/"
                f"comm={self.comm_range_m:g}/noise={_setting_text(self.noise_std)}/{self.message_model}"
                f"{size}")

    @property
    def resolved_sigma_exp(self) -> float | None:
        """The mutation std actually used (None for learned policies)."""
        if self.sigma_exp != TABLE2:
            return float(self.sigma_exp)
        return DEFAULT_SIGMA_EXP.get(self.algorithm)


def _setting_text(v: float | str) -> str:
    """A grid value as it appears in a cell id: a setting name as is, a number in %g."""
    return v if isinstance(v, str) else f"{v:g}"


@dataclass(frozen=True)
class ExperimentDefinition:
    """A validated experiment (see the module docstring for the TOML form).

    ``w_range`` is (start, stop, step) when w was given as a range (the quick variant
    coarsens it), else None. ``variant`` is "full" or "quick".
    """

    id: str
    scenario: tuple[str, ...]
    algorithm: tuple[str, ...]
    w: tuple[float, ...] = (0.5,)
    sigma_exp: tuple[float | str, ...] = (TABLE2,)
    comm_range_m: tuple[float, ...] = (0.5,)
    noise_std: tuple[float | str, ...] = (SCENARIO_NOISE,)
    message_model: tuple[str, ...] = ("inbox",)
    n_robots: tuple[int | None, ...] = (None,)  # None: the world's n_robots
    seeds: int = 20
    seed_offset: int = 0
    duration_s: float = 60.0
    world: tuple[tuple[str, Any], ...] = ()
    policy: tuple[tuple[str, Any], ...] = ()
    genome_runs: int = 0
    two_groups: bool = False
    title: str = ""
    paper: str = ""
    figures: tuple[tuple[str, str], ...] = ()
    quick: QuickSettings = field(default_factory=QuickSettings)
    w_range: tuple[float, float, float] | None = None
    variant: str = "full"

    def __post_init__(self) -> None:
        _validate(self)
        for k in ("w", "comm_range_m"):
            object.__setattr__(self, k, tuple(float(v) for v in getattr(self, k)))
        object.__setattr__(self, "n_robots", tuple(None if n is None else int(n) for n in self.n_robots))
        for k, keep in (("sigma_exp", TABLE2), ("noise_std", SCENARIO_NOISE)):
            object.__setattr__(self, k, tuple(v if v == keep else float(v) for v in getattr(self, k)))
        object.__setattr__(self, "duration_s", float(self.duration_s))

    # ----- grid
    def cells(self) -> list[Cell]:
        """Every cell in canonical order (the product of the axes, scenario outermost)."""
        axes = [getattr(self, k) for k in _GRID_KEYS]
        return [Cell(i, *combo) for i, combo in enumerate(itertools.product(*axes))]

    @property
    def seed_list(self) -> list[int]:
        """The seeds of every cell."""
        return list(range(self.seed_offset, self.seed_offset + self.seeds))

    @property
    def n_runs(self) -> int:
        """Episodes in the whole grid."""
        return len(self.cells()) * self.seeds

    def world_config(self, cell: Cell) -> WorldConfig:
        """The world of a cell (definition's world overrides, swarm size, duration, range,
        messages; ``arena_side_m = "auto"`` resolved for the cell's N)."""
        return WorldConfig(**self._world_fields(cell.n_robots), duration_s=self.duration_s,
                           comm_range_m=cell.comm_range_m, message_model=cell.message_model)

    def _world_fields(self, n_robots: int | None) -> dict[str, Any]:
        world = dict(self.world)
        if n_robots is not None:
            world["n_robots"] = n_robots
        if "arena_side_m" in world:
            world["arena_side_m"] = resolve_arena_side(
                world["arena_side_m"], world.get("n_robots", WorldConfig.n_robots),
                "[world] arena_side_m")
        return world

    def policy_kwargs(self, cell: Cell) -> dict[str, Any]:
        """Options passed to make_policy for a cell (none for learned policies)."""
        if cell.algorithm.startswith(SB3_PREFIX) or cell.algorithm not in POLICIES:
            return {}  # learned policies and plug-ins are built with no options
        return {**dict(self.policy), "sigma_exp": cell.resolved_sigma_exp}

    # ----- variants, identity
    def quick_variant(self) -> ExperimentDefinition:
        """The documented smaller grid: quick.seeds seeds, w step quick.w_step (ranges only),
        quick.duration_s long runs; never larger than the full grid."""
        if self.variant == "quick":
            return self
        q = self.quick
        w, w_range = self.w, self.w_range
        if w_range is not None and q.w_step > w_range[2]:
            w_range = (w_range[0], w_range[1], q.w_step)
            w = expand_range(*w_range)
        return replace(self, seeds=min(self.seeds, q.seeds), w=w, w_range=w_range,
                       duration_s=min(self.duration_s, q.duration_s), variant="quick")

    def with_seeds(self, seeds: int) -> ExperimentDefinition:
        """The same grid with another number of seeds per cell."""
        return replace(self, seeds=seeds)

    def results_key(self) -> dict[str, Any]:
        """Every field that changes the results table (what :meth:`hash` covers)."""
        d = {k: v for k, v in asdict(self).items() if k not in ("title", "paper", "figures", "quick")}
        if self.n_robots == (None,):  # no swarm-size axis: the key (hash) of older definitions
            del d["n_robots"]
        if not self.two_groups:
            del d["two_groups"]
        d["schema_version"] = SCHEMA_VERSION
        return json.loads(json.dumps(d))

    def hash(self) -> str:
        """16 hex digits of SHA-256 over :meth:`results_key` as canonical JSON."""
        text = json.dumps(self.results_key(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-able dict; :func:`from_dict` inverts it."""
        return json.loads(json.dumps(asdict(self)))


def expand_range(start: float, stop: float, step: float) -> tuple[float, ...]:
    """start, start + step, ... up to stop inclusive, rounded to 10 decimals (0.02 steps give
    exactly 0.5, 0.52, ...)."""
    check_range("w step", step, 0, lo_open=True)
    n = math.floor((stop - start) / step + 1e-9)
    return tuple(round(start + k * step, 10) for k in range(n + 1))


def from_dict(d: dict[str, Any]) -> ExperimentDefinition:
    """Rebuild a definition from :meth:`ExperimentDefinition.to_dict` output."""
    kw = dict(d)
    for k in (*_GRID_KEYS,):
        if k in kw:  # n_robots is absent from definitions written before it existed
            kw[k] = tuple(kw[k])
    kw["world"] = tuple(tuple(p) for p in kw.get("world", ()))
    kw["policy"] = tuple(tuple(p) for p in kw.get("policy", ()))
    kw["figures"] = tuple(tuple(p) for p in kw.get("figures", ()))
    kw["quick"] = QuickSettings(**kw.get("quick", {}))
    if kw.get("w_range") is not None:
        kw["w_range"] = tuple(kw["w_range"])
    return ExperimentDefinition(**kw)


def parse_definition(data: dict[str, Any], source: str = "definition") -> ExperimentDefinition:
    """A definition from the TOML structure (a dict); ``source`` names it in errors."""
    unknown = set(data) - _TOP_KEYS
    if unknown:
        raise ValueError(f"{source}: unknown keys {sorted(unknown)}; allowed: {sorted(_TOP_KEYS)}")
    grid = dict(data.get("grid", {}))
    bad = set(grid) - set(_GRID_KEYS)
    if bad:
        raise ValueError(f"{source}: unknown grid axes {sorted(bad)}; allowed: {list(_GRID_KEYS)}")
    for k in ("id",):
        if k not in data:
            raise ValueError(f"{source}: missing key {k!r}")
    for k in ("scenario", "algorithm"):
        if k not in grid:
            raise ValueError(f"{source}: missing grid axis {k!r}")
    if "reproduce" in data:  # which shipped files `swarm-ta reproduce` runs; not a definition field
        check_range(f"{source}: reproduce", data["reproduce"], 1, integer=True)
    kw: dict[str, Any] = {k: data[k] for k in ("id", "title", "paper", "seeds", "seed_offset",
                                               "duration_s") if k in data}
    w = grid.pop("w", [0.5])
    if isinstance(w, dict):
        if set(w) != {"start", "stop", "step"}:
            raise ValueError(f"{source}: grid.w as a table needs exactly start, stop, step; got {sorted(w)}")
        kw["w_range"] = (float(w["start"]), float(w["stop"]), float(w["step"]))
        kw["w"] = expand_range(*kw["w_range"])
    else:
        kw["w"] = tuple(_as_list(w, "grid.w", source))
    for k, v in grid.items():
        kw[k] = tuple(_as_list(v, f"grid.{k}", source))
    kw["world"] = tuple(sorted(dict(data.get("world", {})).items()))
    kw["policy"] = tuple(sorted(dict(data.get("policy", {})).items()))
    record = dict(data.get("record", {}))
    kw["genome_runs"], kw["two_groups"] = record.get("genome_runs", 0), record.get("two_groups", False)
    kw["figures"] = tuple((str(k), str(v)) for k, v in dict(data.get("figures", {})).items())
    try:
        kw["quick"] = QuickSettings(**dict(data.get("quick", {})))
    except TypeError as exc:
        raise ValueError(f"{source}: bad [quick] table ({exc}); keys: seeds, w_step, duration_s") from None
    return ExperimentDefinition(**kw)


def _as_list(v: Any, name: str, source: str) -> list[Any]:
    if not isinstance(v, list) or not v:
        raise ValueError(f"{source}: {name} must be a non-empty list, got {v!r}")
    return v


def _validate(d: ExperimentDefinition) -> None:
    if not isinstance(d.id, str) or not _ID_RE.match(d.id):
        raise ValueError(f"id must match [A-Za-z0-9_-]+, got {d.id!r}")
    check_range("seeds", d.seeds, 1, integer=True)
    check_range("seed_offset", d.seed_offset, 0, integer=True)
    check_range("duration_s", d.duration_s, 0, lo_open=True)
    check_range("record.genome_runs", d.genome_runs, 0, d.seeds, integer=True)
    if not isinstance(d.two_groups, bool):
        raise ValueError(f"record.two_groups must be true or false, got {d.two_groups!r}")
    known_scen = scenario_names()
    for s in d.scenario:
        if s not in known_scen:
            raise ValueError(f"grid.scenario: unknown scenario {s!r}; known: {', '.join(known_scen)}")
    for a in d.algorithm:
        if not isinstance(a, str) or not (a in POLICIES or a.startswith(SB3_PREFIX)
                                          or is_plugin_name(a)):
            raise ValueError(f"grid.algorithm: unknown algorithm {a!r}; known: "
                             f"{', '.join(POLICIES)}, sb3:MODEL.zip, package.module:factory, "
                             "or a swarm_ta.policies entry-point name")
        if a not in POLICIES and any(s != TABLE2 for s in d.sigma_exp):
            raise ValueError(f"grid.algorithm {a!r} is a learned policy or plug-in: it takes no "
                             "sigma_exp; use sigma_exp = [\"table2\"] or a separate definition")
    for w in d.w:
        check_range("grid.w", w, 0.0, 1.0)
    for s in d.sigma_exp:
        if s != TABLE2:
            check_range("grid.sigma_exp (or \"table2\")", s, 0.0, 1.0, lo_open=True)
    for c in d.comm_range_m:
        check_range("grid.comm_range_m", c, 0.0)
    for n in d.noise_std:
        if n != SCENARIO_NOISE:
            check_range("grid.noise_std (or \"scenario\")", n, 0.0)
    for m in d.message_model:
        if m not in MESSAGE_MODELS:
            raise ValueError(f"grid.message_model must be one of {MESSAGE_MODELS}, got {m!r}")
    for n in d.n_robots:
        if n is not None:
            check_range("grid.n_robots", n, 1, integer=True)
    if d.n_robots != (None,) and "n_robots" in dict(d.world):
        raise ValueError("[world] n_robots and grid.n_robots both set the swarm size: keep one")
    for k in _GRID_KEYS:
        vals = getattr(d, k)
        if len(set(vals)) != len(vals):
            raise ValueError(f"grid.{k} has repeated values: {list(vals)}")
    world = dict(d.world)
    reserved = _WORLD_RESERVED & set(world)
    if reserved:
        raise ValueError(f"[world] may not set {sorted(reserved)}: use duration_s and the grid axes")
    allowed = {f.name for f in fields(WorldConfig)}
    if set(world) - allowed:
        raise ValueError(f"[world]: unknown fields {sorted(set(world) - allowed)}; "
                         f"allowed: {sorted(allowed)}")
    for n in d.n_robots:
        WorldConfig(**d._world_fields(n), duration_s=d.duration_s)  # validates the values
    for name, kind in d.figures:
        if kind not in FIGURE_KINDS:
            raise ValueError(f"figures.{name}: unknown figure kind {kind!r}; "
                             f"known: {', '.join(FIGURE_KINDS)}")
    check_range("quick.seeds", d.quick.seeds, 1, integer=True)
    check_range("quick.w_step", d.quick.w_step, 0, 1, lo_open=True)
    check_range("quick.duration_s", d.quick.duration_s, 0, lo_open=True)
    if d.variant not in ("full", "quick"):
        raise ValueError(f"variant must be 'full' or 'quick', got {d.variant!r}")


# the shipped definitions (defs/*.toml) and the loader live in .shipped; re-exported here
from benchmarks.experiments.shipped import (  # noqa: E402  (shipped imports parse_definition)
    EXPERIMENT_IDS,
    builtin_definitions,
    load_definition,
    shipped_ids,
)

__all__ = ["EXPERIMENT_IDS", "Cell", "ExperimentDefinition", "QuickSettings", "builtin_definitions",
           "expand_range", "from_dict", "load_definition", "parse_definition", "shipped_ids"]
