"""One experiment cell from option values, and a run's outputs: the library side of ``swarm-ta run``,
``swarm-ta animate``, the leaderboard's policy check and the trainers' summary line (the
command line only parses and calls these).

Every function takes plain values; a bad value raises ``ValueError`` naming the option the user
typed (``--n-robots``, ``--sigma-exp``, ``--out``, ...), which the ``swarm-ta`` dispatcher prints
on one line with exit status 2.
"""

from __future__ import annotations

import math
import zipfile
from pathlib import Path
from typing import Any

from agents.base import Policy
from agents.loop import EpisodeResults, run_episodes
from agents.registry import SB3_PREFIX, make_policy, policy_names
from swarm_ta_env.config import WorldConfig, check_range, resolve_arena_side
from swarm_ta_env.files import atomic_path
from swarm_ta_env.scenarios import Scenario, make_scenario
from swarm_ta_env.sim import layout as L
from swarm_ta_env.sim.metrics import METRIC_NAMES

ROW_FORMATS = (".csv", ".parquet")
FIGURE_FORMATS = (".png", ".pdf", ".svg")
# option (as a keyword of world_from_options) -> WorldConfig field
WORLD_OPTIONS = {"n_robots": "n_robots", "comm_range": "comm_range_m", "dt": "dt_s",
                 "duration": "duration_s", "message_model": "message_model", "control": "control"}


# ---------------------------------------------------------------------------- the cell
def world_from_options(*, n_robots: int | None = None, comm_range: float | None = None,
                       dt: float | None = None, duration: float | None = None,
                       message_model: str | None = None, control: str | None = None,
                       arena_side: str | float | None = None) -> WorldConfig:
    """The :class:`WorldConfig` of the given options (None keeps the default): ``comm_range``
    and ``arena_side`` in m (or ``"auto"``: the paper's density at any N), ``dt`` and ``duration``
    in s. A bad value raises ValueError naming the option (``--n-robots``, ...)."""
    given = {"n_robots": n_robots, "comm_range": comm_range, "dt": dt, "duration": duration,
             "message_model": message_model, "control": control}
    changes: dict[str, Any] = {WORLD_OPTIONS[k]: v for k, v in given.items() if v is not None}
    if arena_side is not None:
        n = changes.get("n_robots", WorldConfig.n_robots)
        check_range("--n-robots", n, 1, integer=True)
        changes["arena_side_m"] = resolve_arena_side(arena_side, int(n), "--arena-side")
    try:
        return WorldConfig(**changes)
    except ValueError as exc:
        msg = str(exc)
        for option, field in WORLD_OPTIONS.items():
            if msg.startswith(field):
                raise ValueError(f"--{option.replace('_', '-')}: {msg}") from None
        raise


def scenario_from_options(name: str, noise: float | None = None) -> Scenario:
    """The built-in scenario ``name`` with the measurement-noise std ``noise`` (None: the
    scenario's own) applied."""
    if noise is not None:
        check_range("--noise", noise, 0)
    return make_scenario(name, noise_std=noise)


def policy_from_options(algorithm: str, sigma_exp: float | None = None) -> Policy:
    """The policy named ``algorithm`` (a built-in name, ``sb3:MODEL.zip`` passed to the registry
    as is, a plug-in ``package.module:factory`` or an installed ``swarm_ta.policies`` name), with
    the mutation std ``sigma_exp`` (rule-based algorithms only; None: the paper's Table 2 value).
    A model or plug-in that cannot be loaded raises ValueError naming it."""
    kwargs = {} if sigma_exp is None else {"sigma_exp": sigma_exp}
    if kwargs and algorithm not in policy_names():  # sb3: models and plug-ins take none
        raise ValueError(f"--sigma-exp applies to the rule-based algorithms only, not {algorithm!r}")
    try:
        return make_policy(algorithm, **kwargs)
    except (ImportError, OSError, zipfile.BadZipFile) as exc:
        raise ValueError(f"cannot load algorithm {algorithm!r}: {exc}") from None
    except ValueError as exc:
        if str(exc).startswith("sigma_exp"):
            raise ValueError(f"--sigma-exp: {exc}") from None
        raise


def check_output(option: str, path: str, allowed: tuple[str, ...]) -> Path:
    """``path`` as a Path, after checking its extension and that its directory exists."""
    p = Path(path)
    if p.suffix.lower() not in allowed:
        raise ValueError(f"{option} must end in {' or '.join(allowed)}, got {path!r}")
    if not p.parent.is_dir():
        raise ValueError(f"{option}: directory {str(p.parent)!r} does not exist")
    return p


def name_plugin_run(results: EpisodeResults, algorithm: str) -> None:
    """For a plug-in (neither a built-in name nor ``sb3:``), the algorithm string names the run
    in ``results.config``; the policy's own name is kept beside it as ``policy_name``."""
    if algorithm not in policy_names() and not algorithm.startswith(SB3_PREFIX):
        results.config = {**results.config, "algorithm": algorithm,
                          "policy_name": results.config.get("algorithm")}


# ---------------------------------------------------------------------------- a run's outputs
def run_metric_names(results: EpisodeResults) -> list[str]:
    """The metrics reported per run: SPEC section 5 metrics, plus optimality_gap if present."""
    return [k for k in (*METRIC_NAMES, "optimality_gap") if k in results.metrics]


def _finite_or_none(v: float) -> float | None:
    v = float(v)
    return v if math.isfinite(v) else None


def json_payload(results: EpisodeResults, seed_offset: int) -> dict[str, Any]:
    """``{"config", "runs", "summary"}`` with every NaN / inf replaced by None."""
    names = run_metric_names(results)
    config = {k: (_finite_or_none(v) if isinstance(v, float) else v)
              for k, v in results.config.items()}
    config.update(n_seeds=len(results.seeds), seed_offset=int(seed_offset))
    runs = [{"seed": int(s), **{k: _finite_or_none(results.metrics[k][i]) for k in names}}
            for i, s in enumerate(results.seeds)]
    summary = {k: {q: _finite_or_none(v) for q, v in ci.items()}
               for k, ci in results.summary().items()}
    return {"config": config, "runs": runs, "summary": summary}


def format_table(results: EpisodeResults) -> str:
    """A header line naming the settings, then one line per metric: mean and 95% CI."""
    c = results.config
    seeds = results.seeds
    header = (f"{c['algorithm']} on {c['scenario']} | w = {c['w']:g} | {len(seeds)} seeds "
              f"({seeds[0]}..{seeds[-1]}) | {c['duration_s']:g} s, dt {c['dt_s']:g} s | "
              f"N = {c['n_robots']} | comm {c['comm_range_m']:g} m | {c['message_model']}, "
              f"{c['control']} | noise {c['noise_std']:g}")
    if "sigma_exp" in c:
        header += f" | sigma_exp {c['sigma_exp']:g}"
    lines = [header, f"{'metric':<20}{'mean':>11}   95% CI"]
    for name, s in results.summary().items():
        lines.append(f"{name:<20}{s['mean']:>11.4f}   [{s['ci_low']:.4f}, {s['ci_high']:.4f}]")
    return "\n".join(lines)


def write_rows(results: EpisodeResults, path: Path) -> None:
    """One row per run (seed, metrics, settings) as CSV or Parquet, by ``path``'s extension,
    written to a temporary file and moved into place."""
    import pandas as pd

    check_output("--out", str(path), ROW_FORMATS)
    df = pd.DataFrame(results.rows())
    with atomic_path(path) as tmp:
        if path.suffix.lower() == ".csv":
            df.to_csv(tmp, index=False)
        else:
            df.to_parquet(tmp, index=False)


def write_trajectory(results: EpisodeResults, policy: Policy, scenario: Scenario, w: float,
                     world: WorldConfig, path: Path) -> int:
    """Re-run the first seed of ``results`` recording every genome and draw x_n(t) and xbar(t)
    against g's optimum (the paper's Fig. 8-9, :mod:`agents.plots`) into ``path``, written
    atomically; returns that seed."""
    first = run_episodes(policy, scenario, w, [results.seeds[0]], world, record_series=True,
                         record_genomes=True, optimality_gap=False)
    assert first.genomes is not None and first.series is not None
    title = f"{results.config['algorithm']} on {scenario.name}, w = {w:g}, seed {first.seeds[0]}"
    with atomic_path(path) as tmp:
        from agents.plots import plot_genome_trajectories  # matplotlib: only here

        plot_genome_trajectories(first.times_s, first.genomes[0], first.series[0, L.S_XBAR],
                                 scenario.g_optimum, title, path=tmp)
    return int(first.seeds[0])


def print_summary(summary: dict[str, object], as_json: bool) -> None:
    """A training command's one-line summary: one JSON object, or aligned ``name: value`` lines."""
    import json

    print(json.dumps(summary) if as_json else "\n".join(f"{k:>24}: {v}" for k, v in summary.items()))
