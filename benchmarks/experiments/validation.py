"""Checks of an experiment definition's values (:func:`validate_definition`) and the grid's
vocabulary, shared by :mod:`benchmarks.experiments.definitions` (which calls the check on every
definition it builds) and the modules that read definitions."""

from __future__ import annotations

import re
from dataclasses import fields
from typing import Any

from agents.plugins import is_plugin_name
from agents.registry import POLICIES, SB3_PREFIX
from benchmarks.experiments.figure_kinds import FIGURE_KINDS
from benchmarks.experiments.measures import validate_arms
from swarm_ta_env.config import MESSAGE_MODELS, WorldConfig, check_range
from swarm_ta_env.scenarios import scenario_names

TABLE2 = "table2"  # sigma_exp: the algorithm's Table-2 value
SCENARIO_NOISE = "scenario"  # noise_std: the scenario's own
ID_RE = re.compile(r"^[A-Za-z0-9_-]+$")
GRID_KEYS = ("scenario", "algorithm", "w", "sigma_exp", "comm_range_m", "noise_std",
             "message_model", "n_robots")
WORLD_RESERVED = {"duration_s", "comm_range_m", "message_model"}  # set by the grid and duration_s


def validate_definition(d: Any) -> None:
    """Raise ValueError naming the first bad field of an experiment definition ``d`` (an
    :class:`~benchmarks.experiments.definitions.ExperimentDefinition`) and its allowed values."""
    if not isinstance(d.id, str) or not ID_RE.match(d.id):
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
            raise ValueError(f"grid.message_model must be one of {', '.join(MESSAGE_MODELS)}, got {m!r}")
    for n in d.n_robots:
        if n is not None:
            check_range("grid.n_robots", n, 1, integer=True)
    if d.n_robots != (None,) and "n_robots" in dict(d.world):
        raise ValueError("[world] n_robots and grid.n_robots both set the swarm size: keep one")
    for k in GRID_KEYS:
        vals = getattr(d, k)
        if len(set(vals)) != len(vals):
            raise ValueError(f"grid.{k} has repeated values: {list(vals)}")
    world = dict(d.world)
    reserved = WORLD_RESERVED & set(world)
    if reserved:
        raise ValueError(f"[world] may not set {sorted(reserved)}: use duration_s and the grid axes")
    allowed = {f.name for f in fields(WorldConfig)}
    if set(world) - allowed:
        raise ValueError(f"[world]: unknown fields {sorted(set(world) - allowed)}; "
                         f"allowed: {sorted(allowed)}")
    for n in d.n_robots:  # validates the values ("auto" arena resolved for each size)
        WorldConfig(**d.world_fields(n), duration_s=d.duration_s)
    validate_arms(d, ID_RE, WORLD_RESERVED)
    for name, kind in d.figures:
        if kind not in FIGURE_KINDS:
            raise ValueError(f"figures.{name}: unknown figure kind {kind!r}; "
                             f"known: {', '.join(FIGURE_KINDS)}")
    check_range("quick.seeds", d.quick.seeds, 1, integer=True)
    check_range("quick.w_step", d.quick.w_step, 0, 1, lo_open=True)
    check_range("quick.duration_s", d.quick.duration_s, 0, lo_open=True)
    if d.variant not in ("full", "quick"):
        raise ValueError(f"variant must be 'full' or 'quick', got {d.variant!r}")

