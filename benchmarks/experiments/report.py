"""The reproduction report: DIR/report.md (relative figure links) and DIR/report.html (figures
embedded as base64 PNG), built from one list of blocks.

Sections: overview; per experiment its settings and figures; Table 1 in full under every
message model beside the paper's numbers, and SPEC section 8's prototype at matching seed
counts; the optimality gap per algorithm and w range; the swarm-size scaling
(:mod:`benchmarks.experiments.scaling_report`); the analytic one-robot deviation table
(:mod:`benchmarks.experiments.deviation_report`); "Ablations" (one table per difference,
:mod:`benchmarks.experiments.ablation_report`); and "Differences from the paper", whose
statements and ablation verdicts are computed from the numbers
(:mod:`benchmarks.experiments.claims`, :mod:`benchmarks.experiments.ablations`).
"""

from __future__ import annotations

import base64
import html
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from benchmarks.experiments.definitions import EXPERIMENT_IDS, ExperimentDefinition
from benchmarks.experiments.deviation_report import deviation_blocks
from benchmarks.experiments.report_blocks import Block
from benchmarks.experiments.scaling_report import scaling_blocks
from benchmarks.experiments.tables import (
    algorithm_order,
    gap_by_w_bin,
    label,
    markdown,
    table1,
    table1_markdown,
    w_bin_labels,
)
from swarm_ta_env.files import write_bytes_atomic


@dataclass
class ExperimentResults:
    """One experiment folder loaded: definition, rows, genomes (by cell), folder."""

    definition: ExperimentDefinition
    df: pd.DataFrame
    genomes: dict[int, dict[str, np.ndarray]]
    path: Path


def find_experiments(root: Path) -> list[Path]:
    """The results folders under ``root`` (itself if it is one), paper order first."""
    root = Path(root)
    if (root / "definition.json").exists():
        return [root]
    found = [p.parent for p in root.glob("*/definition.json")]
    order = {i: k for k, i in enumerate(EXPERIMENT_IDS)}
    return sorted(found, key=lambda p: (order.get(p.name, len(order)), p.name))


def load_all(root: Path) -> list[ExperimentResults]:
    """Every experiment under ``root`` that has rows."""
    from benchmarks.experiments.store import read_genomes, read_results

    out = []
    for p in find_experiments(root):
        definition, df = read_results(p)
        if len(df):
            out.append(ExperimentResults(definition, df, read_genomes(p), p))
    return out


def _figures(res: ExperimentResults) -> list[Path]:
    from benchmarks.experiments.figures import draw_figures

    def files(stem: str) -> list[Path]:
        return sorted([*res.path.glob(f"{stem}.png"), *res.path.glob(f"{stem}_*-*.png")])

    stems = [stem for stem, _ in res.definition.figures]
    if any(not files(s) for s in stems):
        return draw_figures(res.definition, res.df, res.path, res.genomes)
    return [p for s in stems for p in files(s)]


def _experiment_blocks(res: ExperimentResults, root: Path) -> list[Block]:
    d, df = res.definition, res.df
    n_cells = df["cell_index"].nunique()
    blocks = [Block("h2", f"{d.id}: {d.title or d.id}"),
              Block("p", f"Paper: {d.paper or '-'}. Definition {d.hash()} ({d.variant}): "
                         f"{n_cells} cells x {d.seeds} seeds = {len(df)} runs of {d.duration_s:g} s; "
                         f"scenarios {', '.join(d.scenario)}; w {_w_text(d.w)}; sigma_exp "
                         f"{', '.join(map(str, d.sigma_exp))}; comm range "
                         f"{', '.join(f'{c:g}' for c in d.comm_range_m)} m; "
                         f"message model {', '.join(d.message_model)}.")]
    if d.variant == "quick":
        blocks.append(Block("p", "**Quick variant**: fewer seeds, coarser w, shorter runs; "
                                 "numbers are a smoke test, not the paper's settings."))
    if any(s.startswith("scenario3") for s in d.scenario):
        blocks.append(Block("p", "Scenarios 3.1-3.3 are reconstructions (SPEC section 3): the "
                                 "paper's Table 3 is missing; only the optimal proportions 1:1, 2:5 "
                                 "and 1:4 survive."))
    for p in _figures(res):
        blocks.append(Block("img", p.stem, path=p.relative_to(root) if root in p.parents else p))
    return blocks


def _w_text(w: tuple[float, ...]) -> str:
    if len(w) > 3:
        return f"{w[0]:g}..{w[-1]:g} ({len(w)} values, step {w[1] - w[0]:g})"
    return ", ".join(f"{x:g}" for x in w)


def _table1_blocks(res: ExperimentResults) -> list[Block]:
    t1 = table1(res.df)
    mutation = dict(res.definition.policy).get("mutation", "truncated")
    blocks = [Block("h2", f"Table 1 beside the paper's ({res.definition.id}, {mutation} mutation)"),
              Block("p", "Scenario 1, w = 0.5. Cell: ours ± 95% CI half-width (paper; ours - paper). "
                         "SPEC section 8: the run-to-run spread of a 20-seed mean is about ±0.3.")]
    for mm in sorted(t1["message_model"].unique()):
        blocks += [Block("h3", f'Message model "{mm}"'), Block("md", table1_markdown(t1, mm))]
    return blocks


def _gap_blocks(results: list[ExperimentResults]) -> list[Block]:
    blocks = [Block("h2", "Optimality gap F*(w) - F(t*) by w range"),
              Block("p", "F*(w) from the exact Pareto front (SPEC section 6); mean ± 95% CI over the "
                         "runs of the bin (summed over robots, dimensionless).")]
    any_gap = False
    for res in results:
        if res.df["w"].nunique() < 2:
            continue
        g = gap_by_w_bin(res.df)
        if g.empty:
            continue
        any_gap = True
        bins = w_bin_labels()
        for (scen, comm), sub in g.groupby(["scenario", "comm_range_m"], sort=True):
            rows = []
            for alg in algorithm_order(sub["algorithm"].unique()):
                r = sub[sub["algorithm"] == alg].set_index("w_bin")
                rows.append([label(alg), *[_pm(r, b) for b in bins]])
            blocks += [Block("h3", f"{res.definition.id}: {scen}, comm range {comm:g} m"),
                       Block("table", header=["algorithm", *[f"w in {b}" for b in bins]], rows=rows)]
    if not any_gap:
        blocks.append(Block("p", "No optimality gap column (the Pareto module was not available)."))
    return blocks


def _pm(r: pd.DataFrame, b: str) -> str:
    if b not in r.index:
        return ""
    m, hi = r.loc[b, "optimality_gap_mean"], r.loc[b, "optimality_gap_hi"]
    return f"{m:.2f} ± {hi - m:.2f}"


def build_report(root: Path) -> list[Block]:
    """Every block of the report of the results under ``root``."""
    from benchmarks.experiments.ablation_report import (
        ablation_blocks,
        all_verdicts,
        annotated_findings,
        spec8_blocks,
    )
    from benchmarks.experiments.ablations import ABLATION_IDS
    from benchmarks.experiments.claims import differences

    root = Path(root)
    results = load_all(root)
    if not results:
        raise ValueError(f"{root} holds no experiment results (no */definition.json with rows)")
    runs = sum(len(r.df) for r in results)
    blocks = [Block("h1", "Reproduction of 'bi-objective embodied evolution for task allocation'"),
              Block("p", f"{len(results)} experiment(s), {runs} runs. Metrics as in SPEC section 5 "
                         "(noise-free, true swarm mean); every mean with a 95% Student-t interval.")]
    for res in results:
        blocks += _experiment_blocks(res, root)
    sigma = [r for r in results if "table1" in dict(r.definition.figures).values()]
    for res in sigma:
        blocks += _table1_blocks(res)
    by_id = {r.definition.id: r for r in results}
    blocks += spec8_blocks(by_id)
    blocks += _gap_blocks([r for r in results if r.definition.id not in ABLATION_IDS])
    blocks += scaling_blocks(results)
    blocks += deviation_blocks()
    blocks += _learned_blocks(root)
    verdicts = all_verdicts(by_id)
    blocks += ablation_blocks(by_id, verdicts)
    blocks += [Block("h2", "Differences from the paper"),
               Block("p", "Each statement is computed from the results above. SPEC section 8: where "
                          "the paper describes emergent behaviour in words, this model need not agree; "
                          "Scenarios 3.x are reconstructions (SPEC section 3).")]
    findings = differences(by_id)
    blocks.append(Block("list", items=annotated_findings(findings, by_id, verdicts)))
    return blocks


def _learned_blocks(root: Path) -> list[Block]:
    """The ``rl_vs_ee`` section (``swarm-ta rl-vs-ee --out DIR/rl_vs_ee``), when present:
    its markdown split into blocks (headings, paragraphs, tables) and its figure."""
    section = root / "rl_vs_ee" / "rl_vs_ee.md"
    if not section.exists():
        return []
    blocks: list[Block] = []
    for chunk in section.read_text().split("\n\n"):
        chunk = chunk.strip()
        if not chunk:
            continue
        if chunk.startswith("### "):
            blocks.append(Block("h3", chunk[4:]))
        elif chunk.startswith("## "):
            blocks.append(Block("h2", chunk[3:]))
        elif chunk.startswith("|"):
            blocks.append(Block("md", chunk))
        else:
            blocks.append(Block("p", chunk))
    figure = section.with_suffix(".png")
    if figure.exists():
        blocks.append(Block("img", figure.stem, path=figure.relative_to(root)))
    return blocks


def render_markdown(blocks: list[Block]) -> str:
    """The report as markdown (images as relative links)."""
    out = []
    for b in blocks:
        if b.kind in ("h1", "h2", "h3"):
            out.append("#" * int(b.kind[1]) + " " + b.text)
        elif b.kind == "p":
            out.append(b.text)
        elif b.kind == "list":
            out.append("\n".join(f"- {i}" for i in b.items))
        elif b.kind == "table":
            out.append(markdown(b.header, b.rows))
        elif b.kind == "md":
            out.append(b.text)
        elif b.kind == "img":
            out.append(f"![{b.text}]({b.path})")
    return "\n\n".join(out) + "\n"


def _inline(text: str) -> str:
    t = html.escape(text)
    parts = t.split("**")
    return "".join(f"<b>{p}</b>" if k % 2 else p for k, p in enumerate(parts))


def _html_table(header: list[str], rows: list[list[Any]]) -> str:
    head = "".join(f"<th>{html.escape(str(h))}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in r) + "</tr>" for r in rows)
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def _md_table_to_html(text: str) -> str:
    lines = [ln.strip().strip("|").split("|") for ln in text.strip().splitlines()]
    return _html_table([c.strip() for c in lines[0]], [[c.strip() for c in ln] for ln in lines[2:]])


def render_html(blocks: list[Block], root: Path) -> str:
    """The report as one self-contained HTML page (PNG figures embedded as base64)."""
    out = ["<!doctype html><html><head><meta charset='utf-8'><title>swarm-ta reproduction</title>",
           "<style>body{font-family:sans-serif;max-width:1200px;margin:auto;padding:1em}"
           "table{border-collapse:collapse;font-size:12px;margin:0.5em 0}td,th{border:1px solid #bbb;"
           "padding:2px 6px}img{max-width:100%}</style></head><body>"]
    for b in blocks:
        if b.kind in ("h1", "h2", "h3"):
            out.append(f"<{b.kind}>{html.escape(b.text)}</{b.kind}>")
        elif b.kind == "p":
            out.append(f"<p>{_inline(b.text)}</p>")
        elif b.kind == "list":
            out.append("<ul>" + "".join(f"<li>{_inline(i)}</li>" for i in b.items) + "</ul>")
        elif b.kind == "table":
            out.append(_html_table(b.header, b.rows))
        elif b.kind == "md":
            out.append(_md_table_to_html(b.text))
        elif b.kind == "img" and b.path is not None:
            data = base64.b64encode((root / b.path).read_bytes()).decode()
            out.append(f"<figure><img alt='{html.escape(b.text)}' src='data:image/png;base64,{data}'>"
                       f"<figcaption>{html.escape(b.text)}</figcaption></figure>")
    out.append("</body></html>")
    return "\n".join(out)


def write_report(root: str | Path, blocks: list[Block] | None = None) -> tuple[Path, Path]:
    """Write ``root``/report.md and ``root``/report.html (from ``blocks``, by default
    :func:`build_report` of ``root``); returns both paths."""
    root = Path(root)
    blocks = build_report(root) if blocks is None else blocks
    md, page = root / "report.md", root / "report.html"
    write_bytes_atomic(md, render_markdown(blocks).encode())
    write_bytes_atomic(page, render_html(blocks, root).encode())
    return md, page
