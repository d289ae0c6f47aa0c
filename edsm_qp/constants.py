"""Every tolerance, sentinel and return code that more than one module uses, in one place.

The compiled extension (``edsm_qp/_native.c``) takes the same numbers from the header that is
generated from this module (see ``setup.py``), so Python and C cannot drift apart.  A module
that needs one of these imports it from here; a number used by one module only stays there,
named and documented.
"""

from __future__ import annotations

__all__ = [
    "GRAD_EPS",
    "INACTIVE",
    "SOLVER_INF",
    "TINY",
]

#: A gradient with norm at or below this is treated as vanishing (its direction is round-off):
#: the obstacle's fallback normal is used and the time rate is not divided by it.
GRAD_EPS = 1e-12

#: A row bound at or below this is inactive (the row cannot bind).
INACTIVE = -1e20

#: The solvers' infinity (OSQP's and DAQP's): a bound at or beyond it is absent.
SOLVER_INF = 1e30

#: A floor for divisors that are norms of non-zero quantities (guards 0/0 only; it does not
#: change any finite answer).
TINY = 1e-300
