"""The per-scenario figures of a comparison report.

:func:`make_figures` groups the traces by scenario and calls the figure maker of the
scenario's kind: trajectories with the obstacles drawn (``<scenario>_trajectories.png``) and
clearance and input / overload histories (``<scenario>_histories.png``) of every method's first
seed (seed 0: one scene for all), then the same of the methods whose worst seed is another,
one figure per such seed (one scene each: a random field's obstacles differ by seed;
``<scenario>_worst_seed<k>_*.png``; the traces' ``role`` and ``seed``, see
:mod:`edsm_qp.compare.figure_data`).  A figure maker is
``maker(traces, trajectories_png, histories_png)``, named in the kind's record
(:attr:`edsm_qp.compare.kinds.ScenarioKind.figures`) as ``"module:function"`` and imported when
first drawn (matplotlib and the plotting modules stay unimported otherwise).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from ..compare.kinds import KINDS, resolve
from .style import slug

__all__ = ["FIGURE_MAKERS", "figure_maker", "make_figures"]

#: Figure maker of each scenario kind, as ``"module:function"`` (from the kinds' records).
FIGURE_MAKERS: dict[str, str] = {k.name: k.figures for k in KINDS.values()}


def figure_maker(kind: str) -> Callable[[Sequence[Mapping[str, Any]], Path, Path], None]:
    """The figure maker of scenario kind ``kind`` (imported on first use; a kind without one
    is drawn as a UAV scenario, from the same trace keys)."""
    spec = KINDS.get(kind, KINDS["uav"])
    maker: Callable[[Sequence[Mapping[str, Any]], Path, Path], None] = resolve(spec.figures)
    return maker


def make_figures(traces: Sequence[Mapping[str, Any]], fig_dir: Path) -> dict[str, list[Path]]:
    """Write the per-scenario figures; return ``{scenario: [paths]}``."""
    fig_dir.mkdir(parents=True, exist_ok=True)
    by_scen: dict[str, list[Mapping[str, Any]]] = {}
    for tr in traces:
        by_scen.setdefault(str(tr["scenario"]), []).append(tr)
    out: dict[str, list[Path]] = {}
    for scen, trs in by_scen.items():
        maker = figure_maker(str(trs[0]["kind"]))
        first = [t for t in trs if "first" in str(t.get("role", "first"))]
        worst = [t for t in trs if t.get("role") == "worst"]
        out[scen] = []
        seeds = sorted({int(t.get("seed") or 0) for t in worst})  # one scene a figure
        for name, group in (("", first), *((f"_worst_seed{k}", [
                t for t in worst if int(t.get("seed") or 0) == k]) for k in seeds)):
            if group:
                p1 = fig_dir / f"{slug(scen)}{name}_trajectories.png"
                p2 = fig_dir / f"{slug(scen)}{name}_histories.png"
                maker(group, p1, p2)
                out[scen] += [p1, p2]
    return out
