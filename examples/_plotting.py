"""Small plotting helpers shared by the example scripts (matplotlib, 2-D obstacle outlines).

Not an example itself: the gallery (sphinx-gallery) skips files whose name starts with ``_``.
The scripts import it by name (``python examples/x.py`` puts ``examples/`` on ``sys.path``, so
does the gallery, and the tests prepend it); everything they write goes through :func:`save`
into ``OUTPUT``, which the tests point at a temporary folder.
"""

from __future__ import annotations

import os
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


def save(fig, name, dpi=130, tight=True, title=None, layout=False):
    """Give ``fig`` its ``title`` (``suptitle``) and lay it out (``tight_layout``, when
    ``layout``), write ``OUTPUT/<name>`` at ``dpi`` (cropped to the drawing when ``tight``),
    close the figure, print ``wrote <path>`` and return the path."""
    if title is not None:
        fig.suptitle(title)
    if layout:
        fig.tight_layout()
    OUTPUT.mkdir(parents=True, exist_ok=True)
    path = OUTPUT / name
    fig.savefig(path, dpi=dpi, **({"bbox_inches": "tight"} if tight else {}))
    import matplotlib.pyplot as plt

    plt.close(fig)
    try:  # relative to the working directory: no machine's folders in the gallery's pages
        shown = os.path.relpath(path)
    except ValueError:  # another drive (Windows)
        shown = str(path)
    print(f"wrote {shown}")
    return path


def sweep_axes(plt):
    """The four-panel layout of the parameter sweeps (Fig. 9, Fig. 10): a wide top panel (a)
    and three below (b)-(d); returns ``(fig, [a, b, c, d])``."""
    fig = plt.figure(figsize=(15, 10.5))
    gs = fig.add_gridspec(2, 3, height_ratios=[1.15, 1])
    axes = [fig.add_subplot(gs[0, :]), fig.add_subplot(gs[1, 0]), fig.add_subplot(gs[1, 1]),
            fig.add_subplot(gs[1, 2])]
    return fig, axes


def twin_legend(ax, twin, loc):
    """One legend on ``ax`` for the lines of ``ax`` and of its ``twinx()`` axes ``twin``."""
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = twin.get_legend_handles_labels()
    ax.legend(h1 + h2, l1 + l2, fontsize=8, loc=loc)


#: The subtitle the UAV sweeps share (the scale factor of the guidance law is our choice).
XI_NOTE = "xi = 1 - (1 + Gamma)^-tau (our choice; our scenario values)"
