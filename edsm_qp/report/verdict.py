"""The verdict of a comparison: which method to trust, with rates and 95 % intervals.

Per scenario kind and method, over every scenario and seed (:func:`method_verdicts`): the
collision-free and success rates with Wilson 95 % intervals (:func:`wilson`), worst
clearance, limit use, violated runs, median / p99 time per call; :func:`rank_methods` orders
them for trust and :func:`recommendation` says, one sentence per method, what each is good
for.  :func:`verdict_sections` is the ``## Summary`` of the report.
"""

from __future__ import annotations

import math
import textwrap
from collections.abc import Mapping, Sequence
from typing import Any

from .documents import (
    Block,
    Heading,
    ItemList,
    Paragraph,
    Table,
    render_html_body,
    render_markdown,
)
from .style import fmt, percent
from .tables import (
    TERMINAL_WIDTH,
    TEXT_MARK,
    VIOLATION_TOL,
    aggregate,
    bad_keys,
    kind_report,
    kinds_in,
    row_kind,
    text_grid,
)

__all__ = [
    "method_verdicts",
    "rank_methods",
    "recommendation",
    "verdict_cells",
    "verdict_sections",
    "wilson",
]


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
    see :data:`~edsm_qp.report.tables.VIOLATION_TOL`), ``violation_what``, ``errors``,
    ``t_median_us`` (median over runs) and ``t_p99_us`` (median over runs of each run's p99).
    """
    spec = kind_report(kind)
    out = []
    by_m: dict[str, list[Mapping[str, Any]]] = {}
    for r in rows:
        if row_kind(r) == kind:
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
        v["worst_clearance"] = aggregate([r.get("min_clearance") for r in ok], "min")
        v["limit_use"] = aggregate([r.get("limit_violation") for r in ok], "max")
        what: set[str] = set()
        nviol = 0
        for r in ok:
            bad = bad_keys(r, spec.collision_key) - {spec.collision_key, "collision_free",
                                                     "min_clearance"}
            nviol += bool(bad)
            what |= bad
        v["violations"] = nviol
        v["violation_what"] = sorted(what)
        v["upper_violation"] = aggregate([r.get("upper_violation") for r in ok], "max")
        v["violated_steps"] = aggregate([r.get("violated_steps") for r in ok], "sum")
        v["t_median_us"] = aggregate([r.get("t_median_us") for r in ok], "median")
        v["t_p99_us"] = aggregate([r.get("t_p99_us") for r in ok], "median")
        out.append(v)
    return out


def _rate(v: Mapping[str, Any], key: str) -> str:
    if v.get(key) is None:
        return "–"
    lo, hi = v[f"{key}_ci"]
    return f"{percent(v[key])} [{100 * lo:.0f}–{100 * hi:.0f}]"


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
    "hold_entries": "the zero-order hold (a barrier < 0 at a control sample)",
}


#: What a method that breaks one kind of constraint is still good for.
_USE_ONLY = {
    "the dynamics (ẋ_U ≠ f_U)": "for first-order systems (it does not keep ẋ_U = f_U)",
    "the input limit": "where no input limit applies",
    "the QP constraints (slack > 0)": "where a relaxed (slack) safety constraint is acceptable",
    "the zero-order hold (a barrier < 0 at a control sample)":
        "where its output is not held between samples",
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
        succ = (f", {success_label} {percent(v['success'])}"
                if v["success"] is not None and success_label else "")
        t = f", {fmt(v['t_median_us'])} µs median per call" if v["t_median_us"] else ""
        every = "the 1 trajectory" if n == 1 else f"all {n} trajectories"
        if v["errors"]:
            why = f"**avoid**: {v['errors']} of {v['runs']} runs ended in an error"
        elif v["collision_free"] is not None and v["collision_free"] < 1.0:
            why = (f"**do not trust for safety**: collides in "
                   f"{percent(1 - v['collision_free'])} of {n} trajectories "
                   f"(worst clearance {fmt(v['worst_clearance'])})")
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


def verdict_cells(verdicts: Sequence[Mapping[str, Any]],
                  success: str | None) -> tuple[list[str], list[list[tuple[str, str]]]]:
    """Header and cells ``(text, mark)`` of the verdict table, methods in ranked order."""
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
        row += [(fmt(v["worst_clearance"]), "bad" if coll else ""),
                (fmt(lu), "bad" if lu is not None and lu > VIOLATION_TOL["limit_violation"]
                 else ""),
                (str(v["violations"]), "bad" if v["violations"] else ""),
                (fmt(v["t_median_us"]), ""), (fmt(v["t_p99_us"]), "")]
        cells.append(row)
    return header, cells


_NOTE = ("Rates are over trajectories (every start of every seed); the brackets are Wilson "
         "95 % intervals. Worst clearance: the least over every run (distance to the "
         "surface for spheres/circles, the barrier value h for other shapes; see the "
         "per-scenario tables). Limit use: peak |u| / limit (> 1 exceeds it). Violated "
         "runs: runs that broke the dynamics (upper part), the input limit or a QP "
         "constraint. Times: median over runs of each run's median / 99th percentile per "
         "call (maxima are in results.csv).")


def _title(heading: str, scenarios: int, seeds: list[int]) -> str:
    count = f"{scenarios} scenario{'s' if scenarios != 1 else ''}"
    if len(seeds) > 1:
        return f"{heading} ({count}, seeds {seeds[0]}–{seeds[-1]})"
    return f"{heading} ({count}, seed {seeds[0]})"


def _text_block(title: str, label: str | None, header: list[str],
                cells: list[list[tuple[str, str]]], rec: list[str]) -> list[str]:
    """The terminal form of one kind's verdict (short headers, wrapped recommendation)."""
    short = {"collision-free [95 % CI]": "coll.-free % [CI]",
             f"{label} [95 % CI]": {"converged": "conv. % [CI]",
                                    "intercepted": "hit % [CI]"}.get(str(label),
                                                                     f"{label} % [CI]"),
             "worst clearance": "worst cl.", "violated runs": "viol.",
             "limit use": "limit", "t median [µs]": "med [µs]", "t p99 [µs]": "p99 [µs]"}
    txt = [f"Summary, {title}"]
    txt += text_grid([short.get(h, h) for h in header],
                     [[c.replace(" % [", " [") + TEXT_MARK[m] for c, m in row] for row in cells])
    for line in rec:
        txt += textwrap.wrap(line.replace("**", ""), TERMINAL_WIDTH, subsequent_indent="   ")
    txt.append("")
    return txt


def verdict_blocks(rows: Sequence[Mapping[str, Any]]) -> tuple[list[Block], list[str],
                                                                dict[str, Any]]:
    """The summary as document blocks, terminal lines and JSON-ready data (per kind)."""
    blocks: list[Block] = []
    txt: list[str] = []
    data: dict[str, Any] = {}
    for k in kinds_in(rows):
        spec = kind_report(k)
        verdicts = method_verdicts(rows, k)
        if not verdicts:
            continue
        label = spec.success[1] if spec.success else None
        mine = [r for r in rows if row_kind(r) == k]
        scen = list(dict.fromkeys(str(r["scenario"]) for r in mine))
        seeds = sorted({int(r.get("seed") or 0) for r in mine})
        title = _title(spec.heading, len(scen), seeds)
        header, cells = verdict_cells(verdicts, label)
        rec = recommendation(verdicts, label)
        blocks += [Heading(3, title), Table(header, cells, css="verdict"),
                   Paragraph("Recommendation, most trustworthy first:"),
                   ItemList([line.split(". ", 1)[1] for line in rec], ordered=True, bold=True)]
        txt += _text_block(title, label, header, cells, rec)
        data[k] = {"title": title, "methods": verdicts, "recommendation":
                   [line.replace("**", "") for line in rec]}
    blocks.append(Paragraph(_NOTE, "note"))
    return blocks, txt, data


def verdict_sections(rows: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """The ``## Summary`` of a comparison as Markdown, HTML, plain text and JSON-ready data."""
    blocks, txt, data = verdict_blocks(rows)
    return {"markdown": render_markdown(blocks), "html": render_html_body(blocks),
            "text": "\n".join(txt).rstrip(), "data": data}
