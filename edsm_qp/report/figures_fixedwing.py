"""Figures of the fixed-wing (JSBSim) scenarios: the flown paths in 3-D with top and side
views, and the clearance, load-factor, bank and altitude histories."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .figures_common import equal_3d, panel_title, seed_words
from .style import COLORS, DPI, load_pyplot

__all__ = ["fixedwing_figures"]


def _label(tr: Mapping[str, Any], own_seed: bool = False) -> str:
    st = str(tr["status"])
    return panel_title(tr, own_seed) + ("" if st == "intercepted" else f" ({st})")


def fixedwing_figures(traces: Sequence[Mapping[str, Any]], p1: Path, p2: Path) -> None:
    """Write the flown paths (``p1``: 3-D, top, side) and the histories (``p2``)."""
    plt = load_pyplot()
    first = traces[0]
    own_seed = seed_words(traces)[1]
    fig = plt.figure(figsize=(13, 4.6))
    ax = fig.add_subplot(1, 3, 1, projection="3d")
    top = fig.add_subplot(1, 3, 2)
    side = fig.add_subplot(1, 3, 3)
    th = np.linspace(0, 2 * np.pi, 40)
    for o in first["obstacles"]:
        c0, vel, R = (np.asarray(o["position"], dtype=float),
                      np.asarray(o["velocity"], dtype=float), float(o["radius"]))
        T = float(np.asarray(first["t"])[-1])
        for view, (i, j) in ((top, (0, 1)), (side, (0, 2))):
            view.plot([c0[i], c0[i] + vel[i] * T], [c0[j], c0[j] + vel[j] * T], color="0.6",
                      ls="--", lw=0.8)
            view.add_patch(plt.Circle((c0[i], c0[j]), R, color="0.6", alpha=0.45))
        ax.plot(c0[0] + R * np.cos(th), c0[1] + R * np.sin(th), np.full_like(th, c0[2]),
                color="0.5", lw=0.8)
    for tr in traces:
        P = np.asarray(tr["p"])
        color = COLORS.get(str(tr["method"]), None)
        for a, (i, j) in ((top, (0, 1)), (side, (0, 2))):
            a.plot(P[:, i], P[:, j], color=color, lw=1.3, label=_label(tr, own_seed))
        ax.plot(P[:, 0], P[:, 1], P[:, 2], color=color, lw=1.3)
    tgt = np.asarray(first["target"])
    for a, (i, j) in ((top, (0, 1)), (side, (0, 2))):
        a.plot(tgt[:, i], tgt[:, j], color="k", lw=0.9, ls=":", label="target")
    ax.plot(tgt[:, 0], tgt[:, 1], tgt[:, 2], color="k", lw=0.9, ls=":")
    pts = [np.asarray(tr["p"]) for tr in traces] + [np.asarray(first["target"])]
    P = np.vstack(pts)
    pad = 0.04 * float(np.max(P.max(axis=0) - P.min(axis=0)))
    # equal scales; a flight much flatter than long keeps 15 % of its length in height
    equal_3d(ax, P.min(axis=0) - pad, P.max(axis=0) + pad, floor=0.15)
    top.set_aspect("equal", adjustable="datalim")
    side.set_aspect("equal", adjustable="datalim")  # equal scales: the climb as flown
    top.set_xlabel("east [m]")
    top.set_ylabel("north [m]")
    top.set_title("top view (spheres at t = 0, dashed: their paths)", fontsize=9)
    side.set_xlabel("east [m]")
    side.set_ylabel("up [m]")
    side.set_title("side view", fontsize=9)
    ax.set_xlabel("east [m]")
    ax.set_ylabel("north [m]")
    ax.set_zlabel("up [m]", labelpad=-2)
    ax.locator_params(axis="z", nbins=3)
    ax.tick_params(axis="z", labelsize=7, pad=0)
    ax.set_title("flown paths (JSBSim), equal scales", fontsize=9)
    top.legend(fontsize=7, loc="best")
    fig.suptitle(f"{first['scenario']}: flown paths, {seed_words(traces)[0]}")
    fig.tight_layout(w_pad=4.0)  # room for the 3-D panel's z label
    fig.savefig(p1, dpi=DPI)
    plt.close(fig)

    fig, axes = plt.subplots(1, 4, figsize=(14, 3.6))
    for tr in traces:
        color = COLORS.get(str(tr["method"]), None)
        t = np.asarray(tr["t"])
        axes[0].plot(t, tr["clearance"], color=color, lw=1.1, label=str(tr["method"]))
        axes[1].plot(t, tr["load_factor"], color=color, lw=1.1)
        axes[2].plot(t, tr["bank_deg"], color=color, lw=1.1)
        axes[3].plot(t, np.asarray(tr["p"])[:, 2], color=color, lw=1.1)
    axes[0].axhline(0.0, color="k", lw=0.8)
    axes[1].axhline(float(first["n_limit"]), color="r", lw=0.8, ls="--")
    lo, hi = axes[0].get_ylim()
    axes[0].set_ylim(lo, min(hi, 150.0))
    for a, lab, title in zip(axes, ("clearance [m]", "load factor [g]", "bank [deg]", "up [m]"),
                             ("clearance to the nearest safety sphere", "load factor "
                              "(dashed: airframe limit)", "bank angle", "altitude")):
        a.set_xlabel("t [s]")
        a.set_ylabel(lab)
        a.set_title(title, fontsize=9)
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(p2, dpi=DPI)
    plt.close(fig)
