"""Figures of the multirotor (rotorpy) scenarios: the flown paths in 3-D (equal scales), from
above and from the side with the true obstacles — × a collision, ★ the goal reached, ○ a
flight stopped short (timeout) — and the true clearance and tilt histories."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .figures_common import panel_title, seed_words
from .style import COLORS, DPI, line_style, load_pyplot

__all__ = ["multirotor_figures"]


def _draw_true_obstacles(ax: Any, specs: Sequence[Mapping[str, Any]], t_end: float) -> None:
    u, v = np.mgrid[0 : 2 * np.pi : 20j, 0 : np.pi : 10j]
    ball = np.stack([np.cos(u) * np.sin(v), np.sin(u) * np.sin(v), np.cos(v)], axis=-1)
    th = np.linspace(0, 2 * np.pi, 20)
    for s in specs:
        c = np.asarray(s["center"], dtype=float)
        R = float(s["radius"])
        if s["type"] == "column":
            zz = np.linspace(0.0, float(s.get("height", 3.0)), 2)
            TH, ZZ = np.meshgrid(th, zz)
            ax.plot_surface(c[0] + R * np.cos(TH), c[1] + R * np.sin(TH), ZZ, color="0.6",
                            alpha=0.35, linewidth=0)
            continue
        vel = np.asarray(s.get("velocity", np.zeros(3)), dtype=float)
        if np.any(vel):
            path = np.array([c, c + vel * t_end])
            ax.plot(path[:, 0], path[:, 1], path[:, 2], color="0.5", ls="--", lw=0.8)
        pts = ball * R + c
        ax.plot_surface(pts[..., 0], pts[..., 1], pts[..., 2], color="0.55", alpha=0.35,
                        linewidth=0)


def multirotor_figures(traces: Sequence[Mapping[str, Any]], p1: Path, p2: Path) -> None:
    """Write the 3-D flown paths (``p1``) and the clearance / tilt histories (``p2``)."""
    plt = load_pyplot()
    first = traces[0]
    t_end = max(float(np.asarray(tr["t"])[-1]) for tr in traces)
    fig = plt.figure(figsize=(15, 5.6))
    ax = fig.add_subplot(1, 3, 1, projection="3d")
    top = fig.add_subplot(1, 3, 2)
    side = fig.add_subplot(1, 3, 3)
    _draw_true_obstacles(ax, first["obstacles"], t_end)
    for s in first["obstacles"]:
        c = np.asarray(s["center"], dtype=float)
        vel = np.asarray(s.get("velocity", np.zeros(3)), dtype=float)
        top.add_patch(plt.Circle(c[:2], float(s["radius"]), color="0.6", alpha=0.5))
        if np.any(vel):
            top.plot([c[0], c[0] + vel[0] * t_end], [c[1], c[1] + vel[1] * t_end], color="0.6",
                     ls="--", lw=0.8)
    for s in first["obstacles"]:
        c = np.asarray(s["center"], dtype=float)
        if s["type"] == "column":
            side.add_patch(plt.Rectangle((c[0] - float(s["radius"]), 0.0),
                                         2 * float(s["radius"]), float(s.get("height", 3.0)),
                                         color="0.6", alpha=0.4))
        else:
            side.add_patch(plt.Circle((c[0], c[2]), float(s["radius"]), color="0.6", alpha=0.5))
    words, own_seed = seed_words(traces)
    for i, tr in enumerate(traces):
        P = np.asarray(tr["p"])
        color = COLORS.get(str(tr["method"]), None)
        status = str(tr["status"])
        label = panel_title(tr, own_seed) + ("" if status == "reached" else f" ({status})")
        style = line_style(i)
        ax.plot(P[:, 0], P[:, 1], P[:, 2], color=color, lw=1.4, label=label)
        top.plot(P[:, 0], P[:, 1], color=color, lw=1.4, label=label, **style)
        side.plot(P[:, 0], P[:, 2], color=color, lw=1.4, **style)
        end = ("x", "r", 10) if status.endswith("collision") else \
            ("*", color, 12) if status == "reached" else ("o", color, 8)
        ax.scatter(*P[-1], color=end[1], marker=end[0], s=end[2] * 5)
        for a, (j, k) in ((top, (0, 1)), (side, (0, 2))):
            a.plot(P[-1, j], P[-1, k], end[0], color=end[1], ms=end[2],
                   mec=end[1] if end[0] == "x" else "k", mew=2 if end[0] == "x" else 0.6)
    ax.scatter(*first["start"], color="k", s=15)
    ax.scatter(*first["goal"], color="k", marker="*", s=80)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    # the view: flown paths and static obstacles (moving spheres' paths may leave it)
    pts = [np.asarray(tr["p"]) for tr in traces]
    for s in first["obstacles"]:
        if s["type"] == "sphere" and not np.any(s.get("velocity", [0.0])):
            c, R = np.asarray(s["center"], dtype=float), float(s["radius"])
            pts.append(np.array([c - R, c + R]))
    P = np.vstack(pts)
    lo, hi = P.min(axis=0) - 0.4, P.max(axis=0) + 0.4
    lo[2], hi[2] = max(lo[2], 0.0), max(hi[2], lo[2] + 0.35 * (hi[0] - lo[0]))
    for a3, (l, h) in zip((ax.set_xlim3d, ax.set_ylim3d, ax.set_zlim3d), zip(lo, hi)):
        a3(l, h)
    ax.set_box_aspect(tuple(hi - lo))  # equal scale: spheres look round
    top.set_xlim(lo[0], hi[0])
    top.set_ylim(lo[1], hi[1])
    top.plot(first["start"][0], first["start"][1], "k.", ms=6)
    top.plot(first["goal"][0], first["goal"][1], "k*", ms=11)
    top.set_aspect("equal")
    top.set_xlabel("x [m]")
    top.set_ylabel("y [m]")
    top.set_title("top view (moving spheres at t = 0, dashed: their paths)", fontsize=9)
    side.set_xlim(lo[0], hi[0])
    side.set_ylim(lo[2], hi[2])
    side.set_aspect("equal")
    side.set_xlabel("x [m]")
    side.set_ylabel("z [m]")
    side.set_title("side view (x-z)", fontsize=9)
    top.plot([], [], "rx", ms=8, mew=2, ls="", label="collision")
    top.plot([], [], "k*", ms=9, ls="", label="goal reached")
    top.plot([], [], "ko", ms=6, ls="", label="stopped short")
    handles, labels = top.get_legend_handles_labels()
    fig.legend(handles, labels, fontsize=7, loc="lower center", ncol=min(len(labels), 5))
    ax.set_title("flown paths (rotorpy), equal scales", fontsize=9)
    fig.suptitle(f"{first['scenario']}: flown paths of {words}, vehicle radius "
                 f"{first['radius']} m")
    fig.tight_layout(rect=(0.0, 0.1, 1.0, 1.0))
    fig.savefig(p1, dpi=DPI)
    plt.close(fig)

    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 3.8))
    for i, tr in enumerate(traces):
        color = COLORS.get(str(tr["method"]), None)
        label = panel_title(tr, seed_words(traces)[1])
        a1.plot(tr["t"], tr["clearance"], color=color, lw=1.2, label=label, **line_style(i))
        a2.plot(tr["t"], tr["tilt_deg"], color=color, lw=1.2, label=label, **line_style(i))
    a1.axhline(0.0, color="k", lw=0.8)
    a1.set_xlabel("t [s]")
    a2.set_xlabel("t [s]")
    a1.set_ylabel("clearance [m]")
    a2.set_ylabel("tilt [deg]")
    a1.set_title("true clearance: vehicle ball to the nearest obstacle", fontsize=9)
    a2.set_title("tilt of the vehicle", fontsize=9)
    lo, hi = a1.get_ylim()
    a1.set_ylim(lo, min(hi, 1.5))
    a1.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(p2, dpi=DPI)
    plt.close(fig)
