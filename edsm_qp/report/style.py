"""Look of the reports: method colours, matplotlib loading, number formatting.

matplotlib is imported only inside :func:`load_pyplot` (never by ``import edsm_qp``), with the
non-interactive Agg backend; :data:`PLOT_HINT` says what to install when it is missing.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["COLORS", "PLOT_HINT", "fmt", "load_pyplot", "percent", "plotting_available", "slug"]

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
    """A table cell: ``–`` for ``None``, yes / no, integers as such, else 3 significant digits."""
    if v is None:
        return "–"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    x = float(v)
    if x == 0:
        return "0"
    if x.is_integer() and abs(x) < 1e9:
        return str(int(x))
    if abs(x) >= 1e4 or abs(x) < 1e-3:
        return f"{x:.1e}"
    return f"{x:.3g}" if abs(x) < 100 else f"{x:.1f}"


def percent(x: float | None) -> str:
    """A rate in [0, 1] as a percentage (one decimal just below 100 %)."""
    if x is None:
        return "–"
    return f"{100 * x:.0f} %" if x < 0.995 or x == 1.0 else f"{100 * x:.1f} %"


def slug(name: str) -> str:
    """``name`` with every character other than letters, digits, ``-`` and ``_`` as ``_``."""
    return "".join(ch if ch.isalnum() or ch in "-_" else "_" for ch in name)
