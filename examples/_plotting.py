"""Small plotting helpers shared by the example scripts (matplotlib, 2-D obstacle outlines)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from edsm_qp import evaluate_obstacles

OUTPUT = Path(__file__).with_name("output")


def pyplot():
    """``matplotlib.pyplot`` with the Agg backend, or exit with one line naming the extra."""
    try:
        import matplotlib
    except ImportError:
        raise SystemExit('this example needs matplotlib: pip install -e ".[plot]"') from None
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def draw_obstacles_2d(ax, obstacles, lim, t=0.0, color="0.55"):
    """Fill every obstacle (the set h < 0) on the 2-D axes ``ax`` over the box ``lim``."""
    (x0, x1), (y0, y1) = lim
    gx, gy = np.meshgrid(np.linspace(x0, x1, 400), np.linspace(y0, y1, 400))
    pts = np.column_stack([gx.ravel(), gy.ravel()])
    H = evaluate_obstacles(obstacles, pts, t)[0]
    for i in range(H.shape[1]):
        hi = H[:, i].reshape(gx.shape)
        ax.contourf(gx, gy, hi, levels=[-np.inf, 0.0], colors=[color], alpha=0.8)
        ax.contour(gx, gy, hi, levels=[0.0], colors=["k"], linewidths=0.8)


def ellipsoid_surface(ax, center, axes, color="0.6"):
    """Draw an axis-aligned ellipsoid (semi-axes ``axes``) on 3-D axes."""
    a = np.broadcast_to(np.asarray(axes, dtype=float), (3,))
    u, v = np.meshgrid(np.linspace(0, 2 * np.pi, 30), np.linspace(0, np.pi, 15))
    ax.plot_surface(center[0] + a[0] * np.cos(u) * np.sin(v),
                    center[1] + a[1] * np.sin(u) * np.sin(v),
                    center[2] + a[2] * np.cos(v), color=color, alpha=0.35, linewidth=0)


def save(fig, name):
    """Write ``output/<name>`` and return its path."""
    OUTPUT.mkdir(parents=True, exist_ok=True)
    path = OUTPUT / name
    fig.savefig(path, dpi=130, bbox_inches="tight")
    return path
