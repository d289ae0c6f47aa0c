"""The result of one safety-filter call (shared by every filter in :mod:`edsm_qp.qp`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["FilterBatchResult", "FilterResult", "SOLVED_STATUSES"]

#: Statuses for which :attr:`FilterResult.value` is the QP solution (not the fallback).
SOLVED_STATUSES = ("solved", "solved_with_slack")


@dataclass(frozen=True)
class FilterResult:
    """Outcome of one safety-filter call.

    Attributes
    ----------
    value : numpy.ndarray
        ``(nz,)`` the filtered quantity: a velocity ``z = ẋ`` for :class:`SafetyFilter`, a normal
        acceleration ``a`` [m/s^2] for :class:`UAVSafetyFilter`.  :attr:`velocity` and
        :attr:`input` alias it.
    reference : numpy.ndarray
        ``(nz,)`` what was asked (``z_ref``).
    status : str
        ``"solved"`` (every obstacle row meets its bound within the tolerance, see
        :attr:`violated`); ``"solved_with_slack"`` (solved, but at least one row is short of its
        bound by more than the tolerance); ``"time_limit_reached"`` (the call's ``time_limit``
        ran out before any solver finished: :attr:`value` is the best point found so far, see
        :class:`~edsm_qp.qp.SafetyFilter`); or a solver's failure status
        (``"solved_inaccurate"``, ``"max_iter_reached"``, ``"primal_infeasible"``,
        ``"solver_error"``, ``"non_finite_solution"``, ...), in which case the fallback was
        returned.
    solved : bool
        ``status`` is ``"solved"`` or ``"solved_with_slack"``.
    iterations : int
        Solver iterations (0 where a backend does not report them).
    solve_time : float
        [s] wall time of the QP part of the call (row assembly, solver update and solve,
        post-processing); the reference computation is excluded.
    slack : numpy.ndarray
        ``(N,)`` slack per obstacle row, ``>= 0``, in the row's units: row ``i`` holds as
        ``row_i(value) >= bound_i - slack[i]``.
    active : numpy.ndarray
        ``(N,)`` bool, obstacle rows at their bound (within tolerance).
    violated : numpy.ndarray
        ``(N,)`` bool, rows whose slack is above tolerance: the constraint is not met.
    fallback : bool
        True if the solver failed and the reference clipped to the box was returned.
    total_time : float
        [s] wall time of the whole call, reference included (equals ``solve_time`` where the
        reference is given by the caller).
    solver : str
        What produced :attr:`value`: the backend's name (``"osqp"``, ``"daqp"``, ...);
        ``"exact"`` for the compiled active-set solve (``solver="exact"``, and where OSQP did
        not converge and it answered instead); ``"daqp"`` also where OSQP did not converge and
        DAQP answered (:class:`~edsm_qp.qp.SafetyFilter`); ``"shortcut"`` for the
        feasible-reference shortcut; ``"none"`` for the fallback.
    scale : float
        The call's scale ``σ`` [units of ``value``]: the filter solved the problem divided by
        ``σ``, and the tolerances of :attr:`violated` and :attr:`active` are relative to it
        (1.0 where no normalisation was made).
    viable : bool or None
        With ``SafetyFilter(limit_aware=True)``: True if the state lies in the set the limited
        input can keep (every braking barrier ``>= −1e-9`` [m] and ``f_U(x) = v``, the
        theorem of :class:`~edsm_qp.BrakingBall`), so no ball is entered from it; False
        outside it (the rows may then need slack).  None for any other filter.
    """

    value: np.ndarray
    reference: np.ndarray
    status: str
    solved: bool
    iterations: int
    solve_time: float
    slack: np.ndarray
    active: np.ndarray
    violated: np.ndarray
    fallback: bool
    total_time: float = 0.0
    solver: str = ""
    scale: float = 1.0
    viable: bool | None = None

    @property
    def velocity(self) -> np.ndarray:
        """The filtered velocity ``z`` (alias of :attr:`value`), ``(nz,)``."""
        return self.value

    @property
    def input(self) -> np.ndarray:
        """The filtered input (alias of :attr:`value`), ``(nz,)``."""
        return self.value

    @property
    def any_violated(self) -> bool:
        """True if any obstacle row is not met (slack above tolerance)."""
        return bool(self.violated.any())


@dataclass(frozen=True)
class FilterBatchResult:
    """Outcome of :meth:`~edsm_qp.qp.SafetyFilter.filter_batch` for ``K`` states.

    Attributes
    ----------
    value : numpy.ndarray
        ``(K, n)`` filtered velocities (:attr:`velocity` aliases it).
    reference : numpy.ndarray
        ``(K, n)`` references ``z_ref``.
    status : numpy.ndarray
        ``(K,)`` str, ``"solved"`` or ``"solved_with_slack"`` per state (as
        :attr:`FilterResult.status`).
    slack : numpy.ndarray
        ``(K, N)`` shortfall of each row at :attr:`value`, in ``ḣ`` units.
    active : numpy.ndarray
        ``(K, N)`` bool, rows at their bound (within tolerance).
    violated : numpy.ndarray
        ``(K, N)`` bool, rows short by more than the tolerance.
    solver : numpy.ndarray
        ``(K,)`` str: ``"exact"`` (the compiled active-set solve, :mod:`edsm_qp.qp.exact`),
        ``"batch"`` (the vectorised active-set solve, :mod:`edsm_qp.qp.batch`, without the
        extension or where the compiled solve did not settle), ``"shortcut"`` (clipped
        reference already feasible) or ``"daqp"`` (solved one by one where neither batch
        solve settled).
    scale : numpy.ndarray
        ``(K,)`` the call scale ``σ`` of each state (see :class:`~edsm_qp.qp.SafetyFilter`).
    iterations : numpy.ndarray
        ``(K,)`` int, working-set iterations (plus DAQP's where it answered).
    total_time : float
        [s] wall time of the whole batch call.
    viable : numpy.ndarray or None
        ``(K,)`` bool, :attr:`FilterResult.viable` per state (None unless ``limit_aware``).
    """

    value: np.ndarray
    reference: np.ndarray
    status: np.ndarray
    slack: np.ndarray
    active: np.ndarray
    violated: np.ndarray
    solver: np.ndarray
    scale: np.ndarray
    iterations: np.ndarray
    total_time: float
    viable: np.ndarray | None = None

    @property
    def velocity(self) -> np.ndarray:
        """The filtered velocities (alias of :attr:`value`), ``(K, n)``."""
        return self.value

    @property
    def solved(self) -> np.ndarray:
        """``(K,)`` bool, every state solved (always True: the batch call has no fallback)."""
        return np.isin(self.status, SOLVED_STATUSES)
