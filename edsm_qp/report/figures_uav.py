"""Figures of the UAV guidance scenarios: the paths (planar, or 3-D with a top and a side
view) and the clearance and overload histories (the scenarios are deterministic).

Every method's run has its own target and obstacle tracks (they move with time, and each run
ends at its own time): each is drawn in the method's colour to the run's end, where a ★ marks
an intercept, a ○ the end of a run that did not intercept, and × the first sample inside an
obstacle.  The overload history has the scenario's limit ``n_max`` as a dashed line.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .figures_common import History, equal_3d, history_figure
from .style import COLORS, DPI, line_style, load_pyplot

__all__ = ["uav_3d_trajectory_figure", "uav_figures", "uav_trajectory_figure"]

#: A run ended within this distance of its target counts as an intercept in the figures [m]
#: (the trace is sampled; the simulation's hit radius is smaller).
_HIT_DRAW = 5.0


def _end_marker(tr: Mapping[str, Any]) -> tuple[str, str]:
    """``(marker, label)`` of a run's end: ★ intercept, ○ no intercept."""
    u, tg = np.asarray(tr["uav"]), np.asarray(tr["target"])
    hit = float(np.linalg.norm(u[-1] - tg[-1])) <= _HIT_DRAW
    return ("*", "intercept") if hit else ("o", "end, no intercept")


def _collision_index(tr: Mapping[str, Any]) -> int | None:
    c = np.asarray(tr.get("clearance", ()), dtype=float)
    hit = np.flatnonzero(c < 0.0)
    return int(hit[0]) if hit.size else None


def _views(traces: Sequence[Mapping[str, Any]], axes: Sequence[Any],
           dims: Sequence[tuple[int, ...]], plt: Any) -> None:
    """Draw every run (UAV, its own target and obstacle tracks, markers) on each view."""
    u_s, v_s = np.mgrid[0 : 2 * np.pi : 16j, 0 : np.pi : 9j]
    sphere = np.stack([np.cos(u_s) * np.sin(v_s), np.sin(u_s) * np.sin(v_s), np.cos(v_s)], -1)
    for i, tr in enumerate(traces):
        col = COLORS.get(str(tr["method"]), None)
        u, tg = np.asarray(tr["uav"]), np.asarray(tr["target"])
        obs = np.asarray(tr["obstacles_xy"])
        radii = tr.get("radii") or [0.0] * (obs.shape[1] if obs.ndim == 3 else 0)
        marker, _ = _end_marker(tr)
        hit = _collision_index(tr)
        for ax, d in zip(axes, dims, strict=True):
            three = len(d) == 3
            xs = [u[:, k] for k in d]
            ax.plot(*xs, color=col, lw=1.4, label=str(tr["method"]),
                    **({} if three else line_style(i)))
            ax.plot(*[tg[:, k] for k in d], color=col, lw=0.9, ls=":")
            ax.plot(*[[tg[-1, k]] for k in d], marker=marker, color=col, ms=9, ls="",
                    mec="k", mew=0.6)
            if hit is not None:
                ax.plot(*[[u[hit, k]] for k in d], "x", color="r", ms=10, mew=2)
            if obs.ndim != 3:
                continue
            for j in range(obs.shape[1]):
                c = obs[:, j]
                ax.plot(*[c[:, k] for k in d], color=col, lw=0.6, ls="--", alpha=0.6)
                if three:
                    pts = sphere * radii[j] + c[-1]
                    ax.plot_wireframe(pts[..., 0], pts[..., 1], pts[..., 2], color=col,
                                      linewidth=0.3, alpha=0.5)
                else:
                    ax.add_patch(plt.Circle((c[-1, d[0]], c[-1, d[1]]), radii[j], fc="none",
                                            ec=col, lw=0.8, alpha=0.8))
                    if i == 0:
                        ax.add_patch(plt.Circle((c[0, d[0]], c[0, d[1]]), radii[j],
                                                color="0.8", alpha=0.6))


def _legend_extras(ax: Any) -> None:
    ax.plot([], [], "k:", lw=0.9, label="target track (per run)")
    ax.plot([], [], "k--", lw=0.6, label="obstacle tracks (per run)")
    ax.plot([], [], "k*", ms=8, ls="", label="intercept")
    ax.plot([], [], "ko", ms=6, ls="", label="end, no intercept")
    ax.plot([], [], "rx", ms=8, mew=2, ls="", label="collision")


def uav_trajectory_figure(traces: Sequence[Mapping[str, Any]], path: Path) -> None:
    """Planar guidance scenarios: the UAV paths with each run's own target and obstacle
    tracks (obstacles grey at the start, outlined in the run's colour at its end)."""
    plt = load_pyplot()
    fig, ax = plt.subplots(figsize=(8.0, 5.8))
    _views(traces, [ax], [(0, 1)], plt)
    _legend_extras(ax)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.legend(fontsize=7, loc="best")
    ax.set_title(f"{traces[0]['scenario']}: UAV paths, each run's own target and obstacles "
                 "(deterministic)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)


def uav_3d_trajectory_figure(traces: Sequence[Mapping[str, Any]], path: Path) -> None:
    """3-D guidance scenarios: the paths in 3-D (equal scales), a top view (x-y) and a side
    view (x-z), each run with its own target and obstacle tracks."""
    plt = load_pyplot()
    fig = plt.figure(figsize=(15, 5.0))
    ax3 = fig.add_subplot(1, 3, 1, projection="3d")
    top = fig.add_subplot(1, 3, 2)
    side = fig.add_subplot(1, 3, 3)
    _views(traces, [ax3, top, side], [(0, 1, 2), (0, 1), (0, 2)], plt)
    pts = np.vstack([np.asarray(tr[k]).reshape(-1, 3) for tr in traces
                     for k in ("uav", "target")])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    pad = 0.04 * float(np.max(hi - lo))
    equal_3d(ax3, lo - pad, hi + pad)
    ax3.set_xlabel("x [m]")
    ax3.set_ylabel("y [m]")
    ax3.set_zlabel("z [m]", labelpad=-4)
    ax3.tick_params(axis="z", pad=0, labelsize=7)
    ax3.set_title("3-D (equal scales)")
    for ax, ylab, title in ((top, "y [m]", "top view (x-y)"), (side, "z [m]", "side view (x-z)")):
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel("x [m]")
        ax.set_ylabel(ylab)
        ax.set_title(title)
    _legend_extras(top)
    top.legend(fontsize=6, loc="best")
    fig.suptitle(f"{traces[0]['scenario']}: UAV paths, each run's own target and obstacles")
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)


def _n_max(scenario: str) -> float | None:
    """The overload limit of a built-in scenario [g] (``None`` if unknown)."""
    try:
        from ..guidance import load_scenario

        n = dict(load_scenario(scenario).guidance).get("n_max")
    except Exception:  # noqa: BLE001 -- a user scenario: no limit line
        return None
    return float(n) if n is not None and np.isfinite(float(n)) else None


def uav_figures(traces: Sequence[Mapping[str, Any]], p1: Path, p2: Path) -> None:
    """Write the paths (``p1``, 3-D views for 3-D scenarios) and the clearance / overload
    histories (``p2``) of a UAV scenario."""
    if traces[0].get("dim") == 3:
        uav_3d_trajectory_figure(traces, p1)
    else:
        uav_trajectory_figure(traces, p1)
    curves = [History(str(tr["method"]), np.asarray(tr["t"]), np.asarray(tr["clearance"]),
                      np.asarray(tr["t"]), np.asarray(tr["overload_g"])) for tr in traces]
    history_figure(curves, p2, clearance_label="clearance [m]",
                   input_label="overload |a| [g]", input_title="overload",
                   limit=_n_max(str(traces[0]["scenario"])), limit_label="limit n_max")
