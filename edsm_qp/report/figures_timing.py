"""The latency figure of a comparison: per scenario kind and method, the distribution of the
time per call, as the share of calls slower than each time (a complementary CDF on log axes, so
the median sits at 0.5 and the p99 at 0.01).

A method whose rows hold per-call time histograms (``t_hist``,
:func:`edsm_qp.compare.metrics.timing_histogram`) is drawn as one step curve over its pooled
calls (every scenario and seed of the kind), exact to one histogram bin; rows without one
(older results files, UAV runs) are drawn as each run's four points (median, p95, p99 and
max, the max at one call in the run's count), joined by a thin line, since nothing between
them is known.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..compare.metrics import HIST_BINS, HIST_EDGES_S, HIST_KEY
from .style import COLORS, DPI, line_style, load_pyplot
from .tables import kind_report, kinds_in, row_kind

__all__ = ["latency_figure", "pooled_counts"]

#: Each run's percentiles and the share of its calls slower than each.
_LEVELS = (("t_median_us", 0.5), ("t_p95_us", 0.05), ("t_p99_us", 0.01))


def pooled_counts(rows: Sequence[Mapping[str, Any]]) -> np.ndarray | None:
    """The per-bin call counts of ``rows`` pooled, ``(HIST_BINS,)``; ``None`` when a row has
    no histogram."""
    total = np.zeros(HIST_BINS, dtype=np.int64)
    for r in rows:
        h = r.get(HIST_KEY)
        if not h:
            return None
        counts = np.asarray(h["counts"], dtype=np.int64)
        total[int(h["start"]):int(h["start"]) + counts.size] += counts
    return total


def _run_points(r: Mapping[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    pts = [(float(r[key]), share) for key, share in _LEVELS if r.get(key)]
    if r.get("t_max_us"):
        pts.append((float(r["t_max_us"]), 1.0 / max(float(r.get("calls") or 100), 1.0)))
    x, y = (np.array(pts).T if pts else (np.zeros(0), np.zeros(0)))
    return x, y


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
        mine = [r for r in rows if row_kind(r) == k and str(r.get("status", "ok")) == "ok"
                and r.get("t_median_us")]
        floor = 1.0
        for i, meth in enumerate(dict.fromkeys(str(r["method"]) for r in mine)):
            rs = [r for r in mine if str(r["method"]) == meth]
            style = line_style(i)
            counts = pooled_counts(rs)
            if counts is not None and counts.sum() > 0:
                n = int(counts.sum())
                slower = 1.0 - np.cumsum(counts) / n  # share of calls above each upper edge
                keep = np.flatnonzero(counts)
                lo, hi = int(keep[0]), int(keep[-1])
                x = HIST_EDGES_S[lo:hi + 2] * 1e6
                y = np.concatenate([[1.0], slower[lo:hi + 1]])
                y = np.maximum(y, 0.5 / n)  # the last step (no call slower) at half a call
                ax.step(x, y, where="post", color=COLORS.get(meth), lw=1.2,
                        label=f"{meth} ({n:,} calls)", ls=style["ls"])
                floor = min(floor, 0.5 / n)
                continue
            for j, r in enumerate(rs):
                x, y = _run_points(r)
                if not x.size:
                    continue
                ax.plot(x, y, color=COLORS.get(meth), lw=0.8, alpha=0.8,
                        label=f"{meth} (per run)" if j == 0 else None,
                        **{**style, "markevery": 1})
                floor = min(floor, float(y.min()))
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_ylim(floor * 0.7, 1.3)
        for share, name in ((0.5, "median"), (0.01, "p99")):
            ax.axhline(share, color="0.5", lw=0.6, ls=":")
            ax.text(ax.get_xlim()[0], share, f" {name}", fontsize=6, va="bottom", color="0.4")
        ax.set_xlabel("time per call [µs]")
        ax.set_ylabel("share of calls slower [-]")
        ax.set_title(kind_report(k).heading, fontsize=9)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=6, loc="lower left")
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return True
