"""The per-scenario figures of a comparison report.

:func:`make_figures` groups the traces (seed 0) by scenario and calls the figure maker of the
scenario's kind: trajectories with the obstacles drawn (``<scenario>_trajectories.png``) and
clearance and input / overload histories (``<scenario>_histories.png``).  A figure maker is
``maker(traces, trajectories_png, histories_png)``; :data:`FIGURE_MAKERS` names them by kind as
``"module:function"`` and they are imported when first drawn (matplotlib and the plotting
modules stay unimported otherwise).
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from .style import slug

__all__ = ["FIGURE_MAKERS", "figure_maker", "make_figures"]

#: Figure maker of each scenario kind, as ``"module:function"``.
FIGURE_MAKERS: dict[str, str] = {
    "ds": "edsm_qp.report.figures_ds:ds_figures",
    "uav": "edsm_qp.report.figures_uav:uav_figures",
    "multirotor": "edsm_qp.report.figures_multirotor:multirotor_figures",
}


def figure_maker(kind: str) -> Callable[[Sequence[Mapping[str, Any]], Path, Path], None]:
    """The figure maker of scenario kind ``kind`` (imported on first use; a kind without one
    is drawn as a UAV scenario, from the same trace keys)."""
    module, _, name = FIGURE_MAKERS.get(kind, FIGURE_MAKERS["uav"]).partition(":")
    maker: Callable[[Sequence[Mapping[str, Any]], Path, Path], None] = getattr(
        importlib.import_module(module), name)
    return maker


def make_figures(traces: Sequence[Mapping[str, Any]], fig_dir: Path) -> dict[str, list[Path]]:
    """Write the per-scenario figures; return ``{scenario: [paths]}``."""
    fig_dir.mkdir(parents=True, exist_ok=True)
    by_scen: dict[str, list[Mapping[str, Any]]] = {}
    for tr in traces:
        by_scen.setdefault(str(tr["scenario"]), []).append(tr)
    out: dict[str, list[Path]] = {}
    for scen, trs in by_scen.items():
        p1 = fig_dir / f"{slug(scen)}_trajectories.png"
        p2 = fig_dir / f"{slug(scen)}_histories.png"
        figure_maker(str(trs[0]["kind"]))(trs, p1, p2)
        out[scen] = [p1, p2]
    return out
