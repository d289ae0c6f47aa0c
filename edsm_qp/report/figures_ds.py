"""Figures of the dynamical-system (DS) scenarios: trajectories with the obstacles drawn, and
the clearance and input histories of every start, of seed 0 (every method on one scene) or of
each method's worst seed (each on its own scene); the titles say which.

2-D: one panel per method, equal aspect, the same frame.  3-D: one panel per method with equal
axis scales (spheres look round) in the same frame, then a top view (x-y) and a side view
(x-z) of every method together.  A collision (clearance below ``-COLLISION_TOL``) is marked ×
where it starts.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..compare.metrics import COLLISION_TOL
from ..compare.scenarios import build_obstacle
from .figures_common import History, history_figure, panel_title, seed_words, wrapped_suptitle
from .style import COLORS, DPI, line_style, load_pyplot

__all__ = ["ds_figures", "ds_trajectory_figure"]


def _obstacle_grid(specs: Sequence[Mapping[str, Any]], lims: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray, list[np.ndarray]]:
    """The barrier values of every 2-D obstacle on a 200 × 200 grid (computed once a
    figure)."""
    gx = np.linspace(lims[0, 0], lims[0, 1], 200)
    gy = np.linspace(lims[1, 0], lims[1, 1], 200)
    XX, YY = np.meshgrid(gx, gy)
    P = np.column_stack([XX.ravel(), YY.ravel()])
    hs = [np.asarray(build_obstacle(s, 2, "plot").evaluate(P, 0.0)[0]).reshape(XX.shape)
          for s in specs]
    return XX, YY, hs


def _draw_obstacles_2d(ax: Any, grid: tuple[np.ndarray, np.ndarray, list[np.ndarray]]) -> None:
    XX, YY, hs = grid
    for h in hs:
        ax.contourf(XX, YY, h, levels=[-np.inf, 0.0], colors=["#bbbbbb"], alpha=0.8)
        ax.contour(XX, YY, h, levels=[0.0], colors=["k"], linewidths=0.8)


def _draw_obstacles_projected(ax: Any, specs: Sequence[Mapping[str, Any]],
                              axes: tuple[int, int]) -> None:
    """Spheres and ellipsoids of a 3-D scene seen along the third axis (outlines)."""
    u, v = np.mgrid[0 : 2 * np.pi : 24j, 0 : np.pi : 12j]
    for s in specs:
        c = np.asarray(s["center"], dtype=float) if "center" in s else None
        if c is None:
            continue
        if s["type"] == "sphere":
            ax.add_patch(_circle((c[axes[0]], c[axes[1]]), float(s["radius"])))
            continue
        if s["type"] != "ellipsoid":
            continue
        ax_len = np.broadcast_to(np.asarray(s.get("axes", 1.0), dtype=float), (3,))
        pts = np.stack([np.cos(u) * np.sin(v), np.sin(u) * np.sin(v), np.cos(v)], -1) * ax_len
        if s.get("rotation") is not None:
            pts = pts @ np.asarray(s["rotation"], dtype=float).T
        pts = pts.reshape(-1, 3) + c
        ax.scatter(pts[:, axes[0]], pts[:, axes[1]], s=1, color="0.6", linewidths=0)


def _circle(center: tuple[float, float], r: float) -> Any:
    from matplotlib.patches import Circle

    return Circle(center, r, color="0.75", alpha=0.8, ec="k", lw=0.6)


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


def _limits(allx: np.ndarray, specs: Sequence[Mapping[str, Any]], dim: int) -> np.ndarray:
    """Axis limits ``(dim, 2)`` holding the paths and the obstacles, with 8 % padding."""
    pts = [allx[:, :dim]]
    for s in specs:
        if "center" in s:
            r = float(s.get("radius", np.max(np.asarray(s.get("axes", 1.0), dtype=float))))
            c = np.asarray(s["center"], dtype=float)[:dim]
            pts.append(np.array([c - r, c + r]))
    P = np.vstack(pts)
    lo, hi = P.min(axis=0), P.max(axis=0)
    pad = 0.08 * (hi - lo).max()
    return np.column_stack([lo - pad, hi + pad])


def _collision_at(traj: Mapping[str, Any]) -> int | None:
    """Index of the first sample of a trajectory inside an obstacle, or ``None``."""
    c = np.asarray(traj.get("clearance", ()), dtype=float)
    hit = np.flatnonzero(c < -COLLISION_TOL)
    return int(hit[0]) if hit.size else None


def _projected_view(ax: Any, traces: Sequence[Mapping[str, Any]],
                    specs: Sequence[Mapping[str, Any]], axes: tuple[int, int], lims: np.ndarray,
                    labels: Sequence[str], title: str, legend: bool) -> None:
    """A top or side view (``axes``: the two state axes) of ``traces`` over the obstacles
    ``specs``, equal scales, × a collision; ``legend``: line styles per method and a legend."""
    _draw_obstacles_projected(ax, specs, axes)
    for i, tr in enumerate(traces):
        style = line_style(i) if legend else {}
        for m, traj in enumerate(tr["trajectories"]):
            x = np.asarray(traj["x"])
            ax.plot(x[:, axes[0]], x[:, axes[1]], color=COLORS.get(str(tr["method"]), "C0"),
                    lw=1.0, label=str(tr["method"]) if m == 0 and legend else None, **style)
            hit = _collision_at(traj)
            if hit is not None:
                ax.plot(x[hit, axes[0]], x[hit, axes[1]], "rx", ms=9, mew=2)
    ax.set_xlim(*lims[axes[0]])
    ax.set_ylim(*lims[axes[1]])
    ax.set_aspect("equal")
    ax.set_xlabel(labels[axes[0]], fontsize=8)
    ax.set_ylabel(labels[axes[1]], fontsize=8)
    ax.set_title(title, fontsize=10)
    if legend:
        ax.legend(fontsize=6, loc="best")


def _scene(specs: Any) -> str:
    """The obstacles of a trace as text (lists or arrays alike), to compare two scenes."""
    return json.dumps(specs, sort_keys=True, default=lambda o: np.asarray(o).tolist())


def ds_trajectory_figure(traces: Sequence[Mapping[str, Any]], path: Path) -> None:
    """One panel per method (every start of its seed, obstacles in grey, start dots, goal
    star, × a collision); 3-D scenes get equal axis scales and a top and a side view.

    When the methods' traces are of different scenes (the worst seed of each: random
    obstacles differ by seed) every panel draws its own obstacles and names its seed; in 3-D
    each method then gets its own row: the 3-D view, the top view and the side view.
    """
    plt = load_pyplot()
    dim = int(traces[0]["dim"])
    words, own_seed = seed_words(traces)
    specs = traces[0]["obstacles"]
    shared = len({_scene(tr["obstacles"]) for tr in traces}) == 1
    if dim == 3 and not shared:
        _ds_rows_3d(traces, path, words)
        return
    n = len(traces) + (2 if dim == 3 else 0)
    ncol = min(3, n) if dim != 3 else min(3, n)
    nrow = int(math.ceil(n / ncol))
    size = (4.2, 4.0) if dim != 3 else (4.6, 4.4)
    fig = plt.figure(figsize=(size[0] * ncol, size[1] * nrow))
    allx = np.vstack([tr["x"] for t in traces for tr in t["trajectories"]])
    every = [s for tr in traces for s in tr["obstacles"]]
    lims = _limits(allx, every, 3 if dim == 3 else 2)
    grid = _obstacle_grid(specs, lims) if dim == 2 and specs else None
    upper = list(traces[0].get("upper") or [])
    unit = "[state units]"
    labels = ("x1 " + unit, "x2 " + unit, "x3 " + unit)
    if dim == 2 and upper == [0] and traces[0]["trajectories"] and \
            np.asarray(traces[0]["trajectories"][0]["x"]).shape[1] == 2:
        labels = ("x1 (position) [state units]", "x2 = x1' (velocity) [state units/s]", "")
    collided = False
    for k, tr in enumerate(traces):
        ax = fig.add_subplot(nrow, ncol, k + 1, **({"projection": "3d"} if dim == 3 else {}))
        color = COLORS.get(str(tr["method"]), "C0")
        if dim == 2 and not shared and tr["obstacles"]:
            _draw_obstacles_2d(ax, _obstacle_grid(tr["obstacles"], lims))
        elif grid is not None:
            _draw_obstacles_2d(ax, grid)
        elif dim == 3:
            _draw_obstacles_3d(ax, specs)
        for traj in tr["trajectories"]:
            x = np.asarray(traj["x"])
            hit = _collision_at(traj)
            if dim == 3:
                ax.plot(x[:, 0], x[:, 1], x[:, 2], color=color, lw=1.2)
                ax.scatter(*x[0, :3], color="k", s=8)
                if hit is not None:
                    ax.scatter(*x[hit, :3], color="r", marker="x", s=60, linewidths=2)
            else:
                ax.plot(x[:, 0], x[:, 1], color=color, lw=1.2)
                ax.plot(x[0, 0], x[0, 1], "k.", ms=5)
                if hit is not None:
                    ax.plot(x[hit, 0], x[hit, 1], "rx", ms=9, mew=2)
            collided |= hit is not None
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
            ax.set_xlim(*lims[0])
            ax.set_ylim(*lims[1])
            ax.set_zlim(*lims[2])
            ax.set_box_aspect(tuple(lims[:, 1] - lims[:, 0]))  # equal scales: round spheres
            ax.set_zlabel(labels[2], fontsize=8)
            ax.locator_params(nbins=4)
            ax.tick_params(labelsize=7, pad=0)
        ax.set_title(panel_title(tr, own_seed) + (" (× collision)" if any(
            _collision_at(t) is not None for t in tr["trajectories"]) else ""), fontsize=10)
    if dim == 3:
        for j, (axes, title) in enumerate((((0, 1), "top view (x1-x2), every method"),
                                           ((0, 2), "side view (x1-x3), every method"))):
            ax = fig.add_subplot(nrow, ncol, len(traces) + 1 + j)
            _projected_view(ax, traces, specs, axes, lims, labels, title, legend=j == 0)
    top = wrapped_suptitle(fig, f"{traces[0]['scenario']}: trajectories of {words} "
                           "(obstacles grey, start dots, goal star"
                           + (", × collision" if collided else "") + ")")
    fig.tight_layout(rect=(0.0, 0.0, 1.0, top))
    fig.savefig(path, dpi=DPI)
    plt.close(fig)


def _ds_rows_3d(traces: Sequence[Mapping[str, Any]], path: Path, words: str) -> None:
    """3-D traces of different scenes: a row per method, its 3-D view (equal scales), top view
    and side view, each with that method's own obstacles and seed."""
    plt = load_pyplot()
    fig = plt.figure(figsize=(4.6 * 3, 4.4 * len(traces)))
    unit = "[state units]"
    labels = ("x1 " + unit, "x2 " + unit, "x3 " + unit)
    collided = False
    for k, tr in enumerate(traces):
        allx = np.vstack([np.asarray(t["x"]) for t in tr["trajectories"]])
        lims = _limits(allx, tr["obstacles"], 3)
        color = COLORS.get(str(tr["method"]), "C0")
        ax = fig.add_subplot(len(traces), 3, 3 * k + 1, projection="3d")
        _draw_obstacles_3d(ax, tr["obstacles"])
        for traj in tr["trajectories"]:
            x = np.asarray(traj["x"])
            ax.plot(x[:, 0], x[:, 1], x[:, 2], color=color, lw=1.2)
            ax.scatter(*x[0, :3], color="k", s=8)
            hit = _collision_at(traj)
            if hit is not None:
                ax.scatter(*x[hit, :3], color="r", marker="x", s=60, linewidths=2)
                collided = True
        ax.set_xlim(*lims[0])
        ax.set_ylim(*lims[1])
        ax.set_zlim(*lims[2])
        ax.set_box_aspect(tuple(lims[:, 1] - lims[:, 0]))  # equal scales: round spheres
        ax.locator_params(nbins=4)
        ax.tick_params(labelsize=7, pad=0)
        hit_any = any(_collision_at(t) is not None for t in tr["trajectories"])
        ax.set_title(panel_title(tr, True) + (" (× collision)" if hit_any else ""),
                     fontsize=10)
        for j, axes in enumerate(((0, 1), (0, 2))):
            a = fig.add_subplot(len(traces), 3, 3 * k + 2 + j)
            _projected_view(a, [tr], tr["obstacles"], axes, lims, labels,
                            ("top view (x1-x2)", "side view (x1-x3)")[j], legend=False)
    top = wrapped_suptitle(fig, f"{traces[0]['scenario']}: trajectories of {words} "
                           "(obstacles grey, start dots" + (", × collision" if collided else "")
                           + ")")
    fig.tight_layout(rect=(0.0, 0.0, 1.0, top))
    fig.savefig(path, dpi=DPI)
    plt.close(fig)


def _ds_history(tr: Mapping[str, Any], own_seed: bool = False) -> History:
    """Every start's clearance and input of one seed (one curve each, never an envelope)."""
    curves = [(np.asarray(x["t"]), np.asarray(x["clearance"]), np.asarray(x["t_u"]),
               np.asarray(x["u"])) for x in tr["trajectories"]]
    t, c, tu, u = curves[0]
    return History(str(tr["method"]), t, c, tu, u, tuple(curves[1:]),
                   panel_title(tr, own_seed))


def ds_figures(traces: Sequence[Mapping[str, Any]], p1: Path, p2: Path) -> None:
    """Write the trajectories (``p1``) and the clearance / input histories (``p2``) of a DS
    scenario."""
    ds_trajectory_figure(traces, p1)
    second = bool(traces[0].get("upper"))
    limits = traces[0].get("limits")
    words, own_seed = seed_words(traces)
    history_figure(
        [_ds_history(tr, own_seed) for tr in traces], p2,
        clearance_label="clearance [state units, or h]",
        input_label="input |u| = |ẍ| [state units/s²]" if second
        else "speed |ẋ| [state units/s]",
        input_title="input" if second else "commanded velocity", seed=f", {words}, every start",
        limit=None if limits is None else max(abs(float(limits[0])), abs(float(limits[1]))))
