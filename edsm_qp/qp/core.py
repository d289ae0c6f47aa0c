"""OSQP core: the projection QP set up once with a fixed sparsity pattern.

Layout (``nz`` variables ``z``, ``N`` slacks ``s``; constraint rows top to bottom)::

    [ I_nz  0   ]  zl <= z        <= zu      (box; l = u on the fixed / upper part)
    [ G     I_N ]  b  <= G z + s  <= +inf    (obstacle rows)
    [ 0     I_N ]  0  <= s        <= +inf    (slack sign)

``G`` is stored dense in the CSC pattern (explicit zeros kept), so every call is one
``update(q=..., l=..., u=..., Ax=...)`` followed by a warm-started ``solve()`` (Stellato et al.,
"OSQP: an operator splitting solver for quadratic programs", Math. Prog. Comp. 2020).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from edsm_qp.errors import InputError
from edsm_qp.qp.projection import INACTIVE, ProjectionSpec, RawSolution

__all__ = ["DEFAULT_OSQP_SETTINGS", "OSQPCore", "osqp_status"]

#: Default OSQP settings **[our choice]**, from the sweep in ``benchmarks/bench_qp.py``
#: (``settings_sweep`` in ``benchmarks/results/qp.json``): eps 1e-6 with polishing matches the
#: Clarabel reference to ~1e-9 on random and closed-loop instances; eps 1e-4/1e-5 without
#: polishing is faster but misses the 1e-5 agreement on a fraction of instances.  A fixed
#: ``adaptive_rho_interval`` keeps the iterations deterministic (OSQP's ``0`` = automatic
#: interval depends on the measured setup time).
DEFAULT_OSQP_SETTINGS: dict[str, Any] = {
    "eps_abs": 1e-6,
    "eps_rel": 1e-6,
    "polishing": True,
    "polish_refine_iter": 3,
    "adaptive_rho": True,
    "adaptive_rho_interval": 25,
    "check_termination": 25,
    "max_iter": 4000,
    "warm_starting": True,
    "verbose": False,
}

_STATUS = {
    "solved": "solved",
    "solved inaccurate": "solved_inaccurate",
    "maximum iterations reached": "max_iter_reached",
    "primal infeasible": "primal_infeasible",
    "primal infeasible inaccurate": "primal_infeasible_inaccurate",
    "dual infeasible": "dual_infeasible",
    "dual infeasible inaccurate": "dual_infeasible_inaccurate",
    "run time limit reached": "time_limit_reached",
    "problem non convex": "non_convex",
    "interrupted": "interrupted",
    "unsolved": "unsolved",
}


def osqp_status(text: str) -> str:
    """OSQP's status text as a snake_case status (``"maximum iterations reached"`` ->
    ``"max_iter_reached"``)."""
    return _STATUS.get(text, text.strip().lower().replace(" ", "_"))


def _osqp_matrices(spec: ProjectionSpec) -> tuple[Any, Any]:
    import scipy.sparse as sp

    nz, N = spec.nz, spec.n_rows
    nv = nz + N
    diag = np.concatenate([spec.w, np.full(N, spec.slack_weight)])
    P = sp.csc_matrix((diag, np.arange(nv), np.arange(nv + 1)), shape=(nv, nv))
    # column j < nz: rows j and nz .. nz+N-1 ; column nz+i: rows nz+i and nz+N+i
    idx_z = np.concatenate([np.r_[j, nz + np.arange(N)] for j in range(nz)])
    idx_s = np.concatenate([np.r_[nz + i, nz + N + i] for i in range(N)]) if N else np.zeros(0)
    indices = np.concatenate([idx_z, idx_s]).astype(np.int64)
    indptr = np.concatenate(
        [np.arange(nz + 1) * (N + 1), nz * (N + 1) + 2 * np.arange(1, N + 1)]
    ).astype(np.int64)
    data = np.ones(indices.size)
    A = sp.csc_matrix((data, indices, indptr), shape=(nz + 2 * N, nv))
    return P, A


class OSQPCore:
    """The projection QP of :mod:`edsm_qp.qp.projection` held by one OSQP solver.

    Parameters
    ----------
    spec : ProjectionSpec
        Sizes, weights and fixed components.
    **settings
        OSQP settings overriding :data:`DEFAULT_OSQP_SETTINGS` (e.g. ``eps_abs=1e-5``,
        ``polishing=False``, ``time_limit=1e-3`` [s]).

    Notes
    -----
    Arrays ``q, l, u, Ax`` are allocated once; :meth:`solve` writes into them, calls
    ``update(q=q, l=l, u=u, Ax=Ax)`` and ``solve()``; OSQP warm-starts from the previous
    primal/dual iterate.  The matrix ``P`` never changes.
    """

    name = "osqp"

    def __init__(self, spec: ProjectionSpec, **settings: Any) -> None:
        import osqp

        self.spec = spec
        self.settings: dict[str, Any] = {**DEFAULT_OSQP_SETTINGS, **settings}
        nz, N = spec.nz, spec.n_rows
        self._nz, self._N = nz, N
        P, A = _osqp_matrices(spec)
        self._w = spec.w
        self._q = np.zeros(nz + N)
        self._q[nz:] = spec.slack_linear
        self._l = np.zeros(nz + 2 * N)
        self._u = np.full(nz + 2 * N, np.inf)
        self._l[:nz] = -np.inf
        self._l[nz : nz + N] = -np.inf
        self._Ax = A.data.copy()
        # (nz, N) view on the G entries of Ax: column j holds G[:, j] after its identity entry
        self._GT = self._Ax[: nz * (N + 1)].reshape(nz, N + 1)[:, 1:]
        self._lb = self._l[nz : nz + N]
        self._solver = osqp.OSQP()
        try:
            self._solver.setup(P, self._q, A, self._l, self._u, **self.settings)
        except ValueError as exc:
            raise InputError(f"bad OSQP settings {settings!r}: {exc}") from exc

    def solve(
        self, r: np.ndarray, zl: np.ndarray, zu: np.ndarray, G: np.ndarray, b: np.ndarray
    ) -> RawSolution:
        """One update + warm-started solve.

        Parameters
        ----------
        r : numpy.ndarray
            ``(nz,)`` reference ``z_ref``.
        zl, zu : numpy.ndarray
            ``(nz,)`` box (``zl = zu`` on fixed components; ``±inf`` allowed).
        G : numpy.ndarray
            ``(N, nz)`` obstacle row coefficients.
        b : numpy.ndarray
            ``(N,)`` row lower bounds (``-inf`` = inactive).
        """
        nz = self._nz
        q, l, u = self._q, self._l, self._u
        np.multiply(self._w, r, out=q[:nz])
        np.negative(q[:nz], out=q[:nz])
        l[:nz] = zl
        u[:nz] = zu
        lb = self._lb
        lb[:] = b
        lb[lb <= INACTIVE] = -np.inf
        self._GT[:] = G.T
        s = self._solver
        s.update(q=q, l=l, u=u, Ax=self._Ax)
        res = s.solve(raise_error=False)
        info = res.info
        status = osqp_status(info.status)
        return RawSolution(res.x[:nz], status, status == "solved", int(info.iter))

    def reset(self) -> None:
        """Forget the warm start (zero primal and dual iterate)."""
        self._solver.warm_start(x=np.zeros(self._nz + self._N), y=np.zeros(self._nz + 2 * self._N))
