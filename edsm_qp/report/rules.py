"""The verdict rules of a comparison: what a method must do in every run to be trusted.

One rule per requirement (:data:`RULES`, in priority order): no error, no collision, the task
done (goal reached / target intercepted), the dynamics kept (upper part ``ẋ_U = f_U``), the
input limit kept, the QP constraints kept.  Each rule names the row keys that carry its
evidence (:attr:`Rule.evidence`); the report shows those columns in every table that flags
the rule, and states the rules and thresholds once (:func:`rules_text`).

Thresholds (relative to the scale of what they test where a scale exists):

* dynamics: ``max |ẋ_U − f_U| > DYNAMICS_TOL`` [state units/s] (numerically zero: the
  methods that keep the upper part keep it to round-off);
* input limit: limit use ``max |u| / u_max > 1 + LIMIT_TOL`` [-] (relative to the limit);
* QP constraints: a call is *violated* when a constraint's shortfall exceeds
  ``slack_tol · σ`` (the filter's own test, :class:`~edsm_qp.qp.QPSafetyFilter`,
  ``slack_tol = 1e-5``, ``σ`` the row's scale) — the row's ``violated_steps``; rows without
  that count (UAV guidance) compare the largest slack with ``SLACK_REL`` × the acceleration
  limit ``a_max = n_max g`` (:func:`slack_scale`); a QP solver failure breaks the rule too.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

__all__ = [
    "DYNAMICS_TOL",
    "LIMIT_TOL",
    "NOISE_FLOOR",
    "RULES",
    "SLACK_REL",
    "Rule",
    "failed_rules",
    "metric_rule",
    "qp_excess",
    "rules_text",
    "slack_scale",
]

#: Upper-part violation above which the dynamics count as broken [state units/s].
DYNAMICS_TOL = 1e-6
#: Limit use above ``1 + LIMIT_TOL`` breaks the input limit [-].
LIMIT_TOL = 1e-6
#: Largest slack, relative to the constraint's scale, that still keeps a QP constraint [-]
#: (rows without the filter's own per-call count).
SLACK_REL = 1e-3
#: Smallest relative timing noise assumed for a run [-]: two median call times closer than
#: this (relative to the smaller) are a tie.
NOISE_FLOOR = 0.10
#: Standard gravity [m/s²] (UAV overloads are in g).
_G0 = 9.80665


def _num(row: Mapping[str, Any], key: str) -> float | None:
    v = row.get(key)
    if v is None or isinstance(v, str):
        return None
    try:
        x = float(v)
    except (TypeError, ValueError):
        return None
    return x if math.isfinite(x) else None


def slack_scale(row: Mapping[str, Any]) -> float | None:
    """The scale of a row's QP constraints [their units], for rows without ``violated_steps``.

    A row may carry it as ``slack_scale``; a UAV row's rows are accelerations, scaled by the
    acceleration limit ``a_max = n_max g`` = ``peak_overload_g / limit_violation · g`` [m/s²].
    ``None`` when neither is known.
    """
    s = _num(row, "slack_scale")
    if s is not None and s > 0:
        return s
    peak, use = _num(row, "peak_overload_g"), _num(row, "limit_violation")
    if peak is not None and use is not None and peak > 0 and use > 0:
        return peak / use * _G0
    return None


def qp_excess(row: Mapping[str, Any]) -> float | None:
    """How far a row is from keeping its QP constraints, as a fraction [-] (``None``: no QP).

    With the filter's per-call count (``violated_steps``): violated calls / calls (the rule
    needs 0).  Otherwise the largest slack over its scale (:func:`slack_scale`; with no known
    scale over ``1e-6``, i.e. an absolute tolerance of ``SLACK_REL · 1e-6``), which the rule
    compares with :data:`SLACK_REL`.
    """
    steps = _num(row, "violated_steps")
    if steps is not None:
        calls = _num(row, "calls")
        return steps / calls if calls else (1.0 if steps > 0 else 0.0)
    slack = _num(row, "max_slack")
    if slack is None:
        return None
    scale = slack_scale(row)
    return max(slack, 0.0) / (scale if scale else 1e-6)


def _qp_ok(row: Mapping[str, Any]) -> bool:
    fails = _num(row, "solver_failures")
    if fails is not None and fails > 0:
        return False
    ex = qp_excess(row)
    if ex is None:
        return True
    if _num(row, "violated_steps") is not None:
        return ex == 0.0
    return ex <= SLACK_REL


@dataclass(frozen=True)
class Rule:
    """One requirement of the verdict.

    Attributes
    ----------
    key
        Name of the rule.
    statement
        What a trusted method does, in words ("collision-free in every trajectory").
    broken
        What breaking it is called ("collides").
    evidence
        Row keys whose columns show whether it held (the tables that flag it show them).
    holds
        ``holds(row, success_key, collision_key) -> bool`` on a tidy row or on a summary row
        aggregated over runs (sums of counts, maxima of violations, means of rates).
    """

    key: str
    statement: str
    broken: str
    evidence: tuple[str, ...]
    holds: Callable[[Mapping[str, Any], str | None, str], bool]


def _no_error(row: Mapping[str, Any], success: str | None, coll: str) -> bool:
    errors = _num(row, "errors")
    return (errors is None or errors == 0) and str(row.get("status", "ok")) == "ok"


def _no_collision(row: Mapping[str, Any], success: str | None, coll: str) -> bool:
    c = _num(row, coll)
    return c is None or c == 0


def _task_done(row: Mapping[str, Any], success: str | None, coll: str) -> bool:
    if success is None:
        return True
    v = row.get(success)
    if v is None:
        return True
    return float(v) >= 1.0


def _dynamics(row: Mapping[str, Any], success: str | None, coll: str) -> bool:
    v = _num(row, "upper_violation")
    return v is None or v <= DYNAMICS_TOL


def _limit(row: Mapping[str, Any], success: str | None, coll: str) -> bool:
    v = _num(row, "limit_violation")
    return v is None or v <= 1.0 + LIMIT_TOL


def _qp(row: Mapping[str, Any], success: str | None, coll: str) -> bool:
    return _qp_ok(row)


#: The rules, in priority order (the first broken one names the verdict); a metric with a
#: violation threshold that none of them tests adds a rule of its own (:func:`metric_rule`).
RULES: tuple[Rule, ...] = (
    Rule("errors", "every run finished without an error", "ends in an error", ("errors",),
         _no_error),
    Rule("collision", "collision-free in every trajectory", "collides",
         ("collisions", "min_clearance"), _no_collision),
    Rule("task", "the task done (goal reached without a collision / target intercepted) in "
         "every trajectory",
         "does not finish the task", ("success",), _task_done),
    Rule("dynamics", f"the dynamics kept: max |ẋ_U − f_U| ≤ {DYNAMICS_TOL:g} state units/s",
         "breaks the dynamics (ẋ_U ≠ f_U)", ("upper_violation",), _dynamics),
    Rule("limit", f"the input limit kept: limit use ≤ 1 + {LIMIT_TOL:g}", "breaks the input limit",
         ("limit_violation",), _limit),
    Rule("qp", "the QP constraints kept: no call with a shortfall above slack_tol · σ "
         f"(slack_tol = 1e-5, σ the row's scale; UAV: max slack ≤ {SLACK_REL:g} a_max) and no "
         "solver failure", "breaks the QP constraints", ("qp_excess", "solver_failures"), _qp),
)
#: Metric keys whose thresholds the rules above already test.
_COVERED = frozenset({"collisions", "collision_free", "min_clearance", "upper_violation",
                      "limit_violation", "max_slack", "violated_steps", "solver_failures"})


def metric_rule(metric: Any) -> Rule:
    """The rule of a metric with a violation threshold that no built-in rule tests (a metric
    another module adds to :data:`~edsm_qp.compare.metrics.METRICS` with ``violation=``):
    its value must not exceed the threshold."""
    key, tol = str(metric.key), float(metric.violation)
    name = (metric.header or key).split(" [")[0]

    def holds(row: Mapping[str, Any], success: str | None, coll: str) -> bool:
        v = _num(row, key)
        return v is None or v <= tol

    unit = f" {metric.unit}" if metric.unit and metric.unit not in ("-", "count") else ""
    return Rule(key, f"{name} ≤ {tol:g}{unit}", f"exceeds its {name} threshold", (key,), holds)


def _metric_rules() -> tuple[Rule, ...]:
    from ..compare.metrics import METRICS

    return tuple(metric_rule(m) for m in METRICS
                 if m.violation is not None and m.key not in _COVERED)


RULES = RULES + _metric_rules()
#: The rules by key.
RULE: dict[str, Rule] = {r.key: r for r in RULES}


def failed_rules(row: Mapping[str, Any], success: str | None = None,
                 collision_key: str = "collisions") -> list[str]:
    """Keys of the rules ``row`` breaks, in priority order (``[]``: every rule holds).

    ``success`` is the row key of the task's success rate (``None``: the kind has no task).
    """
    return [r.key for r in RULES if not r.holds(row, success, collision_key)]


def rules_text() -> str:
    """The verdict rules in one paragraph (stated once at the top of the report)."""
    items = "; ".join(f"({i}) {r.statement}" for i, r in enumerate(RULES, 1))
    return (f"**Trust** means every rule holds in every run: {items}. The first rule a method "
            "breaks names its verdict, and the column that shows it is marked ✗ (! in the "
            "terminal) in the same table.")
