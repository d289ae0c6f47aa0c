"""Every tolerance, sentinel and return code that more than one module uses, in one place.

The compiled extension (``edsm_qp/_native.c``) takes the same numbers from the header
``edsm_qp/_constants.h``, which is generated from this module (:func:`c_header`; ``setup.py``
regenerates it at build time and ``tests/test_constants.py`` checks the committed copy), so
Python and C cannot drift apart.  A module that needs one of these imports it from here; a
number used by one module only stays there, named and documented.

This module imports nothing from the package (``setup.py`` loads it by file path).
"""

from __future__ import annotations

__all__ = [
    "CODE_DEFER",
    "CODE_NONFINITE",
    "CODE_SHORTCUT",
    "CODE_SLACK",
    "CODE_SOLVE",
    "CODE_SOLVED",
    "C_CONSTANTS",
    "GRAD_EPS",
    "INACTIVE",
    "KKT_TOL",
    "REG",
    "ROUNDOFF",
    "SOLVER_INF",
    "TINY",
    "c_header",
]

#: A gradient with norm at or below this is treated as vanishing (its direction is round-off):
#: the obstacle's fallback normal is used and the time rate is not divided by it.  In the QP
#: filters such a row is inactive.
GRAD_EPS = 1e-12

#: A row bound at or below this is inactive (the row cannot bind).
INACTIVE = -1e20

#: The solvers' infinity (OSQP's and DAQP's): a bound at or beyond it is absent.
SOLVER_INF = 1e30

#: A floor for divisors that are norms of non-zero quantities (guards 0/0 only; it does not
#: change any finite answer).
TINY = 1e-300

#: Relative round-off floor of a filter call's scale [dimensionless]: a largest row shortfall
#: at the clipped reference below ``ROUNDOFF · (|z0|_∞ + |b_i*|)`` is round-off, and the clipped
#: reference is the answer (``solver == "shortcut"``).
ROUNDOFF = 1e-13

#: Complementarity / feasibility tolerance of the exact active-set solves (compiled and the
#: batch numpy ones) in the normalised units: an answer is returned only at a working set
#: whose multipliers and step meet the KKT conditions to this.
KKT_TOL = 1e-11

#: Relative diagonal regularisation of the active-set working-set systems (dependent rows).
REG = 1e-13

# Return codes of the compiled filter call (edsm_qp._native; edsm_qp.qp.exact re-exports them)
#: solved, every row met
CODE_SOLVED = 0
#: solved with a slack (some row violated beyond ``slack_tol``)
CODE_SLACK = 1
#: the clipped reference meets every row: no solve
CODE_SHORTCUT = 2
#: not settled (iteration limit, breakdown): Python solves the call (DAQP)
CODE_DEFER = 3
#: overflow / NaN in the data: Python's path raises the input error
CODE_NONFINITE = 4
#: ``prepare``: the normalised problem is ready for a solver (OSQP)
CODE_SOLVE = 5

#: The names the C header defines, in its order (``#define NAME value``).
C_CONSTANTS: tuple[str, ...] = (
    "CODE_SOLVED", "CODE_SLACK", "CODE_SHORTCUT", "CODE_DEFER", "CODE_NONFINITE", "CODE_SOLVE",
    "GRAD_EPS", "ROUNDOFF", "INACTIVE", "SOLVER_INF", "TINY", "KKT_TOL", "REG",
)


def c_header() -> str:
    """The text of ``edsm_qp/_constants.h``: one ``#define`` per name of :data:`C_CONSTANTS`
    (floats by ``repr``, which round-trips exactly)."""
    values = globals()
    lines = [
        "/* Generated from edsm_qp/constants.py by its c_header() (setup.py); do not edit. */",
        "#ifndef EDSM_QP_CONSTANTS_H",
        "#define EDSM_QP_CONSTANTS_H",
    ]
    for name in C_CONSTANTS:
        v = values[name]
        text = str(v) if isinstance(v, int) else repr(float(v))
        lines.append(f"#define {name} ({text})")
    lines.append("#endif")
    return "\n".join(lines) + "\n"
