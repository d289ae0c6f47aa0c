r"""The projection QP of many states at once: a vectorised primal-dual active-set method.

For ``K`` independent instances of the (normalised) projection QP of
:mod:`edsm_qp.qp.projection`, with ``y = [δ (n); s (N)]``, ``H = diag(w, ρ_s 1)`` and the
constraints ``C y >= d`` stacked as::

    [ G   I ]  y >= b       (obstacle rows; inactive rows never bind)
    [ 0   I ]  y >= 0       (slack sign)
    [ I   0 ]  y >= zl      (finite lower bounds)
    [-I   0 ]  y >= -zu     (finite upper bounds)

each iteration solves, for every instance not yet converged, the equality-constrained QP of
its working set ``A`` — ``C_A H⁻¹ C_Aᵀ λ_A = d_A + C_A H⁻¹ f``, ``y = H⁻¹ (Cᵀ λ − f)`` — with
one batched ``numpy.linalg.solve``, then updates ``A`` by the primal-dual rule (keep ``j`` while
``λ_j >= 0``, add ``j`` where ``C_j y < d_j``; Hintermüller, Ito and Kunisch, "The primal-dual
active set strategy as a semismooth Newton method", SIAM J. Optim. 2002).  An instance whose
working set repeats has ``λ >= 0``, ``C y >= d`` and complementarity by construction: the KKT
conditions of a strictly convex QP, so its exact optimum (to round-off).  Fixed components
(``zl = zu``) are removed by giving them ``H⁻¹ = 0``.  Instances that do not converge within
``max_iter`` iterations are reported (``ok = False``) for the caller to solve one by one with
an exact active-set solver (:class:`~edsm_qp.qp.daqp_core.DAQPCore`).
"""

from __future__ import annotations

import numpy as np

from edsm_qp.qp.projection import INACTIVE, ProjectionSpec

__all__ = ["linear_weights", "solve_batch"]

_BIG = 1e30
#: complementarity / feasibility tolerance of the working-set update (normalised units)
_TOL = 1e-11
#: diagonal regularisation of the working-set systems, relative (dependent active rows)
_REG = 1e-13


def linear_weights(
    spec: ProjectionSpec, r: np.ndarray, zl: np.ndarray, zu: np.ndarray
) -> np.ndarray:
    """``(K,)`` the per-instance linear slack weight of
    :func:`~edsm_qp.qp.projection.slack_linear_weight`."""
    if not spec.slack_linear:
        return np.zeros(r.shape[0])
    with np.errstate(invalid="ignore"):
        out = spec.w_max * np.maximum((r - zu).max(axis=1), (zl - r).max(axis=1))
    return spec.slack_linear * np.maximum(np.nan_to_num(out, nan=1.0), 1.0)


def solve_batch(
    spec: ProjectionSpec,
    r: np.ndarray,
    zl: np.ndarray,
    zu: np.ndarray,
    G: np.ndarray,
    b: np.ndarray,
    max_iter: int = 30,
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
    M = CH @ C.transpose(0, 2, 1)  # (K, m, m)
    g0 = CH @ f[:, :, None]  # C H^-1 f, (K, m, 1)
    y = -hinv * f
    act = np.einsum("kmv,kv->km", C, y) < d - _TOL
    lam = np.zeros((K, m))
    iters = np.zeros(K, dtype=int)
    todo = np.arange(K)
    ok = np.zeros(K, dtype=bool)
    eye_m = np.eye(m)
    scale_m = np.maximum(np.abs(M).max(axis=(1, 2)), 1.0)
    for _ in range(max_iter):
        if todo.size == 0:
            break
        A = act[todo]
        Mi = M[todo]
        AA = A[:, :, None] & A[:, None, :]
        sys_ = np.where(AA, Mi, 0.0) + eye_m * np.where(A, _REG * scale_m[todo, None], 1.0)[
            :, None, :
        ]
        rhs = np.where(A, d[todo] + g0[todo, :, 0], 0.0)
        li = np.linalg.solve(sys_, rhs[:, :, None])[:, :, 0]
        li = np.where(A, li, 0.0)
        yi = hinv[todo] * (np.einsum("kmv,km->kv", C[todo], li) - f[todo])
        res = np.einsum("kmv,kv->km", C[todo], yi) - d[todo]
        new = np.where(A, li >= -_TOL, res < -_TOL)
        iters[todo] += 1
        lam[todo] = li
        y[todo] = yi
        done = (new == A).all(axis=1)
        act[todo] = new
        ok[todo[done]] = True
        todo = todo[~done]
    z = y[:, :n] + y_fixed
    return z, ok, iters
