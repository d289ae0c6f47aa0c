"""The report of a comparison: ``report.md``, ``report.html`` and ``figures/``.

A ``## Summary`` first (:func:`~edsm_qp.report.verdict.verdict_sections`), then one table per
scenario kind (per scenario and method, over every seed), the compute time per call, the
errors, the figures of seed 0 and the "how this was run" block.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from .disturbances import disturbance_section
from .documents import Block, ItemList, Paragraph, Table, write_documents
from .figures import make_figures
from .style import PLOT_HINT, plotting_available
from .tables import TIMING, kind_report, kinds_in, row_kind, summarize, table_marks
from .verdict import verdict_blocks

__all__ = ["write_report"]

_MEASURE_WORDS = {"distance": "distance to the surface [state units]",
                  "h": "barrier value h [-]",
                  "mixed": "distance for spheres/circles, barrier value h for the other shapes"}

_INTRO = (
    "Every method on every scenario with the same integrator and step; one row per "
    "method × scenario × seed in results.csv / results.json. The summary comes first: "
    "which method to trust, with rates and 95 % intervals over every seed. In the tables, "
    "bold (green) marks the best value of a metric among the collision-free methods of "
    "its scenario; ✗ (red) marks a collision, a violation (dynamics, input limit, QP "
    "constraint) or an error. Tables aggregate every seed; the figures show seed 0 (it "
    "says so in their titles). DS scenarios named after the paper's figures are set up in "
    "their spirit (the paper's tables are lost)."
)


def _table(summary: Sequence[Mapping[str, Any]], cols: Sequence[tuple[str, str, str]]) -> Table:
    return Table(*table_marks(summary, cols))


def _kind_section(rows: Sequence[Mapping[str, Any]], kind: str) -> tuple[str, list[Block]]:
    """The per-scenario table of one kind and its legend (seeds, what clearance measures)."""
    spec = kind_report(kind)
    summary = summarize([r for r in rows if row_kind(r) == kind], spec.columns)
    measures = {str(s["scenario"]): s.get("clearance_measure") for s in summary}
    seeds = {str(s["scenario"]): s["seeds"] for s in summary}
    legend = "; ".join(
        f"{sc}: {seeds[sc]} seed{'s' if seeds[sc] != 1 else ''}"
        + (f", clearance = {_MEASURE_WORDS.get(str(m), m)}" if m else "")
        for sc, m in measures.items())
    return (f"{spec.heading}: per scenario",
            [_table(summary, spec.columns), Paragraph(f"Per scenario: {legend}.")])


def write_report(
    rows: Sequence[Mapping[str, Any]],
    traces: Sequence[Mapping[str, Any]],
    out: str | Path,
    meta: Mapping[str, Any],
    figures: bool = True,
) -> dict[str, Any]:
    """Write ``report.md``, ``report.html`` and ``figures/`` for a comparison.

    Parameters
    ----------
    rows
        Tidy result rows (one per method × scenario × seed).
    traces
        Traces returned with the rows of seed 0 (for the figures).
    out
        Output directory.
    meta
        The "how this was run" information (:func:`~edsm_qp.report.files.run_info` plus
        seeds, workers, ...).
    figures
        Draw figures (needs matplotlib; skipped with a note when it is missing).

    Returns
    -------
    dict
        ``{"markdown": path, "html": path, "figures": {scenario: [paths]}, "note": str|None}``.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    note = None
    figs: dict[str, list[Path]] = {}
    if figures and traces:
        if plotting_available():
            figs = make_figures(traces, out / "figures")
        else:
            note = PLOT_HINT
    sections: list[tuple[str, Sequence[Block]]] = [("Summary", verdict_blocks(rows)[0])]
    sections += [_kind_section(rows, kind) for kind in kinds_in(rows)]
    dist_blocks, dist_figs = disturbance_section(rows, out / "figures" if figures else None)
    if dist_blocks:  # multirotor flights over several (wind, noise) cells
        sections.append(("Multirotor under disturbances", dist_blocks))
        if dist_figs:
            figs["disturbances"] = dist_figs
    if rows:
        sections.append(("Compute time per call", [_table(summarize(rows, TIMING), TIMING)]))
    errors = [r for r in rows if str(r.get("status", "ok")) != "ok"]
    if errors:
        sections.append(("Errors", [ItemList(
            [f"{r['scenario']} / {r['method']} / seed {r['seed']}: {r['status']}"
             for r in errors])]))
    md_path, html_path = write_documents(
        out, "edsm_qp comparison", _INTRO, sections, figs, meta, "report", note
    )
    return {"markdown": md_path, "html": html_path, "figures": figs, "note": note}
