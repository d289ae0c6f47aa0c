"""Reports of a comparison or a sweep: Markdown, self-contained HTML, PNG figures.

:func:`write_report` turns the tidy rows (and the traces of seed 0) of a comparison into

* ``report.md`` — a ``## Summary`` first (:func:`verdict_sections`: per scenario kind and
  method the collision-free and success rates with Wilson 95 % intervals over every seed, worst
  clearance, limit use, violated runs, median / p99 time, and a ranked recommendation), then
  the per-scenario tables ("best" in bold only among the collision-free methods; collisions,
  violations and errors marked ✗), a timing table, figures linked from ``figures/``, and a
  "how this was run" block (versions, command, seeds);
* ``report.html`` — the same, self-contained: figures embedded as base64 PNGs, best values
  green, collisions and violations red; tables scroll instead of being cut off;
* ``figures/*.png`` — per scenario: trajectories with the obstacles drawn, and clearance and
  input (DS) / overload (UAV) histories, all of seed 0 (the titles say so).

A scenario kind (``"ds"``, ``"uav"``, or a new one) plugs into the summary and the tables with
:func:`register_kind`.  :func:`load_results` / :func:`load_traces` read a run directory back
(``edsm-qp report DIR``).  :func:`write_sweep_report` does the same for a parameter sweep (line
plots with the min–max over seeds for one parameter, heat maps of the mean and of the spread
for two).  Figures need matplotlib (the ``plot`` extra); without it the reports are written
without figures and :data:`PLOT_HINT` says what to install.  matplotlib is imported only
inside the plotting functions (never by ``import edsm_qp``), with the non-interactive Agg
backend.
"""

from __future__ import annotations

import base64
import html
import math
import platform
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .compare.metrics import HIGHER_IS_BETTER, LOWER_IS_BETTER

__all__ = [
    "KINDS",
    "PLOT_HINT",
    "KindReport",
    "format_table",
    "load_results",
    "load_traces",
    "method_verdicts",
    "plotting_available",
    "rank_methods",
    "recommendation",
    "register_kind",
    "run_info",
    "save_trace",
    "summarize",
    "sweep_points",
    "verdict_sections",
    "wilson",
    "write_report",
    "write_sweep_report",
]

PLOT_HINT = 'figures need matplotlib: pip install "edsm_qp[plot]"'

#: Summary columns of DS and UAV scenarios: (row key, header, aggregation).
DS_SUMMARY: tuple[tuple[str, str, str], ...] = (
    ("collisions", "collisions", "sum"),
    ("collision_free", "collision-free [-]", "mean"),
    ("min_clearance", "min clearance", "min"),
    ("upper_violation", "upper viol. [1/s]", "max"),
    ("limit_violation", "limit use [-]", "max"),
    ("converged", "converged [-]", "mean"),
    ("effort", "effort", "mean"),
    ("path_length", "path length", "mean"),
    ("t_median_us", "t median [µs]", "median"),
    ("t_p99_us", "t p99 [µs]", "median"),
    ("solver_failures", "QP failures", "sum"),
    ("violated_steps", "violated steps", "sum"),
    ("max_slack", "max slack", "max"),
)
UAV_SUMMARY: tuple[tuple[str, str, str], ...] = (
    ("collisions", "collisions", "sum"),
    ("min_clearance", "min clearance [m]", "min"),
    ("intercepted", "intercepted", "mean"),
    ("intercept_time", "intercept time [s]", "mean"),
    ("miss_distance", "miss [m]", "max"),
    ("peak_overload_g", "peak overload [g]", "max"),
    ("limit_violation", "limit use [-]", "max"),
    ("effort", "effort [m²/s³]", "mean"),
    ("t_median_us", "t median [µs]", "median"),
    ("t_p99_us", "t p99 [µs]", "median"),
    ("solver_failures", "QP failures", "sum"),
    ("max_slack", "max slack", "max"),
)



#: Columns left out of the terminal table (they stay in the reports and the files).
TERMINAL_SKIP: frozenset[str] = frozenset(
    {"path_length", "max_slack", "upper_violation_int", "collision_free", "effort",
     "miss_distance", "solver_failures", "intercept_time"})
#: Short headers of the terminal table (it has to fit 100 columns).
TERMINAL_HEADERS: dict[str, str] = {
    "collisions": "coll.",
    "min_clearance": "min clear.",
    "upper_violation": "upper viol.",
    "limit_violation": "limit use",
    "converged": "conv.",
    "intercepted": "hit",
    "peak_overload_g": "peak [g]",
    "t_median_us": "med [µs]",
    "t_p99_us": "p99 [µs]",
    "violated_steps": "viol.",
}
#: Widest terminal table line [characters].
TERMINAL_WIDTH = 100
TIMING: tuple[tuple[str, str, str], ...] = (
    ("calls", "calls", "sum"),
    ("t_median_us", "median [µs]", "median"),
    ("t_p99_us", "p99 [µs]", "median"),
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


register_kind(KindReport("ds", "Dynamical-system scenarios", DS_SUMMARY,
                         ("converged", "converged"), clearance_unit="distance or h"))
register_kind(KindReport("uav", "UAV guidance scenarios", UAV_SUMMARY,
                         ("intercepted", "intercepted"), clearance_unit="m"))


def _kind(kind: str) -> KindReport:
    if kind == "multirotor" and kind not in KINDS:  # its module is imported only when needed
        from .compare.multirotor import MULTIROTOR_SUMMARY

        register_kind(KindReport("multirotor", "Multirotor scenarios (rotorpy)",
                                 MULTIROTOR_SUMMARY, ("converged", "reached goal"),
                                 clearance_unit="m"))
    if kind not in KINDS:  # an unregistered kind still gets a table of its numeric columns
        register_kind(KindReport(kind, f"{kind} scenarios", DS_SUMMARY, None))
    return KINDS[kind]


# -- tables -----------------------------------------------------------------------------------
def _agg(values: list[Any], how: str) -> Any:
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
        kind = str(rs[0].get("kind", "ds"))
        cols = columns if columns is not None else _kind(kind).columns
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
            s[key] = _agg([r.get(key) for r in ok], how)
        out.append(s)
    return out


def _fmt(v: Any) -> str:
    if v is None:
        return "–"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    x = float(v)
    if x == 0:
        return "0"
    if x.is_integer() and abs(x) < 1e9:
        return str(int(x))
    if abs(x) >= 1e4 or abs(x) < 1e-3:
        return f"{x:.1e}"
    return f"{x:.3g}" if abs(x) < 100 else f"{x:.1f}"


#: Absolute tolerance under which two summary values count as a tie (per metric).
_TIE_TOL: dict[str, float] = {"max_slack": 1e-6, "upper_violation": 1e-9, "limit_violation": 1e-9}
#: Tolerances above which a value is a *violation* (drawn red): upper-part violation
#: [state units/s], limit use [-] (1 = at the limit), QP slack [rate units].
VIOLATION_TOL: dict[str, float] = {"upper_violation": 1e-6, "limit_violation": 1.0 + 1e-6,
                                   "max_slack": 1e-6, "violated_steps": 0.0,
                                   "solver_failures": 0.0}


def _bad_keys(s: Mapping[str, Any], collision_key: str = "collisions") -> set[str]:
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


def _table_marks(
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
        key = _kind(str(s.get("kind", "ds"))).collision_key
        return not s.get("errors") and s.get(key) is not None and float(s[key]) == 0.0

    for idx in by_scen.values():
        safe = [i for i in idx if collision_free(summary[i])]
        sub = [summary[i] for i in safe]
        for key, _, _ in cols:
            for j in _best(sub, key):
                best[(safe[j], key)] = True
    cells = []
    for i, s in enumerate(summary):
        bad = _bad_keys(s, _kind(str(s.get("kind", "ds"))).collision_key)
        method = str(s["method"]) + (f" ({s['errors']} errors)" if s.get("errors") else "")
        row = [(str(s["scenario"]), ""), (method, "bad" if s.get("errors") else "")]
        row += [(_fmt(s.get(key)), "bad" if key in bad else
                 "best" if best.get((i, key), False) else "") for key, _, _ in cols]
        cells.append(row)
    return header, cells


def _table_cells(
    summary: Sequence[Mapping[str, Any]], cols: Sequence[tuple[str, str, str]]
) -> tuple[list[str], list[list[tuple[str, bool]]]]:
    """Header and cells ``(text, is_best)`` (see :func:`_table_marks`)."""
    header, cells = _table_marks(summary, cols)
    return header, [[(c, m == "best") for c, m in row] for row in cells]


_TEXT_MARK = {"": "", "best": "*", "bad": "!"}


def _text_grid(header: Sequence[str], rows: Sequence[Sequence[str]],
               left: int = 1) -> list[str]:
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
    kinds = list(dict.fromkeys(str(r.get("kind", "ds")) for r in rows))
    kinds.sort(key=lambda k: list(KINDS).index(k) if k in KINDS else len(KINDS))
    for k in kinds:
        if kind not in (None, k):
            continue
        spec = _kind(k)
        cols = spec.columns if full else tuple(c for c in spec.columns
                                                if c[0] not in TERMINAL_SKIP)
        sub = [r for r in rows if r.get("kind", "ds") == k]
        summary = summarize(sub, cols)
        header, cells = _table_marks(summary, cols)
        short = [TERMINAL_HEADERS.get(key, h) if not full else h for (key, h, _) in cols]
        text = [[c + _TEXT_MARK[m] for c, m in row] for row in cells]
        lines = [f"{spec.heading}: per scenario (clearance: {spec.clearance_unit})"]
        grid = _text_grid(["method", *short], [r[1:] for r in text])
        lines += grid[:2]
        prev = None
        for r, s, g in zip(text, summary, grid[2:], strict=True):
            if r[0] != prev:
                seeds = f"{s['seeds']} seed{'s' if s['seeds'] != 1 else ''}"
                measure = s.get("clearance_measure")
                lines.append(f"{r[0]}  ({seeds}" + (f"; clearance = {measure}" if measure
                                                    and k == "ds" else "") + ")")
                prev = r[0]
            lines.append(g)
        parts.append("\n".join(lines))
    if parts:
        parts.append("(* = best among the collision-free methods of its scenario; "
                     "! = collision, violation or error)")
    return "\n\n".join(parts)


def _md_table(summary: Sequence[Mapping[str, Any]], cols: Sequence[tuple[str, str, str]]) -> str:
    header, cells = _table_marks(summary, cols)
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for row in cells:
        lines.append("| " + " | ".join(
            f"**{c}**" if m == "best" else f"{c} ✗" if m == "bad" else c for c, m in row) + " |")
    return "\n".join(lines)


def _html_table(summary: Sequence[Mapping[str, Any]], cols: Sequence[tuple[str, str, str]]) -> str:
    header, cells = _table_marks(summary, cols)
    out = ['<div class="scroll"><table>',
           "<tr>" + "".join(f"<th>{html.escape(h)}</th>" for h in header) + "</tr>"]
    for row in cells:
        tds = "".join(
            f'<td class="{m}">{html.escape(c)}</td>' if m else f"<td>{html.escape(c)}</td>"
            for c, m in row
        )
        cls = ' class="bad"' if any(m == "bad" for _, m in row) else ""
        out.append(f"<tr{cls}>{tds}</tr>")
    out.append("</table></div>")
    return "\n".join(out)


# -- the verdict ------------------------------------------------------------------------------
def wilson(successes: float, n: float, z: float = 1.959964) -> tuple[float, float]:
    """Wilson score interval of a proportion (95 % by default).

    Parameters
    ----------
    successes, n
        Count of successes and of trials (``n = 0`` gives ``(0, 1)``).
    """
    if n <= 0:
        return 0.0, 1.0
    p = successes / n
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return max(0.0, c - h), min(1.0, c + h)


def method_verdicts(rows: Sequence[Mapping[str, Any]], kind: str) -> list[dict[str, Any]]:
    """Per method, over every scenario of ``kind`` and every seed: the numbers of the verdict.

    Returns one dictionary per method (first-seen order) with ``method``, ``runs``,
    ``trajectories``, ``collision_free`` (rate) and ``collision_free_ci`` (Wilson 95 % over
    trajectories), ``success`` / ``success_ci`` (the kind's success rate, ``None`` if it has
    none), ``worst_clearance``, ``limit_use`` (max), ``violations`` (runs with a violation,
    see :data:`VIOLATION_TOL`), ``violation_what``, ``errors``, ``t_median_us`` (median over
    runs) and ``t_p99_us`` (median over runs of each run's p99).
    """
    spec = _kind(kind)
    out = []
    by_m: dict[str, list[Mapping[str, Any]]] = {}
    for r in rows:
        if str(r.get("kind", "ds")) == kind:
            by_m.setdefault(str(r["method"]), []).append(r)
    for meth, rs in by_m.items():
        ok = [r for r in rs if str(r.get("status", "ok")) == "ok"]
        n = sum(int(r.get("n_traj") or 1) for r in ok)
        coll = sum(float(r.get(spec.collision_key) or 0) for r in ok)
        v: dict[str, Any] = {"method": meth, "runs": len(rs), "errors": len(rs) - len(ok),
                             "trajectories": n}
        v["collision_free"] = (n - coll) / n if n else None
        v["collision_free_ci"] = wilson(n - coll, n) if n else None
        v["success"] = v["success_ci"] = None
        if spec.success is not None:
            key = spec.success[0]
            vals = [(float(r[key]), int(r.get("n_traj") or 1)) for r in ok
                    if r.get(key) is not None]
            m = sum(k for _, k in vals)
            if m:
                hits = sum(x * k for x, k in vals)
                v["success"] = hits / m
                v["success_ci"] = wilson(hits, m)
        v["worst_clearance"] = _agg([r.get("min_clearance") for r in ok], "min")
        v["limit_use"] = _agg([r.get("limit_violation") for r in ok], "max")
        what: set[str] = set()
        nviol = 0
        for r in ok:
            bad = _bad_keys(r, spec.collision_key) - {spec.collision_key, "collision_free",
                                                      "min_clearance"}
            nviol += bool(bad)
            what |= bad
        v["violations"] = nviol
        v["violation_what"] = sorted(what)
        v["upper_violation"] = _agg([r.get("upper_violation") for r in ok], "max")
        v["violated_steps"] = _agg([r.get("violated_steps") for r in ok], "sum")
        v["t_median_us"] = _agg([r.get("t_median_us") for r in ok], "median")
        v["t_p99_us"] = _agg([r.get("t_p99_us") for r in ok], "median")
        out.append(v)
    return out


def _pct(x: float | None) -> str:
    if x is None:
        return "–"
    return f"{100 * x:.0f} %" if x < 0.995 or x == 1.0 else f"{100 * x:.1f} %"


def _rate(v: Mapping[str, Any], key: str) -> str:
    if v.get(key) is None:
        return "–"
    lo, hi = v[f"{key}_ci"]
    return f"{_pct(v[key])} [{100 * lo:.0f}–{100 * hi:.0f}]"


def _is_safe(v: Mapping[str, Any]) -> bool:
    return v["collision_free"] == 1.0 and not v["violations"] and not v["errors"]


def rank_methods(verdicts: Sequence[Mapping[str, Any]]) -> list[Mapping[str, Any]]:
    """Methods ranked for trust: collision-free rate, then no violations, then success rate,
    then median compute time."""
    def key(v: Mapping[str, Any]) -> tuple[float, ...]:
        return (
            -(v["collision_free"] if v["collision_free"] is not None else -1.0),
            float(v["violations"] > 0) + float(v["errors"] > 0),
            -(v["success"] if v["success"] is not None else 0.0),
            v["t_median_us"] if v["t_median_us"] is not None else math.inf,
        )

    return sorted(verdicts, key=key)


_VIOLATION_WORDS = {
    "upper_violation": "the dynamics (ẋ_U ≠ f_U)",
    "limit_violation": "the input limit",
    "max_slack": "the QP constraints (slack > 0)",
    "violated_steps": "the QP constraints (slack > 0)",
    "solver_failures": "the QP solver (failures)",
}


#: What a method that breaks one kind of constraint is still good for.
_USE_ONLY = {
    "the dynamics (ẋ_U ≠ f_U)": "for first-order systems (it does not keep ẋ_U = f_U)",
    "the input limit": "where no input limit applies",
    "the QP constraints (slack > 0)": "where a relaxed (slack) safety constraint is acceptable",
}


def recommendation(verdicts: Sequence[Mapping[str, Any]], success_label: str | None) -> list[str]:
    """The ranked recommendation: one sentence per method, most trustworthy first."""
    ranked = rank_methods(verdicts)
    safe = [v for v in ranked if _is_safe(v)]
    roles: dict[str, list[str]] = {str(v["method"]): [] for v in ranked}

    def unique_best(cands: list[Mapping[str, Any]], key: str, high: bool) -> None | str:
        vals = [v for v in cands if v.get(key) is not None]
        if len(vals) < 2:
            return None
        target = (max if high else min)(float(v[key]) for v in vals)
        best = [v for v in vals if abs(float(v[key]) - target) <= 1e-9 * max(1.0, abs(target))]
        return str(best[0]["method"]) if len(best) == 1 else None

    for key, high, role in (("success", True, f"the highest {success_label} rate"),
                            ("t_median_us", False, "the fastest safe call"),
                            ("worst_clearance", True, "the widest worst-case margin")):
        if key == "success" and not success_label:
            continue
        winner = unique_best(safe, key, high)
        if winner is not None:
            roles[winner].append(role)
    lines = []
    for i, v in enumerate(ranked, 1):
        m = str(v["method"])
        n = v["trajectories"]
        succ = (f", {success_label} {_pct(v['success'])}"
                if v["success"] is not None and success_label else "")
        t = f", {_fmt(v['t_median_us'])} µs median per call" if v["t_median_us"] else ""
        every = "the 1 trajectory" if n == 1 else f"all {n} trajectories"
        if v["errors"]:
            why = f"**avoid**: {v['errors']} of {v['runs']} runs ended in an error"
        elif v["collision_free"] is not None and v["collision_free"] < 1.0:
            why = (f"**do not trust for safety**: collides in "
                   f"{_pct(1 - v['collision_free'])} of {n} trajectories "
                   f"(worst clearance {_fmt(v['worst_clearance'])})")
        elif v["violations"]:
            what = ", ".join(dict.fromkeys(_VIOLATION_WORDS.get(w, w)
                                           for w in v["violation_what"]))
            use = [_USE_ONLY[w] for w in dict.fromkeys(
                _VIOLATION_WORDS.get(w, w) for w in v["violation_what"]) if w in _USE_ONLY]
            why = (f"collision-free in {every}, **but breaks {what}** in "
                   f"{v['violations']} of {v['runs']} runs"
                   + (f" — use it only {' and '.join(use)}" if use else ""))
        else:
            r = roles[m]
            why = (f"**trust** — collision-free in {every}, no violations"
                   + (f"; {', '.join(r)}" if r else ""))
        lines.append(f"{i}. {m}: {why}{succ}{t}.")
    return lines


def _verdict_cells(verdicts: Sequence[Mapping[str, Any]],
                   success: str | None) -> tuple[list[str], list[list[tuple[str, str]]]]:
    header = ["method", "runs", "collision-free [95 % CI]"]
    if success:
        header.append(f"{success} [95 % CI]")
    header += ["worst clearance", "limit use", "violated runs", "t median [µs]", "t p99 [µs]"]
    cells = []
    for v in rank_methods(verdicts):
        coll = v["collision_free"] is not None and v["collision_free"] < 1.0
        row = [(str(v["method"]), "bad" if v["errors"] else ""), (str(v["runs"]), ""),
               (_rate(v, "collision_free"), "bad" if coll else "")]
        if success:
            row.append((_rate(v, "success"), ""))
        lu = v["limit_use"]
        row += [(_fmt(v["worst_clearance"]), "bad" if coll else ""),
                (_fmt(lu), "bad" if lu is not None and lu > VIOLATION_TOL["limit_violation"]
                 else ""),
                (str(v["violations"]), "bad" if v["violations"] else ""),
                (_fmt(v["t_median_us"]), ""), (_fmt(v["t_p99_us"]), "")]
        cells.append(row)
    return header, cells


def verdict_sections(rows: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """The ``## Summary`` of a comparison as Markdown, HTML, plain text and JSON-ready data."""
    md: list[str] = []
    hb: list[str] = []
    txt: list[str] = []
    data: dict[str, Any] = {}
    kinds = [k for k in KINDS if any(str(r.get("kind", "ds")) == k for r in rows)]
    kinds += [k for k in dict.fromkeys(str(r.get("kind", "ds")) for r in rows) if k not in kinds]
    for k in kinds:
        spec = _kind(k)
        verdicts = method_verdicts(rows, k)
        if not verdicts:
            continue
        label = spec.success[1] if spec.success else None
        scen = list(dict.fromkeys(str(r["scenario"]) for r in rows
                                  if str(r.get("kind", "ds")) == k))
        seeds = sorted({int(r.get("seed") or 0) for r in rows if str(r.get("kind", "ds")) == k})
        title = (f"{spec.heading} ({len(scen)} scenario{'s' if len(scen) != 1 else ''}, "
                 f"seeds {seeds[0]}–{seeds[-1]})" if len(seeds) > 1 else
                 f"{spec.heading} ({len(scen)} scenario{'s' if len(scen) != 1 else ''}, "
                 f"seed {seeds[0]})")
        header, cells = _verdict_cells(verdicts, label)
        rec = recommendation(verdicts, label)
        md += [f"### {title}", "", "| " + " | ".join(header) + " |",
               "|" + "---|" * len(header)]
        md += ["| " + " | ".join(f"{c} ✗" if m == "bad" else c for c, m in row) + " |"
               for row in cells]
        md += ["", "Recommendation, most trustworthy first:", "", *rec, ""]
        hb.append(f"<h3>{html.escape(title)}</h3>")
        hb.append('<div class="scroll"><table class="verdict"><tr>'
                  + "".join(f"<th>{html.escape(h)}</th>" for h in header) + "</tr>")
        for row in cells:
            cls = ' class="bad"' if any(m == "bad" for _, m in row) else ""
            hb.append(f"<tr{cls}>" + "".join(
                f'<td class="{m}">{html.escape(c)}</td>' if m else f"<td>{html.escape(c)}</td>"
                for c, m in row) + "</tr>")
        hb.append("</table></div><p>Recommendation, most trustworthy first:</p><ol>")
        hb += [f"<li>{_md_inline(line.split('. ', 1)[1])}</li>" for line in rec]
        hb.append("</ol>")
        short = {"collision-free [95 % CI]": "coll.-free % [CI]",
                 f"{label} [95 % CI]": {"converged": "conv. % [CI]",
                                        "intercepted": "hit % [CI]"}.get(str(label),
                                                                         f"{label} % [CI]"),
                 "worst clearance": "worst cl.", "violated runs": "viol.",
                 "limit use": "limit", "t median [µs]": "med [µs]", "t p99 [µs]": "p99 [µs]"}
        txt.append(f"Summary, {title}")
        txt += _text_grid([short.get(h, h) for h in header],
                          [[c.replace(" % [", " [") + _TEXT_MARK[m] for c, m in row]
                           for row in cells])
        import textwrap

        for line in rec:
            txt += textwrap.wrap(line.replace("**", ""), TERMINAL_WIDTH,
                                 subsequent_indent="   ")
        txt.append("")
        data[k] = {"title": title, "methods": verdicts, "recommendation":
                   [line.replace("**", "") for line in rec]}
    note = ("Rates are over trajectories (every start of every seed); the brackets are Wilson "
            "95 % intervals. Worst clearance: the least over every run (distance to the "
            "surface for spheres/circles, the barrier value h for other shapes; see the "
            "per-scenario tables). Limit use: peak |u| / limit (> 1 exceeds it). Violated "
            "runs: runs that broke the dynamics (upper part), the input limit or a QP "
            "constraint. Times: median over runs of each run's median / 99th percentile per "
            "call (maxima are in results.csv).")
    md.append(note)
    hb.append(f"<p class='note'>{html.escape(note)}</p>")
    return {"markdown": "\n".join(md), "html": "\n".join(hb), "text": "\n".join(txt).rstrip(),
            "data": data}


def _md_inline(text: str) -> str:
    """Escape ``text`` for HTML and turn Markdown ``**bold**`` into ``<strong>``."""
    parts = html.escape(text).split("**")
    return "".join(f"<strong>{p}</strong>" if i % 2 else p for i, p in enumerate(parts))


# -- result files ------------------------------------------------------------------------------
def _csv_value(text: str) -> Any:
    if text == "":
        return None
    if text in ("True", "False"):
        return text == "True"
    if text.startswith("{"):
        import json

        return json.loads(text)
    try:
        return int(text)
    except ValueError:
        pass
    try:
        return float(text)
    except ValueError:
        return text


def load_results(directory: str | Path, stem: str = "results") -> tuple[dict[str, Any],
                                                                        list[dict[str, Any]]]:
    """``(meta, rows)`` of a run directory: ``<stem>.json``, else ``<stem>.csv``.

    Raises
    ------
    FileNotFoundError
        If neither file exists.
    """
    import csv
    import json

    d = Path(directory)
    jp, cp = d / f"{stem}.json", d / f"{stem}.csv"
    if jp.is_file():
        try:
            data = json.loads(jp.read_text(encoding="utf-8"))
            return dict(data.get("meta") or {}), list(data.get("rows") or [])
        except (ValueError, AttributeError):
            if not cp.is_file():
                raise
    if not cp.is_file():
        raise FileNotFoundError(f"no {stem}.json or {stem}.csv in {str(d)!r}")
    with cp.open(encoding="utf-8", newline="") as fh:
        rows = [{k: _csv_value(v) for k, v in r.items()} for r in csv.DictReader(fh)]
    for r in rows:
        r["params"] = r.get("params") or {}
    return {}, rows


def _jsonable(obj: Any) -> Any:
    if isinstance(obj, Mapping):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        if obj.dtype.kind == "f":
            return [_jsonable(v) for v in obj.tolist()] if obj.ndim else _jsonable(obj.item())
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def save_trace(trace: Mapping[str, Any], path: Path) -> None:
    """Write one figure trace as JSON (so ``edsm-qp report DIR`` can redraw the figures)."""
    import json

    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(_jsonable(trace)), encoding="utf-8")


def _arrays(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {k: _arrays(v) for k, v in obj.items()}
    if isinstance(obj, list) and obj and isinstance(obj[0], dict):
        return [_arrays(v) for v in obj]
    if isinstance(obj, list) and obj and isinstance(obj[0], (int, float, list)) \
            and not isinstance(obj[0], bool):
        try:
            return np.array(obj, dtype=float)
        except (TypeError, ValueError):
            return obj
    return obj


def load_traces(directory: str | Path) -> dict[int, dict[str, Any]]:
    """The traces saved under ``directory/traces/<task index>.json``, by task index."""
    import json

    out: dict[int, dict[str, Any]] = {}
    for p in sorted((Path(directory) / "traces").glob("*.json")):
        if p.stem.isdigit():
            try:
                tr = json.loads(p.read_text(encoding="utf-8"))
            except ValueError:  # a trace cut short by an interrupt
                continue
            tr = _arrays(tr)
            for key in ("obstacles", "upper", "radii"):
                if key in tr and isinstance(tr[key], np.ndarray):
                    tr[key] = tr[key].tolist()
            out[int(p.stem)] = tr
    return out


# -- run information -----------------------------------------------------------------------
def run_info(command: Sequence[str] | None = None, **extra: Any) -> dict[str, Any]:
    """Versions, platform and command line of this run (the "how this was run" block)."""
    import importlib.metadata as md

    versions = {"python": platform.python_version()}
    for pkg in ("edsm_qp", "numpy", "scipy", "osqp", "dask", "distributed", "matplotlib"):
        try:
            versions[pkg] = md.version(pkg)
        except md.PackageNotFoundError:
            versions[pkg] = "not installed"
    info: dict[str, Any] = {
        "command": " ".join(command if command is not None else sys.argv),
        "platform": platform.platform(),
        "machine": platform.machine(),
        "versions": versions,
    }
    info.update(extra)
    return info


def _how_md(meta: Mapping[str, Any]) -> str:
    lines = ["```text"]
    for key, value in meta.items():
        if key == "versions":
            value = ", ".join(f"{k} {v}" for k, v in value.items())
        lines.append(f"{key}: {value}")
    lines.append("```")
    return "\n".join(lines)


# -- figures ---------------------------------------------------------------------------------
def plotting_available() -> bool:
    """True when matplotlib can be imported."""
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        return False
    return True


def _plt() -> Any:
    try:
        import matplotlib
    except ImportError:
        raise ImportError(PLOT_HINT) from None
    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


_COLORS = {
    "nominal": "#7f7f7f",
    "dsm": "#d62728",
    "edsm": "#1f77b4",
    "edsm-nearest": "#17becf",
    "dsm+qp": "#ff7f0e",
    "edsm+qp": "#2ca02c",
    "cbf-qp": "#9467bd",
    "pn": "#7f7f7f",
    "pn+edsm": "#1f77b4",
    "pn+edsm+qp": "#2ca02c",
    "pn+cbf-qp": "#9467bd",
}


def _draw_obstacles_2d(ax: Any, specs: Sequence[Mapping[str, Any]], lims: np.ndarray) -> None:
    from .compare.scenarios import _build_obstacle

    if not specs:
        return
    obstacles = [_build_obstacle(s, 2, "plot") for s in specs]
    gx = np.linspace(lims[0, 0], lims[0, 1], 300)
    gy = np.linspace(lims[1, 0], lims[1, 1], 300)
    XX, YY = np.meshgrid(gx, gy)
    P = np.column_stack([XX.ravel(), YY.ravel()])
    for obs in obstacles:
        h = np.asarray(obs.evaluate(P, 0.0)[0]).reshape(XX.shape)
        ax.contourf(XX, YY, h, levels=[-np.inf, 0.0], colors=["#bbbbbb"], alpha=0.8)
        ax.contour(XX, YY, h, levels=[0.0], colors=["k"], linewidths=0.8)


def _draw_obstacles_3d(ax: Any, specs: Sequence[Mapping[str, Any]]) -> None:
    u, v = np.mgrid[0 : 2 * np.pi : 24j, 0 : np.pi : 12j]
    for s in specs:
        if s["type"] == "sphere":
            axes = np.full(3, float(s["radius"]))
        elif s["type"] == "ellipsoid":
            axes = np.broadcast_to(np.asarray(s.get("axes", 1.0), dtype=float), (3,))
        else:
            continue
        c = np.asarray(s["center"], dtype=float)
        pts = np.stack([np.cos(u) * np.sin(v), np.sin(u) * np.sin(v), np.cos(v)], axis=-1) * axes
        if s.get("rotation") is not None:
            pts = pts @ np.asarray(s["rotation"], dtype=float).T
        ax.plot_wireframe(
            pts[..., 0] + c[0], pts[..., 1] + c[1], pts[..., 2] + c[2], color="0.5",
            linewidth=0.4,
        )


def _ds_trajectory_figure(traces: Sequence[Mapping[str, Any]], path: Path) -> None:
    plt = _plt()
    dim = int(traces[0]["dim"])
    n = len(traces)
    ncol = min(3, n)
    nrow = int(math.ceil(n / ncol))
    proj = {"projection": "3d"} if dim == 3 else {}
    size = (4.2, 4.0) if dim != 3 else (5.0, 4.8)
    fig = plt.figure(figsize=(size[0] * ncol, size[1] * nrow))
    allx = np.vstack([tr["x"] for t in traces for tr in t["trajectories"]])
    specs = traces[0]["obstacles"]
    if dim == 2:
        pts = [allx[:, :2]]
        for s in specs:
            if "center" in s:
                r = float(s.get("radius", np.max(np.asarray(s.get("axes", 1.0), dtype=float))))
                c = np.asarray(s["center"], dtype=float)
                pts.append(np.array([c - r, c + r]))
        P = np.vstack(pts)
        lo, hi = P.min(axis=0), P.max(axis=0)
        pad = 0.08 * (hi - lo).max()
        lims = np.column_stack([lo - pad, hi + pad])
    upper = list(traces[0].get("upper") or [])
    unit = "[state units]"
    labels = ("x1 " + unit, "x2 " + unit, "x3 " + unit)
    if dim == 2 and upper == [0] and traces[0]["trajectories"] and \
            np.asarray(traces[0]["trajectories"][0]["x"]).shape[1] == 2:
        labels = ("x1 (position) [state units]", "x2 = x1' (velocity) [state units/s]", "")
    for k, tr in enumerate(traces):
        ax = fig.add_subplot(nrow, ncol, k + 1, **proj)
        color = _COLORS.get(str(tr["method"]), "C0")
        if dim == 2:
            _draw_obstacles_2d(ax, specs, lims)
        elif dim == 3:
            _draw_obstacles_3d(ax, specs)
        for traj in tr["trajectories"]:
            x = np.asarray(traj["x"])
            if dim == 3:
                ax.plot(x[:, 0], x[:, 1], x[:, 2], color=color, lw=1.2)
                ax.scatter(*x[0, :3], color="k", s=8)
            else:
                ax.plot(x[:, 0], x[:, 1], color=color, lw=1.2)
                ax.plot(x[0, 0], x[0, 1], "k.", ms=5)
        goal = tr.get("goal")
        if goal is not None and dim in (2, 3):
            if dim == 3:
                ax.scatter(*np.asarray(goal)[:3], marker="*", color="k", s=60)
            else:
                ax.plot(goal[0], goal[1], "k*", ms=10)
        if dim == 2:
            ax.set_xlim(*lims[0])
            ax.set_ylim(*lims[1])
            ax.set_aspect("equal")
        ax.set_xlabel(labels[0], fontsize=8)
        ax.set_ylabel(labels[1], fontsize=8)
        if dim == 3:
            ax.set_zlabel(labels[2], fontsize=8)
            ax.locator_params(nbins=4)
            ax.tick_params(labelsize=7, pad=0)
        ax.set_title(str(tr["method"]))
    fig.suptitle(f"{traces[0]['scenario']}: trajectories of seed 0 (obstacles in grey, "
                 "start dots, goal star)")
    fig.tight_layout(rect=(0.0, 0.0, 1.0, 1.0 - 0.45 / fig.get_figheight()))
    fig.savefig(path, dpi=90)
    plt.close(fig)


def _uav_trajectory_figure(traces: Sequence[Mapping[str, Any]], path: Path) -> None:
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7.5, 5.5))
    first = traces[0]
    obs = np.asarray(first["obstacles_xy"])
    radii = first.get("radii") or [0.0] * (obs.shape[1] if obs.ndim == 3 else 0)
    if obs.ndim == 3:
        for j in range(obs.shape[1]):
            ax.plot(obs[:, j, 0], obs[:, j, 1], color="0.6", lw=0.8, ls="--")
            for k in (0, -1):
                ax.add_patch(plt.Circle(obs[k, j], radii[j], color="0.7", alpha=0.5 if k else 0.25))
    tgt = np.asarray(first["target"])
    ax.plot(tgt[:, 0], tgt[:, 1], "k:", lw=1.2, label="target")
    for tr in traces:
        u = np.asarray(tr["uav"])
        ax.plot(u[:, 0], u[:, 1], color=_COLORS.get(str(tr["method"]), None), lw=1.4,
                label=str(tr["method"]))
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.legend(fontsize=8)
    ax.set_title(f"{first['scenario']}: UAV paths (deterministic; obstacles at start and end, "
                 "grey)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def _uav_3d_trajectory_figure(traces: Sequence[Mapping[str, Any]], path: Path) -> None:
    """3-D guidance scenarios: the paths in 3-D, a top view (x-y) and a side view (x-z).

    Obstacles: their centre tracks (grey dashed) and their safety spheres at the start (light)
    and at the end (darker), as wireframes in 3-D and as circles in the two views.
    """
    plt = _plt()
    fig = plt.figure(figsize=(15, 4.8))
    ax3 = fig.add_subplot(1, 3, 1, projection="3d")
    top = fig.add_subplot(1, 3, 2)
    side = fig.add_subplot(1, 3, 3)
    first = traces[0]
    obs = np.asarray(first["obstacles_xy"])
    radii = first.get("radii") or [0.0] * (obs.shape[1] if obs.ndim == 3 else 0)
    u, v = np.mgrid[0 : 2 * np.pi : 16j, 0 : np.pi : 9j]
    sphere = np.stack([np.cos(u) * np.sin(v), np.sin(u) * np.sin(v), np.cos(v)], axis=-1)
    if obs.ndim == 3 and obs.shape[-1] == 3:
        for j in range(obs.shape[1]):
            c = obs[:, j]
            ax3.plot(c[:, 0], c[:, 1], c[:, 2], color="0.6", lw=0.8, ls="--")
            top.plot(c[:, 0], c[:, 1], color="0.6", lw=0.8, ls="--")
            side.plot(c[:, 0], c[:, 2], color="0.6", lw=0.8, ls="--")
            for k, alpha in ((0, 0.25), (-1, 0.5)):
                pts = sphere * radii[j] + c[k]
                ax3.plot_wireframe(pts[..., 0], pts[..., 1], pts[..., 2], color="0.6",
                                   linewidth=0.3, alpha=alpha + 0.2)
                top.add_patch(plt.Circle((c[k, 0], c[k, 1]), radii[j], color="0.7",
                                         alpha=alpha))
                side.add_patch(plt.Circle((c[k, 0], c[k, 2]), radii[j], color="0.7",
                                          alpha=alpha))
    tgt = np.asarray(first["target"])
    ax3.plot(tgt[:, 0], tgt[:, 1], tgt[:, 2], "k:", lw=1.2, label="target")
    top.plot(tgt[:, 0], tgt[:, 1], "k:", lw=1.2, label="target")
    side.plot(tgt[:, 0], tgt[:, 2], "k:", lw=1.2, label="target")
    for tr in traces:
        p = np.asarray(tr["uav"])
        col = _COLORS.get(str(tr["method"]), None)
        ax3.plot(p[:, 0], p[:, 1], p[:, 2], color=col, lw=1.4, label=str(tr["method"]))
        top.plot(p[:, 0], p[:, 1], color=col, lw=1.4, label=str(tr["method"]))
        side.plot(p[:, 0], p[:, 2], color=col, lw=1.4, label=str(tr["method"]))
    ax3.set_xlabel("x [m]")
    ax3.set_ylabel("y [m]")
    ax3.set_zlabel("z [m]")
    ax3.set_title("3-D")
    for ax, ylab, title in ((top, "y [m]", "top view (x-y)"), (side, "z [m]", "side view (x-z)")):
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
        ax.set_ylabel(ylab)
        ax.set_title(title)
    top.legend(fontsize=7)
    fig.suptitle(f"{first['scenario']}: UAV paths (obstacle spheres at start and end, grey)")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def _history_figure(traces: Sequence[Mapping[str, Any]], path: Path) -> None:
    plt = _plt()
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 3.8))
    for tr in traces:
        color = _COLORS.get(str(tr["method"]), None)
        if tr["kind"] == "ds":
            trajs = tr["trajectories"]
            t = np.asarray(trajs[0]["t"])
            c = np.min(np.vstack([np.asarray(x["clearance"])[: len(t)] for x in trajs]), axis=0)
            tu = np.asarray(trajs[0]["t_u"])
            u = np.max(np.vstack([np.asarray(x["u"])[: len(tu)] for x in trajs]), axis=0)
        else:
            t, c = np.asarray(tr["t"]), np.asarray(tr["clearance"])
            tu, u = t, np.asarray(tr["overload_g"])
        a1.plot(t, c, color=color, lw=1.2, label=str(tr["method"]))
        a2.plot(tu, u, color=color, lw=1.2, label=str(tr["method"]))
    a1.axhline(0.0, color="k", lw=0.8)
    uav = traces[0]["kind"] == "uav"
    second = bool(traces[0].get("upper"))
    limits = traces[0].get("limits")
    if not uav and limits is not None:
        a2.axhline(max(abs(float(limits[0])), abs(float(limits[1]))), color="k", lw=0.8,
                   ls="--", label="input limit")
    a1.set_xlabel("t [s]")
    a2.set_xlabel("t [s]")
    seed = "" if uav else ", seed 0, worst start"
    a1.set_ylabel("clearance [m]" if uav else "clearance [state units, or h]")
    if uav:
        a2.set_ylabel("overload |a| [g]")
    elif second:
        a2.set_ylabel("input |u| = |ẍ| [state units/s²]")
    else:
        a2.set_ylabel("speed |ẋ| [state units/s]")
    a1.set_title(f"clearance to the nearest obstacle{seed}", fontsize=10)
    a2.set_title(("overload" if uav else "input" if second else "commanded velocity") + seed,
                 fontsize=10)
    lo, hi = a1.get_ylim()
    if hi > 20 * max(abs(lo), 1e-3) and hi > 5:
        a1.set_ylim(lo, min(hi, max(5 * abs(lo), 5.0)))
    a1.legend(fontsize=7)
    if not uav and limits is not None:
        a2.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def _slug(name: str) -> str:
    return "".join(ch if ch.isalnum() or ch in "-_" else "_" for ch in name)


def make_figures(traces: Sequence[Mapping[str, Any]], fig_dir: Path) -> dict[str, list[Path]]:
    """Write the per-scenario figures; return ``{scenario: [paths]}``."""
    fig_dir.mkdir(parents=True, exist_ok=True)
    by_scen: dict[str, list[Mapping[str, Any]]] = {}
    for tr in traces:
        by_scen.setdefault(str(tr["scenario"]), []).append(tr)
    out: dict[str, list[Path]] = {}
    for scen, trs in by_scen.items():
        p1 = fig_dir / f"{_slug(scen)}_trajectories.png"
        p2 = fig_dir / f"{_slug(scen)}_histories.png"
        if trs[0]["kind"] == "multirotor":
            from .compare.multirotor import multirotor_figures

            multirotor_figures(trs, p1, p2)
        elif trs[0]["kind"] == "ds":
            _ds_trajectory_figure(trs, p1)
            _history_figure(trs, p2)
        elif trs[0].get("dim") == 3:
            _uav_3d_trajectory_figure(trs, p1)
            _history_figure(trs, p2)
        else:
            _uav_trajectory_figure(trs, p1)
            _history_figure(trs, p2)
        out[scen] = [p1, p2]
    return out


# -- documents ------------------------------------------------------------------------------
_CSS = """
body{font-family:system-ui,sans-serif;max-width:1200px;margin:2em auto;padding:0 1em;color:#222}
.scroll{max-width:100%;overflow-x:auto}
table{border-collapse:collapse;margin:1em 0;font-size:12.5px}
th,td{border:1px solid #ccc;padding:3px 6px;text-align:right;white-space:nowrap}
th{background:#f0f0f0;white-space:normal;vertical-align:bottom}
td:first-child,td:nth-child(2){text-align:left}
table.verdict td:nth-child(2){text-align:right}
td.best{background:#d8f5d0;font-weight:bold}
tr.bad td{background:#fdecec}
tr.bad td.bad,td.bad{background:#f6b8b8;color:#8b0000;font-weight:bold}
p.note{font-size:13px;color:#444}
pre{background:#f6f6f6;padding:0.8em;overflow-x:auto;white-space:pre-wrap}
img{max-width:100%;height:auto;border:1px solid #eee}
"""


def _embed(path: Path) -> str:
    data = base64.b64encode(path.read_bytes()).decode("ascii")
    return f'<img alt="{html.escape(path.stem)}" src="data:image/png;base64,{data}">'


def _documents(
    out: Path,
    title: str,
    intro: str,
    sections: Sequence[tuple[str, str, str]],
    figures: Mapping[str, Sequence[Path]],
    meta: Mapping[str, Any],
    stem: str,
    note: str | None,
) -> tuple[Path, Path]:
    """Assemble Markdown and HTML from (heading, markdown body, html body) sections."""
    md = [f"# {title}", "", intro, ""]
    hb = [f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{html.escape(title)}</title>",
          "<meta name='viewport' content='width=device-width, initial-scale=1'>",
          f"<style>{_CSS}</style></head><body>", f"<h1>{html.escape(title)}</h1>",
          f"<p>{html.escape(intro)}</p>"]
    if note:
        md += [f"> {note}", ""]
        hb.append(f"<p><em>{html.escape(note)}</em></p>")
    for heading, mbody, hbody in sections:
        md += [f"## {heading}", "", mbody, ""]
        hb += [f"<h2>{html.escape(heading)}</h2>", hbody]
    if figures:
        md += ["## Figures", ""]
        hb.append("<h2>Figures</h2>")
        for scen, paths in figures.items():
            md += [f"### {scen}", ""]
            hb.append(f"<h3>{html.escape(scen)}</h3>")
            for p in paths:
                md += [f"![{p.stem}]({p.relative_to(out).as_posix()})", ""]
                hb.append(_embed(p))
    md += ["## How this was run", "", _how_md(meta), ""]
    hb += ["<h2>How this was run</h2>",
           "<pre>" + html.escape(_how_md(meta).strip("`").replace("text\n", "", 1)) + "</pre>",
           "</body></html>"]
    md_path = out / f"{stem}.md"
    html_path = out / f"{stem}.html"
    md_path.write_text("\n".join(md), encoding="utf-8")
    html_path.write_text("\n".join(hb), encoding="utf-8")
    return md_path, html_path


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
        The "how this was run" information (:func:`run_info` plus seeds, workers, ...).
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
    verdict = verdict_sections(rows)
    sections = [("Summary", verdict["markdown"], verdict["html"])]
    kinds = [k for k in KINDS if any(str(r.get("kind", "ds")) == k for r in rows)]
    kinds += [k for k in dict.fromkeys(str(r.get("kind", "ds")) for r in rows) if k not in kinds]
    for kind in kinds:
        spec = _kind(kind)
        sub = [r for r in rows if str(r.get("kind", "ds")) == kind]
        summary = summarize(sub, spec.columns)
        measures = {str(s["scenario"]): s.get("clearance_measure") for s in summary}
        seeds = {str(s["scenario"]): s["seeds"] for s in summary}
        legend = "; ".join(
            f"{sc}: {seeds[sc]} seed{'s' if seeds[sc] != 1 else ''}"
            + (f", clearance = {_MEASURE_WORDS.get(str(m), m)}" if m else "")
            for sc, m in measures.items())
        body_md = _md_table(summary, spec.columns) + f"\n\nPer scenario: {legend}."
        body_html = (_html_table(summary, spec.columns)
                     + f"<p>Per scenario: {html.escape(legend)}.</p>")
        sections.append((f"{spec.heading}: per scenario", body_md, body_html))
    if rows:
        timing = summarize(rows, TIMING)
        sections.append(
            ("Compute time per call", _md_table(timing, TIMING), _html_table(timing, TIMING))
        )
    errors = [r for r in rows if str(r.get("status", "ok")) != "ok"]
    if errors:
        body = "\n".join(
            f"* {r['scenario']} / {r['method']} / seed {r['seed']}: {r['status']}" for r in errors
        )
        sections.append(("Errors", body, "<ul>" + "".join(
            f"<li>{html.escape(str(r['scenario']))} / {html.escape(str(r['method']))} / seed "
            f"{r['seed']}: {html.escape(str(r['status']))}</li>" for r in errors) + "</ul>"))
    intro = (
        "Every method on every scenario with the same integrator and step; one row per "
        "method × scenario × seed in results.csv / results.json. The summary comes first: "
        "which method to trust, with rates and 95 % intervals over every seed. In the tables, "
        "bold (green) marks the best value of a metric among the collision-free methods of "
        "its scenario; ✗ (red) marks a collision, a violation (dynamics, input limit, QP "
        "constraint) or an error. Tables aggregate every seed; the figures show seed 0 (it "
        "says so in their titles). DS scenarios named after the paper's figures are set up in "
        "their spirit (the paper's tables are lost)."
    )
    md_path, html_path = _documents(
        out, "edsm_qp comparison", intro, sections, figs, meta, "report", note
    )
    return {"markdown": md_path, "html": html_path, "figures": figs, "note": note}


_MEASURE_WORDS = {"distance": "distance to the surface [state units]",
                  "h": "barrier value h [-]",
                  "mixed": "distance for spheres/circles, barrier value h for the other shapes"}


#: Metrics whose least value a one-parameter sweep plot marks (lower is better).
_SWEEP_MARK_LEAST = frozenset({"effort", "intercept_time"})
#: Axis labels (with units) of the swept metrics, by scenario kind.
SWEEP_LABELS: dict[str, dict[str, str]] = {
    "ds": {"min_clearance": "min clearance [state units, or h]",
           "effort": "effort ∫|u|² dt [units²/s³ or /s]",
           "path_length": "path length [state units]", "collisions": "collisions [count]"},
    "uav": {"min_clearance": "min clearance [m]", "effort": "effort ∫a² dt [m²/s³]",
            "intercept_time": "intercept time [s]", "peak_overload_g": "peak overload [g]"},
}
#: Units of swept parameters, by scenario kind.
PARAM_UNITS: dict[str, dict[str, str]] = {
    "ds": {"rho": "-", "tau": "1/state units", "beta": "-", "m": "-", "gamma": "1/s"},
    "uav": {"tau": "-", "alpha": "m", "k": "1/s", "N": "-"},
}


def _param_label(kind: str, name: str) -> str:
    unit = PARAM_UNITS.get(kind, {}).get(name)
    return f"{name} [{unit}]" if unit else name


def sweep_points(
    rows: Sequence[Mapping[str, Any]], params: Sequence[str], metrics: Sequence[str]
) -> list[dict[str, Any]]:
    """Per grid point: the parameter values and, per metric, mean / min / max over seeds.

    Returns dictionaries ``{"params": {...}, "seeds": n, "errors": k, metric: {"mean", "min",
    "max"}}`` in first-seen grid order.
    """
    groups: dict[tuple[Any, ...], list[Mapping[str, Any]]] = {}
    for r in rows:
        groups.setdefault(tuple((r.get("params") or {}).get(p) for p in params), []).append(r)
    out = []
    for point, rs in groups.items():
        ok = [r for r in rs if r.get("status") == "ok"]
        d: dict[str, Any] = {"params": dict(zip(params, point, strict=True)),
                             "seeds": len(rs), "errors": len(rs) - len(ok)}
        for m in metrics:
            vals = [r.get(m) for r in ok]
            d[m] = {"mean": _agg(vals, "mean"), "min": _agg(vals, "min"),
                    "max": _agg(vals, "max")}
        out.append(d)
    return out


def _sweep_figure(
    rows: Sequence[Mapping[str, Any]], params: Sequence[str], metrics: Sequence[str], path: Path
) -> None:
    plt = _plt()
    kind = str(rows[0].get("kind", "ds")) if rows else "ds"
    points = sweep_points(rows, params, metrics)
    seeds = max((p["seeds"] for p in points), default=1)
    two = len(params) >= 2
    nrow = 2 if two and seeds > 1 else 1
    fig, axes = plt.subplots(nrow, len(metrics), figsize=(4.4 * len(metrics), 3.8 * nrow),
                             squeeze=False)
    labels = SWEEP_LABELS.get(kind, {})
    spread = f"mean over {seeds} seeds" if seeds > 1 else "1 seed (deterministic)"
    for col, key in enumerate(metrics):
        ax = axes[0][col]
        if not two:
            pts = sorted(points, key=lambda p: float(p["params"][params[0]]))
            xs = [float(p["params"][params[0]]) for p in pts]
            mean = np.array([np.nan if p[key]["mean"] is None else p[key]["mean"] for p in pts])
            lo = np.array([np.nan if p[key]["min"] is None else p[key]["min"] for p in pts])
            hi = np.array([np.nan if p[key]["max"] is None else p[key]["max"] for p in pts])
            ax.plot(xs, mean, "o-", label="mean")
            if seeds > 1:
                ax.fill_between(xs, lo, hi, alpha=0.25, label=f"min–max over {seeds} seeds")
            if key in _SWEEP_MARK_LEAST and np.isfinite(mean).any():
                j = int(np.nanargmin(mean))
                ax.plot(xs[j], mean[j], "*", ms=14, color="C3",
                        label=f"least at {params[0]} = {xs[j]:g}")
            if seeds > 1 or key in _SWEEP_MARK_LEAST:
                ax.legend(fontsize=7, loc="best")
            ax.set_xlabel(_param_label(kind, params[0]))
            ax.set_ylabel(labels.get(key, key), fontsize=9)
            ax.set_title(f"{labels.get(key, key).split(' [')[0]} ({spread})", fontsize=9)
        else:
            xs = sorted({float(p["params"][params[0]]) for p in points})
            ys = sorted({float(p["params"][params[1]]) for p in points})
            look = {(float(p["params"][params[0]]), float(p["params"][params[1]])): p[key]
                    for p in points}

            def grid(stat: str, fn: Any = None, xs: list[float] = xs, ys: list[float] = ys,
                     look: dict[Any, Any] = look) -> np.ndarray:
                out = np.full((len(ys), len(xs)), np.nan)
                for i, y in enumerate(ys):
                    for j, x in enumerate(xs):
                        v = look.get((x, y))
                        if v is not None:
                            val = fn(v) if fn else v[stat]
                            out[i, j] = np.nan if val is None else val
                return out

            name = labels.get(key, key)
            im = ax.pcolormesh(xs, ys, grid("mean"), shading="nearest")
            fig.colorbar(im, ax=ax, label=name)
            ax.set_xlabel(_param_label(kind, params[0]))
            ax.set_ylabel(_param_label(kind, params[1]))
            ax.set_title(f"{name.split(' [')[0]} ({spread})", fontsize=9)
            if nrow == 2:
                ax2 = axes[1][col]
                rng = grid("", lambda v: None if v["max"] is None else v["max"] - v["min"])
                im2 = ax2.pcolormesh(xs, ys, rng, shading="nearest", cmap="Greys")
                fig.colorbar(im2, ax=ax2, label="max − min")
                ax2.set_xlabel(_param_label(kind, params[0]))
                ax2.set_ylabel(_param_label(kind, params[1]))
                ax2.set_title(f"{name.split(' [')[0]}: spread over {seeds} seeds", fontsize=9)
    m = rows[0]["method"] if rows else "?"
    sc = rows[0]["scenario"] if rows else "?"
    fig.suptitle(f"sweep of {', '.join(params)} for {m} on {sc}", fontsize=11)
    fig.tight_layout(rect=(0.0, 0.0, 1.0, 1.0 - 0.35 / fig.get_figheight()))
    fig.savefig(path, dpi=90)
    plt.close(fig)


def write_sweep_report(
    rows: Sequence[Mapping[str, Any]],
    params: Sequence[str],
    out: str | Path,
    meta: Mapping[str, Any],
    figures: bool = True,
) -> dict[str, Any]:
    """Write ``sweep.md``, ``sweep.html`` and a line plot / heat map of the main metrics.

    Only the first two parameters are plotted (others are averaged over).
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    kind = str(rows[0].get("kind", "ds")) if rows else "ds"
    metrics = (
        ["min_clearance", "effort", "intercept_time", "peak_overload_g"]
        if kind == "uav"
        else ["min_clearance", "effort", "path_length", "collisions"]
    )
    metrics = [m for m in metrics if any(r.get(m) is not None for r in rows)]
    note = None
    figs: dict[str, list[Path]] = {}
    plotted = list(params[:2])
    if figures and rows and plotted and metrics:
        if plotting_available():
            (out / "figures").mkdir(exist_ok=True)
            p = out / "figures" / "sweep.png"
            _sweep_figure(rows, plotted, metrics, p)
            figs = {"sweep": [p]}
        else:
            note = PLOT_HINT
    points = sweep_points(rows, params, metrics)
    seeds = max((p["seeds"] for p in points), default=1)
    short = {"min_clearance": "min clearance", "effort": "effort", "path_length": "path length",
             "collisions": "collisions", "intercept_time": "intercept time [s]",
             "peak_overload_g": "peak overload [g]"}
    header = [_param_label(kind, p) for p in params] + [
        short.get(m, m) + (" (min–max)" if seeds > 1 else "") for m in metrics] + ["seeds"]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    hrows = ['<div class="scroll"><table><tr>'
             + "".join(f"<th>{html.escape(h)}</th>" for h in header) + "</tr>"]

    def cell(v: Mapping[str, Any]) -> str:
        if seeds > 1 and v["min"] is not None:
            return f"{_fmt(v['mean'])} ({_fmt(v['min'])}–{_fmt(v['max'])})"
        return _fmt(v["mean"])

    for pt in points:
        vals = [_fmt(pt["params"][p]) for p in params] + [cell(pt[m]) for m in metrics] + [
            str(pt["seeds"])]
        lines.append("| " + " | ".join(vals) + " |")
        hrows.append("<tr>" + "".join(f"<td>{html.escape(v)}</td>" for v in vals) + "</tr>")
    hrows.append("</table></div>")
    intro = (
        f"Sweep of {', '.join(params)} for {rows[0]['method'] if rows else '?'} on "
        f"{rows[0]['scenario'] if rows else '?'}: mean over seeds per grid point"
        + (" (min–max over the seeds in brackets)." if seeds > 1 else ".")
    )
    md_path, html_path = _documents(
        out, "edsm_qp sweep", intro, [("Results", "\n".join(lines), "\n".join(hrows))], figs,
        meta, "sweep", note,
    )
    return {"markdown": md_path, "html": html_path, "figures": figs, "note": note,
            "points": points}
