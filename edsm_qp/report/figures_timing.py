"""The latency figure of a comparison: per scenario kind and method, the per-call time
distribution of every run, from the percentiles each row keeps (median, p95, p99, max).

Each run is one thin line through its four points (time, share of its calls at or below it;
the four levels evenly spaced on the vertical axis), so the figure is each run's empirical
CDF at those levels; the rows hold no per-call times, so nothing between them is known.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .style import COLORS, DPI, line_style, load_pyplot
from .tables import kind_report, kinds_in, row_kind

__all__ = ["latency_figure"]

_LEVELS = (("t_median_us", 0.5), ("t_p95_us", 0.95), ("t_p99_us", 0.99), ("t_max_us", 1.0))


def latency_figure(rows: Sequence[Mapping[str, Any]], path: Path) -> bool:
    """Write the latency figure of ``rows`` to ``path``; ``False`` (nothing written) when no
    row has its time percentiles."""
    kinds = [k for k in kinds_in(rows) if any(row_kind(r) == k and r.get("t_median_us")
                                              for r in rows)]
    if not kinds:
        return False
    plt = load_pyplot()
    fig, axes = plt.subplots(1, len(kinds), figsize=(5.0 * len(kinds), 3.8), squeeze=False)
    for ax, k in zip(axes[0], kinds, strict=True):
        mine = [r for r in rows if row_kind(r) == k and str(r.get("status", "ok")) == "ok"]
        for i, meth in enumerate(dict.fromkeys(str(r["method"]) for r in mine)):
            style = {**line_style(i), "markevery": 1}
            for j, r in enumerate(r for r in mine if str(r["method"]) == meth):
                pts = [(float(r[key]), lv) for lv, (key, _) in enumerate(_LEVELS) if r.get(key)]
                if not pts:
                    continue
                x, y = np.array(pts).T
                ax.plot(x, y, color=COLORS.get(meth), lw=0.8, alpha=0.8,
                        label=meth if j == 0 else None, **style)
        ax.set_xscale("log")
        ax.set_yticks(range(len(_LEVELS)))
        ax.set_yticklabels(["median (50 %)", "p95", "p99", "max (100 %)"])
        ax.set_ylim(-0.2, len(_LEVELS) - 0.8)
        ax.set_xlabel("time per call [µs]")
        ax.set_ylabel("share of a run's calls at or below (levels evenly spaced)", fontsize=8)
        ax.set_title(kind_report(k).heading, fontsize=9)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=6, loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return True
