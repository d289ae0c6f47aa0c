"""The clearance and input history figure shared by the DS and the UAV scenario kinds."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .style import COLORS, load_pyplot

__all__ = ["History", "history_figure"]


@dataclass(frozen=True)
class History:
    """One method's curves: clearance ``c`` at times ``t`` and input ``u`` at times ``tu``."""

    method: str
    t: np.ndarray
    c: np.ndarray
    tu: np.ndarray
    u: np.ndarray


def history_figure(curves: Sequence[History], path: Path, *, clearance_label: str,
                   input_label: str, input_title: str, seed: str = "",
                   limit: float | None = None) -> None:
    """Clearance (left) and input (right) against time, one line per method.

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
        An input limit drawn as a dashed line, or ``None``.
    """
    plt = load_pyplot()
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 3.8))
    for h in curves:
        color = COLORS.get(h.method, None)
        a1.plot(h.t, h.c, color=color, lw=1.2, label=h.method)
        a2.plot(h.tu, h.u, color=color, lw=1.2, label=h.method)
    a1.axhline(0.0, color="k", lw=0.8)
    if limit is not None:
        a2.axhline(limit, color="k", lw=0.8, ls="--", label="input limit")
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
    fig.savefig(path, dpi=90)
    plt.close(fig)
