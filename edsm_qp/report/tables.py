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
from ..compare.metrics import (
    HIGHER_IS_BETTER,
    HIST_KEY,
    HIST_RATIO,
    LOWER_IS_BETTER,
    METRIC,
    METRICS,
    pooled_percentile,
    summary_column,
)
from .rules import NOISE_FLOOR, RULE, failed_rules
from .style import fmt, percent

__all__ = [
    "DS_SUMMARY",
    "KINDS",
    "POOLED_NOTE",
    "TERMINAL_HEADERS",
    "TERMINAL_SKIP",
    "TERMINAL_WIDTH",
    "TIMING",
    "UAV_SUMMARY",
    "VIOLATION_TOL",
    "KindReport",
    "aggregate",
    "bad_keys",
    "fit_grid",
    "format_table",
    "header_with_unit",
    "kind_report",
    "pooled_times",
    "register_kind",
    "summarize",
    "table_marks",
    "table_columns",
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
    summary_column("calls", "calls [count]"),
    summary_column("t_median_us", "median [µs]"),
    summary_column("t_p99_us", "p99 [µs]"),
)
#: What a pooled p99 is, said once under every table that shows one.
POOLED_NOTE = (f"p95 / p99: over the pooled calls of every run of the row, to one bin of the "
               f"time histogram (log bins 0.1 µs .. 1 s, each {100 * (HIST_RATIO - 1):.1f} % "
               "wide; the bin's upper edge, an upper bound); ≤ marks the largest per-run "
               "value where the runs hold no histogram (an older results.json): still an upper "
               "bound, as no run has more than 1 % of its calls above its own p99.")
#: Row keys every summary row aggregates (the verdict rules need them), shown or not.
RULE_KEYS: tuple[tuple[str, str], ...] = (
    ("calls", "sum"), ("violated_steps", "sum"), ("max_slack", "max"),
    ("solver_failures", "sum"), ("upper_violation", "max"), ("limit_violation", "max"),
    ("peak_overload_g", "max"), ("final_error", "max"), ("reached", "mean"),
)
#: ``(key, aggregation)`` of the metrics with a rule of their own (a violation threshold).
_METRIC_RULE_KEYS: tuple[tuple[str, str], ...] = tuple(
    (r.key, METRIC[r.key].how or "max") for r in RULE.values() if r.key in METRIC)
#: The columns that show each rule's evidence (a table flagging the rule shows them).
EVIDENCE: dict[str, tuple[str, ...]] = {
    "dynamics": ("upper_violation",),
    "limit": ("limit_violation",),
    "qp": ("violated_steps", "max_slack", "solver_failures"),
}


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


def pooled_times(rows: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """p95 and p99 [µs] of the calls of ``rows`` pooled (``t_p95_us``, ``t_p99_us``), and
    ``t_pooled``: whether they are.

    One timed row: its own percentiles (exact).  Several, each with a time histogram
    (:data:`~edsm_qp.compare.metrics.HIST_KEY`): :func:`~edsm_qp.compare.metrics.pooled_percentile`
    (an upper bound, one bin tight).  Otherwise (rows of a results file written before the
    histogram, or UAV rows, whose law keeps no per-call times) the largest per-run value with
    ``t_pooled`` false: still an upper bound on the pooled percentile (no run has more than
    1 % of its calls above its own p99, so neither has the pool).
    """
    timed = [r for r in rows if r.get("t_p99_us") is not None]
    if len(timed) <= 1:
        r = timed[0] if timed else {}
        return {"t_p95_us": aggregate([r.get("t_p95_us")], "max"),
                "t_p99_us": aggregate([r.get("t_p99_us")], "max"), "t_pooled": True}
    if all(r.get(HIST_KEY) for r in timed):
        hists = [r[HIST_KEY] for r in timed]
        return {"t_p95_us": pooled_percentile(hists, 95.0),
                "t_p99_us": pooled_percentile(hists, 99.0), "t_pooled": True}
    return {"t_p95_us": aggregate([r.get("t_p95_us") for r in timed], "max"),
            "t_p99_us": aggregate([r.get("t_p99_us") for r in timed], "max"), "t_pooled": False}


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
        for key, how in RULE_KEYS + _METRIC_RULE_KEYS:
            s[key] = aggregate([r.get(key) for r in ok], how)
        for key, _, how in cols:
            s[key] = aggregate([r.get(key) for r in ok], how)
        s.update(pooled_times(ok))
        out.append(s)
    return out


#: Absolute tolerance under which two summary values count as a tie (per metric).
_TIE_TOL: dict[str, float] = {m.key: m.tie for m in METRICS if m.tie}
#: Tolerances above which a value is a *violation* (drawn red): upper-part violation
#: [state units/s], limit use [-] (1 = at the limit), QP slack [rate units], QP failures and
#: violated steps [count] (from the metric table).
VIOLATION_TOL: dict[str, float] = {m.key: m.violation for m in METRICS
                                   if m.violation is not None}


def bad_keys(s: Mapping[str, Any], collision_key: str = "collisions",
             success: str | None = None) -> set[str]:
    """Keys of a summary (or result) row whose column shows a broken verdict rule
    (:data:`~edsm_qp.report.rules.RULES`): a collision, the task missed (``success``: the
    kind's success key), the dynamics, the input limit or the QP constraints broken."""
    bad: set[str] = set()
    for rule in failed_rules(s, success, collision_key):
        if rule == "collision":
            bad |= {collision_key, "collision_free", "min_clearance"}
        elif rule == "task" and success:
            bad.add(success)
        elif rule == "qp":
            counted = s.get("violated_steps") is not None
            bad |= {k for k in EVIDENCE["qp"] if s.get(k) is not None
                    and (k != "max_slack" or not counted)
                    and (k == "max_slack" or float(s[k]) > 0)}
        else:
            bad |= set(EVIDENCE.get(rule, RULE[rule].evidence if rule in RULE else ()))
    return bad


def header_with_unit(key: str, header: str, clearance_unit: str = "") -> str:
    """``header`` with its unit in brackets (from the metric table) when it has none; a
    percentage column says ``[%]``."""
    m = METRIC.get(key)
    if m is not None and m.display == "percent":
        return header.replace("[-]", "[%]") if "[" in header else f"{header} [%]"
    if "[" in header or m is None or not m.unit:
        return header
    unit = m.unit
    if key == "min_clearance":
        unit = {"distance or h": "state units | h"}.get(clearance_unit, clearance_unit or unit)
    return f"{header} [{unit}]"


def cell_text(key: str, value: Any, pooled: bool = True) -> str:
    """A summary value as its table cell (percentages for rates, else :func:`fmt`; a p95 /
    p99 that is not pooled, see :func:`pooled_times`, as ``≤`` the largest per-run value)."""
    if not pooled and key in ("t_p95_us", "t_p99_us") and value is not None:
        return "≤" + fmt(value)
    m = METRIC.get(key)
    if value is not None and m is not None and m.display == "percent" \
            and not isinstance(value, str):
        return percent(float(value))
    return fmt(value)


def table_columns(kind: str, summary: Sequence[Mapping[str, Any]] | None = None,
                  terminal: bool = False) -> tuple[tuple[str, str, str], ...]:
    """The columns of a kind's per-scenario table: the kind's summary columns (without
    :data:`TERMINAL_SKIP` for the terminal) plus the evidence column of every verdict rule a
    row of ``summary`` breaks (so each flag points at a column of the same table), and
    ``reached`` where a method reached the goal more often than it converged (DS: converged
    counts only the runs that reached it without a collision)."""
    spec = kind_report(kind)
    cols = [c for c in spec.columns if not terminal or c[0] not in TERMINAL_SKIP]
    have = {c[0] for c in cols}
    success = spec.success[0] if spec.success else None
    need: list[str] = []
    for s in summary or ():
        for rule in failed_rules(s, success, spec.collision_key):
            keys = EVIDENCE.get(rule, RULE[rule].evidence if rule in RULE and rule not in
                                ("collision", "task", "errors") else ())
            if rule == "qp":
                keys = tuple(k for k in keys if s.get(k) is not None and
                             (k != "max_slack" or s.get("violated_steps") is None) and
                             (k != "solver_failures" or float(s[k]) > 0))
            need += [k for k in keys if k not in have and k not in need]
        # runs that reached the goal through an obstacle: converged (the task) < reached
        if success and "reached" not in have | set(need) and s.get("reached") is not None \
                and s.get(success) is not None and float(s["reached"]) > float(s[success]):
            need.append("reached")
    order = list(METRIC)
    for key in sorted(need, key=lambda k: order.index(k) if k in order else len(order)):
        if key in METRIC:
            cols.append(summary_column(key))
    return tuple(cols)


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
    if key in METRIC and METRIC[key].timing:  # times closer than the timing noise tie
        tol += NOISE_FLOOR * abs(target)
    best = {i for i, v in vals if abs(v - target) <= tol}
    return set() if len(best) == len(vals) else best


def table_marks(
    summary: Sequence[Mapping[str, Any]], cols: Sequence[tuple[str, str, str]]
) -> tuple[list[str], list[list[tuple[str, str]]]]:
    """Header (with units) and cells ``(text, mark)`` with mark ``""``, ``"best"`` or ``"bad"``.

    "Best" is decided within each scenario and only among the methods that are collision-free
    and ran without errors (a colliding method's short path is no merit); "bad" marks the
    column of a broken verdict rule (:func:`bad_keys`) or an error.
    """
    unit = kind_report(row_kind(summary[0])).clearance_unit if summary else ""
    header = ["scenario", "method"] + [header_with_unit(k, h, unit) for k, h, _ in cols]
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
        spec = kind_report(row_kind(s))
        bad = bad_keys(s, spec.collision_key, spec.success[0] if spec.success else None)
        method = str(s["method"]) + (f" ({s['errors']} errors)" if s.get("errors") else "")
        row = [(str(s["scenario"]), ""), (method, "bad" if s.get("errors") else "")]
        pooled = s.get("t_pooled", True) is not False
        row += [(cell_text(key, s.get(key), pooled), "bad" if key in bad else
                 "best" if best.get((i, key), False) else "") for key, _, _ in cols]
        cells.append(row)
    return header, cells


#: How the terminal marks a cell (best, bad).
TEXT_MARK = {"": "", "best": "*", "bad": "!"}


def text_grid(header: Sequence[str], rows: Sequence[Sequence[str]], left: int = 1) -> list[str]:
    """Aligned plain-text columns (the first ``left`` columns left-aligned).

    A header with a line break (``"min clear.\\n[m]"``) takes two lines (name, then unit).
    """
    heads = [h.split("\n") for h in header]
    depth = max((len(h) for h in heads), default=1)
    heads = [h + [""] * (depth - len(h)) for h in heads]
    w = [max(max(len(x) for x in h), *(len(r[j]) for r in rows)) if rows else
         max(len(x) for x in h) for j, h in enumerate(heads)]

    def line(cells: Sequence[str]) -> str:
        return "  ".join(c.ljust(w[j]) if j < left else c.rjust(w[j])
                         for j, c in enumerate(cells)).rstrip()

    return [*(line([h[d] for h in heads]) for d in range(depth)),
            "  ".join("-" * x for x in w), *(line(r) for r in rows)]


def fit_grid(header: Sequence[str], rows: Sequence[Sequence[str]], width: int = TERMINAL_WIDTH,
             keep: int = 1, left: int = 1, groups: Sequence[str | None] | None = None
             ) -> list[str]:
    """:func:`text_grid` split into parts of at most ``width`` characters a line.

    The first ``keep`` columns are repeated in every part; ``groups``: a line printed before
    row ``i`` when ``groups[i]`` is not ``None`` (e.g. the scenario of a block of rows).
    """
    ncol = len(header)
    hw = [max(len(x) for x in h.split("\n")) for h in header]
    w = [max(hw[j], *(len(r[j]) for r in rows)) if rows else hw[j] for j in range(ncol)]
    depth = 1 + max((h.count("\n") for h in header), default=0)
    parts: list[list[int]] = []
    cur = list(range(min(keep, ncol)))
    base = sum(w[j] + 2 for j in cur)
    used = base
    for j in range(len(cur), ncol):
        if used + w[j] > width and len(cur) > keep:
            parts.append(cur)
            cur, used = list(range(keep)), base
        cur.append(j)
        used += w[j] + 2
    parts.append(cur)
    out: list[str] = []
    for p, cols in enumerate(parts):
        if p:
            out.append("")
        grid = text_grid([header[j] for j in cols], [[r[j] for j in cols] for r in rows], left)
        out += grid[:depth + 1]
        for i, line in enumerate(grid[depth + 1:]):
            if groups is not None and groups[i] is not None:
                out.append(str(groups[i]))
            out.append(line)
    return out


#: Shorter units of the terminal tables.
_SHORT_UNITS = {"state units": "s.u.", "state units/s": "s.u./s", "state units | h": "s.u.|h",
                "×weight": "×wt", "constraint units": "constr.", "count": "#"}


def _two_lines(short: str, full: str) -> str:
    """A terminal header: the short name over its unit (from the full header)."""
    name = short.split(" [")[0]
    unit = full.rsplit(" [", 1)[1].rstrip("]") if " [" in full else ""
    unit = _SHORT_UNITS.get(unit, unit)
    return f"{name}\n[{unit}]" if unit else name


def format_table(
    rows: Sequence[Mapping[str, Any]], kind: str | None = None, full: bool = False
) -> str:
    """Plain-text tables for the terminal: one block per scenario kind, at most
    :data:`TERMINAL_WIDTH` columns a line (a wide table is split into parts).

    Parameters
    ----------
    rows
        Tidy result rows.
    kind
        A scenario kind (``"ds"``, ``"uav"``) to restrict to; ``None`` prints every kind.
    full
        Every summary column; default leaves out :data:`TERMINAL_SKIP` (but keeps the
        evidence column of every broken verdict rule).
    """
    parts = []
    bounded = False
    kinds = list(dict.fromkeys(row_kind(r) for r in rows))
    kinds.sort(key=lambda k: list(KINDS).index(k) if k in KINDS else len(KINDS))
    for k in kinds:
        if kind not in (None, k):
            continue
        spec = kind_report(k)
        sub = [r for r in rows if r.get("kind", "ds") == k]
        cols = table_columns(k, summarize(sub, spec.columns), terminal=not full)
        summary = summarize(sub, cols)
        header, cells = table_marks(summary, cols)
        short = [header[2 + j] if full else _two_lines(
            TERMINAL_HEADERS.get(key, h), header[2 + j]) for j, (key, h, _) in enumerate(cols)]
        text = [[c + TEXT_MARK[m] for c, m in row] for row in cells]
        bounded = bounded or any(c.startswith("≤") for r in text for c in r)
        if not full:
            pct = [j for j, (key, _, _) in enumerate(cols, 2) if key in METRIC
                   and METRIC[key].display == "percent"]
            text = [[c.replace(" %", "") if j in pct else c for j, c in enumerate(r)]
                    for r in text]
        groups: list[str | None] = []
        prev = None
        for r, s in zip(text, summary, strict=True):
            if r[0] != prev:
                seeds = f"{s['seeds']} seed{'s' if s['seeds'] != 1 else ''}"
                measure = s.get("clearance_measure")
                named = measure and k in SCENARIO_KINDS and SCENARIO_KINDS[k].names_measure
                groups.append(f"{r[0]}  ({seeds}" + (f"; clearance = {measure}" if named
                                                     else "") + ")")
                prev = r[0]
            else:
                groups.append(None)
        lines = [f"{spec.heading}: per scenario (clearance: {spec.clearance_unit})"]
        lines += fit_grid(["method", *short], [r[1:] for r in text], groups=groups)
        parts.append("\n".join(lines))
    if parts:
        parts.append("(* = best among the collision-free methods of its scenario;\n"
                     " ! = the column of a broken verdict rule, or an error;\n"
                     " s.u. = state units, h = barrier value [-], # = count, "
                     "ẋU err = max |ẋ_U − f_U|;\n p99: of the pooled calls, to one "
                     f"{100 * (HIST_RATIO - 1):.1f} % bin" + (
                         "; ≤ = the largest per-run p99 (no time histogram)" if bounded
                         else "") + ")")
    return "\n\n".join(parts)
