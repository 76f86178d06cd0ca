"""``swarm-ta bench``: simulator throughput against the issues' targets.

``swarm-ta bench`` prints one table row per measurement (what, B, N, rate and unit, wall
seconds, target, met?); ``--json`` prints exactly one JSON object instead (``machine``,
``settings``, ``measurements``: the dicts of :mod:`benchmarks.throughput`) and nothing else on
stdout; ``--quick`` runs a reduced grid in a few seconds; ``--seconds S`` sets the minimum
wall time of each timed cell.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from typing import Any

from swarm_ta_env.config import check_range

JSON_KEYS = ("machine", "settings", "measurements")
MEASUREMENT_KEYS = ("name", "what", "path", "B", "N", "rate", "unit", "wall_s", "cpu_s", "target",
                    "target_kind", "met")


def register(subparsers: Any) -> None:
    """Add the ``bench`` subcommand to the ``swarm-ta`` parser."""
    p = subparsers.add_parser(
        "bench", help="measure simulator throughput (robot-ticks/s) against the targets",
        description="Throughput of the engine (tick-by-tick and fused paths), the bi-objective "
                    "EE policy, the PettingZoo env, and whole-experiment wall times.")
    p.add_argument("--json", action="store_true",
                   help="print one JSON object (machine info and every measurement) and nothing else")
    p.add_argument("--quick", action="store_true",
                   help="reduced grid (B in {1, 64}, N in {20, 200}, short cells): a few seconds")
    p.add_argument("--seconds", type=float, default=None, metavar="S",
                   help="minimum wall seconds per timed cell (default 1.5; 0.1 with --quick)")
    p.add_argument("--no-compile", action="store_true",
                   help="skip the cold-compilation measurement (10-40 s; never run with --quick)")
    p.set_defaults(func=run_bench)


def run_bench(args: argparse.Namespace) -> int:
    """Run the measurements and print them (table or JSON)."""
    from benchmarks.throughput import run_all

    if args.seconds is not None:
        check_range("--seconds", args.seconds, 0, 600)
    compile_cold = False if (args.no_compile or args.quick) else None
    bar = _ProgressBar()
    try:
        results = run_all(quick=args.quick, seconds=args.seconds, compile_cold=compile_cold,
                          progress=bar.step)
    finally:
        bar.close()
    if args.json:
        print(json.dumps(_json_safe(results), allow_nan=False))
    else:
        print(format_table(results))
    return 0


class _ProgressBar:
    """A tqdm bar on stderr (silent when stderr is not a terminal)."""

    def __init__(self) -> None:
        from tqdm import tqdm

        self._bar = tqdm(desc="bench", unit="cell", file=sys.stderr, disable=None, leave=False)
        self._started = False

    def step(self, label: str) -> None:
        if self._started:
            self._bar.update(1)
        self._started = True
        self._bar.set_postfix_str(label)

    def close(self) -> None:
        self._bar.close()


def _json_safe(value: Any) -> Any:
    """NaN and infinities become None (strict JSON); tuples become lists."""
    if isinstance(value, dict):
        return {str(k): _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if hasattr(value, "item") and not isinstance(value, (str, bytes)):  # numpy scalars
        return _json_safe(value.item())
    return value


def _num(v: float | None, unit: str = "") -> str:
    """3 significant digits (seconds >= 10: one decimal); "-" for None or a non-finite value."""
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    if unit == "s":
        return f"{v:.1f}" if v >= 10 else f"{v:.3g}"
    return f"{v:.3g}"


def _notes(m: dict[str, Any]) -> str:
    parts = []
    if m.get("available") is False:
        parts.append(f"unavailable ({m.get('reason', '')})")
    if "ticks" in m:
        parts.append(f"{m['ticks']} ticks")
    if "ns_per_robot_tick" in m:
        parts.append(f"{m['ns_per_robot_tick']:.0f} ns/robot-tick")
    if m.get("state_gb", 0) >= 0.1:
        parts.append(f"state {m['state_gb']:.1f} GB")
    if m.get("host_before") and m.get("host_after"):
        parts.append(f"host python loop {m['host_before']['python_ms']:.0f}/"
                     f"{m['host_after']['python_ms']:.0f} ms before/after")
    if "frames" in m:
        parts.append(f"{m['frames']} frames")
    if "guard_us" in m:
        parts.append(f"guard {m['guard_us']:.3g} us of a {m['step_us']:.3g} us step")
    if "policy_fraction" in m:
        parts.append(f"policy {100 * m['policy_fraction']:.0f}% of time")
    if m.get("wall_s") and m.get("cpu_s") and math.isfinite(m["cpu_s"]) and m["unit"] != "s":
        parts.append(f"cpu/wall {m['cpu_s'] / m['wall_s']:.2f}")
    if m.get("first_call_s") is not None:
        parts.append(f"first call {m['first_call_s']:.2g} s")
    if "episodes_per_s" in m:
        parts.append(f"{m['episodes_per_s']:.0f} episodes/s")
    if "parts_s" in m:
        parts.append(", ".join(f"{k} {v:.2g}" for k, v in m["parts_s"].items() if k != "total"))
    return "; ".join(parts)


def format_table(results: dict[str, Any]) -> str:
    """The readable table of :func:`benchmarks.throughput.run_all` results."""
    from benchmarks.throughput.harness import HOST_CHANGE_WARN, speed_change

    mach = results["machine"]
    head = (f"machine: {mach['cores']} cores ({mach['processor']}), numba {mach['numba']} with "
            f"{mach['numba_threads']} threads ({mach['numba_threading_layer']}), numpy {mach['numpy']}, "
            f"pettingzoo {mach['pettingzoo']}, python {mach['python']}; load average before/after "
            f"{mach['load_avg_before'][0]:.1f}/{mach['load_avg_1_5_15'][0]:.1f}"
            + (f"; peak RSS {mach['peak_rss_gb']:.1f} GB" if "peak_rss_gb" in mach else ""))
    before, after = mach.get("host_before"), mach.get("host_after")
    if before and after:
        head += (f"\nhost speed before/after (benchmarks.throughput.host_speed): python loop "
                 f"{before['python_ms']:.1f}/{after['python_ms']:.1f} ms, random read "
                 f"{before['read_ns']:.1f}/{after['read_ns']:.1f} ns")
    cols = ("what", "B", "N", "rate", "unit", "wall s", "target", "met?", "notes")
    rows = []
    for m in results["measurements"]:
        target = "-" if m["target"] is None else ("<= " if m["target_kind"] == "max" else ">= ") + _num(
            m["target"], m["unit"])
        met = "-" if m["met"] is None else ("yes" if m["met"] else "NO")
        b, n = ("-" if v is None else str(v) for v in (m["B"], m["N"]))
        rows.append((m["what"], b, n, _num(m["rate"], m["unit"]), m["unit"], _num(m["wall_s"], "s"),
                     target, met, _notes(m)))
    widths = [max([len(c), *(len(r[i]) for r in rows)]) for i, c in enumerate(cols)]  # rows may be none
    right = {1, 2, 3, 5}

    def line(cells: tuple[str, ...]) -> str:
        return "  ".join(c.rjust(w) if i in right else c.ljust(w)
                         for i, (c, w) in enumerate(zip(cells, widths, strict=True))).rstrip()

    out = [head, "", line(cols), line(tuple("-" * w for w in widths)), *map(line, rows)]
    busy = max(mach["load_avg_before"][0], mach["load_avg_1_5_15"][0])
    if mach["cores"] and busy > mach["cores"]:
        out += ["", f"warning: the load average ({busy:.1f}) exceeded the {mach['cores']} cores while "
                    "measuring; rates are lower than on an idle machine (see cpu/wall)."]
    change = speed_change(before, after) if before and after else 1.0
    if change > HOST_CHANGE_WARN:
        out += ["", f"warning: the host's speed changed by a factor {change:.2f} "
                    "between the probes before and after (a virtual machine's host busy with other "
                    "work, which the load average does not show); rates from its slow spells are "
                    "low. Compare code by alternating runs (python -m benchmarks.throughput.ab)."]
    return "\n".join(out)
