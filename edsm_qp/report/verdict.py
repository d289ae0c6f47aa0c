"""The verdict of a comparison: which method to trust, by rules stated in the report.

Per scenario kind and method, over every scenario and seed (:func:`method_verdicts`): the
collision-free and success rates with Wilson 95 % intervals (:func:`wilson`) over
trajectories, the worst clearance per clearance measure (distances and barrier values ``h``
are never pooled), the evidence of every rule of :mod:`edsm_qp.report.rules` (dynamics error,
limit use, QP violations), the median time per call and the p99 of the pooled calls.

**Trust** needs every rule to hold in every run (:data:`~edsm_qp.report.rules.RULES`).
:func:`rank_methods` orders the methods by the rule (:data:`RANKING`): fewer and less severe
broken rules first, then the higher collision-free and success rates, then the wider
worst-case margin (equal to 3 significant figures is a tie), then the faster median call —
but only when the difference exceeds the run's own timing noise (:func:`timing_noise`) —
and last the order of the method registry.  :func:`recommendation` says, one sentence per
method, what each is good for; :func:`verdict_sections` is the ``## Summary`` of the report.
"""

from __future__ import annotations

import math
import textwrap
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ..compare.methods import METHODS
from ..compare.metrics import METRIC
from .documents import (
    Block,
    Heading,
    ItemList,
    Paragraph,
    Table,
    render_html_body,
    render_markdown,
)
from .rules import NOISE_FLOOR, RULE, RULES, failed_rules, qp_excess, rules_text
from .style import fmt, percent
from .tables import (
    TERMINAL_WIDTH,
    TEXT_MARK,
    aggregate,
    fit_grid,
    header_with_unit,
    kind_report,
    kinds_in,
    pooled_times,
    row_kind,
)

__all__ = [
    "NOISE_FLOOR",
    "RANKING",
    "method_verdicts",
    "rank_methods",
    "recommendation",
    "timing_noise",
    "verdict_cells",
    "verdict_sections",
    "wilson",
]


#: The ranking rule, stated in the report.
RANKING = ("Ranking: (1) the first broken rule, the later the better (trusted methods "
           "first); (2) higher collision-free rate, then higher task rate, then fewer broken "
           "rules; (3) wider worst-case "
           "margin (values equal to 3 significant figures tie); (4) faster median call, "
           "when the difference exceeds the run's timing noise; (5) the order of the method "
           "registry.")

_MEASURES = ("distance", "mixed", "h")
#: The built-in rules (the ones after them are metrics' own thresholds).
_BUILTIN = ("errors", "collision", "task", "dynamics", "limit", "qp")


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


def timing_noise(rows: Sequence[Mapping[str, Any]]) -> float:
    """The run's relative timing noise [-]: the median, over (scenario, method) pairs run with
    several seeds, of the relative spread ``max / min − 1`` of their per-run median call times
    (the same work timed again), at least :data:`NOISE_FLOOR`."""
    groups: dict[tuple[str, str], list[float]] = {}
    for r in rows:
        t = r.get("t_median_us")
        if t is not None and str(r.get("status", "ok")) == "ok" and float(t) > 0:
            groups.setdefault((str(r["scenario"]), str(r["method"])), []).append(float(t))
    spreads = [max(v) / min(v) - 1.0 for v in groups.values() if len(v) > 1]
    return max(NOISE_FLOOR, float(np.median(spreads)) if spreads else 0.0)


def _measure(r: Mapping[str, Any]) -> str:
    m = r.get("clearance_measure")
    return str(m) if m in _MEASURES else "distance"


def method_verdicts(rows: Sequence[Mapping[str, Any]], kind: str) -> list[dict[str, Any]]:
    """Per method, over every scenario of ``kind`` and every seed: the numbers of the verdict.

    Returns one dictionary per method (first-seen order) with ``method``, ``runs``,
    ``errors``, ``trajectories`` (of the runs without an error), ``collided`` and
    ``collision_free`` (rate over trajectories) with ``collision_free_ci`` (Wilson 95 %),
    ``success`` / ``success_ci`` / ``success_hits`` / ``success_n`` (the kind's task, ``None``
    if it has none), ``worst`` (``{measure: least clearance}``, measure ``"distance"``,
    ``"h"`` or ``"mixed"``), ``worst_clearance`` (least over every measure), ``final_error``
    (largest, of the runs that missed the task), ``upper_violation`` / ``limit_use`` (max),
    ``qp_excess`` (violated calls / calls, or the largest relative slack; see
    :func:`~edsm_qp.report.rules.qp_excess`) and ``qp_counted`` (it is a count),
    ``solver_failures`` (sum), ``failed`` (``{rule: runs breaking it}``, priority order),
    ``t_median_us`` (median over runs of each run's median) and ``t_p99_us`` / ``t_pooled``
    (the p99 of the pooled calls to one histogram bin, or where the rows hold no histogram the
    largest per-run p99, an upper bound: :func:`~edsm_qp.report.tables.pooled_times`).
    """
    spec = kind_report(kind)
    success_key = spec.success[0] if spec.success else None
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
                             "trajectories": n, "collided": int(round(coll))}
        v["collision_free"] = (n - coll) / n if n else None
        v["collision_free_ci"] = wilson(n - coll, n) if n else None
        v["success"] = v["success_ci"] = v["success_hits"] = v["success_n"] = None
        if success_key is not None:
            vals = [(float(r[success_key]), int(r.get("n_traj") or 1)) for r in ok
                    if r.get(success_key) is not None]
            m = sum(k for _, k in vals)
            if m:
                hits = sum(x * k for x, k in vals)
                v["success"] = hits / m
                v["success_ci"] = wilson(hits, m)
                v["success_hits"] = int(round(hits))
                v["success_n"] = m
        worst: dict[str, float] = {}
        for r in ok:
            c = aggregate([r.get("min_clearance")], "min")
            if c is not None:
                key = _measure(r)
                worst[key] = min(worst.get(key, math.inf), c)
        v["worst"] = worst
        v["worst_clearance"] = min(worst.values()) if worst else None
        missed = [r for r in ok if success_key and r.get(success_key) is not None
                  and float(r[success_key]) < 1.0]
        v["final_error"] = aggregate([r.get("final_error") for r in missed], "max")
        v["upper_violation"] = aggregate([r.get("upper_violation") for r in ok], "max")
        v["limit_use"] = aggregate([r.get("limit_violation") for r in ok], "max")
        counted = [r for r in ok if r.get("violated_steps") is not None]
        if counted:
            calls = sum(float(r.get("calls") or 0) for r in counted)
            steps = sum(float(r["violated_steps"]) for r in counted)
            v["qp_excess"] = steps / calls if calls else float(steps > 0)
            v["qp_counted"] = True
        else:
            v["qp_excess"] = aggregate([qp_excess(r) for r in ok], "max")
            v["qp_counted"] = False
        v["solver_failures"] = aggregate([r.get("solver_failures") for r in ok], "sum")
        failed: dict[str, int] = {}
        if v["errors"]:
            failed["errors"] = v["errors"]
        for r in ok:
            for key in failed_rules(r, success_key, spec.collision_key):
                failed[key] = failed.get(key, 0) + 1
        v["failed"] = {r.key: failed[r.key] for r in RULES if r.key in failed}
        for rule in RULES[len(_BUILTIN):]:  # metrics with a threshold of their own
            v[rule.key] = aggregate([r.get(rule.key) for r in ok], "max")
        v["t_median_us"] = aggregate([r.get("t_median_us") for r in ok], "median")
        pooled = pooled_times(ok)
        v["t_p99_us"], v["t_pooled"] = pooled["t_p99_us"], pooled["t_pooled"]
        out.append(v)
    return out


def _sig3(x: float | None) -> float:
    if x is None or not math.isfinite(x):
        return -math.inf
    return float(f"{x:.3g}")


def _margin_key(v: Mapping[str, Any]) -> tuple[float, ...]:
    w = v.get("worst") or {}
    return tuple(-_sig3(w.get(m)) for m in _MEASURES)


def _order(method: str) -> int:
    names = list(METHODS)
    return names.index(method) if method in names else len(names)


def rank_methods(verdicts: Sequence[Mapping[str, Any]],
                 noise: float = NOISE_FLOOR) -> list[Mapping[str, Any]]:
    """The methods ranked by :data:`RANKING` (``noise``: the relative timing noise under which
    two median call times tie, see :func:`timing_noise`)."""
    def key(v: Mapping[str, Any]) -> tuple[Any, ...]:
        failed = list(v.get("failed") or {})
        first = -len(RULES) if not failed else -[r.key for r in RULES].index(failed[0])
        return (
            first,
            -(v["collision_free"] if v["collision_free"] is not None else -1.0),
            -(v["success"] if v["success"] is not None else 0.0),
            len(failed),
            _margin_key(v),
        )

    ordered = sorted(verdicts, key=key)
    out: list[Mapping[str, Any]] = []
    i = 0
    while i < len(ordered):  # groups tied on every key above: by speed classes, then registry
        j = i
        while j < len(ordered) and key(ordered[j]) == key(ordered[i]):
            j += 1
        out += _by_speed(ordered[i:j], noise)
        i = j
    return out


def _speed_classes(group: Sequence[Mapping[str, Any]], noise: float) -> list[int]:
    """Class of each method of ``group``: methods whose median times lie within ``noise`` of
    the fastest of their class share it (0 = fastest)."""
    times = [float(v["t_median_us"]) if v.get("t_median_us") else math.inf for v in group]
    order = sorted(range(len(group)), key=lambda k: times[k])
    cls = [0] * len(group)
    c, base = 0, None
    for k in order:
        if base is None:
            base = times[k]
        elif times[k] > base * (1.0 + noise):
            c, base = c + 1, times[k]
        cls[k] = c
    return cls


def _by_speed(group: Sequence[Mapping[str, Any]], noise: float) -> list[Mapping[str, Any]]:
    cls = _speed_classes(group, noise)
    idx = sorted(range(len(group)), key=lambda k: (cls[k], _order(str(group[k]["method"]))))
    return [group[k] for k in idx]


def _plural(n: int, what: str) -> str:
    if n == 1:
        return what
    return what[:-1] + "ies" if what.endswith("y") else what + "s"


def _count(k: int, n: int, what: str) -> str:
    """``"1 of 39 trajectories (3 %)"``."""
    return f"{k} of {n} {_plural(n, what)} ({percent(k / n if n else 0.0)})"


def _every(n: int, what: str) -> str:
    """``"its 1 trajectory"``, ``"both runs"``, ``"each of the 39 trajectories"``."""
    if n == 1:
        return f"its 1 {what}"
    if n == 2:
        return f"both {_plural(2, what)}"
    return f"each of the {n} {_plural(n, what)}"


def _unit(clearance_unit: str) -> str:
    """The unit of a distance clearance (a kind whose clearance is "distance or h" measures
    distances in state units)."""
    return clearance_unit if clearance_unit not in ("", "distance or h") else "state units"


def _clearance_words(v: Mapping[str, Any], unit: str) -> str:
    w = v.get("worst") or {}
    parts = []
    for m in _MEASURES:
        if m in w:
            if m == "distance":
                parts.append(f"{fmt(w[m])} {_unit(unit)}")
            elif m == "h":
                parts.append(f"h = {fmt(w[m])}")
            else:
                parts.append(f"{fmt(w[m])} (distance or h)")
    return "worst clearance " + ", ".join(parts) if parts else ""


_USE_ONLY = {
    "dynamics": "for first-order systems (it does not keep ẋ_U = f_U)",
    "limit": "where no input limit applies",
    "qp": "where a relaxed (slack) safety constraint is acceptable",
    "task": "where finishing the task matters less than safety",
    "hold_entries": "where its output is not held between samples",
}


def recommendation(verdicts: Sequence[Mapping[str, Any]], success_label: str | None,
                   noise: float = NOISE_FLOOR, clearance_unit: str = "") -> list[str]:
    """The ranked recommendation: one sentence per method, most trustworthy first."""
    ranked = rank_methods(verdicts, noise)
    trusted = [v for v in ranked if not v.get("failed")]
    roles: dict[str, list[str]] = {str(v["method"]): [] for v in ranked}
    if len(trusted) > 1:
        margins = [_margin_key(v) for v in trusted]
        best = min(margins)
        if margins.count(best) == 1:
            roles[str(trusted[margins.index(best)]["method"])].append(
                "the widest worst-case margin")
        cls = _speed_classes(trusted, noise)
        fastest = [k for k, c in enumerate(cls) if c == 0]
        if len(fastest) == 1:
            roles[str(trusted[fastest[0]]["method"])].append(
                f"the fastest trusted call (by more than the {percent(noise)} timing noise)")
        elif all(trusted[k].get("t_median_us") for k in fastest):
            names = " and ".join(str(trusted[k]["method"]) for k in fastest)
            for k in fastest:
                roles[str(trusted[k]["method"])].append(
                    f"as fast as any ({names} tie within the {percent(noise)} timing noise)")
    lines = []
    for i, v in enumerate(ranked, 1):
        m = str(v["method"])
        n = int(v["trajectories"])
        failed = v.get("failed") or {}
        clear = _clearance_words(v, clearance_unit)
        t = f"{fmt(v['t_median_us'])} µs median per call" if v.get("t_median_us") else ""
        if not failed:
            why = (f"**trust** — every rule holds in {_every(n, 'trajectory')}; {clear}"
                   + (f"; {'; '.join(roles[m])}" if roles[m] else ""))
        elif "errors" in failed:
            why = f"**avoid**: {_count(v['errors'], v['runs'], 'run')} ended in an error"
        elif "collision" in failed:
            more = [RULE[k].broken for k in failed if k not in ("collision", "task")]
            why = (f"**do not trust for safety**: collides in "
                   f"{_count(v['collided'], n, 'trajectory')}"
                   + (f"; it also {', '.join(more)}" if more else "") + f"; {clear}")
        else:
            first = next(iter(failed))
            if first == "task":
                label = success_label or "task done"
                what = (f"**but does not finish the task**: {label} in "
                        f"{_count(v['success_hits'], v['success_n'], 'trajectory')}")
                if v.get("final_error") is not None:
                    what += (f", ending up to {fmt(v['final_error'])} {_unit(clearance_unit)} "
                             "from the goal")
            else:
                what = (f"**but {RULE[first].broken}** in "
                        f"{_count(failed[first], v['runs'] - v['errors'], 'run')}")
            more = [RULE[k].broken for k in failed if k != first]
            use = [_USE_ONLY[k] for k in failed if k in _USE_ONLY]
            why = (f"not trusted: collision-free in {_every(n, 'trajectory')}, {what}"
                   + (f"; it also {', '.join(more)}" if more else "")
                   + (f" — use it only {' and '.join(use)}" if use else "") + f"; {clear}")
        lines.append(f"{i}. {m}: {why}" + (f"; {t}" if t else "") + ".")
    return lines


def _evidence_columns(verdicts: Sequence[Mapping[str, Any]]) -> list[str]:
    """The rule-evidence columns a kind's verdict table needs (the ones with any value)."""
    cols = []
    if any(v.get("upper_violation") is not None for v in verdicts):
        cols.append("upper_violation")
    if any(v.get("limit_use") is not None for v in verdicts):
        cols.append("limit_use")
    if any(v.get("qp_excess") is not None for v in verdicts):
        cols.append("qp_excess")
    cols += [r.key for r in RULES[len(_BUILTIN):]
             if any(v.get(r.key) is not None for v in verdicts)]
    return cols


def _measures(verdicts: Sequence[Mapping[str, Any]]) -> list[str]:
    present = {m for v in verdicts for m in (v.get("worst") or {})}
    return [m for m in _MEASURES if m in present]


def _headers(verdicts: Sequence[Mapping[str, Any]], success: str | None,
             unit: str) -> list[tuple[str, str, str]]:
    """``(key, header, terminal header)`` of the verdict table's columns."""
    cols = [("method", "method", "method"), ("verdict", "verdict", "verdict")]
    counts = {(v["trajectories"], v["runs"]) for v in verdicts}
    if len(counts) > 1 or any(v["errors"] for v in verdicts):
        cols.append(("trajectories", "trajectories (runs)", "traj."))
    cols.append(("collision_free", "collision-free [%, 95 % CI]", "safe % [CI]"))
    if success:
        cols.append(("success", f"{success} [%, 95 % CI]", "task % [CI]"))
    measures = _measures(verdicts)
    named = {"distance": (f"worst distance [{_unit(unit)}]", "worst d"),
             "h": ("worst h [-]", "worst h"),
             "mixed": ("worst distance or h [state units | -]", "worst d|h")}
    if measures == ["distance"]:
        named["distance"] = (f"worst clearance [{_unit(unit)}]", "worst cl.")
    cols += [(f"worst:{m}", *named[m]) for m in measures]
    for key in _evidence_columns(verdicts):
        if key == "upper_violation":
            cols.append((key, "dynamics error max |ẋ_U − f_U| [state units/s]", "dyn."))
        elif key == "limit_use":
            cols.append((key, "limit use max [-]", "limit"))
        elif key == "qp_excess" and any(v.get("qp_counted") for v in verdicts):
            cols.append((key, "QP violated calls [%]", "QP %"))
        elif key == "qp_excess":
            cols.append((key, "QP max slack / scale [-]", "slack/sc"))
        else:  # a metric's own rule: its header
            m = METRIC.get(key)
            head = header_with_unit(key, m.header if m else key)
            cols.append((key, head, (m.short if m and m.short else head.split(" [")[0])[:9]))
    cols.append(("t_median_us", "t median [µs]", "med µs"))
    return cols


def _rate(v: Mapping[str, Any], key: str, terminal: bool = False) -> str:
    if v.get(key) is None:
        return "–"
    lo, hi = v[f"{key}_ci"]
    sep = "" if terminal else " %"
    return f"{percent(v[key]).replace(' %', sep)} [{100 * lo:.0f}–{100 * hi:.0f}]"


_SHORT_VERDICT = {"errors": "error", "collision": "collides", "task": "task",
                  "dynamics": "dynamics", "limit": "limit", "qp": "QP"}
#: (a metric's own rule is called by its key, at most 9 characters)


def verdict_cells(verdicts: Sequence[Mapping[str, Any]], success: str | None,
                  noise: float = NOISE_FLOOR, clearance_unit: str = "",
                  terminal: bool = False) -> tuple[list[str], list[list[tuple[str, str]]]]:
    """Header and cells ``(text, mark)`` of the verdict table, methods in ranked order.

    Every broken rule marks the cell that shows it ``"bad"`` (the rule's evidence column);
    ``terminal``: short headers and rates without ``%``.
    """
    cols = _headers(verdicts, success, clearance_unit)
    header = [c[2] if terminal else c[1] for c in cols]
    cells = []
    for v in rank_methods(verdicts, noise):
        failed = v.get("failed") or {}
        bad_for = {"trajectories": "errors", "collision_free": "collision",
                   "success": "task", "upper_violation": "dynamics", "limit_use": "limit",
                   "qp_excess": "qp", **{r.key: r.key for r in RULES[len(_BUILTIN):]}}
        row = []
        for key, _, _ in cols:
            mark = "bad" if bad_for.get(key) in failed else ""
            if key == "method":
                text = str(v["method"])
            elif key == "verdict":
                first = next(iter(failed), "")
                text = "trust" if not failed else _SHORT_VERDICT.get(first, first[:9])
                mark = "best" if not failed else "bad"
            elif key == "trajectories":
                text = f"{v['trajectories']} ({v['runs']})"
            elif key in ("collision_free", "success"):
                text = _rate(v, key, True)
            elif key.startswith("worst:"):
                text = fmt((v.get("worst") or {}).get(key[6:]))
                mark = "bad" if "collision" in failed and text != "–" and \
                    float((v.get("worst") or {}).get(key[6:], 0.0)) < 0 else ""
            elif key == "qp_excess":
                x = v.get("qp_excess")
                text = "–" if x is None else (percent(x, False) if v.get("qp_counted")
                                             else fmt(x))
                if v.get("solver_failures"):
                    text += f" ({fmt(v['solver_failures'])} failed)"
            else:
                text = fmt(v.get(key))
            row.append((text, mark))
        cells.append(row)
    return header, cells


_NOTE = ("Rates are over trajectories (every start of every seed), the count beside them; the "
         "brackets are Wilson 95 % intervals. Worst clearance: the least over every run, "
         "per measure (distance to the surface for spheres/circles, the barrier value h for "
         "other shapes, never pooled; 'distance or h' where a scenario has both). Dynamics "
         "error, limit use (peak |u| / limit), QP violated calls (% of the QP calls whose "
         "shortfall exceeded slack_tol · σ) or max slack / scale: the evidence of rules 4–6. "
         "Times: median over runs of each run's median call (the p99 is in the compute-time "
         "table). Two median times closer than the timing noise tie.")


def _title(heading: str, scenarios: int, seeds: list[int],
           verdicts: Sequence[Mapping[str, Any]] = ()) -> str:
    count = f"{scenarios} scenario{'s' if scenarios != 1 else ''}"
    seed = (f"seeds {seeds[0]}–{seeds[-1]}" if len(seeds) > 1 else f"seed {seeds[0]}")
    counts = {(v["trajectories"], v["runs"]) for v in verdicts}
    if len(counts) == 1:
        n, runs = counts.pop()
        seed += (f"; {n} {_plural(n, 'trajectory')} in {runs} {_plural(runs, 'run')} "
                 "per method")
    return f"{heading} ({count}, {seed})"


def _text_block(title: str, header: list[str], cells: list[list[tuple[str, str]]],
                rec: list[str]) -> list[str]:
    """The terminal form of one kind's verdict (short headers, wrapped recommendation)."""
    txt = [f"Summary, {title}"]
    txt += fit_grid(header, [[c + TEXT_MARK[m] if m == "bad" else c for c, m in row]
                             for row in cells])
    for line in rec:
        txt += textwrap.wrap(line.replace("**", ""), TERMINAL_WIDTH, subsequent_indent="   ")
    txt.append("")
    return txt


def _legend(noise: float) -> str:
    return (f"Timing noise of this run: {percent(noise)} (median times closer than this "
            "tie). " + RANKING)


def verdict_blocks(rows: Sequence[Mapping[str, Any]]) -> tuple[list[Block], list[str],
                                                                dict[str, Any]]:
    """The summary as document blocks, terminal lines and JSON-ready data (per kind)."""
    noise = timing_noise(rows)
    blocks: list[Block] = [Paragraph(rules_text()), Paragraph(_legend(noise), "note")]
    txt: list[str] = []
    data: dict[str, Any] = {"timing_noise": noise,
                            "rules": [{"key": r.key, "statement": r.statement}
                                      for r in RULES]}
    for k in kinds_in(rows):
        spec = kind_report(k)
        verdicts = method_verdicts(rows, k)
        if not verdicts:
            continue
        label = spec.success[1] if spec.success else None
        mine = [r for r in rows if row_kind(r) == k]
        scen = list(dict.fromkeys(str(r["scenario"]) for r in mine))
        seeds = sorted({int(r.get("seed") or 0) for r in mine})
        title = _title(spec.heading, len(scen), seeds, verdicts)
        header, cells = verdict_cells(verdicts, label, noise, spec.clearance_unit)
        theader, tcells = verdict_cells(verdicts, label, noise, spec.clearance_unit,
                                        terminal=True)
        rec = recommendation(verdicts, label, noise, spec.clearance_unit)
        blocks += [Heading(3, title), Table(header, cells, css="verdict"),
                   Paragraph("Recommendation, most trustworthy first:"),
                   ItemList([line.split(". ", 1)[1] for line in rec], ordered=True, bold=True)]
        txt += _text_block(title, theader, tcells, rec)
        data[k] = {"title": title, "methods": verdicts, "recommendation":
                   [line.replace("**", "") for line in rec]}
    blocks.append(Paragraph(_NOTE, "note"))
    txt += textwrap.wrap("(" + rules_text().replace("**", "").replace("✗ (! in the "
                         "terminal)", "!") + " " + _legend(noise) + ")", TERMINAL_WIDTH)
    txt.append("")
    return blocks, txt, data


def verdict_sections(rows: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """The ``## Summary`` of a comparison as Markdown, HTML, plain text and JSON-ready data."""
    blocks, txt, data = verdict_blocks(rows)
    return {"markdown": render_markdown(blocks), "html": render_html_body(blocks),
            "text": "\n".join(txt).rstrip(), "data": data}
