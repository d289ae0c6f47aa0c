"""Figures of the dynamical-system (DS) scenarios: trajectories with the obstacles drawn, and
the clearance and input histories, all of seed 0 (the titles say so)."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..compare.scenarios import build_obstacle
from .figures_common import History, history_figure
from .style import COLORS, load_pyplot

__all__ = ["ds_figures", "ds_trajectory_figure"]


def _draw_obstacles_2d(ax: Any, specs: Sequence[Mapping[str, Any]], lims: np.ndarray) -> None:
    if not specs:
        return
    obstacles = [build_obstacle(s, 2, "plot") for s in specs]
    gx = np.linspace(lims[0, 0], lims[0, 1], 300)
    gy = np.linspace(lims[1, 0], lims[1, 1], 300)
    XX, YY = np.meshgrid(gx, gy)
    P = np.column_stack([XX.ravel(), YY.ravel()])
    for obs in obstacles:
        h = np.asarray(obs.evaluate(P, 0.0)[0]).reshape(XX.shape)
        ax.contourf(XX, YY, h, levels=[-np.inf, 0.0], colors=["#bbbbbb"], alpha=0.8)
        ax.contour(XX, YY, h, levels=[0.0], colors=["k"], linewidths=0.8)


def _draw_obstacles_3d(ax: Any, specs: Sequence[Mapping[str, Any]]) -> None:
    u, v = np.mgrid[0 : 2 * np.pi : 24j, 0 : np.pi : 12j]
    for s in specs:
        if s["type"] == "sphere":
            axes = np.full(3, float(s["radius"]))
        elif s["type"] == "ellipsoid":
            axes = np.broadcast_to(np.asarray(s.get("axes", 1.0), dtype=float), (3,))
        else:
            continue
        c = np.asarray(s["center"], dtype=float)
        pts = np.stack([np.cos(u) * np.sin(v), np.sin(u) * np.sin(v), np.cos(v)], axis=-1) * axes
        if s.get("rotation") is not None:
            pts = pts @ np.asarray(s["rotation"], dtype=float).T
        ax.plot_wireframe(
            pts[..., 0] + c[0], pts[..., 1] + c[1], pts[..., 2] + c[2], color="0.5",
            linewidth=0.4,
        )


def _limits_2d(allx: np.ndarray, specs: Sequence[Mapping[str, Any]]) -> np.ndarray:
    """Axis limits ``(2, 2)`` holding the paths and the obstacles, with 8 % padding."""
    pts = [allx[:, :2]]
    for s in specs:
        if "center" in s:
            r = float(s.get("radius", np.max(np.asarray(s.get("axes", 1.0), dtype=float))))
            c = np.asarray(s["center"], dtype=float)
            pts.append(np.array([c - r, c + r]))
    P = np.vstack(pts)
    lo, hi = P.min(axis=0), P.max(axis=0)
    pad = 0.08 * (hi - lo).max()
    return np.column_stack([lo - pad, hi + pad])


def ds_trajectory_figure(traces: Sequence[Mapping[str, Any]], path: Path) -> None:
    """One panel per method: the trajectories of seed 0, obstacles in grey, start dots, goal."""
    plt = load_pyplot()
    dim = int(traces[0]["dim"])
    n = len(traces)
    ncol = min(3, n)
    nrow = int(math.ceil(n / ncol))
    proj = {"projection": "3d"} if dim == 3 else {}
    size = (4.2, 4.0) if dim != 3 else (5.0, 4.8)
    fig = plt.figure(figsize=(size[0] * ncol, size[1] * nrow))
    allx = np.vstack([tr["x"] for t in traces for tr in t["trajectories"]])
    specs = traces[0]["obstacles"]
    lims = _limits_2d(allx, specs) if dim == 2 else np.zeros((2, 2))
    upper = list(traces[0].get("upper") or [])
    unit = "[state units]"
    labels = ("x1 " + unit, "x2 " + unit, "x3 " + unit)
    if dim == 2 and upper == [0] and traces[0]["trajectories"] and \
            np.asarray(traces[0]["trajectories"][0]["x"]).shape[1] == 2:
        labels = ("x1 (position) [state units]", "x2 = x1' (velocity) [state units/s]", "")
    for k, tr in enumerate(traces):
        ax = fig.add_subplot(nrow, ncol, k + 1, **proj)
        color = COLORS.get(str(tr["method"]), "C0")
        if dim == 2:
            _draw_obstacles_2d(ax, specs, lims)
        elif dim == 3:
            _draw_obstacles_3d(ax, specs)
        for traj in tr["trajectories"]:
            x = np.asarray(traj["x"])
            if dim == 3:
                ax.plot(x[:, 0], x[:, 1], x[:, 2], color=color, lw=1.2)
                ax.scatter(*x[0, :3], color="k", s=8)
            else:
                ax.plot(x[:, 0], x[:, 1], color=color, lw=1.2)
                ax.plot(x[0, 0], x[0, 1], "k.", ms=5)
        goal = tr.get("goal")
        if goal is not None and dim in (2, 3):
            if dim == 3:
                ax.scatter(*np.asarray(goal)[:3], marker="*", color="k", s=60)
            else:
                ax.plot(goal[0], goal[1], "k*", ms=10)
        if dim == 2:
            ax.set_xlim(*lims[0])
            ax.set_ylim(*lims[1])
            ax.set_aspect("equal")
        ax.set_xlabel(labels[0], fontsize=8)
        ax.set_ylabel(labels[1], fontsize=8)
        if dim == 3:
            ax.set_zlabel(labels[2], fontsize=8)
            ax.locator_params(nbins=4)
            ax.tick_params(labelsize=7, pad=0)
        ax.set_title(str(tr["method"]))
    fig.suptitle(f"{traces[0]['scenario']}: trajectories of seed 0 (obstacles in grey, "
                 "start dots, goal star)")
    fig.tight_layout(rect=(0.0, 0.0, 1.0, 1.0 - 0.45 / fig.get_figheight()))
    fig.savefig(path, dpi=90)
    plt.close(fig)


def _ds_history(tr: Mapping[str, Any]) -> History:
    """The worst start's clearance and the largest input over the trajectories of seed 0."""
    trajs = tr["trajectories"]
    t = np.asarray(trajs[0]["t"])
    c = np.min(np.vstack([np.asarray(x["clearance"])[: len(t)] for x in trajs]), axis=0)
    tu = np.asarray(trajs[0]["t_u"])
    u = np.max(np.vstack([np.asarray(x["u"])[: len(tu)] for x in trajs]), axis=0)
    return History(str(tr["method"]), t, c, tu, u)


def ds_figures(traces: Sequence[Mapping[str, Any]], p1: Path, p2: Path) -> None:
    """Write the trajectories (``p1``) and the clearance / input histories (``p2``) of a DS
    scenario."""
    ds_trajectory_figure(traces, p1)
    second = bool(traces[0].get("upper"))
    limits = traces[0].get("limits")
    history_figure(
        [_ds_history(tr) for tr in traces], p2,
        clearance_label="clearance [state units, or h]",
        input_label="input |u| = |ẍ| [state units/s²]" if second
        else "speed |ẋ| [state units/s]",
        input_title="input" if second else "commanded velocity", seed=", seed 0, worst start",
        limit=None if limits is None else max(abs(float(limits[0])), abs(float(limits[1]))))
