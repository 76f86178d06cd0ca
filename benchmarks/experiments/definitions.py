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
    two_groups = false                  # a 0/1 column: final genomes split in two groups
                                        # (swarm_ta_env.sim.metrics.two_groups)
    derived = []                        # per-run measures (benchmarks.experiments.measures)

    [arms.NAME]                         # optional axis of named world / policy / landscape
    world = { inbox_capacity = 2 }      # overrides (ablations); cell ids end in /arm=NAME
    policy = { affinity_scale = 0.1 }
    landscape = { f = [[0.35, 0.2, 1.0]], g = [[0.65, 0.2, 1.0]] }   # (centre, width, weight)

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
import tomllib
from dataclasses import asdict, dataclass, field, replace
from importlib import resources
from pathlib import Path
from typing import Any

from agents.registry import POLICIES, SB3_PREFIX
from agents.rule_based import DEFAULT_SIGMA_EXP
from benchmarks.experiments.measures import parse_arms
from benchmarks.experiments.validation import (
    GRID_KEYS,
    ID_RE,
    SCENARIO_NOISE,
    TABLE2,
    validate_definition,
)
from swarm_ta_env.config import WorldConfig, check_range, resolve_arena_side

SCHEMA_VERSION = 1  # bump when the meaning of a results row changes
_TOP_KEYS = {"id", "title", "paper", "reproduce", "seeds", "seed_offset", "duration_s", "grid", "world",
             "policy", "record", "figures", "quick", "arms"}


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
    arm: str = ""

    @property
    def cell_id(self) -> str:
        """Readable unique key, e.g.
        ``scenario1/baseline_ee/w=0.5/sigma=table2/comm=0.5/noise=scenario/inbox`` (then
        ``/arm=NAME`` in a definition with arms; ``/N=1000`` before it with a ``grid.n_robots``
        axis)."""
        return (f"{self.scenario}/{self.algorithm}/w={self.w:g}/sigma={_setting_text(self.sigma_exp)}/"
                f"comm={self.comm_range_m:g}/noise={_setting_text(self.noise_std)}/{self.message_model}"
                + ("" if self.n_robots is None else f"/N={self.n_robots}")
                + (f"/arm={self.arm}" if self.arm else ""))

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
    arms: tuple[tuple[str, str], ...] = ()  # (name, canonical JSON of its table), in order
    derived: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        validate_definition(self)
        for k in ("w", "comm_range_m"):
            object.__setattr__(self, k, tuple(float(v) for v in getattr(self, k)))
        object.__setattr__(self, "n_robots", tuple(None if n is None else int(n) for n in self.n_robots))
        for k, keep in (("sigma_exp", TABLE2), ("noise_std", SCENARIO_NOISE)):
            object.__setattr__(self, k, tuple(v if v == keep else float(v) for v in getattr(self, k)))
        object.__setattr__(self, "duration_s", float(self.duration_s))

    # ----- grid
    def cells(self) -> list[Cell]:
        """Every cell in canonical order (the product of the axes, scenario outermost)."""
        axes = [getattr(self, k) for k in GRID_KEYS] + [[a for a, _ in self.arms] or [""]]
        return [Cell(i, *combo) for i, combo in enumerate(itertools.product(*axes))]

    def arm_table(self, arm: str) -> dict[str, Any]:
        """The overrides of an arm (``{}`` for the no-arm cell)."""
        return json.loads(dict(self.arms)[arm]) if arm else {}

    @property
    def seed_list(self) -> list[int]:
        """The seeds of every cell."""
        return list(range(self.seed_offset, self.seed_offset + self.seeds))

    @property
    def n_runs(self) -> int:
        """Episodes in the whole grid."""
        return len(self.cells()) * self.seeds

    def world_config(self, cell: Cell) -> WorldConfig:
        """The world of a cell (definition's and arm's world overrides, swarm size, duration,
        range, messages; ``arena_side_m = "auto"`` resolved for the cell's N)."""
        return WorldConfig(**self.world_fields(cell.n_robots, self.arm_table(cell.arm).get("world", {})),
                           duration_s=self.duration_s, comm_range_m=cell.comm_range_m,
                           message_model=cell.message_model)

    def world_fields(self, n_robots: int | None, overrides: dict[str, Any] | None = None) -> dict[str, Any]:
        """The [world] table (with ``overrides``) for swarm size ``n_robots`` (None: the
        table's), its ``arena_side_m = "auto"`` resolved to a side in m."""
        world = {**dict(self.world), **(overrides or {})}
        if n_robots is not None:
            world["n_robots"] = n_robots
        if "arena_side_m" in world:
            world["arena_side_m"] = resolve_arena_side(
                world["arena_side_m"], world.get("n_robots", WorldConfig.n_robots), "[world] arena_side_m")
        return world

    def policy_kwargs(self, cell: Cell) -> dict[str, Any]:
        """Options passed to make_policy for a cell (none for learned policies)."""
        if cell.algorithm.startswith(SB3_PREFIX) or cell.algorithm not in POLICIES:
            return {}  # learned policies and plug-ins are built with no options
        return {**dict(self.policy), **self.arm_table(cell.arm).get("policy", {}),
                "sigma_exp": cell.resolved_sigma_exp}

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
        d["schema_version"] = SCHEMA_VERSION
        for k in ("arms", "derived", "two_groups"):  # absent when unused: older definitions
            if not d[k]:                             # keep their hash
                del d[k]
        if self.n_robots == (None,):  # no swarm-size axis
            del d["n_robots"]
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
    for k in (*GRID_KEYS,):
        if k in kw:  # n_robots is absent from definitions written before it existed
            kw[k] = tuple(kw[k])
    kw["world"] = tuple(tuple(p) for p in kw.get("world", ()))
    kw["policy"] = tuple(tuple(p) for p in kw.get("policy", ()))
    kw["figures"] = tuple(tuple(p) for p in kw.get("figures", ()))
    kw["arms"] = tuple(tuple(p) for p in kw.get("arms", ()))
    kw["derived"] = tuple(kw.get("derived", ()))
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
    bad = set(grid) - set(GRID_KEYS)
    if bad:
        raise ValueError(f"{source}: unknown grid axes {sorted(bad)}; allowed: {list(GRID_KEYS)}")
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
    kw["arms"], kw["derived"] = parse_arms(data, source)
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


def load_definition(id_or_path: str | Path) -> ExperimentDefinition:
    """A shipped definition by id (``"w_sweep_s1"``) or a TOML file path."""
    text, source = _definition_text(id_or_path)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{source}: not valid TOML ({exc})") from None
    return parse_definition(data, source)


def _shipped_tables() -> dict[str, dict[str, Any]]:
    """The TOML table of every shipped ``defs/<id>.toml``, by id (its file name)."""
    out = {}
    for p in sorted(resources.files("benchmarks.experiments").joinpath("defs").iterdir(),
                    key=lambda p: p.name):
        if p.name.endswith(".toml"):
            data = tomllib.loads(p.read_text())
            if data.get("id") != p.name[:-5]:
                raise ValueError(f"defs/{p.name}: its id {data.get('id')!r} differs from its file name")
            out[p.name[:-5]] = data
    return out


def _reproduction_ids() -> tuple[str, ...]:
    """Ids of the shipped definitions with a ``reproduce`` position, in that order."""
    order = {i: t["reproduce"] for i, t in _shipped_tables().items() if "reproduce" in t}
    if len(set(order.values())) != len(order):
        raise ValueError(f"shipped definitions share a reproduce position: {order}")
    return tuple(sorted(order, key=order.__getitem__))


# the experiments of `swarm-ta reproduce` (SPEC section 7), in order: from defs/, nowhere else
EXPERIMENT_IDS: tuple[str, ...] = _reproduction_ids()


def shipped_ids() -> list[str]:
    """Ids of every shipped definition: the reproduction's (:data:`EXPERIMENT_IDS`), then the
    extras (e.g. ``sigma_sweep_clip``: Table 1 with clipped instead of truncated mutations)."""
    return [*EXPERIMENT_IDS, *(i for i in _shipped_tables() if i not in EXPERIMENT_IDS)]


def _definition_text(id_or_path: str | Path) -> tuple[str, str]:
    name = str(id_or_path)
    if ID_RE.match(name) and name in shipped_ids():
        return resources.files("benchmarks.experiments").joinpath(f"defs/{name}.toml").read_text(), name
    path = Path(name)
    if not path.is_file():
        raise ValueError(f"{name!r} is neither a shipped experiment id ({', '.join(shipped_ids())}) "
                         "nor an existing TOML file")
    return path.read_text(), str(path)


def builtin_definitions() -> list[ExperimentDefinition]:
    """The experiments of ``swarm-ta reproduce`` (SPEC section 7), in order."""
    return [load_definition(i) for i in EXPERIMENT_IDS]
