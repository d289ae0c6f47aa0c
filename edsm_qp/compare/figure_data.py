"""Which figure traces a comparison keeps: per (scenario, method) the one of seed 0 and the one
of its worst seed, chosen as the rows arrive, so no more than two traces per (scenario, method)
are ever held (or written under ``traces/``), however many seeds run.

The *worst* run of a (scenario, method) is, in this order: one that did not finish as ``"ok"``
(stopped: diverged, departed, a trajectory stopped), then one with a collision (the most
collided trajectories first), then the least clearance; ties keep the lower seed.  Its trace is
drawn in a figure of its own (the report's "worst seed" figures) beside the seed-0 figures,
which show every method on the same scene.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

__all__ = ["FigureKeeper", "keep_figure_traces", "worst_key"]


def worst_key(row: Mapping[str, Any]) -> tuple[float, float, float]:
    """How bad a run is (larger is worse): not finished ``"ok"``, collided trajectories, minus
    the least clearance (``-inf`` when it has none)."""
    clearance = row.get("min_clearance")
    c = float(clearance) if isinstance(clearance, (int, float)) and \
        math.isfinite(float(clearance)) else math.inf
    return (float(str(row.get("status", "ok")) != "ok"), float(row.get("collisions") or 0), -c)


@dataclass
class FigureKeeper:
    """Keeps the figure traces of seed 0 and of the worst seed per (scenario, method).

    :meth:`add` each ``(task index, row, trace)`` as it arrives; it returns the task indices
    whose traces are no longer kept (to forget, and to delete from ``traces/``).  Each kept
    trace is marked with its ``seed`` and ``role`` (``"first"``: the lowest seed, normally 0;
    ``"worst"``; or both, ``"first, worst"``), which the figures name in their titles.
    """

    #: Kept traces by task index.
    traces: dict[int, dict[str, Any]] = field(default_factory=dict)
    #: Per (scenario, method): task index of the first seed's trace, of the worst run's, and
    #: the worst run's key and seed.
    _first: dict[tuple[str, str], tuple[int, int]] = field(default_factory=dict)
    _worst: dict[tuple[str, str], tuple[tuple[float, float, float], int, int]] = field(
        default_factory=dict)

    def add(self, index: int, row: Mapping[str, Any], trace: Mapping[str, Any] | None
            ) -> list[int]:
        """Offer the trace of task ``index`` (its result ``row``); return the indices dropped
        (possibly ``index`` itself, when it is neither seed 0 nor the worst so far)."""
        if trace is None:
            return []
        group = (str(row["scenario"]), str(row["method"]))
        seed = int(row.get("seed") or 0)
        key = worst_key(row)
        before = self._kept(group)
        first, worst = self._first.get(group), self._worst.get(group)
        if first is None or seed < first[1]:
            self._first[group] = (index, seed)
        if worst is None or key > worst[0] or (key == worst[0] and seed < worst[2]):
            self._worst[group] = (key, index, seed)
        after = self._kept(group)
        if index in after:
            self.traces[index] = dict(trace)
        dropped = sorted((before | {index}) - after)
        for i in dropped:
            self.traces.pop(i, None)
        fi, fs = self._first[group]
        _, wi, ws = self._worst[group]
        self.traces[fi].update(seed=fs, role="first" if fi != wi else "first, worst")
        if wi != fi:
            self.traces[wi].update(seed=ws, role="worst")
        return dropped

    def _kept(self, group: tuple[str, str]) -> set[int]:
        out = set()
        if group in self._first:
            out.add(self._first[group][0])
        if group in self._worst:
            out.add(self._worst[group][1])
        return out

    def ordered(self) -> list[dict[str, Any]]:
        """The kept traces in task order."""
        return [self.traces[i] for i in sorted(self.traces)]


def keep_figure_traces(rows: Any, traces: Any) -> list[dict[str, Any]]:
    """Of ``traces`` (each with ``scenario``, ``method`` and ``seed``; no ``seed``: 0), the
    ones a :class:`FigureKeeper` keeps given the result ``rows`` (matched by scenario, method
    and seed), marked with their role: the report's figures re-derive the roles from the rows,
    so traces written by an earlier run, or before the worst seed was known, are drawn right.
    """
    by_key = {(str(r["scenario"]), str(r["method"]), int(r.get("seed") or 0)): r for r in rows}
    keeper = FigureKeeper()
    for i, tr in enumerate(traces):
        if "scenario" not in tr or "method" not in tr:  # not a run's trace: passed on as is
            keeper.traces[i] = dict(tr)
            continue
        key = (str(tr["scenario"]), str(tr["method"]), int(tr.get("seed") or 0))
        row = by_key.get(key, {"scenario": key[0], "method": key[1], "seed": key[2]})
        keeper.add(i, row, tr)
    return keeper.ordered()
