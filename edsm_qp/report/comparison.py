"""The report of a comparison: ``report.md``, ``report.html`` and ``figures/``.

A table of contents, a ``## Summary`` first (:func:`~edsm_qp.report.verdict.verdict_sections`:
the rules, then per kind the verdict table and the recommendation), then per scenario kind
and scenario: a description (dynamics, obstacles, limits, tolerances, horizon), its table
(methods × metrics with units, over every seed) and its figures with captions (seed 0, then
each method's worst seed where it is another); the
methods, the compute time per call, the errors and the "how this was run" block.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from ..compare.figure_data import keep_figure_traces
from .descriptions import method_description, scenario_description
from .disturbances import disturbance_section
from .documents import (
    Block,
    Heading,
    Image,
    ItemList,
    Paragraph,
    Table,
    fit_table,
    write_documents,
)
from .figures import make_figures
from .style import PLOT_HINT, fmt, plotting_available
from .tables import (
    POOLED_NOTE,
    aggregate,
    cell_text,
    kind_report,
    kinds_in,
    pooled_times,
    row_kind,
    summarize,
    table_columns,
    table_marks,
)
from .verdict import verdict_blocks

__all__ = ["write_report"]

_MEASURE_WORDS = {"distance": "distance to the surface [state units]",
                  "h": "barrier value h [-]",
                  "mixed": "distance for spheres/circles, barrier value h for the other shapes"}

_INTRO = (
    "Every method on every scenario with the same integrator and step; one row per "
    "method × scenario × seed in results.csv / results.json. The summary comes first: "
    "which method to trust, by the rules stated there, with rates and 95 % intervals over "
    "every seed. In the tables, bold (green) marks the best value of a metric among the "
    "collision-free methods of its scenario; ✗ (red) marks the column of a broken rule "
    "(collision, task missed, dynamics, input limit, QP constraint) or an error. Tables "
    "aggregate every seed; the figures show seed 0, then the worst seed of each method where "
    "it is another (their captions say so). DS scenarios "
    "named after the paper's figures are set up in their spirit (the paper's tables are lost)."
)

#: Captions of the two figures of a scenario, per kind (``{scenario}`` is filled in); a kind
#: without an entry gets :data:`_CAPTION_DEFAULT`.
_CAPTIONS: dict[str, tuple[str, str]] = {
    "ds": ("Trajectories of {scenario}, seed 0: one panel per method, every start; obstacles "
           "grey, start dots, goal star.",
           "Clearance to the nearest obstacle (below 0: inside it) and input against time, "
           "{scenario}, seed 0, every method (line styles tell overlapping lines apart); "
           "dashed: the input limit."),
    "uav": ("Paths of {scenario}: the UAV of each method and the target and obstacles of "
            "that run (obstacles at the start and the end); the scenario is deterministic.",
            "Clearance to the nearest obstacle [m] (below 0: inside it) and overload [g] "
            "against time, {scenario}; dashed: the overload limit."),
    "multirotor": ("Flown paths of {scenario} (rotorpy), 3-D and from above: true "
                   "obstacles grey, × a collision, start dot, goal star.",
                   "True clearance of the vehicle ball [m] and tilt [deg] against time, "
                   "{scenario}."),
}
#: Captions of the worst-seed figures (trajectories, histories).
_WORST_CAPTIONS = (
    "Seed {seed} of {scenario}: the methods whose worst run is this seed (a failed run, else a "
    "collision, else the least clearance) and not their first; × a collision.",
    "Clearance and input against time of the worst runs on seed {seed} of {scenario}, every "
    "start; the legend names the seed.")
_CAPTION_DEFAULT = ("Paths of every method on {scenario} (seed 0).",
                    "Clearance and input against time, {scenario} (seed 0).")


def _table(summary: Sequence[Mapping[str, Any]], cols: Sequence[tuple[str, str, str]]) -> Table:
    return Table(*table_marks(summary, cols))


def _method_table(summary: Sequence[Mapping[str, Any]],
                  cols: Sequence[tuple[str, str, str]]) -> list[Block]:
    """One scenario's table, method first (sticky in HTML), without the columns that have no
    value in it, split into tables that fit an 800 px page (:func:`fit_table`; each repeats
    the method column)."""
    header, cells = table_marks(summary, cols)
    keep = [0] + [j for j in range(1, len(header) - 1)
                  if any(row[j + 1][0] != "–" for row in cells)]
    return list(fit_table(Table([header[1:][j] for j in keep],
                                [[row[1:][j] for j in keep] for row in cells])))


def _figures(kind: str, scenario: str, paths: Sequence[Path], out: Path) -> list[Block]:
    caps = _CAPTIONS.get(kind, _CAPTION_DEFAULT)
    first = [p for p in paths if "_worst_" not in p.name]
    blocks: list[Block] = [Image(p, p.relative_to(out).as_posix(),
                                 caps[min(i, len(caps) - 1)].format(scenario=scenario))
                           for i, p in enumerate(first)]
    for p in (p for p in paths if "_worst_" in p.name):
        m = re.search(r"_worst_seed(\d+)_", p.name)
        cap = _WORST_CAPTIONS[0 if p.name.endswith("_trajectories.png") else 1]
        blocks.append(Image(p, p.relative_to(out).as_posix(),
                            cap.format(scenario=scenario, seed=m.group(1) if m else "?")))
    return blocks


def _kind_section(rows: Sequence[Mapping[str, Any]], kind: str,
                  figs: Mapping[str, Sequence[Path]], out: Path) -> tuple[str, list[Block]]:
    """One kind: per scenario its description, its table (methods × metrics, with units) and
    its figures."""
    spec = kind_report(kind)
    mine = [r for r in rows if row_kind(r) == kind]
    cols = table_columns(kind, summarize(mine, spec.columns))
    summary = summarize(mine, cols)
    blocks: list[Block] = []
    for scen in dict.fromkeys(str(s["scenario"]) for s in summary):
        sub = [s for s in summary if str(s["scenario"]) == scen]
        seeds = sub[0]["seeds"]
        m = sub[0].get("clearance_measure")
        words = _MEASURE_WORDS.get(str(m), str(m))
        if spec.clearance_unit not in ("", "distance or h"):
            words = words.replace("[state units]", f"[{spec.clearance_unit}]")
        extra = f" {seeds} seed{'s' if seeds != 1 else ''}" + (
            f"; clearance = {words}" if m else "")
        blocks += [Heading(3, scen),
                   Paragraph(f"{scenario_description(kind, scen)} Tables:{extra}.", "note"),
                   *_method_table(sub, cols)]
        blocks += _figures(kind, scen, figs.get(scen, ()), out)
    return f"{spec.heading}: per scenario", blocks


def _methods_section(rows: Sequence[Mapping[str, Any]]) -> list[Block]:
    names = list(dict.fromkeys(str(r["method"]) for r in rows))
    return [ItemList([f"**{n}** — {method_description(n) or 'a user method'}"
                      for n in names], bold=True)]


def p99_cell(rows: Sequence[Mapping[str, Any]]) -> str:
    """The p99 of the pooled calls of ``rows`` as a table cell (:func:`pooled_times`)."""
    p = pooled_times(rows)
    return cell_text("t_p99_us", p["t_p99_us"], p["t_pooled"])


def _timing_section(rows: Sequence[Mapping[str, Any]], fig: Path | None = None,
                    out: Path | None = None) -> list[Block]:
    """Per kind and method over every scenario and seed: calls, median, pooled p99."""
    header = ["method", "scenarios", "calls [count]", "median [µs]", "p99 [µs]"]
    cells = []
    for k in kinds_in(rows):
        mine = [r for r in rows if row_kind(r) == k and str(r.get("status", "ok")) == "ok"]
        for meth in dict.fromkeys(str(r["method"]) for r in mine):
            rs = [r for r in mine if str(r["method"]) == meth]
            cells.append([(meth, ""), (kind_report(k).heading.split(" scenarios")[0], ""),
                          (fmt(aggregate([r.get("calls") for r in rs], "sum")), ""),
                          (fmt(aggregate([r.get("t_median_us") for r in rs], "median")), ""),
                          (p99_cell(rs), "")])
    note = ("Median: over runs of each run's median call. " + POOLED_NOTE +
            " Per-scenario values are in the tables above.")
    blocks: list[Block] = [Table(header, cells), Paragraph(note, "note")]
    if fig is not None and out is not None:
        blocks.append(Image(fig, fig.relative_to(out).as_posix(),
                            "Time per call per kind and method: the share of calls slower "
                            "than each time (log axes; dotted: the median and the p99). A step "
                            "curve pools every call of the method (its time histograms, one "
                            "8.4 % bin); a thin line joins one run's median, p95, p99 and "
                            "maximum where the runs hold no histogram."))
    return blocks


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
            figs = make_figures(keep_figure_traces(rows, traces), out / "figures")
        else:
            note = PLOT_HINT
    sections: list[tuple[str, Sequence[Block]]] = [("Summary", verdict_blocks(rows)[0])]
    sections += [_kind_section(rows, kind, figs, out) for kind in kinds_in(rows)]
    dist_blocks, dist_figs = disturbance_section(rows, out / "figures" if figures else None)
    if dist_blocks:  # multirotor flights over several (wind, noise) cells
        dist_blocks += [Image(p, p.relative_to(out).as_posix(),
                              "Collisions and worst true clearance by wind and position noise.")
                        for p in dist_figs]
        sections.append(("Multirotor under disturbances", dist_blocks))
    if rows:
        sections.append(("Methods", _methods_section(rows)))
        lat = None
        if figures and plotting_available():
            from .figures_timing import latency_figure

            lat = out / "figures" / "latency.png"
            lat.parent.mkdir(parents=True, exist_ok=True)
            if not latency_figure(rows, lat):
                lat = None
        sections.append(("Compute time per call", _timing_section(rows, lat, out)))
    errors = [r for r in rows if str(r.get("status", "ok")) != "ok"]
    if errors:
        sections.append(("Errors", [ItemList(
            [f"{r['scenario']} / {r['method']} / seed {r['seed']}: {r['status']}"
             for r in errors])]))
    md_path, html_path = write_documents(
        out, "edsm_qp comparison", _INTRO, sections, {}, meta, "report", note
    )
    return {"markdown": md_path, "html": html_path, "figures": figs, "note": note}
