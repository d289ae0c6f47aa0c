"""The clearance and input history figure shared by the DS and the UAV scenario kinds."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..compare.metrics import COLLISION_TOL
from .style import COLORS, DPI, line_style, load_pyplot

__all__ = ["History", "history_figure", "mark_collisions"]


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
            label = h.method if j == 0 else None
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
