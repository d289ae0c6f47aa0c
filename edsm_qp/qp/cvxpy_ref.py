"""The projection QP in cvxpy with Parameters (DPP): the reference the OSQP path is tested against.

The problem is compiled once per :class:`~edsm_qp.qp.projection.ProjectionSpec`; each
:meth:`CvxpyFilter.solve` only assigns Parameter values, so cvxpy reuses its canonicalisation
(Disciplined Parametrized Programming, Agrawal et al., "Differentiable convex optimization
layers", NeurIPS 2019).  Default solver Clarabel (Goulart & Chen 2024), an interior-point method
independent of OSQP.  Infinite bounds are replaced by finite ones that cannot be active
(:func:`~edsm_qp.qp.projection.finite_box`) and inactive rows by the trivial row
``0·z + s >= 0``, which leaves the solution unchanged.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from edsm_qp.errors import EDSMError, SolverNotFoundError
from edsm_qp.qp.projection import (
    INACTIVE,
    ProjectionSpec,
    RawSolution,
    finite_box,
    slack_linear_weight,
)

__all__ = ["CvxpyFilter"]

#: Clarabel tolerances for the reference: its default relative gap (1e-8) on an objective of
#: a few hundred leaves ``z`` uncertain at the 1e-4 level (cost differences scale with the
#: square of ``z`` errors), too loose to check OSQP to 1e-5.
_CLARABEL_TIGHT = {
    "tol_gap_abs": 1e-10,
    "tol_gap_rel": 1e-10,
    "tol_feas": 1e-10,
    "tol_ktratio": 1e-9,
    "max_iter": 500,
}
_CLARABEL_RETRIES: tuple[dict[str, Any], ...] = (
    {"max_step_fraction": 0.95},
    {"equilibrate_enable": False},
    {"max_step_fraction": 0.9, "tol_gap_abs": 1e-8, "tol_gap_rel": 1e-8, "tol_feas": 1e-8},
)


class CvxpyFilter:
    """The projection QP as a DPP cvxpy problem.

    Parameters
    ----------
    spec : ProjectionSpec
        Sizes, weights and fixed components.
    solver : str
        cvxpy solver name, default ``"CLARABEL"``.
    **solve_kwargs
        Passed to ``Problem.solve``; for Clarabel the defaults are tightened to 1e-10 (gap and
        feasibility) so that the reference is accurate well below 1e-5.

    Raises
    ------
    SolverNotFoundError
        cvxpy or the named solver is not installed.
    """

    name = "cvxpy"

    def __init__(self, spec: ProjectionSpec, solver: str = "CLARABEL", **solve_kwargs: Any) -> None:
        try:
            import cvxpy as cp
        except ImportError as exc:  # pragma: no cover - cvxpy is a core dependency
            raise SolverNotFoundError("cvxpy is not installed: run `pip install cvxpy`") from exc
        if solver.upper() not in cp.installed_solvers():
            raise SolverNotFoundError(
                f"cvxpy solver {solver!r} is not installed: run `pip install {solver.lower()}` "
                f"(installed: {cp.installed_solvers()})"
            )
        self.spec = spec
        self.solver = solver.upper()
        if self.solver == "CLARABEL":
            solve_kwargs = {**_CLARABEL_TIGHT, **solve_kwargs}
        self.solve_kwargs = solve_kwargs
        nz, N = spec.nz, spec.n_rows
        fixed = list(spec.fixed)
        free = list(spec.free)
        self._fixed = np.asarray(fixed, dtype=int)
        self._free = np.asarray(free, dtype=int)
        self.z = cp.Variable(nz, name="z")
        self.r = cp.Parameter(nz, name="z_ref")
        sw = np.sqrt(spec.w)
        cost = 0.5 * cp.sum_squares(cp.multiply(sw, self.z - self.r))
        cons = []
        if free:
            self.zl = cp.Parameter(len(free), name="z_lower")
            self.zu = cp.Parameter(len(free), name="z_upper")
            cons += [self.z[free] >= self.zl, self.z[free] <= self.zu]
        if fixed:
            self.zf = cp.Parameter(len(fixed), name="z_fixed")
            cons.append(self.z[fixed] == self.zf)
        if N:
            self.s = cp.Variable(N, name="s")
            self.G = cp.Parameter((N, nz), name="G")
            self.b = cp.Parameter(N, name="b")
            cost = cost + 0.5 * spec.slack_weight * cp.sum_squares(self.s)
            if spec.slack_linear:
                self.rho1 = cp.Parameter(nonneg=True, name="slack_linear")
                cost = cost + self.rho1 * cp.sum(self.s)
            cons += [self.G @ self.z + self.s >= self.b, self.s >= 0]
        self.problem = cp.Problem(cp.Minimize(cost), cons)
        if not self.problem.is_dpp():  # by construction; checked so a cvxpy change cannot slip by
            raise EDSMError("the cvxpy projection problem is not DPP (cvxpy changed its rules?)")

    def solve(
        self, r: np.ndarray, zl: np.ndarray, zu: np.ndarray, G: np.ndarray, b: np.ndarray
    ) -> RawSolution:
        """Solve once; see :meth:`edsm_qp.qp.core.OSQPCore.solve` for the arguments."""
        self.r.value = np.asarray(r, dtype=float)
        if self._free.size:
            lo, hi = finite_box(self.spec, r, zl, zu, G, b)
            self.zl.value = lo[self._free]
            self.zu.value = hi[self._free]
        if self._fixed.size:
            self.zf.value = np.asarray(zl[self._fixed], dtype=float)
        if self.spec.n_rows and self.spec.slack_linear:
            self.rho1.value = slack_linear_weight(self.spec, r, zl, zu)
        if self.spec.n_rows:
            inactive = b <= INACTIVE
            self.G.value = np.where(inactive[:, None], 0.0, G)
            self.b.value = np.where(inactive, 0.0, b)
        try:
            self.problem.solve(solver=self.solver, **self.solve_kwargs)
            status = str(self.problem.status)
            if self.solver == "CLARABEL":
                # Clarabel occasionally cycles at full step length (seen on 3-variable
                # instances); a shorter step or no equilibration then converges
                for retry in _CLARABEL_RETRIES:
                    if status == "optimal":
                        break
                    self.problem.solve(solver=self.solver, **{**self.solve_kwargs, **retry})
                    status = str(self.problem.status)
        except Exception as exc:  # any backend failure is a status
            return RawSolution(None, f"solver_error: {type(exc).__name__}", False, 0)
        ok = status == "optimal"
        iters = 0
        stats = self.problem.solver_stats
        if stats is not None and stats.num_iters is not None:
            iters = int(stats.num_iters)
        z = None if self.z.value is None else np.array(self.z.value, dtype=float)
        return RawSolution(z, "solved" if ok else status, ok, iters)
