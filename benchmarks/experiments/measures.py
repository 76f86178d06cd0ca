"""Per-run measures for the ablations, computed where a run ran from its recorded series or
genomes (so only scalars reach the results table), and the parsing of definition arms.

``[record] derived = ["convergence", "groups"]`` in a definition adds these columns:

- ``convergence`` (from the F, L, G series, every tick): the first time (s) at which a
  quantity Q reaches Q(0) + q (Q_ref - Q(0)):
  ``conv_f90`` / ``conv_f95`` / ``conv_f99`` (Q = F, Q_ref = its peak, q = 0.9 / 0.95 / 0.99;
  ``conv_f95`` is SPEC section 5's ``convergence_time``); ``conv_smooth95`` (Q = F averaged
  over a trailing 1 s window); ``conv_final95`` (Q = F, Q_ref = the mean of F over the last
  10 s instead of its peak); ``conv_l95`` / ``conv_g95`` (Q = L or G alone).
- ``groups`` (from every genome x_n(t)): "two groups" is the project's one definition,
  :func:`swarm_ta_env.sim.metrics.two_groups` (the best two-group split explains >= 80% of the
  genome variance, the smaller group holds >= 10% of the robots, the means are >= 0.2 apart,
  each group's std is <= 0.1).
  Columns: ``two_groups_final`` (1/0 on the final genomes), ``largest_gap_final`` (the largest
  gap between consecutive sorted genomes with at least GROUP_MIN = 2 robots on each side, a
  description of the spread), ``split_time_frac`` (fraction of the
  1 s samples of the episode's second half with two groups), ``collapsed`` (1 when the run
  had two groups at some 1 s sample from t = COLLAPSE_FROM_S = 5 s on and ends without), and
  the group tenure: each robot is labelled low / high by the boundary b between f's two
  highest optima with a hysteresis of TENURE_BAND = 0.1 (a robot moves to "high" when
  x > b + 0.1 and to "low" when x < b - 0.1); ``excursions_per_min`` counts every label change
  per robot-minute; a *lasting* switch is one whose new label holds for at least MIN_DWELL_S =
  1 s (shorter excursions, e.g. a copied genome dropped at the next loop, are ignored):
  ``group_switches_per_min`` (lasting switches per robot-minute) and ``group_tenure_s`` (mean
  length, s, of a robot's stretches in one group between lasting switches: robot-time /
  stretches).
"""

from __future__ import annotations

import json
import re
from collections.abc import Callable
from dataclasses import fields
from typing import Any

import numpy as np

from swarm_ta_env.sim.metrics import two_groups

GROUP_MIN = 2
TENURE_BAND = 0.1
MIN_DWELL_S = 1.0
COLLAPSE_FROM_S = 5.0
SMOOTH_S = 1.0
FINAL_WINDOW_S = 10.0
ARM_KEYS = ("world", "policy", "landscape")


# ----------------------------------------------------------------------------- groups
def largest_gap(genomes: np.ndarray, min_size: int = GROUP_MIN) -> np.ndarray:
    """Largest gap between consecutive sorted genomes (last axis = robots) that leaves at
    least ``min_size`` robots on each side; 0 when the population is too small."""
    x = np.sort(np.asarray(genomes, dtype=np.float64), axis=-1)
    n = x.shape[-1]
    if n < 2 * min_size:
        return np.zeros(x.shape[:-1])
    gaps = np.diff(x, axis=-1)[..., min_size - 1:n - min_size]
    return gaps.max(axis=-1)


def group_boundary(f: Callable[[np.ndarray], np.ndarray]) -> float:
    """The genome of f's lowest point between its two highest local maxima on [0, 1] (grid of
    1001 points); 0.5 when f has fewer than two local maxima."""
    grid = np.linspace(0.0, 1.0, 1001)
    v = np.asarray(f(grid), dtype=np.float64)
    inner = np.flatnonzero((v[1:-1] > v[:-2]) & (v[1:-1] >= v[2:])) + 1
    peaks = [i for i in (0, len(v) - 1) if v[i] > v[1 if i == 0 else -2]] + list(inner)
    if len(peaks) < 2:
        return 0.5
    a, b = sorted(sorted(peaks, key=lambda i: -v[i])[:2])
    return float(grid[a + int(np.argmin(v[a:b + 1]))])


def group_labels(traj: np.ndarray, boundary: float, band: float = TENURE_BAND) -> np.ndarray:
    """Low (0) / high (1) label of each robot at each time of ``traj`` float[T, N], with
    hysteresis: the label changes only when x crosses boundary +- band."""
    traj = np.asarray(traj, dtype=np.float64)
    lab = np.empty(traj.shape, dtype=np.int8)
    cur = (traj[0] > boundary).astype(np.int8)
    for t in range(traj.shape[0]):
        cur = np.where(traj[t] > boundary + band, 1, np.where(traj[t] < boundary - band, 0, cur))
        lab[t] = cur
    return lab


def lasting_switches(labels: np.ndarray, min_dwell: int) -> int:
    """Lasting label changes of one robot's label sequence: a stretch of another label counts
    as a switch only if it lasts at least ``min_dwell`` samples; shorter excursions (including
    a short final stretch) are ignored and the robot is taken to stay in its group."""
    change = np.flatnonzero(np.diff(labels)) + 1
    starts = np.concatenate([[0], change])
    lengths = np.diff(np.concatenate([starts, [len(labels)]]))
    current, count = labels[0], 0
    for st, ln in zip(starts, lengths, strict=True):
        if labels[st] != current and ln >= min_dwell:
            current, count = labels[st], count + 1
    return count


def tenure(traj: np.ndarray, dt: float, boundary: float, band: float = TENURE_BAND,
           min_dwell_s: float = MIN_DWELL_S) -> tuple[float, float, float]:
    """(excursions per robot-minute, lasting switches per robot-minute, mean stretch in one
    group in s) of one run's genome trajectory float[T, N] sampled every ``dt`` seconds."""
    lab = group_labels(traj, boundary, band)
    n = traj.shape[1]
    minutes = n * (traj.shape[0] - 1) * dt / 60.0
    raw = int(np.abs(np.diff(lab, axis=0)).sum())
    dwell = max(1, round(min_dwell_s / dt))
    lasting = sum(lasting_switches(lab[:, i], dwell) for i in range(n))
    return raw / minutes, lasting / minutes, 60.0 * minutes / (lasting + n)


def group_measures(genomes: np.ndarray, dt: float, boundary: float) -> dict[str, np.ndarray]:
    """The ``groups`` columns for genome trajectories float[runs, T, N] sampled every dt."""
    runs = genomes.shape[0]
    step = max(1, round(1.0 / dt))
    samples = genomes[:, ::step]
    split = two_groups(samples)
    half = split[:, samples.shape[1] // 2:]
    final = genomes[:, -1]
    ten = np.array([tenure(genomes[r], dt, boundary) for r in range(runs)]).reshape(runs, 3)
    late = split[:, round(COLLAPSE_FROM_S):]
    return {"two_groups_final": two_groups(final).astype(np.float64),
            "largest_gap_final": largest_gap(final),
            "split_time_frac": half.mean(axis=1),
            "collapsed": (late.any(axis=1) & ~two_groups(final)).astype(np.float64),
            "excursions_per_min": ten[:, 0], "group_switches_per_min": ten[:, 1],
            "group_tenure_s": ten[:, 2]}


# ----------------------------------------------------------------------------- convergence
def first_reach(q: np.ndarray, ref: np.ndarray, fraction: float, dt: float) -> np.ndarray:
    """Per row of q float[runs, T]: first time (s) with q >= q(0) + fraction (ref - q(0));
    NaN when never reached."""
    thr = q[:, 0] + fraction * (ref - q[:, 0])
    hit = q >= thr[:, None] - 1e-12
    return np.where(hit.any(axis=1), np.argmax(hit, axis=1) * dt, np.nan)


def convergence_measures(series: np.ndarray, dt: float) -> dict[str, np.ndarray]:
    """The ``convergence`` columns for series float[runs, 4, T] (F, L, G, xbar per tick)."""
    f, lo, g = series[:, 0], series[:, 1], series[:, 2]
    k = max(1, round(SMOOTH_S / dt))
    c = np.cumsum(np.pad(f, ((0, 0), (1, 0))), axis=1)
    idx = np.arange(f.shape[1])
    smooth = (c[:, idx + 1] - c[:, np.maximum(idx + 1 - k, 0)]) / np.minimum(idx + 1, k)
    last = max(1, round(FINAL_WINDOW_S / dt))
    out = {f"conv_f{int(q * 100)}": first_reach(f, f.max(axis=1), q, dt) for q in (0.9, 0.95, 0.99)}
    out["conv_smooth95"] = first_reach(smooth, smooth.max(axis=1), 0.95, dt)
    out["conv_final95"] = first_reach(f, f[:, -last:].mean(axis=1), 0.95, dt)
    out["conv_l95"] = first_reach(lo, lo.max(axis=1), 0.95, dt)
    out["conv_g95"] = first_reach(g, g.max(axis=1), 0.95, dt)
    return out


DERIVED = ("convergence", "groups")


def derived_measures(kinds: tuple[str, ...], res: Any, dt: float,
                     f: Callable[[np.ndarray], np.ndarray]) -> dict[str, np.ndarray]:
    """Every column asked for by ``kinds`` from an :class:`agents.loop.EpisodeResults` that
    recorded its series (convergence) and genomes (groups)."""
    out: dict[str, np.ndarray] = {}
    if "convergence" in kinds:
        out.update(convergence_measures(res.series, dt))
    if "groups" in kinds:
        out.update(group_measures(res.genomes, dt, group_boundary(f)))
    return out


# ----------------------------------------------------------------------------- arms
def parse_arms(data: dict[str, Any], source: str) -> tuple[tuple[tuple[str, str], ...], tuple[str, ...]]:
    """(arms as (name, canonical JSON), derived measure names) from a definition's TOML dict."""
    record = dict(data.get("record", {}))
    derived = record.get("derived", [])
    if not isinstance(derived, list):
        raise ValueError(f"{source}: record.derived must be a list of names, got {derived!r}")
    arms = []
    for name, table in dict(data.get("arms", {})).items():
        if not isinstance(table, dict) or set(table) - set(ARM_KEYS):
            raise ValueError(f"{source}: arms.{name} must be a table with keys among {list(ARM_KEYS)}")
        arms.append((str(name), json.dumps(table, sort_keys=True)))
    return tuple(arms), tuple(derived)


def validate_arms(d: Any, id_re: re.Pattern[str], reserved: set[str]) -> None:
    """Raise ValueError for unknown derived measures or an arm whose overrides are invalid."""
    from agents.registry import POLICIES
    from swarm_ta_env.config import WorldConfig
    from swarm_ta_env.scenarios import GaussianMixture

    for k in d.derived:
        if k not in DERIVED:
            raise ValueError(f"record.derived: unknown measure {k!r}; known: {', '.join(DERIVED)}")
    allowed = {f.name for f in fields(WorldConfig)} - reserved
    for name, _ in d.arms:
        if not id_re.match(name):
            raise ValueError(f"arms: name must match [A-Za-z0-9_-]+, got {name!r}")
        arm = d.arm_table(name)
        world = {**dict(d.world), **arm.get("world", {})}
        if set(world) - allowed:
            raise ValueError(f"arms.{name}.world: unknown or reserved fields "
                             f"{sorted(set(world) - allowed)}; allowed: {sorted(allowed)}")
        for n in d.n_robots:  # "auto" arena sides resolved for each swarm size
            WorldConfig(**d.world_fields(n, arm.get("world", {})), duration_s=d.duration_s)
        for alg in d.algorithm:
            if alg in POLICIES:
                POLICIES[alg](**{**dict(d.policy), **arm.get("policy", {})})
        for key, bumps in arm.get("landscape", {}).items():
            if key not in ("f", "g"):
                raise ValueError(f"arms.{name}.landscape: keys are f and g, got {key!r}")
            GaussianMixture.of(*[tuple(b) for b in bumps])


def arm_scenario(scen: Any, arm: dict[str, Any], arm_name: str) -> Any:
    """The cell's scenario with an arm's landscape override (f and / or g as bump lists)."""
    land = arm.get("landscape")
    if not land:
        return scen
    from swarm_ta_env.scenarios import GaussianMixture, Scenario

    f = GaussianMixture.of(*map(tuple, land["f"])) if "f" in land else scen.f
    g = GaussianMixture.of(*map(tuple, land["g"])) if "g" in land else scen.g
    return Scenario(f"{scen.name}+{arm_name}", f, g, scen.noise_std,
                    f"{scen.description}; ablation arm {arm_name}", True)
