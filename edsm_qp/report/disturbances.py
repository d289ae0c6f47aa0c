"""Where each method stops being safe: collisions and worst clearance against wind and noise.

The multirotor rows carry the disturbance a flight met (``wind_max`` [m/s], the largest wind
seen; ``noise_p`` [m], the position noise σ) and the margin it used (``margin`` [m]).
:func:`disturbance_section` groups the rows of a comparison whose multirotor flights span more
than one (wind, σ) cell by (method, wind level, σ): wind levels are ``wind_max`` rounded to
0.5 m/s (:func:`disturbance_cells` takes another wind column, e.g. the wind bound of a study
grid).  Flights flown with ``margin = 0`` (the ideal-model inflation) are grouped apart from
the method's others, as ``"<method> (α = 0)"``, so one map shows the collisions appear without
the margin and go with it.  Per cell it gives the collisions (of the flights), the worst true
clearance [m] and the margins used [m] as a table, and (with matplotlib) one heat-map pair per
method, ``figures/disturbance_map.png``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from .documents import Block, Paragraph, Table
from .style import fmt, load_pyplot, plotting_available

__all__ = ["WIND_STEP", "disturbance_cells", "disturbance_heatmap", "disturbance_section",
           "method_label"]

#: Wind levels are the largest wind seen, rounded to this step [m/s].
WIND_STEP = 0.5


def _level(v: Any, step: float) -> float:
    x = float(v) if isinstance(v, (int, float)) and math.isfinite(float(v)) else 0.0
    return round(round(x / step) * step, 6)


def method_label(row: Mapping[str, Any]) -> str:
    """The row's method, ``"<method> (α = 0)"`` when it flew with margin 0."""
    m = row.get("margin")
    zero = isinstance(m, (int, float)) and not isinstance(m, bool) and float(m) == 0.0
    return f"{row['method']} (α = 0)" if zero else str(row["method"])


def disturbance_cells(rows: Sequence[Mapping[str, Any]], wind: str = "wind_max"
                      ) -> dict[tuple[str, float, float], dict[str, Any]]:
    """``{(method label, wind level [m/s], σ_p [m]): {"flights", "collisions", "worst",
    "margin"}}``.

    Only multirotor rows without an error count; the label is :func:`method_label`; the wind
    level is column ``wind`` [m/s] (default the largest wind seen) rounded to
    :data:`WIND_STEP`; ``worst`` is the smallest ``min_clearance`` [m] of the cell (negative:
    the vehicle entered an obstacle); ``margin`` the ``(least, largest)`` margin α [m] used.
    """
    out: dict[tuple[str, float, float], dict[str, Any]] = {}
    for r in rows:
        if r.get("kind") != "multirotor" or str(r.get("status", "ok")) != "ok":
            continue
        key = (method_label(r), _level(r.get(wind), WIND_STEP), _level(r.get("noise_p"), 0.001))
        c = out.setdefault(key, {"flights": 0, "collisions": 0, "worst": math.inf,
                                 "margin": (math.inf, -math.inf)})
        c["flights"] += 1
        c["collisions"] += int(r.get("collisions") or 0)
        mc = r.get("min_clearance")
        if isinstance(mc, (int, float)):
            c["worst"] = min(c["worst"], float(mc))
        a = r.get("margin")
        if isinstance(a, (int, float)) and math.isfinite(float(a)):
            lo, hi = c["margin"]
            c["margin"] = (min(lo, float(a)), max(hi, float(a)))
    for c in out.values():
        if not math.isfinite(c["margin"][0]):
            c["margin"] = (math.nan, math.nan)
    return out


def _margin_text(m: tuple[float, float]) -> str:
    lo, hi = m
    if not math.isfinite(lo):
        return "–"
    return fmt(lo) if round(lo, 3) == round(hi, 3) else f"{fmt(lo)}–{fmt(hi)}"


def disturbance_heatmap(cells: Mapping[tuple[str, float, float], Mapping[str, Any]],
                        path: Path, wind_label: str = "largest wind seen [m/s]") -> Path:
    """Draw collisions and worst clearance per (wind, σ) cell, one row of panels per method
    label (:func:`disturbance_cells`); ``wind_label`` names the x axis."""
    plt = load_pyplot()
    methods = sorted({k[0] for k in cells})
    winds = sorted({k[1] for k in cells})
    sigmas = sorted({k[2] for k in cells})
    fig, axes = plt.subplots(len(methods), 2, figsize=(9.0, 3.0 * len(methods)), squeeze=False)
    for i, m in enumerate(methods):
        for j, (what, cmap) in enumerate((("collisions", "Reds"), ("worst", "RdYlGn"))):
            ax = axes[i][j]
            grid = [[float(cells[(m, w, s)][what]) if (m, w, s) in cells else math.nan
                     for w in winds] for s in sigmas]
            if what == "worst":
                lim = max((abs(v) for row in grid for v in row if math.isfinite(v)), default=1.0)
                im = ax.imshow(grid, origin="lower", cmap=cmap, vmin=-lim, vmax=lim,
                               aspect="auto")
            else:
                top = max((v for row in grid for v in row if math.isfinite(v)), default=0.0)
                im = ax.imshow(grid, origin="lower", cmap=cmap, vmin=0, vmax=max(1.0, top),
                               aspect="auto")  # white: none
            for a, row in enumerate(grid):
                for b, v in enumerate(row):
                    if math.isfinite(v):
                        ax.text(b, a, f"{v:.0f}" if what == "collisions" else f"{v:.3f}",
                                ha="center", va="center", fontsize=8)
            ax.set_xticks(range(len(winds)), [f"{w:g}" for w in winds])
            ax.set_yticks(range(len(sigmas)), [f"{s:g}" for s in sigmas])
            ax.set_xlabel(wind_label)
            ax.set_ylabel("noise σ_p [m]")
            ax.set_title(f"{m}: " + ("collisions [count]" if what == "collisions"
                                     else "worst clearance [m]"))
            fig.colorbar(im, ax=ax)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def disturbance_section(rows: Sequence[Mapping[str, Any]], fig_dir: Path | None = None
                        ) -> tuple[list[Block], list[Path]]:
    """The report's "Multirotor under disturbances" blocks and figure (none for one cell)."""
    cells = disturbance_cells(rows)
    if len({(k[1], k[2]) for k in cells}) < 2:
        return [], []
    header = ["method", "wind [m/s]", "σ_p [m]", "flights", "collisions", "worst clearance [m]",
              "margin α [m]"]
    body = [[(m, ""), (fmt(w), ""), (fmt(s), ""), (str(c["flights"]), ""),
             (str(c["collisions"]), "bad" if c["collisions"] else ""),
             (fmt(c["worst"]), "bad" if c["worst"] < 0 else ""), (_margin_text(c["margin"]), "")]
            for (m, w, s), c in sorted(cells.items())]
    blocks: list[Block] = [
        Paragraph("Multirotor flights by the largest wind seen (rounded to 0.5 m/s) and the "
                  "position noise σ_p: collisions, the worst true clearance and the margin "
                  "used (flights with margin 0, the ideal-model inflation, apart as "
                  "\"(α = 0)\"). A negative clearance is where a method stopped being safe."),
        Table(header, body),
    ]
    figs: list[Path] = []
    if fig_dir is not None and plotting_available():
        figs.append(disturbance_heatmap(cells, fig_dir / "disturbance_map.png"))
    return blocks, figs
