r"""The exact path ``SafetyFilter(solver="exact")``: the whole call in compiled code.

:class:`~edsm_qp.qp.SafetyFilter` stays the reference implementation of the call (rows,
normalisation, projection QP, :func:`~edsm_qp.qp.projection.finish`); ``edsm_qp/_native.c``
does the same steps in C, solving the normalised QP by a primal-dual active-set method on the
pieces of the slack-eliminated cost (see the comment at the top of that file).  It answers a
call only when its working set meets the KKT conditions of the strictly convex QP to ``1e-11``
in the normalised units — then its answer is the optimum up to round-off — and hands every
other call (iteration limit, a breakdown, non-finite data) back to the Python path, which
solves it with DAQP (``FilterResult.solver == "daqp"``) or raises the input error.
``tests/test_native.py`` holds both equal on the seeded fuzz of ``tests/test_qp_fuzz.py``.

The extension is built by ``pip install`` where a C compiler is found (``setup.py``,
``optional=True``); without it ``solver="exact"`` is the DAQP path, with the same answers.
The obstacles are evaluated in C as well when they are all axis-aligned ellipsoids or spheres
(static or moving), or all :class:`~edsm_qp.obstacles.HalfSpace`, and the rows are ``"cbf"``
or ``"edsm"`` with :func:`~edsm_qp.scaling.power` scale factors; otherwise Python evaluates
them and C does the rest.
"""

from __future__ import annotations

import importlib
from typing import Any

import numpy as np

from edsm_qp.constants import (
    CODE_DEFER,
    CODE_NONFINITE,
    CODE_SHORTCUT,
    CODE_SLACK,
    CODE_SOLVE,
    CODE_SOLVED,
)

__all__ = ["DEFER", "NONFINITE", "SHORTCUT", "SLACK", "SOLVE", "SOLVED", "max_iterations",
           "native_available", "workspace"]

# the optional extension, looked up by name (it may be absent; importing it as a name of the
# package would also make ``edsm_qp/__init__`` a dependency of this module)
try:
    _native: Any = importlib.import_module("edsm_qp._native")
except ImportError:  # pragma: no cover - built wherever a C compiler is found
    _native = None

#: The compiled call's return codes (:mod:`edsm_qp.constants`, shared with C through the
#: generated header ``edsm_qp/_constants.h``).
SOLVED, SLACK, SHORTCUT = CODE_SOLVED, CODE_SLACK, CODE_SHORTCUT
DEFER, NONFINITE, SOLVE = CODE_DEFER, CODE_NONFINITE, CODE_SOLVE


def max_iterations(n: int, N: int) -> int:
    """The iteration limit of the compiled QP for ``n`` components and ``N`` rows, after which
    the call goes to DAQP **[our choice]**: generous (an iteration is a few hundred flops); on
    the seeded fuzz the compiled solve needs at most 37 with < 8 rows and 290 with 50–100."""
    return 30 + 4 * (n + N)


def native_available() -> bool:
    """True if the compiled exact path (``edsm_qp._native``) was built."""
    return _native is not None


def workspace(
    n: int, N: int, weights: np.ndarray, slack_weight: float, slack_linear: float,
    slack_tol: float, active_tol: float, shortcut_tol: float,
) -> Any:
    """A compiled workspace for one filter, or None without the extension."""
    if _native is None:
        return None
    w = np.ascontiguousarray(weights, dtype=np.float64)
    return _native.Workspace(n, N, w, float(slack_weight), float(slack_linear),
                             float(slack_tol), float(active_tol), float(shortcut_tol),
                             max_iterations(n, N))
