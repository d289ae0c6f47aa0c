"""Figures of the UAV guidance scenarios: the paths (planar, or 3-D with a top and a side
view) and the clearance and overload histories (the scenarios are deterministic)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .figures_common import History, history_figure
from .style import COLORS, load_pyplot

__all__ = ["uav_3d_trajectory_figure", "uav_figures", "uav_trajectory_figure"]


def uav_trajectory_figure(traces: Sequence[Mapping[str, Any]], path: Path) -> None:
    """Planar guidance scenarios: the UAV paths, the target and the obstacles (start, end)."""
    plt = load_pyplot()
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
        ax.plot(u[:, 0], u[:, 1], color=COLORS.get(str(tr["method"]), None), lw=1.4,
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


def uav_3d_trajectory_figure(traces: Sequence[Mapping[str, Any]], path: Path) -> None:
    """3-D guidance scenarios: the paths in 3-D, a top view (x-y) and a side view (x-z).

    Obstacles: their centre tracks (grey dashed) and their safety spheres at the start (light)
    and at the end (darker), as wireframes in 3-D and as circles in the two views.
    """
    plt = load_pyplot()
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
        col = COLORS.get(str(tr["method"]), None)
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
                   input_label="overload |a| [g]", input_title="overload")
