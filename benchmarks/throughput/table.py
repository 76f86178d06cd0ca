"""The ``swarm-ta bench`` table and JSON: formatting of :func:`benchmarks.throughput.run_all`'s
results (machine, settings, measurements)."""

from __future__ import annotations

import math
from typing import Any

from benchmarks.throughput.harness import HOST_CHANGE_WARN

JSON_KEYS = ("machine", "settings", "measurements")
MEASUREMENT_KEYS = ("name", "what", "path", "B", "N", "rate", "unit", "wall_s", "cpu_s", "target",
                    "target_kind", "met")


def json_safe(value: Any) -> Any:
    """NaN and infinities become None (strict JSON); tuples become lists."""
    if isinstance(value, dict):
        return {str(k): json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if hasattr(value, "item") and not isinstance(value, (str, bytes)):  # numpy scalars
        return json_safe(value.item())
    return value


def format_number(v: float | None, unit: str = "") -> str:
    """3 significant digits (seconds >= 10: one decimal); "-" for None or a non-finite value."""
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    if unit == "s":
        return f"{v:.1f}" if v >= 10 else f"{v:.3g}"
    return f"{v:.3g}"


def row_notes(m: dict[str, Any]) -> str:
    """The notes column of one row (shared by the table and :mod:`benchmarks.throughput.markdown`)."""
    parts = []
    if m.get("available") is False:
        parts.append(f"unavailable ({m.get('reason', '')})")
    for key in ("numerator", "denominator", "measured", "host"):
        if isinstance(m.get(key), dict):
            r = m[key]
            parts.append(f"{key} {r['name']}: {format_number(r['rate'], r['unit'])} {r['unit']}")
    if "ceiling_bracket_ns" in m:
        a, b = m["ceiling_bracket_ns"]
        drift = max(a, b) / min(a, b) if min(a, b) > 0 else math.inf
        moved = f", host moved {drift:.2f}x: not to be trusted" if drift > HOST_CHANGE_WARN else ""
        parts.append(f"ceiling {a:.1f}/{b:.1f} ns before/after (1 thread){moved}")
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


COLUMNS = ("what", "B", "N", "rate", "unit", "wall s", "target", "met?", "notes")


def row_cells(m: dict[str, Any], no: str = "NO") -> tuple[str, ...]:
    """One row's :data:`COLUMNS` as text (the table's and :mod:`benchmarks.throughput.markdown`'s):
    the target as ">= v" or "<= v", met? "yes" / ``no`` / "-", a row that was not measured with
    rate "-"."""
    target = "-" if m.get("target") is None else (
        ("<= " if m.get("target_kind") == "max" else ">= ") + format_number(m["target"], m["unit"]))
    met = "-" if m.get("met") is None else ("yes" if m["met"] else no)
    b, n = ("-" if v is None else str(v) for v in (m.get("B"), m.get("N")))
    rate = "-" if m.get("available") is False else format_number(m.get("rate"), m["unit"])
    return (m["what"], b, n, rate, m["unit"], format_number(m.get("wall_s"), "s"), target, met, row_notes(m))


def machine_line(mach: dict[str, Any]) -> str:
    """The machine of a results dict in one line (cores, CPU, library versions, load, peak RSS)."""
    return (f"machine: {mach['cores']} cores ({mach['processor']}), numba {mach['numba']} with "
            f"{mach['numba_threads']} threads ({mach['numba_threading_layer']}), numpy {mach['numpy']}, "
            f"pettingzoo {mach['pettingzoo']}, python {mach['python']}; load average before/after "
            f"{mach['load_avg_before'][0]:.1f}/{mach['load_avg_1_5_15'][0]:.1f}"
            + (f"; peak RSS {mach['peak_rss_gb']:.1f} GB" if "peak_rss_gb" in mach else "")
            + (f"; huge pages: kernel {mach['thp_mode']}, torch THP_MEM_ALLOC_ENABLE="
               f"{mach.get('torch_thp_alloc')}" if "thp_mode" in mach else "")
            + (f"; {mach['date_utc']}" if "date_utc" in mach else ""))


def host_line(mach: dict[str, Any]) -> str:
    """The host probes before and after the run (``host_before``, ``host_after``) in one line."""
    before, after = mach["host_before"], mach["host_after"]
    return (f"host speed before/after (benchmarks.throughput.host_speed): python loop "
            f"{before['python_ms']:.1f}/{after['python_ms']:.1f} ms, random read "
            f"{before['read_ns']:.1f}/{after['read_ns']:.1f} ns")


def format_table(results: dict[str, Any]) -> str:
    """The readable table of :func:`benchmarks.throughput.run_all` results."""
    from benchmarks.throughput.harness import speed_change

    mach = results["machine"]
    before, after = mach.get("host_before"), mach.get("host_after")
    head = machine_line(mach) + (f"\n{host_line(mach)}" if before and after else "")
    rows = [row_cells(m) for m in results["measurements"]]
    cols = COLUMNS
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
