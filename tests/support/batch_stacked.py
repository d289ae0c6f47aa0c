"""The projection QP of many states in the plain stacked formulation of
:mod:`edsm_qp.qp.batch` (systems of up to ``2 (N + n)``): an independent second solver that
``tests/test_qp_fuzz.py`` holds equal to :func:`edsm_qp.qp.batch.solve_batch_rows`, the one the
library uses.  Test support only (the library has no caller of it)."""

from __future__ import annotations

import numpy as np

from edsm_qp.constants import INACTIVE, KKT_TOL, REG, SOLVER_INF
from edsm_qp.qp.batch import PDAS_ITER, linear_weights, spd_solve
from edsm_qp.qp.projection import ProjectionSpec

_BIG = SOLVER_INF
_TOL = KKT_TOL
_REG = REG


def _residual(y: np.ndarray, G: np.ndarray, d: np.ndarray, N: int, n: int) -> np.ndarray:
    """``C y - d`` for the stacked constraints (without forming ``C``)."""
    dz, s = y[:, :n], y[:, n:]
    out = np.empty(d.shape)
    out[:, :N] = np.einsum("kin,kn->ki", G, dz) + s
    out[:, N : 2 * N] = s
    out[:, 2 * N : 2 * N + n] = dz
    out[:, 2 * N + n :] = -dz
    return out - d


def _transpose_times(lam: np.ndarray, G: np.ndarray, N: int, n: int) -> np.ndarray:
    """``Cᵀ λ`` for the stacked constraints."""
    out = np.empty((lam.shape[0], n + N))
    out[:, :n] = np.einsum("kin,ki->kn", G, lam[:, :N]) + lam[:, 2 * N : 2 * N + n] \
        - lam[:, 2 * N + n :]
    out[:, n:] = lam[:, :N] + lam[:, N : 2 * N]
    return out


def solve_batch(
    spec: ProjectionSpec, r: np.ndarray, zl: np.ndarray, zu: np.ndarray, G: np.ndarray,
    b: np.ndarray, max_iter: int = 30,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Solve ``K`` projection QPs.

    Parameters
    ----------
    spec : ProjectionSpec
        Sizes and weights (``spec.nz = n``, ``spec.n_rows = N``).
    r, zl, zu : numpy.ndarray
        ``(K, n)`` references and boxes (``±inf`` allowed; ``zl = zu`` fixes a component).
    G : numpy.ndarray
        ``(K, N, n)`` row coefficients.
    b : numpy.ndarray
        ``(K, N)`` row bounds (``<= -1e20`` inactive).
    max_iter : int
        Working-set iterations.

    Returns
    -------
    z : numpy.ndarray
        ``(K, n)`` solutions (meaningful where ``ok``).
    ok : numpy.ndarray
        ``(K,)`` bool, converged (KKT met).
    iterations : numpy.ndarray
        ``(K,)`` int.
    """
    K, n = r.shape
    N = spec.n_rows
    nv, m = n + N, 2 * N + 2 * n
    w = spec.w
    fixed = np.isfinite(zl) & (zl == zu)
    hinv = np.empty((K, nv))
    hinv[:, :n] = np.where(fixed, 0.0, 1.0 / w)
    hinv[:, n:] = 1.0 / spec.slack_weight
    f = np.empty((K, nv))
    f[:, :n] = -w * np.where(fixed, zl, r)
    f[:, n:] = linear_weights(spec, r, zl, zu)[:, None]
    y_fixed = np.where(fixed, zl, 0.0)  # fixed components are constants
    C = np.zeros((K, m, nv))
    C[:, :N, :n] = G
    eyeN, eyen = np.eye(N), np.eye(n)
    C[:, :N, n:] = eyeN
    C[:, N : 2 * N, n:] = eyeN
    C[:, 2 * N : 2 * N + n, :n] = eyen
    C[:, 2 * N + n :, :n] = -eyen
    d = np.empty((K, m))
    d[:, :N] = np.where(b > INACTIVE, b, -_BIG)
    d[:, N : 2 * N] = 0.0
    d[:, 2 * N : 2 * N + n] = np.where(np.isfinite(zl) & ~fixed, zl, -_BIG)
    d[:, 2 * N + n :] = np.where(np.isfinite(zu) & ~fixed, -zu, -_BIG)
    # the fixed components' constant contribution moves into d
    d[:, :N] -= np.where(b > INACTIVE, (G @ y_fixed[:, :, None])[..., 0], 0.0)
    CH = C * hinv[:, None, :]
    rhs_all = d + np.einsum("kmv,kv->km", CH, f)  # d + C H^-1 f, (K, m)
    y = -hinv * f
    # initial working set: every slack at zero, the rows the clipped reference misses, the
    # box bounds the reference lies beyond (what the unconstrained point violates)
    act = _residual(y, G, d, N, n) < -_TOL
    z0 = np.clip(np.where(fixed, 0.0, r), zl, zu)
    act[:, :N] = (d[:, :N] - np.einsum("kin,kn->ki", G, z0)) > _TOL
    act[:, N : 2 * N] = True
    iters = np.zeros(K, dtype=int)
    todo = np.arange(K)
    ok = np.zeros(K, dtype=bool)
    for it in range(max_iter):
        if todo.size == 0:
            break
        A = act[todo]
        cnt = A.sum(axis=1)
        # the working set compressed to its first p slots, grouped by its size p: systems
        # of size p, not m
        order_all = np.argsort(~A, axis=1, kind="stable")
        li = np.zeros((todo.size, m))
        for p in np.unique(cnt):
            if p == 0:
                continue
            sel = np.flatnonzero(cnt == p)
            order = order_all[sel, :p]
            rows_k = todo[sel, None]
            CA = C[rows_k, order]  # (k, p, nv)
            sys0 = np.einsum("kpv,kqv->kpq", CA * hinv[todo[sel], None, :], CA)
            dg = np.einsum("kpp->kp", sys0)
            sys_ = sys0 + np.eye(p) * (_REG * (1.0 + dg.max(axis=1)))[:, None, None]
            rhs = rhs_all[rows_k, order]
            x = spd_solve(sys_, rhs)
            # one step of iterative refinement against the unregularised system: removes
            # the regularisation's error (reg · λ, large where multipliers are large)
            x += spd_solve(sys_, rhs - np.einsum("kpq,kq->kp", sys0, x))
            li[sel[:, None], order] = x
        yi = hinv[todo] * (_transpose_times(li, G[todo], N, n) - f[todo])
        res = _residual(yi, G[todo], d[todo], N, n)
        if it < PDAS_ITER:
            new = np.where(A, li >= -_TOL, res < -_TOL)
        else:  # one change a step (drop the most negative multiplier, else add the most
            # violated row): slower than the primal-dual rule but it rarely cycles
            new = A.copy()
            neg = np.where(A, li, np.inf)
            viol = np.where(A, np.inf, res)
            jd, ja = neg.argmin(axis=1), viol.argmin(axis=1)
            rows = np.arange(todo.size)
            drop = neg[rows, jd] < -_TOL
            add = ~drop & (viol[rows, ja] < -_TOL)
            new[rows[drop], jd[drop]] = False
            new[rows[add], ja[add]] = True
        iters[todo] += 1
        y[todo] = yi
        done = (new == A).all(axis=1)
        act[todo] = new
        ok[todo[done]] = True
        todo = todo[~done]
    z = y[:, :n] + y_fixed
    return z, ok, iters
