"""The clearance and input history figure shared by the DS and the UAV scenario kinds."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..compare.metrics import COLLISION_TOL
from .style import COLORS, DPI, line_style, load_pyplot

__all__ = ["History", "history_figure", "mark_collisions", "equal_3d",
           "panel_title", "seed_words", "wrapped_suptitle"]


@dataclass(frozen=True)
class History:
    """One method's curves: clearance ``c`` at times ``t`` and input ``u`` at times ``tu``.

    ``starts``: further ``(t, c, tu, u)`` curves of the same method (one per start of a
    bundle), drawn with the same colour and style — never an envelope.
    """

    method: str
    t: np.ndarray
    c: np.ndarray
    tu: np.ndarray
    u: np.ndarray
    starts: tuple[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray], ...] = field(
        default=())
    #: Legend entry (``""``: the method), e.g. ``"edsm (seed 3)"``.
    label: str = ""


def mark_collisions(ax: object, t: np.ndarray, c: np.ndarray, color: str | None) -> bool:
    """Mark with × the first sample where clearance ``c`` falls below ``-COLLISION_TOL``;
    return whether there was one."""
    c = np.asarray(c, dtype=float)
    hit = np.flatnonzero(c < -COLLISION_TOL)
    if hit.size:
        k = int(hit[0])
        ax.plot(t[k], c[k], "x", color=color or "k", ms=9, mew=2, zorder=5)  # type: ignore[attr-defined]
    return bool(hit.size)


def history_figure(curves: Sequence[History], path: Path, *, clearance_label: str,
                   input_label: str, input_title: str, seed: str = "",
                   limit: float | None = None, limit_label: str = "input limit") -> None:
    """Clearance (left) and input (right) against time, one line per method and start.

    Parameters
    ----------
    curves
        One :class:`History` per method.
    path
        PNG file to write.
    clearance_label, input_label
        Axis labels with units.
    input_title
        Title of the right panel (``seed`` is appended to both titles).
    limit
        A limit of the input drawn as a dashed line (``limit_label`` in the legend), or
        ``None``.
    """
    plt = load_pyplot()
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4.0))
    collided = False
    for i, h in enumerate(curves):
        color = COLORS.get(h.method, None)
        style = line_style(i)
        for j, (t, c, tu, u) in enumerate(((h.t, h.c, h.tu, h.u), *h.starts)):
            label = (h.label or h.method) if j == 0 else None
            a1.plot(t, c, color=color, lw=1.1, label=label, **style)
            a2.plot(tu, u, color=color, lw=1.1, label=label, **style)
            collided |= mark_collisions(a1, np.asarray(t), np.asarray(c), color)
    a1.axhline(0.0, color="k", lw=0.8)
    if collided:
        a1.plot([], [], "kx", ms=8, mew=2, label="collision")
    if limit is not None:
        a2.axhline(limit, color="k", lw=1.0, ls="--", label=limit_label)
    a1.set_xlabel("t [s]")
    a2.set_xlabel("t [s]")
    a1.set_ylabel(clearance_label)
    a2.set_ylabel(input_label)
    a1.set_title(f"clearance to the nearest obstacle{seed}", fontsize=10)
    a2.set_title(input_title + seed, fontsize=10)
    lo, hi = a1.get_ylim()
    if hi > 20 * max(abs(lo), 1e-3) and hi > 5:
        a1.set_ylim(lo, min(hi, max(5 * abs(lo), 5.0)))
    a1.legend(fontsize=7)
    if limit is not None:
        a2.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)


def seed_words(traces: Sequence[Mapping[str, Any]]) -> tuple[str, bool]:
    """What the titles say of the seeds of ``traces`` (``"seed 0"``, or ``"each method's worst
    seed"``) and whether each panel / legend entry has to name its own seed."""
    seeds = {int(tr.get("seed") or 0) for tr in traces}
    worst = any(tr.get("role") == "worst" for tr in traces)
    if worst:
        return "each method's worst seed", True
    return (f"seed {seeds.pop()}", False) if len(seeds) == 1 else ("seeds as titled", True)


def panel_title(tr: Mapping[str, Any], own_seed: bool) -> str:
    """A panel's title or legend entry: the method, and its seed when ``own_seed``."""
    return str(tr["method"]) + (f" (seed {int(tr.get('seed') or 0)})" if own_seed else "")


def equal_3d(ax: Any, lo: Any, hi: Any, floor: float = 0.05) -> tuple[np.ndarray, np.ndarray]:
    """Give a 3-D axes equal scales on every axis: limits ``lo .. hi`` and a box of the same
    proportions (an axis spanning less than ``floor`` of the largest is widened to it about
    its centre, so a flat flight stays readable).  Returns the limits set."""
    lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    span = hi - lo
    half = np.maximum(span, floor * max(float(span.max()), 1e-9)) / 2
    mid = (lo + hi) / 2
    lo, hi = mid - half, mid + half
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(lo[2], hi[2])
    ax.set_box_aspect(tuple(hi - lo))
    return lo, hi


def wrapped_suptitle(fig: Any, text: str) -> float:
    """Set ``text`` as the figure's title, wrapped to the figure's width; return the top of
    the room left for the panels (a ``tight_layout`` rect's top, in figure fractions)."""
    import textwrap

    lines = textwrap.wrap(text, max(int(fig.get_figwidth() * 9), 30))
    fig.suptitle("\n".join(lines))
    return 1.0 - (0.1 + 0.3 * len(lines)) / fig.get_figheight()
