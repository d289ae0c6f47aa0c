r"""The rescue policy of the OSQP default: which solver answers after which failure.

With ``SafetyFilter(solver="osqp", rescue=True)`` (the default) a call goes

1. to OSQP (two stages, :mod:`edsm_qp.qp.core`), with the iteration limits below and
   ``stall_exit`` (a hard stage that stalls hands over at once);
2. where OSQP does not return ``solved``: to the compiled exact solve of the same normalised
   QP (:mod:`edsm_qp.qp.exact`, ``FilterResult.solver == "exact"``), where the extension is
   built and no ``time_limit`` is set;
3. where that is absent or does not settle: to DAQP (:class:`~edsm_qp.qp.daqp_core.DAQPCore`,
   ``solver == "daqp"``), within what is left of the ``time_limit``;
4. out of time: the better of the last iterate and the clipped reference
   (:func:`best_effort`), never the plain fallback; the clipped-reference fallback is left
   only for a DAQP failure (the fuzz of ``tests/test_qp_fuzz.py`` never produced one).

:data:`RESCUES` maps the policy name of :data:`edsm_qp.qp.backends.SOLVERS` to the function
that sets OSQP up for it and builds its DAQP stage.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np

from edsm_qp.constants import INACTIVE
from edsm_qp.qp.projection import ProjectionSpec, RawSolution, slack_linear_weight

__all__ = [
    "RESCUES",
    "RESCUE_MAX_ITER",
    "RESCUE_ORDER",
    "SMALL_QP_ROWS",
    "SMALL_RESCUE_MAX_ITER",
    "best_effort",
    "daqp_rescue",
    "osqp_rescue",
]

#: The order in which solvers answer a call of the OSQP default (module docstring).
RESCUE_ORDER = ("osqp", "exact", "daqp")

#: OSQP's iteration limit (over both stages) when the exact rescue is on **[our choice]**, for
#: QPs with at least :data:`SMALL_QP_ROWS` rows.  First measured on the one-stage default with
#: rows in Python (1,500 fuzz cases with < 8 obstacles, seed 13, loaded machine): the limits
#: 1000 / 400 / 250 / 150 gave iteration p99.9 1017 / 428 / 281 / 185 and latency p99.9
#: 4.3 ms / 645 µs / 613 µs / 653 µs (median 132–145 µs) with 1 / 4 / 12 / 27 % of the solved
#: calls answered by DAQP; the exact solve is exact, so the tail is cut where OSQP is slow, not
#: where it is inaccurate.  With 20 circles (``benchmarks/bench_cbfpy.py``) 150 sends 4.6 % of
#: the calls to the rescue against 1.3 % at 250.
RESCUE_MAX_ITER = 250
#: OSQP's iteration limit with the rescue for QPs with fewer than :data:`SMALL_QP_ROWS` rows
#: **[our choice]**: there the compiled exact solve costs about as much as 20–30 ADMM iterations
#: (8–12 µs against 0.3–0.5 µs per iteration on the 5-circle CBF-QP), and 100 more iterations
#: on a call that has not converged by 150 are the fuzz's tail.  On the fuzz with < 8
#: obstacles, half-spaces in C, per-call minimum over three passes: p99.9 202 → 146 µs (median
#: 41 → 40 µs), OSQP answering 78 % of the calls that reach the QP against 92 %; on the
#: 5-circle CBF-QP 2,995 of 3,000 calls against 2,998.
SMALL_RESCUE_MAX_ITER = 150
#: QPs with fewer rows than this get :data:`SMALL_RESCUE_MAX_ITER`
SMALL_QP_ROWS = 8


def osqp_rescue(spec: ProjectionSpec, settings: dict[str, Any]) -> Any:
    """Set OSQP up for the rescue (in ``settings``, unless given: no cold restart — an exact
    solve answers faster than it, exactly —, the iteration limit of :data:`RESCUE_MAX_ITER` /
    :data:`SMALL_RESCUE_MAX_ITER`, ``stall_exit`` where there is a DAQP stage) and return the
    DAQP stage (:class:`~edsm_qp.qp.daqp_core.DAQPCore`), or None where DAQP is not
    installed."""
    from edsm_qp.qp.daqp_core import DAQPCore, daqp_available

    settings.setdefault("restart", False)
    settings.setdefault("max_iter", SMALL_RESCUE_MAX_ITER
                        if spec.n_rows < SMALL_QP_ROWS else RESCUE_MAX_ITER)
    stage = DAQPCore(spec) if daqp_available() else None
    settings.setdefault("stall_exit", stage is not None)
    return stage


#: Rescue policy name (:class:`edsm_qp.qp.backends.SolverChoice` ``rescue``) → its setup.
RESCUES: dict[str, Callable[[ProjectionSpec, dict[str, Any]], Any]] = {"osqp": osqp_rescue}


def daqp_rescue(
    stage: Any, raw: RawSolution, r: np.ndarray, zl: np.ndarray, zu: np.ndarray,
    G: np.ndarray, b: np.ndarray, limit: float | None, t_qp: float,
) -> tuple[RawSolution, bool]:
    """Step 3 of the policy on the normalised QP ``(r, zl, zu, G, b)`` that the earlier stages
    failed on (``raw``): DAQP within what is left of ``limit`` [s] since ``t_qp``
    (``perf_counter``).  Returns the solution to use and whether DAQP's answer replaced
    ``raw`` (it does when it is ok, or when there is no time limit)."""
    left = None if limit is None else limit - (time.perf_counter() - t_qp)
    if left is None or left > 0.0:
        exact = stage.solve(r, zl, zu, G, b, time_limit=left)
        if exact.ok or limit is None:
            return RawSolution(exact.z, exact.status, exact.ok,
                               raw.iterations + exact.iterations), True
    return raw, False


def best_effort(
    spec: ProjectionSpec, raw: RawSolution, r: np.ndarray, zl: np.ndarray, zu: np.ndarray,
    G: np.ndarray, b: np.ndarray,
) -> RawSolution:
    """Out of time (step 4): the better of the solver's last iterate and ``δ = 0`` (the
    clipped reference) by the QP's cost, status ``"time_limit_reached"``."""
    w, rho_s = spec.w, spec.slack_weight
    act = b > INACTIVE
    lin = slack_linear_weight(spec, r, zl, zu)

    def cost(z: np.ndarray) -> float:
        s = np.maximum(b[act] - G[act] @ z, 0.0)
        return float(0.5 * w @ (z - r) ** 2 + 0.5 * rho_s * s @ s + lin * s.sum())

    best = np.zeros_like(r)
    z = raw.z
    if z is not None and np.isfinite(z).all():
        zc = np.minimum(np.maximum(z, zl), zu)
        if cost(zc) < cost(best):
            best = zc
    return RawSolution(best, "time_limit_reached", False, raw.iterations)
