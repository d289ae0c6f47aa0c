"""Summary tables of a comparison: the scenario kinds' columns, aggregation, best / bad marks.

:func:`summarize` aggregates the tidy rows per (scenario, method) over seeds;
:func:`table_marks` decides which cells are the best of their scenario (among the
collision-free methods) and which are a collision, a violation or an error;
:func:`format_table` prints them for the terminal.  The Markdown and HTML tables are rendered
from the same marks by :mod:`edsm_qp.report.documents`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..compare.kinds import KINDS as SCENARIO_KINDS
from ..compare.metrics import HIGHER_IS_BETTER, LOWER_IS_BETTER, METRICS, summary_column
from .style import fmt

__all__ = [
    "DS_SUMMARY",
    "KINDS",
    "TERMINAL_HEADERS",
    "TERMINAL_SKIP",
    "TERMINAL_WIDTH",
    "TIMING",
    "UAV_SUMMARY",
    "VIOLATION_TOL",
    "KindReport",
    "aggregate",
    "bad_keys",
    "format_table",
    "kind_report",
    "register_kind",
    "summarize",
    "table_marks",
    "text_grid",
]

#: Summary columns of DS and UAV scenarios: (row key, header, aggregation), from the kinds'
#: records (:data:`edsm_qp.compare.kinds.KINDS`) and the metric table.
DS_SUMMARY: tuple[tuple[str, str, str], ...] = SCENARIO_KINDS["ds"].summary_columns
UAV_SUMMARY: tuple[tuple[str, str, str], ...] = SCENARIO_KINDS["uav"].summary_columns

#: Columns left out of the terminal table (they stay in the reports and the files).
TERMINAL_SKIP: frozenset[str] = frozenset(m.key for m in METRICS if not m.terminal)
#: Short headers of the terminal table (it has to fit 100 columns).
TERMINAL_HEADERS: dict[str, str] = {m.key: m.short for m in METRICS if m.short}
#: Widest terminal table line [characters].
TERMINAL_WIDTH = 100
TIMING: tuple[tuple[str, str, str], ...] = (
    summary_column("calls"),
    summary_column("t_median_us", "median [µs]"),
    summary_column("t_p99_us", "p99 [µs]"),
)


@dataclass(frozen=True)
class KindReport:
    """How the report treats one scenario kind (``"ds"``, ``"uav"``, ...).

    A new scenario kind plugs into the summary and the tables by registering one of these
    with :func:`register_kind`; its metrics rank by
    :data:`~edsm_qp.compare.metrics.HIGHER_IS_BETTER` /
    :data:`~edsm_qp.compare.metrics.LOWER_IS_BETTER`.

    Attributes
    ----------
    kind
        The rows' ``kind`` value.
    heading
        Section heading of its detail table.
    columns
        Detail-table columns ``(row key, header, aggregation)``.
    success
        ``(row key, label)`` of the task's success rate (a fraction per trajectory or a bool
        per run), e.g. ``("converged", "converged")``; ``None`` if the kind has none.
    collision_key
        Row key counting collided trajectories (``0`` = collision-free).
    clearance_unit
        Unit of ``min_clearance`` for the summary's header.
    """

    kind: str
    heading: str
    columns: tuple[tuple[str, str, str], ...]
    success: tuple[str, str] | None
    collision_key: str = "collisions"
    clearance_unit: str = ""


#: The registered scenario kinds, in report order.
KINDS: dict[str, KindReport] = {}


def register_kind(spec: KindReport) -> None:
    """Add (or replace) a scenario kind of the summary and the tables."""
    KINDS[spec.kind] = spec


def _from_record(name: str) -> KindReport:
    k = SCENARIO_KINDS[name]
    return KindReport(k.name, k.heading, k.summary_columns, k.success,
                      clearance_unit=k.clearance_unit)


for _name in SCENARIO_KINDS:
    register_kind(_from_record(_name))


def kind_report(kind: str) -> KindReport:
    """The :class:`KindReport` of ``kind``: registered here, else from its scenario-kind record
    (:data:`edsm_qp.compare.kinds.KINDS`, e.g. a kind registered after this module was
    imported), else one with the DS columns."""
    if kind not in KINDS and kind in SCENARIO_KINDS:
        register_kind(_from_record(kind))
    if kind not in KINDS:  # an unregistered kind still gets a table of its numeric columns
        register_kind(KindReport(kind, f"{kind} scenarios", DS_SUMMARY, None))
    return KINDS[kind]


def row_kind(row: Mapping[str, Any]) -> str:
    """The scenario kind of a row or summary row (``"ds"`` when it has none)."""
    return str(row.get("kind", "ds"))


def kinds_in(rows: Sequence[Mapping[str, Any]]) -> list[str]:
    """The scenario kinds of ``rows``: the registered ones in report order, then the others."""
    present = list(dict.fromkeys(row_kind(r) for r in rows))
    return [k for k in KINDS if k in present] + [k for k in present if k not in KINDS]


def aggregate(values: list[Any], how: str) -> Any:
    """``how`` (sum / min / max / median / mean) of the finite numbers in ``values``."""
    vals = []
    for v in values:
        try:
            x = float(v)
        except (TypeError, ValueError):
            continue
        if math.isfinite(x):
            vals.append(x)
    if not vals:
        return None
    if how == "sum":
        return float(np.sum(vals))
    if how == "min":
        return float(np.min(vals))
    if how == "max":
        return float(np.max(vals))
    if how == "median":
        return float(np.median(vals))
    return float(np.mean(vals))


def summarize(
    rows: Sequence[Mapping[str, Any]], columns: Sequence[tuple[str, str, str]] | None = None
) -> list[dict[str, Any]]:
    """Aggregate rows per (scenario, method) over seeds, in first-seen order.

    Each summary row has ``scenario``, ``method``, ``kind``, ``runs``, ``errors``, ``seeds``
    (distinct seeds), ``clearance_measure`` and one value per column key (aggregated by its
    rule: sum / min / max / mean / median).
    """
    groups: dict[tuple[str, str], list[Mapping[str, Any]]] = {}
    for r in rows:
        groups.setdefault((str(r["scenario"]), str(r["method"])), []).append(r)
    out = []
    for (scen, meth), rs in groups.items():
        kind = row_kind(rs[0])
        cols = columns if columns is not None else kind_report(kind).columns
        ok = [r for r in rs if str(r.get("status", "ok")) == "ok"]
        measures = {str(r["clearance_measure"]) for r in ok if r.get("clearance_measure")}
        s: dict[str, Any] = {
            "scenario": scen,
            "method": meth,
            "kind": kind,
            "runs": len(rs),
            "errors": len(rs) - len(ok),
            "seeds": len({r.get("seed") for r in rs}),
            "clearance_measure": measures.pop() if len(measures) == 1 else
            ("mixed" if measures else None),
        }
        for key, _, how in cols:
            s[key] = aggregate([r.get(key) for r in ok], how)
        out.append(s)
    return out


#: Absolute tolerance under which two summary values count as a tie (per metric).
_TIE_TOL: dict[str, float] = {m.key: m.tie for m in METRICS if m.tie}
#: Tolerances above which a value is a *violation* (drawn red): upper-part violation
#: [state units/s], limit use [-] (1 = at the limit), QP slack [rate units], QP failures and
#: violated steps [count] (from the metric table).
VIOLATION_TOL: dict[str, float] = {m.key: m.violation for m in METRICS
                                   if m.violation is not None}


def bad_keys(s: Mapping[str, Any], collision_key: str = "collisions") -> set[str]:
    """Keys of a summary (or result) row whose value is a collision or a violation."""
    bad: set[str] = set()
    c = s.get(collision_key)
    if c is not None and float(c) > 0:
        bad |= {collision_key, "collision_free", "min_clearance"}
    for key, tol in VIOLATION_TOL.items():
        v = s.get(key)
        if v is not None and float(v) > tol:
            bad.add(key)
    return bad


def _best(summary: Sequence[Mapping[str, Any]], key: str) -> set[int]:
    """Indices of the best summary rows for ``key`` (ties included)."""
    vals = [(i, float(s[key])) for i, s in enumerate(summary) if s.get(key) is not None]
    if len(vals) < 2:
        return set()
    if key in HIGHER_IS_BETTER:
        target = max(v for _, v in vals)
    elif key in LOWER_IS_BETTER:
        target = min(v for _, v in vals)
    else:
        return set()
    tol = _TIE_TOL.get(key, 0.0) + 1e-9 * abs(target)
    best = {i for i, v in vals if abs(v - target) <= tol}
    return set() if len(best) == len(vals) else best


def table_marks(
    summary: Sequence[Mapping[str, Any]], cols: Sequence[tuple[str, str, str]]
) -> tuple[list[str], list[list[tuple[str, str]]]]:
    """Header and cells ``(text, mark)`` with mark ``""``, ``"best"`` or ``"bad"``.

    "Best" is decided within each scenario and only among the methods that are collision-free
    and ran without errors (a colliding method's short path is no merit); "bad" marks a
    collision, a violation (:data:`VIOLATION_TOL`) or an error.
    """
    header = ["scenario", "method"] + [h for _, h, _ in cols]
    best: dict[tuple[int, str], bool] = {}
    by_scen: dict[str, list[int]] = {}
    for i, s in enumerate(summary):
        by_scen.setdefault(str(s["scenario"]), []).append(i)

    def collision_free(s: Mapping[str, Any]) -> bool:
        key = kind_report(row_kind(s)).collision_key
        return not s.get("errors") and s.get(key) is not None and float(s[key]) == 0.0

    for idx in by_scen.values():
        safe = [i for i in idx if collision_free(summary[i])]
        sub = [summary[i] for i in safe]
        for key, _, _ in cols:
            for j in _best(sub, key):
                best[(safe[j], key)] = True
    cells = []
    for i, s in enumerate(summary):
        bad = bad_keys(s, kind_report(row_kind(s)).collision_key)
        method = str(s["method"]) + (f" ({s['errors']} errors)" if s.get("errors") else "")
        row = [(str(s["scenario"]), ""), (method, "bad" if s.get("errors") else "")]
        row += [(fmt(s.get(key)), "bad" if key in bad else
                 "best" if best.get((i, key), False) else "") for key, _, _ in cols]
        cells.append(row)
    return header, cells


#: How the terminal marks a cell (best, bad).
TEXT_MARK = {"": "", "best": "*", "bad": "!"}


def text_grid(header: Sequence[str], rows: Sequence[Sequence[str]], left: int = 1) -> list[str]:
    """Aligned plain-text columns (the first ``left`` columns left-aligned)."""
    w = [max(len(h), *(len(r[j]) for r in rows)) if rows else len(h)
         for j, h in enumerate(header)]

    def line(cells: Sequence[str]) -> str:
        return "  ".join(c.ljust(w[j]) if j < left else c.rjust(w[j])
                         for j, c in enumerate(cells)).rstrip()

    return [line(header), "  ".join("-" * x for x in w), *(line(r) for r in rows)]


def format_table(
    rows: Sequence[Mapping[str, Any]], kind: str | None = None, full: bool = False
) -> str:
    """Plain-text tables for the terminal: the verdict, then one block per scenario.

    Parameters
    ----------
    rows
        Tidy result rows.
    kind
        A scenario kind (``"ds"``, ``"uav"``) to restrict to; ``None`` prints every kind.
    full
        Every summary column; default leaves out :data:`TERMINAL_SKIP` and fits
        :data:`TERMINAL_WIDTH` columns.
    """
    parts = []
    kinds = list(dict.fromkeys(row_kind(r) for r in rows))
    kinds.sort(key=lambda k: list(KINDS).index(k) if k in KINDS else len(KINDS))
    for k in kinds:
        if kind not in (None, k):
            continue
        spec = kind_report(k)
        cols = spec.columns if full else tuple(c for c in spec.columns
                                                if c[0] not in TERMINAL_SKIP)
        sub = [r for r in rows if r.get("kind", "ds") == k]
        summary = summarize(sub, cols)
        header, cells = table_marks(summary, cols)
        short = [TERMINAL_HEADERS.get(key, h) if not full else h for (key, h, _) in cols]
        text = [[c + TEXT_MARK[m] for c, m in row] for row in cells]
        lines = [f"{spec.heading}: per scenario (clearance: {spec.clearance_unit})"]
        grid = text_grid(["method", *short], [r[1:] for r in text])
        lines += grid[:2]
        prev = None
        for r, s, g in zip(text, summary, grid[2:], strict=True):
            if r[0] != prev:
                seeds = f"{s['seeds']} seed{'s' if s['seeds'] != 1 else ''}"
                measure = s.get("clearance_measure")
                named = measure and k in SCENARIO_KINDS and SCENARIO_KINDS[k].names_measure
                lines.append(f"{r[0]}  ({seeds}" + (f"; clearance = {measure}" if named
                                                    else "") + ")")
                prev = r[0]
            lines.append(g)
        parts.append("\n".join(lines))
    if parts:
        parts.append("(* = best among the collision-free methods of its scenario; "
                     "! = collision, violation or error)")
    return "\n\n".join(parts)
