r"""QP safety filter on the UAV's normal acceleration (MATH §5-§6).

.. math::

    \min_{a, s}\ \tfrac12 \|a - a_{ref}\|^2 + \tfrac12 \rho_s \|s\|^2 + \rho_1 \mathbf 1^\top s
    \quad\text{s.t.}\quad G a \ge \ell - s,\quad s \ge 0,\quad -a_{max} \le a_j \le a_{max}

``a`` is the normal acceleration [m/s^2] (``dims = 1`` for the planar model, two components for
a 3-D one).  The guidance law builds the rows: per obstacle ``g_i a >= lower_i`` with
``lower_i = min(ξ_i Γ̇_i⁰, -γ Γ_i) - c_i`` ("edsm") or ``-γ Γ_i - c_i`` ("cbf").  ``ρ_1 = 0`` by
default (MATH §6's objective).
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from edsm_qp._validate import as_index, as_real_array, nonnegative, positive, real_number
from edsm_qp.errors import InputError, NonFiniteError, ShapeError
from edsm_qp.qp.backends import BACKENDS, make_backend
from edsm_qp.qp.projection import ProjectionSpec, finish
from edsm_qp.qp.result import FilterResult

__all__ = ["DATA_LIMIT", "MAX_SIDES", "UAVPolygonFilter", "UAVSafetyFilter"]

#: Largest magnitude of the filters' data (``a_ref``, ``G``, a finite ``lower``, ``a_max``):
#: OSQP's infinity, above which it rejects the problem data (and answered nothing new)
DATA_LIMIT = 1e30
#: Most sides of the 3-D filter's overload polygon (one QP row each)
MAX_SIDES = 4096



def _filter_inputs(
    a_ref: Any, G: Any, lower: Any, d: int, N: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Checked ``a_ref (d,)`` (own copy), ``G (N, d)`` and ``lower (N,)`` of a UAV filter call.

    Raises
    ------
    NonFiniteError
        NaN/inf in ``a_ref`` or ``G``, NaN or ``+inf`` in ``lower``.
    ShapeError
        Wrong shapes.
    """
    r = np.array(as_real_array(a_ref, "a_ref")).reshape(-1)  # own copy: stored in the result
    if r.shape != (d,):
        raise ShapeError(f"a_ref must be a scalar or have shape ({d},), got {r.shape}")
    Gm = as_real_array(G, "G")
    if d == 1 and Gm.shape == (N,):
        Gm = Gm.reshape(N, 1)
    if Gm.shape != (N, d):
        raise ShapeError(f"G must have shape ({N}, {d}), got {Gm.shape}")
    lo = as_real_array(lower, "lower").reshape(-1)
    if lo.shape != (N,):
        raise ShapeError(f"lower must have shape ({N},), got {lo.shape}")
    if not np.all(np.isfinite(r)):
        raise NonFiniteError(f"a_ref must be finite, got {r.tolist()}")
    if not np.all(np.isfinite(Gm)):
        raise NonFiniteError("G must be finite, got NaN/inf entries")
    if np.isnan(lo).any() or np.isposinf(lo).any():
        raise NonFiniteError(f"lower must be finite or -inf, got {lo.tolist()}")
    big = np.abs(np.concatenate((r, Gm.ravel(), lo[np.isfinite(lo) & (lo > -1e20)])))
    if big.size and float(big.max()) >= DATA_LIMIT:
        raise InputError(f"a_ref, G and lower must be below {DATA_LIMIT:g} in magnitude (the "
                         f"solver's infinity) [m/s^2], got {float(big.max())!r}")
    return r, Gm, lo

def _cap(a_max: Any) -> float:
    """``a_max`` checked: a number in ``(0, DATA_LIMIT)`` [m/s^2]."""
    a = positive(a_max, "a_max", " [m/s^2]")
    if not a < DATA_LIMIT:
        raise InputError(f"a_max must be a number in (0, {DATA_LIMIT:g}) [m/s^2], got {a_max!r}")
    return a


class UAVSafetyFilter:
    """Project a reference normal acceleration onto the overload box and obstacle rows.

    Parameters
    ----------
    n_obstacles : int
        Number of obstacle rows ``N >= 0`` (fixed: the sparsity pattern is built once).
    a_max : float
        [m/s^2] box ``|a_j| <= a_max`` on each component, ``> 0``.
    dims : int
        Number of acceleration components (1 planar, 2 for a 3-D model).
    slack_weight : float
        ``ρ_s > 0`` [(s^2/m)^2] quadratic slack weight, default 1e4.
    eps_abs, eps_rel : float
        OSQP tolerances, default 1e-6.
    slack_linear : float
        ``ρ_1 >= 0`` linear (exact-penalty) slack weight, default 0 **[our choice]**; with
        ``ρ_1`` above the rows' multipliers a reachable row is met exactly.
    slack_tol : float
        [m/s^2] a row whose shortfall exceeds this is reported ``violated``, default 1e-2.  With
        ``ρ_1 = 0`` a binding row is always missed by ``≈ correction / ρ_s``; this tolerance keeps
        that residual from being reported as a violation.
    solver : str
        ``"osqp"`` (default), ``"cvxpy"`` or a qpsolvers backend name.
    **osqp_settings
        Further settings for the backend (for OSQP see
        :data:`edsm_qp.qp.core.DEFAULT_OSQP_SETTINGS`).
    """

    def __init__(
        self, n_obstacles: int, a_max: float, dims: int = 1, slack_weight: float = 1e4,
        eps_abs: float = 1e-6, eps_rel: float = 1e-6, *, slack_linear: float = 0.0,
        slack_tol: float = 1e-2, solver: str = "osqp", **osqp_settings: Any,
    ) -> None:
        n_obs, nd = as_index(n_obstacles, "n_obstacles"), as_index(dims, "dims")
        if n_obs < 0:
            raise InputError(f"n_obstacles must be an integer >= 0, got {n_obstacles!r}")
        if nd < 1:
            raise InputError(f"dims must be an integer >= 1, got {dims!r}")
        a_max = _cap(a_max)
        self.n_obstacles = n_obs
        self.dims = nd
        self.a_max = a_max
        self.slack_tol = positive(slack_tol, "slack_tol", " [-]")
        self.spec = ProjectionSpec(
            nz=self.dims,
            n_rows=self.n_obstacles,
            weights=(1.0,) * self.dims,
            slack_weight=positive(slack_weight, "slack_weight", " [-]"),
            slack_linear=nonnegative(slack_linear, "slack_linear", " [-]"),
        )
        settings = dict(osqp_settings)
        record = BACKENDS.get(solver) if isinstance(solver, str) else None
        if record is not None and record.tolerances:  # OSQP: eps_abs / eps_rel given here
            settings.setdefault("eps_abs", eps_abs)
            settings.setdefault("eps_rel", eps_rel)
        self.backend = make_backend(self.spec, solver, **settings)
        self._zl = np.full(self.dims, -a_max)
        self._zu = np.full(self.dims, a_max)
        self._active_tol = max(10.0 * real_number(eps_abs, "eps_abs"), 1e-6)

    def filter(self, a_ref: float | np.ndarray, G: np.ndarray, lower: np.ndarray) -> FilterResult:
        """Filter one reference acceleration.

        Parameters
        ----------
        a_ref : float or numpy.ndarray
            [m/s^2] reference, scalar or ``(dims,)``.
        G : numpy.ndarray
            ``(N, dims)`` row coefficients (``g_i`` for the planar model; ``(N,)`` accepted
            when ``dims == 1``).
        lower : numpy.ndarray
            ``(N,)`` [m/s^2] lower bounds; ``-inf`` (or ``<= -1e20``) marks an inactive row.

        Returns
        -------
        FilterResult
            ``value`` is ``a`` ``(dims,)``; slack in [m/s^2] per row.

        Raises
        ------
        NonFiniteError
            NaN/inf in ``a_ref`` or ``G``, NaN in ``lower``.
        ShapeError
            Wrong shapes.
        """
        t0 = time.perf_counter()
        d, N = self.dims, self.n_obstacles
        r, Gm, lo = _filter_inputs(a_ref, G, lower, d, N)
        raw = self.backend.solve(r, self._zl, self._zu, Gm, lo)
        return finish(
            raw,
            r,
            self._zl,
            self._zu,
            Gm,
            lo,
            slack_tol=self.slack_tol,
            active_tol=self._active_tol,
            t_qp=t0,
            t_call=t0,
        )

    def reset(self) -> None:
        """Forget the solver's warm start (OSQP only)."""
        reset = getattr(self.backend, "reset", None)
        if reset is not None:
            reset()


class UAVPolygonFilter:
    r"""The 3-D UAV filter: two normal-acceleration components, the overload *circle* as a polygon.

    .. math::

        \min_{a, s}\ \tfrac12 \|a - a_{ref}\|^2 + \tfrac12 \rho_s \|s\|^2
        \quad\text{s.t.}\quad G a \ge \ell - s,\quad s \ge 0,\quad
        n_k^\top a \le a_{max} \cos(\pi / M),\ k = 0..M-1

    with ``n_k = (cos((2k + 1) pi / M), sin((2k + 1) pi / M))``: the regular ``M``-gon with
    vertices ``a_max (cos(2 k pi / M), sin(2 k pi / M))`` on the circle ``|a| = a_max``.  The
    polygon is **inscribed**, so every point it allows has ``|a| <= a_max`` (the cap holds
    exactly, up to the solver tolerance, which the guidance law removes by a radial clip); the
    price is at most ``1 - cos(pi / M)`` of the cap between two vertices (0.86 % for
    ``M = 24``).  The vertices include ``(+-a_max, 0)``, so in a plane (``a_2 = 0``) the full
    planar cap is available.  The polygon rows are hard; the obstacle rows are slackened as in
    :class:`UAVSafetyFilter`.  OSQP with a fixed sparsity pattern, warm-started; a call whose
    warm-started solve fails is solved once more from a cold start (counted in ``restarts``);
    a call that still fails is solved exactly by DAQP (``solver = "daqp"``); a reference that
    already meets every row and the polygon is returned without a solve
    (``solver = "shortcut"``).

    Parameters
    ----------
    n_obstacles : int
        Number of obstacle rows ``N >= 0``.
    a_max : float
        [m/s^2] radius of the overload circle, ``> 0``.
    sides : int
        ``M >= 4`` sides of the inscribed polygon; default 24.
    slack_weight : float
        ``rho_s > 0`` quadratic slack weight, default 1e4.
    eps_abs, eps_rel : float
        OSQP tolerances, default 1e-6.
    slack_tol : float
        [m/s^2] a row whose shortfall exceeds this is reported ``violated``, default 1e-2.
    **osqp_settings
        Further OSQP settings (see :data:`edsm_qp.qp.core.DEFAULT_OSQP_SETTINGS`).
    """

    def __init__(
        self, n_obstacles: int, a_max: float, sides: int = 24, slack_weight: float = 1e4,
        eps_abs: float = 1e-6, eps_rel: float = 1e-6, *, slack_tol: float = 1e-2,
        **osqp_settings: Any,
    ) -> None:
        import osqp
        import scipy.sparse as sp

        from edsm_qp.qp.core import resolve_settings
        from edsm_qp.qp.projection import ProjectionSpec

        n_chk = as_index(n_obstacles, "n_obstacles")
        if n_chk < 0:
            raise InputError(f"n_obstacles must be an integer >= 0, got {n_obstacles!r}")
        if (isinstance(sides, bool) or not isinstance(sides, (int, float, np.integer, np.floating))
                or not math.isfinite(sides) or int(sides) != sides
                or not 4 <= sides <= MAX_SIDES):
            raise InputError(f"sides must be an integer in [4, {MAX_SIDES}] (polygon sides), "
                             f"got {sides!r}")
        n_obstacles = n_chk
        a_max = _cap(a_max)
        slack_weight = positive(slack_weight, "slack_weight", " [-]")
        slack_tol = positive(slack_tol, "slack_tol", " [m/s^2]")
        N, M = int(n_obstacles), int(sides)
        self.n_obstacles, self.sides, self.a_max = N, M, a_max
        self.dims = 2
        self.slack_tol = float(slack_tol)
        self.spec = ProjectionSpec(nz=2, n_rows=N, weights=(1.0, 1.0),
                                   slack_weight=float(slack_weight))
        # scaling = 10 (Ruiz iterations) **[our choice]**: on 200 random 3-D snapshots with 5
        # obstacles the polygon problem reached max_iter 5 times unscaled (the planar filter's
        # "auto" choice for slack weight 1e4), once with scaling 10
        settings = resolve_settings(self.spec, {"eps_abs": eps_abs, "eps_rel": eps_rel,
                                                "scaling": 10, **osqp_settings})
        phi = (2.0 * np.arange(M) + 1.0) * math.pi / M
        #: (M, 2) outward normals of the polygon's edges
        self.normals = np.column_stack((np.cos(phi), np.sin(phi)))
        #: distance of every edge from the origin [m/s^2]
        self.edge = a_max * math.cos(math.pi / M)
        nv, m = 2 + N, M + 2 * N
        P = sp.diags(np.concatenate(([1.0, 1.0], np.full(N, self.spec.slack_weight)))).tocsc()
        # columns: a_1, a_2 (polygon rows then obstacle rows), s_i (obstacle row, slack row)
        rows_a = np.concatenate((np.arange(M), M + np.arange(N)))
        indices = np.concatenate((rows_a, rows_a,
                                  np.ravel(np.column_stack((M + np.arange(N),
                                                            M + N + np.arange(N)))))).astype(
            np.int64)
        indptr = np.concatenate(([0, M + N, 2 * (M + N)],
                                 2 * (M + N) + 2 * np.arange(1, N + 1))).astype(np.int64)
        data = np.concatenate((self.normals[:, 0], np.ones(N), self.normals[:, 1], np.ones(N),
                               np.ones(2 * N)))
        A = sp.csc_matrix((data, indices, indptr), shape=(m, nv))
        self._Ax = data.copy()
        self._q = np.zeros(nv)
        self._l = np.concatenate((np.full(M, -np.inf), np.full(N, -np.inf), np.zeros(N)))
        self._u = np.concatenate((np.full(M, self.edge), np.full(2 * N, np.inf)))
        self._solver = osqp.OSQP()
        try:
            self._solver.setup(P, self._q, A, self._l, self._u, **settings)
        except Exception as exc:  # bad settings
            raise InputError(f"bad OSQP settings {osqp_settings!r}: {exc}") from exc
        self._inf = float(self._solver.constant("OSQP_INFTY"))
        np.maximum(self._l, -self._inf, out=self._l)
        np.minimum(self._u, self._inf, out=self._u)
        self._zl = np.full(2, -a_max)
        self._zu = np.full(2, a_max)
        self._active_tol = max(10.0 * float(eps_abs), 1e-6)
        self._M, self._N = M, N
        #: number of calls that needed the cold restart
        self.restarts = 0

    def filter(self, a_ref: np.ndarray, G: np.ndarray, lower: np.ndarray) -> FilterResult:
        """Filter one reference ``a_ref`` ``(2,)`` [m/s^2] with rows ``G`` ``(N, 2)`` and bounds
        ``lower`` ``(N,)`` [m/s^2] (``-inf`` = inactive row).

        Returns
        -------
        FilterResult
            ``value`` is ``a`` ``(2,)``; slack in [m/s^2] per row.

        Raises
        ------
        NonFiniteError, ShapeError
            As :meth:`UAVSafetyFilter.filter`: NaN/inf in ``a_ref`` or ``G``, NaN in ``lower``;
            wrong shapes.
        """
        from edsm_qp.qp.core import osqp_status
        from edsm_qp.qp.projection import RawSolution

        t0 = time.perf_counter()
        N, M = self._N, self._M
        r, Gm, lo = _filter_inputs(a_ref, G, lower, 2, N)
        if float(np.max(self.normals @ r)) <= self.edge and bool(
                np.all(Gm @ r >= lo - 1e-9 * (1.0 + np.abs(lo)))):
            # feasible reference (to round-off: the EDSM reference meets its own row with
            # equality): it is the optimum -- no solver call
            return finish(RawSolution(r.copy(), "solved", True, 0), r, self._zl, self._zu, Gm,
                          lo, slack_tol=self.slack_tol, active_tol=self._active_tol, t_qp=t0,
                          t_call=t0, solver="shortcut")
        self._q[:2] = -r
        np.maximum(lo, -self._inf, out=self._l[M : M + N])
        self._Ax[M : M + N] = Gm[:, 0]
        self._Ax[2 * M + N : 2 * (M + N)] = Gm[:, 1]
        self._solver.update(q=self._q, l=self._l, Ax=self._Ax)
        out = self._solver.solve(raise_error=False)
        status = osqp_status(str(out.info.status))
        ok = status == "solved"
        if not ok:
            # as OSQPCore: a warm start from a very different previous problem can stall ADMM;
            # solve once more from a cold start before reporting the failure
            self.restarts += 1
            self._solver.warm_start(x=np.zeros(2 + N), y=np.zeros(M + 2 * N))
            out = self._solver.solve(raise_error=False)
            status = osqp_status(str(out.info.status))
            ok = status == "solved"
        z = None if out.x is None else np.array(out.x[:2], dtype=float)
        raw = RawSolution(z, status, ok, int(out.info.iter))
        solver = "osqp"
        if not ok:  # the same small QP, exactly, by an active-set method
            exact = self._exact(r, Gm, lo)
            if exact.ok:
                raw = RawSolution(exact.z, exact.status, True, raw.iterations + exact.iterations)
                solver = "daqp"
        return finish(raw, r, self._zl, self._zu, Gm, lo, slack_tol=self.slack_tol,
                      active_tol=self._active_tol, t_qp=t0, t_call=t0, solver=solver)

    def _exact(self, r: np.ndarray, G: np.ndarray, lo: np.ndarray) -> Any:
        """The QP of :meth:`filter` solved by DAQP (where OSQP did not converge twice)."""
        import daqp

        from edsm_qp.qp.daqp_core import DAQP_INF, daqp_status
        from edsm_qp.qp.projection import RawSolution

        N, M = self._N, self._M
        nv = 2 + N
        H = np.diag(np.concatenate(([1.0, 1.0], np.full(N, self.spec.slack_weight))))
        f = np.zeros(nv)
        f[:2] = -r
        A = np.zeros((M + N, nv))
        A[:M, :2] = self.normals
        A[M:, :2] = G
        A[M:, 2:] = np.eye(N)
        bu = np.full(nv + M + N, DAQP_INF)
        bl = np.full(nv + M + N, -DAQP_INF)
        bl[2:nv] = 0.0  # s >= 0
        bu[nv : nv + M] = self.edge
        bl[nv + M :] = np.maximum(lo, -DAQP_INF)
        sense = np.zeros(nv + M + N, dtype=np.intc)
        try:
            x, _, flag, info = daqp.solve(H, f, A, bu, bl, sense, primal_tol=1e-10)
        except Exception as exc:  # pragma: no cover - any failure of the extension is a status
            return RawSolution(None, f"solver_error: {type(exc).__name__}", False, 0)
        status = daqp_status(flag)
        ok = status == "solved"
        z = np.array(x[:2], dtype=float) if ok else None
        return RawSolution(z, status, ok, int(info.get("iterations", 0)))
