"""Look of the reports: method colours, matplotlib loading, number formatting.

matplotlib is imported only inside :func:`load_pyplot` (never by ``import edsm_qp``), with the
non-interactive Agg backend; :data:`PLOT_HINT` says what to install when it is missing.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["COLORS", "DPI", "PLOT_HINT", "fmt", "line_style", "load_pyplot", "percent",
           "plotting_available", "slug"]

#: Resolution of every figure [dots per inch].
DPI = 150
#: Line styles and markers cycled over the methods of a figure, so that lines drawn on top of
#: each other stay distinguishable (and colour-blind readers can tell them apart).
_STYLES = (("-", ""), ("--", "o"), ("-.", "s"), (":", "^"), ((0, (5, 1)), "v"),
           ((0, (3, 1, 1, 1, 1, 1)), "D"), ((0, (1, 1)), "x"))


def line_style(i: int) -> dict[str, object]:
    """Matplotlib keywords (line style, a marker every few points) of the ``i``-th method."""
    ls, marker = _STYLES[i % len(_STYLES)]
    return {"ls": ls, "marker": marker or None, "markevery": 0.12 + 0.013 * i, "ms": 4,
            "fillstyle": "none"}

PLOT_HINT = 'figures need matplotlib: pip install "edsm_qp[plot]"'

#: Line colour of each method in every figure.
COLORS: dict[str, str] = {
    "nominal": "#7f7f7f",
    "dsm": "#d62728",
    "edsm": "#1f77b4",
    "edsm-nearest": "#17becf",
    "dsm+qp": "#ff7f0e",
    "edsm+qp": "#2ca02c",
    "cbf-qp": "#9467bd",
    "pn": "#7f7f7f",
    "pn+edsm": "#1f77b4",
    "pn+edsm+qp": "#2ca02c",
    "pn+cbf-qp": "#9467bd",
}


def plotting_available() -> bool:
    """True when matplotlib can be imported."""
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        return False
    return True


def load_pyplot() -> Any:
    """``matplotlib.pyplot`` with the Agg backend.

    Raises
    ------
    ImportError
        With :data:`PLOT_HINT` when matplotlib is not installed.
    """
    try:
        import matplotlib
    except ImportError:
        raise ImportError(PLOT_HINT) from None
    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def fmt(v: Any) -> str:
    """A table cell: ``–`` for ``None``, yes / no, integers as such, exact zeros as ``0``, else
    3 significant figures (``134``, ``0.0123``, ``3880``; ``1.2e-05`` / ``1.2e+06`` outside
    ``[1e-3, 1e5)``)."""
    if v is None:
        return "–"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    x = float(v)
    if x == 0:
        return "0"
    if x.is_integer() and abs(x) < 1e5:
        return str(int(x))
    if abs(x) >= 1e5 or abs(x) < 1e-3:
        return f"{x:.1e}"
    r = float(f"{x:.3g}")
    return str(int(r)) if abs(r) >= 100 else f"{r:.3g}"


def percent(x: float | None, unit: bool = True) -> str:
    """A rate in [0, 1] as a percentage: whole percent, one decimal just below 100 %, two
    significant figures under 1 % (``0.56 %``); exact 0 and 1 as ``0 %`` and ``100 %``.
    ``unit=False`` leaves out the `` %``."""
    if x is None:
        return "–"
    p = 100 * float(x)
    if p == 0 or p == 100:
        text = f"{p:.0f}"
    elif p < 1:
        text = f"{p:.2g}"
    elif p < 99.5:
        text = f"{p:.0f}"
    else:
        text = f"{min(p, 99.9):.1f}"
    return text + (" %" if unit else "")


def slug(name: str) -> str:
    """``name`` with every character other than letters, digits, ``-`` and ``_`` as ``_``."""
    return "".join(ch if ch.isalnum() or ch in "-_" else "_" for ch in name)
