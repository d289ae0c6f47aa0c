"""Benchmarks of the library, run by ``edsm-qp bench``.

Each area is a module ``edsm_qp.bench.<area>`` with ``run(quick: bool = False) -> dict``
returning JSON-ready results.  The registry imports an area only when it is run (a missing
optional dependency then only disables that area):

* ``modulation`` — closed-form DSM / EDSM call and batch;
* ``qp`` — the QP safety filter call, OSQP vs the other solvers;
* ``guidance`` — the UAV guidance laws and a whole engagement;
* ``scaling`` — one modulation / filter call vs number of obstacles (1–100) and state
  dimension (2–10).

Timing numbers are per call in microseconds [µs]; no timing is asserted by the unit tests.
"""

from __future__ import annotations

import importlib
import importlib.util
from collections.abc import Mapping
from typing import Any

__all__ = ["AREAS", "available_areas", "format_results", "run_area"]

#: Known benchmark areas, in the order ``edsm-qp bench`` runs them.
AREAS: tuple[str, ...] = ("modulation", "qp", "guidance", "scaling")


def available_areas() -> list[str]:
    """The areas whose module exists in this installation."""
    return [a for a in AREAS if importlib.util.find_spec(f"{__name__}.{a}") is not None]


def run_area(name: str, quick: bool = False) -> dict[str, Any]:
    """Import ``edsm_qp.bench.<name>`` and return its ``run(quick)`` result.

    Raises
    ------
    InputError
        For an unknown or missing area (the message lists the available ones).
    """
    from ..errors import InputError

    if name not in available_areas():
        raise InputError(
            f"unknown benchmark area {name!r}; expected one of {', '.join(available_areas())}"
        )
    module = importlib.import_module(f"{__name__}.{name}")
    result = module.run(quick=quick)
    if not isinstance(result, dict):
        raise InputError(f"benchmark area {name!r} returned {type(result).__name__}, not a dict")
    return result


#: Keys that name a list item in the table (left out of its value listing).
_LABEL_KEYS = ("name", "case", "method", "label", "n_obstacles", "dim", "solver", "law")


def _label(item: Mapping[str, Any], i: int) -> str:
    for key in _LABEL_KEYS[:4]:
        if key in item:
            parts = [str(item[key])]
            for extra in _LABEL_KEYS[4:]:
                if extra in item:
                    parts.append(f"{extra}={item[extra]}")
            return " ".join(parts)
    return str(i)


def format_results(result: Mapping[str, Any], max_scalars: int = 30) -> str:
    """Plain-text table of a benchmark result.

    Every nested dictionary holding ``median_us`` becomes one line (median, p95, max [µs]);
    other numbers and flags are listed below it (at most ``max_scalars``; machine information
    is left out).
    """
    timed: list[tuple[str, Any, Any, Any]] = []
    scalars: list[tuple[str, Any]] = []

    def walk(prefix: str, obj: Any, skip: tuple[str, ...] = ()) -> None:
        if isinstance(obj, Mapping):
            if "median_us" in obj:
                timed.append((prefix, obj.get("median_us"), obj.get("p95_us"), obj.get("max_us")))
                return
            for k, v in obj.items():
                if k in ("machine", "platform", "environment") or k in skip:
                    continue
                walk(f"{prefix}.{k}" if prefix else str(k), v)
        elif isinstance(obj, (list, tuple)) and obj and all(isinstance(x, Mapping) for x in obj):
            for i, x in enumerate(obj):
                label = _label(x, i)
                walk(f"{prefix}[{label}]" if prefix != "results" else label, x, _LABEL_KEYS)
        elif isinstance(obj, (bool, int, float, str)) and not isinstance(obj, str) or (
            isinstance(obj, str) and len(obj) < 60
        ):
            scalars.append((prefix, obj))

    walk("", result)

    def fmt(v: Any) -> str:
        if v is None:
            return "–"
        if isinstance(v, float):
            return f"{v:.4g}"
        return str(v)

    lines: list[str] = []
    if timed:
        w = max(len("case"), *(len(t[0]) for t in timed))
        lines.append(f"{'case'.ljust(w)}  {'median [µs]':>12}  {'p95 [µs]':>10}  {'max [µs]':>10}")
        lines.append("-" * (w + 38))
        for name, med, p95, mx in timed:
            lines.append(f"{name.ljust(w)}  {fmt(med):>12}  {fmt(p95):>10}  {fmt(mx):>10}")
    if scalars:
        if lines:
            lines.append("")
        for name, v in scalars[:max_scalars]:
            lines.append(f"{name}: {fmt(v)}")
        if len(scalars) > max_scalars:
            lines.append(f"... ({len(scalars) - max_scalars} more values in the JSON file)")
    return "\n".join(lines)
