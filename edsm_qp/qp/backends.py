"""The solver registry of the projection QP: OSQP core (default), DAQP, cvxpy, qpsolvers.

Two tables, read by :class:`~edsm_qp.qp.filter.SafetyFilter`,
:class:`~edsm_qp.qp.uav.UAVSafetyFilter` and :func:`make_backend` (no ``if solver == ...``
chain elsewhere):

* :data:`BACKENDS` — backend name → :class:`BackendRecord` (how to build it, whether it is
  installed): ``"osqp"`` is :class:`~edsm_qp.qp.core.OSQPCore` (fixed sparsity, update + warm
  start), ``"daqp"`` :class:`~edsm_qp.qp.daqp_core.DAQPCore` (exact, dual active set),
  ``"cvxpy"`` :class:`~edsm_qp.qp.cvxpy_ref.CvxpyFilter` (DPP reference, Clarabel);
* :data:`SOLVERS` — what ``SafetyFilter(solver=name)`` means (:class:`SolverChoice`: the
  backend it builds, the rescue policy of :mod:`edsm_qp.qp.rescue` it uses, whether the
  backend takes the filter's ``time_limit``, and which compiled path of
  :mod:`edsm_qp.qp.exact` runs the call).

Any other name goes through qpsolvers (Caron et al., *qpsolvers: Quadratic Programming Solvers
in Python*), which rebuilds the problem on every call — a comparison path, not a real-time one.
Optional solvers are in the ``solvers`` extra: ``pip install "edsm_qp[solvers]"``.
"""

from __future__ import annotations

import importlib.util
from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np

from edsm_qp.constants import INACTIVE
from edsm_qp.errors import InputError, SolverNotFoundError
from edsm_qp.qp.projection import (
    ProjectionBackend,
    ProjectionSpec,
    RawSolution,
    finite_box,
    slack_linear_weight,
)

__all__ = [
    "BACKENDS",
    "PIP_NAMES",
    "SOLVERS",
    "BackendRecord",
    "QpsolversBackend",
    "SolverChoice",
    "available_solvers",
    "make_backend",
    "solver_choice",
]

#: pip distribution to install for each qpsolvers backend name.
PIP_NAMES: dict[str, str] = {
    "clarabel": "clarabel",
    "copt": "coptpy",
    "cvxopt": "cvxopt",
    "daqp": "daqp",
    "ecos": "ecos",
    "gurobi": "gurobipy",
    "highs": "highspy",
    "hpipm": "hpipm_python",
    "jaxopt_osqp": "jaxopt",
    "kvxopt": "kvxopt",
    "mosek": "mosek",
    "osqp": "osqp",
    "piqp": "piqp",
    "proxqp": "proxsuite",
    "qpalm": "qpalm",
    "qpoases": "qpoases",
    "qpswift": "qpSWIFT",
    "quadprog": "quadprog",
    "scs": "scs",
}


def available_solvers() -> list[str]:
    """Names accepted by ``solver=``: ``"osqp"``, ``"cvxpy"`` and installed qpsolvers backends."""
    import qpsolvers

    return sorted({"osqp", "cvxpy", *qpsolvers.available_solvers})


def _known_qpsolvers() -> set[str]:
    from qpsolvers import solvers

    names = {n[: -len("_solve_qp")] for n in solvers.__all__ if n.endswith("_solve_qp")}
    return names | set(PIP_NAMES)


def _require(name: str) -> None:
    import qpsolvers

    if name in qpsolvers.available_solvers:
        return
    if name not in _known_qpsolvers():
        raise InputError(
            f"unknown solver {name!r}; expected 'osqp', 'cvxpy' or a qpsolvers backend "
            f"(installed: {sorted(qpsolvers.available_solvers)})"
        )
    pip = PIP_NAMES.get(name, name)
    raise SolverNotFoundError(
        f"QP solver {name!r} is not installed: run `pip install {pip}` "
        f"(or `pip install \"edsm_qp[solvers]\"`); installed: {sorted(qpsolvers.available_solvers)}"
    )


class QpsolversBackend:
    """The projection QP solved through :func:`qpsolvers.solve_problem` (rebuilt every call).

    Parameters
    ----------
    spec : ProjectionSpec
        Sizes, weights and fixed components.
    solver : str
        qpsolvers backend name (``"clarabel"``, ``"daqp"``, ``"quadprog"``, ``"highs"``, ...).
    **options
        Passed to the backend.

    Raises
    ------
    SolverNotFoundError
        The backend is known to qpsolvers but not installed (the message names the
        ``pip install``).
    InputError
        Unknown name.
    """

    def __init__(self, spec: ProjectionSpec, solver: str, **options: Any) -> None:
        _require(solver)
        import qpsolvers

        self.spec = spec
        self.name = solver
        if solver == "osqp" and not options:
            # qpsolvers' OSQP defaults (eps 1e-3, no polishing) are far looser than the core's
            options = {"eps_abs": 1e-6, "eps_rel": 1e-6, "polishing": True}
        self.options = options
        self._dense = solver in qpsolvers.dense_solvers
        nz, N = spec.nz, spec.n_rows
        nv = nz + N
        self._P = np.diag(np.concatenate([spec.w, np.full(N, spec.slack_weight)]))
        self._q = np.zeros(nv)
        self._q[nz:] = spec.slack_linear
        self._fixed = np.asarray(spec.fixed, dtype=int)
        self._free = np.asarray(spec.free, dtype=int)
        self._A = np.zeros((self._fixed.size, nv))
        self._A[np.arange(self._fixed.size), self._fixed] = 1.0
        self._Gfull = np.zeros((N, nv))
        self._Gfull[:, nz:] = -np.eye(N)

    def solve(
        self, r: np.ndarray, zl: np.ndarray, zu: np.ndarray, G: np.ndarray, b: np.ndarray
    ) -> RawSolution:
        """Solve once; see :meth:`edsm_qp.qp.core.OSQPCore.solve` for the arguments."""
        import qpsolvers

        nz, N = self.spec.nz, self.spec.n_rows
        q = self._q.copy()
        q[:nz] = -self.spec.w * r
        q[nz:] = slack_linear_weight(self.spec, r, zl, zu)
        inactive = b <= INACTIVE
        Gf = self._Gfull.copy()
        Gf[:, :nz] = np.where(inactive[:, None], 0.0, -G)
        h = np.where(inactive, 0.0, -b)
        lo, hi = finite_box(self.spec, r, zl, zu, G, b)
        lb = np.concatenate([lo, np.zeros(N)])
        ub = np.concatenate([hi, np.full(N, np.inf)])
        lb[self._fixed] = lo[self._fixed] - 1.0  # fixed components go through the equalities
        ub[self._fixed] = hi[self._fixed] + 1.0
        A = self._A if self._fixed.size else None
        beq = zl[self._fixed] if self._fixed.size else None
        P, Gm, Am = self._P, Gf, A
        if not self._dense:
            import scipy.sparse as sp

            P = sp.csc_matrix(P)
            Gm = sp.csc_matrix(Gf)
            Am = sp.csc_matrix(A) if A is not None else None
        problem = qpsolvers.Problem(P, q, Gm if N else None, h if N else None, Am, beq, lb, ub)
        try:
            sol = qpsolvers.solve_problem(problem, solver=self.name, **self.options)
        except Exception as exc:  # any backend failure is a status
            return RawSolution(None, f"solver_error: {type(exc).__name__}", False, 0)
        if not sol.found or sol.x is None:
            return RawSolution(None, "not_found", False, 0)
        iters = 0
        extras = sol.extras or {}
        for key in ("iter", "iterations", "num_iter", "iter_count"):
            v = extras.get(key)
            if isinstance(v, (int, np.integer)):
                iters = int(v)
                break
        return RawSolution(np.array(sol.x[:nz], dtype=float), "solved", True, iters)


def _build_osqp(spec: ProjectionSpec, **settings: Any) -> ProjectionBackend:
    from edsm_qp.qp.core import OSQPCore

    return OSQPCore(spec, **settings)


def _build_cvxpy(spec: ProjectionSpec, **settings: Any) -> ProjectionBackend:
    from edsm_qp.qp.cvxpy_ref import CvxpyFilter

    return CvxpyFilter(spec, **settings)


def _build_daqp(spec: ProjectionSpec, **settings: Any) -> ProjectionBackend:
    from edsm_qp.qp.daqp_core import DAQPCore

    return DAQPCore(spec, **settings)


def _importable(module: str) -> Callable[[], bool]:
    return lambda: importlib.util.find_spec(module) is not None


class BackendRecord(NamedTuple):
    """One backend of :data:`BACKENDS`: ``build(spec, **settings)`` makes it (settings as the
    backend takes them, a bad one raises :class:`~edsm_qp.errors.InputError`);
    ``available()`` says whether its package is installed; ``tolerances``: it takes
    ``eps_abs`` / ``eps_rel`` (OSQP's), which :class:`~edsm_qp.qp.uav.UAVSafetyFilter` passes
    on; ``summary`` one line for the docs."""

    build: Callable[..., ProjectionBackend]
    available: Callable[[], bool]
    tolerances: bool
    summary: str


#: The backends built without qpsolvers (any other name goes through it).
BACKENDS: dict[str, BackendRecord] = {
    "osqp": BackendRecord(_build_osqp, _importable("osqp"), True,
                          "OSQP, fixed sparsity, update + warm start (two stages)"),
    "daqp": BackendRecord(_build_daqp, _importable("daqp"), False,
                          "DAQP's dual active-set method, exact, called directly"),
    "cvxpy": BackendRecord(_build_cvxpy, _importable("cvxpy"), False,
                           "the same QP in cvxpy (DPP), the test reference"),
}


class SolverChoice(NamedTuple):
    """What ``SafetyFilter(solver=name)`` means (one entry of :data:`SOLVERS`).

    ``backend``: the :func:`make_backend` name built; ``rescue``: the rescue policy of
    :data:`edsm_qp.qp.rescue.RESCUES` used with ``rescue=True`` (None: none);
    ``time_limit``: the backend takes the filter's ``time_limit`` as a setting;
    ``compiled``: ``"call"`` — the whole call compiled (:mod:`edsm_qp.qp.exact`), ``"osqp"`` —
    rows, normalisation and finish compiled around the OSQP solve where the extension is
    built and no time limit is set, None — the call in Python.
    """

    backend: str
    rescue: str | None
    time_limit: bool
    compiled: str | None


#: The filter's solver names; any other is a backend name with no rescue, no time limit, in
#: Python (:func:`solver_choice`).
SOLVERS: dict[str, SolverChoice] = {
    "osqp": SolverChoice("osqp", "osqp", True, "osqp"),
    "exact": SolverChoice("daqp", None, True, "call"),
    "daqp": SolverChoice("daqp", None, True, None),
}


def solver_choice(solver: Any) -> SolverChoice:
    """The :class:`SolverChoice` of ``solver`` (case-insensitive); a name not in
    :data:`SOLVERS` is that backend with no rescue, no time limit, in Python.  Raises
    :class:`~edsm_qp.errors.InputError` for a non-string (an unknown name raises when the
    backend is built)."""
    if not isinstance(solver, str):
        raise InputError(f"solver must be a string, got {solver!r}")
    name = solver.lower()
    return SOLVERS.get(name) or SolverChoice(name, None, False, None)


def make_backend(spec: ProjectionSpec, solver: str = "osqp", **settings: Any) -> ProjectionBackend:
    """The backend named ``solver`` for ``spec``.

    ``settings`` go to OSQP (``solver="osqp"``), to cvxpy's ``solve`` (``"cvxpy"``), to DAQP
    called directly (``"daqp"``, :class:`~edsm_qp.qp.daqp_core.DAQPCore`), or to the
    qpsolvers backend; ``"qpsolvers:<name>"`` forces the qpsolvers route (``"qpsolvers:osqp"``
    is OSQP rebuilt every call through qpsolvers, ``"qpsolvers:daqp"`` DAQP through it).
    """
    if not isinstance(solver, str):
        raise InputError(f"solver must be a string, got {solver!r}")
    name = solver.lower()
    if name.startswith("qpsolvers:"):  # force the qpsolvers route, e.g. "qpsolvers:osqp"
        return QpsolversBackend(spec, name.split(":", 1)[1], **settings)
    record = BACKENDS.get(name)
    if record is not None:
        return record.build(spec, **settings)
    return QpsolversBackend(spec, name, **settings)
