r"""The projection QP of many states at once: vectorised primal-dual active-set methods.

The method, :func:`solve_batch_rows` (the slacks eliminated, systems of the size of the row
count; used by :meth:`~edsm_qp.qp.SafetyFilter.filter_batch`).  The plain stacked formulation
below (systems of up to ``2 (N + n)``), which reads like the QP, is kept in the test tree
(``tests/support/batch_stacked.py``) and held equal to it by ``tests/test_qp_fuzz.py``.

For ``K`` independent instances of the (normalised) projection QP of
:mod:`edsm_qp.qp.projection`, with ``y = [δ (n); s (N)]``, ``H = diag(w, ρ_s 1)`` and the
constraints ``C y >= d`` stacked as::

    [ G   I ]  y >= b       (obstacle rows; inactive rows never bind)
    [ 0   I ]  y >= 0       (slack sign)
    [ I   0 ]  y >= zl      (finite lower bounds)
    [-I   0 ]  y >= -zu     (finite upper bounds)

each iteration solves, for every instance not yet converged, the equality-constrained QP of
its working set ``A`` — ``C_A H⁻¹ C_Aᵀ λ_A = d_A + C_A H⁻¹ f``, ``y = H⁻¹ (Cᵀ λ − f)`` — by
Gaussian elimination vectorised over the instances (grouped by ``|A|``), then updates ``A``:
the first iterations by the primal-dual rule (keep ``j`` while ``λ_j >= 0``, add ``j`` where
``C_j y < d_j``; Hintermüller, Ito and Kunisch, "The primal-dual active set strategy as a
semismooth Newton method", SIAM J. Optim. 2002), then one change a step (drop the most
negative multiplier, else add the most violated constraint), which cycles far less.  The
initial working set holds every ``s_i >= 0`` and the rows the clipped reference misses.
An instance whose working set repeats has ``λ >= 0``, ``C y >= d`` (both to ``1e-11`` in the
normalised units) and complementarity by construction: the KKT conditions of a strictly convex
QP, so its exact optimum up to round-off (the working-set systems carry a ``1e-13`` relative
regularisation, which keeps dependent active rows solvable, followed by one step of iterative
refinement against the unregularised system).  Fixed components
(``zl = zu``) are removed by giving them ``H⁻¹ = 0``.  Instances that do not converge within
``max_iter`` iterations are reported (``ok = False``) for the caller to solve one by one with
an exact active-set solver (:class:`~edsm_qp.qp.daqp_core.DAQPCore`).
"""

from __future__ import annotations

import numpy as np

from edsm_qp.constants import INACTIVE, KKT_TOL, REG, SOLVER_INF, TINY
from edsm_qp.qp.projection import ProjectionSpec

__all__ = ["linear_weights", "solve_batch_enum", "solve_batch_rows", "spd_solve"]

# the solvers' infinity, the complementarity / feasibility tolerance of the working-set
# update (normalised units) and the relative diagonal regularisation of the working-set
# systems (dependent active rows): edsm_qp.constants, shared with the compiled solve
_BIG = SOLVER_INF
_TOL = KKT_TOL
_REG = REG


#: primal-dual (all changes at once) iterations before switching to one change a step
#: **[our choice]**: on 10^4 random 2-D / 5-circle states 4 was faster than 8 or 12 (both
#: solvers; :func:`solve_batch_rows` on the cbfpy scenes: 4 / 8 / 15 gave 7.2 / 7.1 / 6.1
#: × 10^4 states/s)
PDAS_ITER = 4


def spd_solve(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Solve ``K`` small symmetric positive-definite systems ``A x = b`` (``(K, p, p)``,
    ``(K, p)``) by Gaussian elimination vectorised over ``K`` (no pivoting: SPD); for the
    sizes here (``p <= 2 (N + n)``) much faster than ``numpy.linalg.solve``'s per-matrix
    LAPACK calls."""
    if A.shape[0] < 32:  # few systems: LAPACK per matrix is cheaper than p² numpy calls
        return np.linalg.solve(A, b[:, :, None])[:, :, 0]
    A = A.copy()
    x = b.copy()
    p = A.shape[1]
    for j in range(p):
        piv = A[:, j, j]
        fac = A[:, j + 1 :, j] / piv[:, None]
        A[:, j + 1 :, j:] -= fac[:, :, None] * A[:, j, None, j:]
        x[:, j + 1 :] -= fac * x[:, j, None]
    for j in range(p - 1, -1, -1):
        x[:, j] = (x[:, j] - np.einsum("kq,kq->k", A[:, j, j + 1 :], x[:, j + 1 :])) / A[:, j, j]
    return x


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


def solve_batch_rows(
    spec: ProjectionSpec, r: np.ndarray, zl: np.ndarray, zu: np.ndarray, G: np.ndarray,
    b: np.ndarray, max_iter: int = 40,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    r"""The same ``K`` QPs as :func:`solve_batch`, with the slacks eliminated: systems of size
    ``N`` (rows) instead of ``2 (N + n)``.

    Each row is *inactive* (``λ_i = 0``, ``s_i = 0``), *tight* (``G_i δ = b_i``, ``s_i = 0``,
    ``0 <= λ_i <= ρ₁``) or *slackened* (``s_i = (λ_i − ρ₁)/ρ_s > 0``); each component is free
    or at a bound.  For a working set, stationarity ``W (δ − r) = Gᵀ λ + μ`` gives
    ``δ_F = r_F + W_F⁻¹ G_Fᵀ λ`` on the free components and the ``N × N`` system
    ``(G_{R,F} W_F⁻¹ G_{R,F}ᵀ + diag(slackened / ρ_s)) λ_R = b_R − G_{R,B} δ_B − G_{R,F} r_F
    + slackened · ρ₁/ρ_s`` on the tight and slackened rows ``R``.  The working set is updated
    by the primal-dual rule (a row enters where it is violated, leaves where ``λ_i < 0``,
    becomes slackened where ``λ_i > ρ₁`` and tight again where ``λ_i < ρ₁``; a component goes
    to a bound it passes and leaves it where its multiplier ``μ_j`` changes sign), for the
    first iterations all at once, then one change a step.  An instance whose working set
    repeats meets every KKT condition (to ``1e-11 (1 + ρ₁)``): its exact optimum.  Same
    arguments and returns as :func:`solve_batch`.
    """
    K, n = r.shape
    N = spec.n_rows
    w = spec.w
    rho_s = spec.slack_weight
    rho1 = linear_weights(spec, r, zl, zu)  # (K,)
    tol = _TOL * (1.0 + rho1)[:, None]
    fixed = np.isfinite(zl) & (zl == zu)
    live = b > INACTIVE
    bb = np.where(live, b, 0.0)
    z0 = np.minimum(np.maximum(np.where(fixed, zl, r), zl), zu)
    mode = np.where(live & (bb - np.einsum("kin,kn->ki", G, z0) > _TOL), 1, 0)  # 0 / 1 / 2
    side = np.where(fixed | (r <= zl), -1, np.where(r >= zu, 1, 0))  # -1 lower, +1 upper
    delta = z0.copy()
    iters = np.zeros(K, dtype=int)
    ok = np.zeros(K, dtype=bool)
    todo = np.arange(K)
    eyeN = np.eye(N)
    for it in range(max_iter):
        if todo.size == 0:
            break
        md, sd = mode[todo], side[todo]
        Gi, ri, rho1i, tl = G[todo], r[todo], rho1[todo], tol[todo]
        zli, zui = zl[todo], zu[todo]
        free = sd == 0
        dB = np.where(sd < 0, zli, np.where(sd > 0, zui, 0.0))
        Gf = Gi * (free / w)[:, None, :]
        M = np.einsum("kin,kjn->kij", Gi * free[:, None, :], Gf)
        inR = md > 0
        slk = md == 2
        M = M + eyeN * np.where(slk, 1.0 / rho_s, 0.0)[:, None, :]
        rhs = bb[todo] - np.einsum("kin,kn->ki", Gi, dB + np.where(free, ri, 0.0)) \
            + np.where(slk, rho1i[:, None] / rho_s, 0.0)
        RR = inR[:, :, None] & inR[:, None, :]
        sys0 = np.where(RR, M, 0.0) + eyeN * np.where(inR, 0.0, 1.0)[:, None, :]
        dg = np.abs(np.einsum("kii->ki", sys0)).max(axis=1)
        sys_ = sys0 + eyeN * (_REG * (1.0 + dg))[:, None, None]
        rh = np.where(inR, rhs, 0.0)
        lam = spd_solve(sys_, rh)
        lam += spd_solve(sys_, rh - np.einsum("kpq,kq->kp", sys0, lam))
        lam = np.where(inR, lam, 0.0)
        dl = np.where(free, ri + np.einsum("kin,ki->kn", Gf, lam), dB)
        s = np.where(slk, (lam - rho1i[:, None]) / rho_s, 0.0)
        g = np.einsum("kin,kn->ki", Gi, dl) + s - bb[todo]  # row residual (>= 0 feasible)
        mu = w * (dl - ri) - np.einsum("kin,ki->kn", Gi, lam)  # box multipliers
        # candidate changes and how strongly each is called for
        new_md = md.copy()
        v_md = np.zeros(md.shape)
        enter = live[todo] & (md == 0) & (g < -tl)
        leave = (md == 1) & (lam < -tl)
        to_slk = (md == 1) & (lam > rho1i[:, None] + tl)
        to_tgt = (md == 2) & (lam < rho1i[:, None] - tl)
        new_md[enter | to_slk] = np.where(enter, 1, 2)[enter | to_slk]
        new_md[leave] = 0
        new_md[to_tgt] = 1
        v_md[enter] = -g[enter]
        v_md[leave] = -lam[leave]
        v_md[to_slk] = (lam - rho1i[:, None])[to_slk]
        v_md[to_tgt] = (rho1i[:, None] - lam)[to_tgt]
        new_sd = sd.copy()
        v_sd = np.zeros(sd.shape)
        lo_hit = free & (dl < zli - tl)
        up_hit = free & (dl > zui + tl)
        lo_off = (sd < 0) & ~fixed[todo] & (mu < -tl)
        up_off = (sd > 0) & ~fixed[todo] & (mu > tl)
        new_sd[lo_hit] = -1
        new_sd[up_hit] = 1
        new_sd[lo_off | up_off] = 0
        v_sd[lo_hit] = (zli - dl)[lo_hit]
        v_sd[up_hit] = (dl - zui)[up_hit]
        v_sd[lo_off] = -mu[lo_off]
        v_sd[up_off] = mu[up_off]
        if it >= PDAS_ITER:  # one change a step: the most violated condition only
            allv = np.concatenate([v_md, v_sd], axis=1)
            j = allv.argmax(axis=1)
            keep_md = np.arange(N)[None, :] == j[:, None]
            keep_sd = np.arange(n)[None, :] == (j - N)[:, None]
            new_md = np.where(keep_md, new_md, md)
            new_sd = np.where(keep_sd, new_sd, sd)
        iters[todo] += 1
        delta[todo] = dl
        done = (new_md == md).all(axis=1) & (new_sd == sd).all(axis=1)
        mode[todo] = new_md
        side[todo] = new_sd
        ok[todo[done]] = True
        todo = todo[~done]
    return delta, ok, iters


#: Largest free dimension and row count that :func:`solve_batch_enum` takes (above them the
#: candidate working sets outnumber what one vectorised pass can hold).
ENUM_MAX_FREE = 2
ENUM_MAX_ROWS = 8
#: States per pass of :func:`solve_batch_enum` (bounds its memory: ``chunk × candidates``).
_ENUM_CHUNK = 4096
_ENUM_SETS: dict[tuple[int, int], list[tuple[np.ndarray, np.ndarray, np.ndarray]]] = {}


def _enum_sets(m: int, N: int) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Working sets with ``1 <= |R|`` tight rows and ``|R| + |B| <= m`` components at a bound,
    grouped by ``(|R|, |B|)``: ``R (C, |R|)`` rows, ``B (C, |B|)`` components, ``S (C, |B|)``
    sides (0 lower, 1 upper)."""
    from itertools import combinations, product

    key = (m, N)
    if key not in _ENUM_SETS:
        groups = []
        for nr in range(1, min(m, N) + 1):
            for nb in range(m - nr + 1):
                sets = [(R, B, S) for R in combinations(range(N), nr)
                        for B in combinations(range(m), nb) for S in product((0, 1), repeat=nb)]
                groups.append(tuple(np.array([c[i] for c in sets], dtype=np.intp).reshape(
                    len(sets), (nr, nb, nb)[i]) for i in range(3)))
        _ENUM_SETS[key] = groups  # type: ignore[assignment]
    return _ENUM_SETS[key]


def solve_batch_enum(
    spec: ProjectionSpec, r: np.ndarray, zl: np.ndarray, zu: np.ndarray, G: np.ndarray,
    b: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    r"""The QPs of :func:`solve_batch_rows` where at most :data:`ENUM_MAX_FREE` components are
    free, by trying every working set at once (no iteration).

    A working set without slackened rows — tight rows ``R`` (``G_R δ = b_R``) and components
    ``B`` at a bound — has the closed-form solution ``δ_F = r_F + W_F⁻¹ G_{R,F}ᵀ λ`` with
    ``(G_{R,F} W_F⁻¹ G_{R,F}ᵀ) λ = b_R − G_{R,B} δ_B − G_{R,F} r_F``.  A candidate that meets
    every row and bound, with ``0 <= λ <= ρ₁`` and the bound multipliers of the right sign,
    meets the KKT conditions of the slackened QP with ``s = 0`` (the slack's multiplier is
    ``ρ₁ − λ >= 0``), so it is the unique optimum (to ``1e-10`` in the normalised units).  The
    clipped reference (``R`` empty) is tried first.  States where no candidate qualifies — the
    optimum needs slack, or rows are degenerate — come back with ``ok = False`` for
    :func:`solve_batch_rows`.  Fixed components (``zl = zu``) must be the same in every
    instance.  Returns ``(δ (K, n), ok (K,))``.
    """
    K, n = r.shape
    N = G.shape[1]
    fixed = np.isfinite(zl) & (zl == zu)
    fx = fixed[0]
    free_c = np.flatnonzero(~fx)
    m = free_c.size
    if N > ENUM_MAX_ROWS or m > ENUM_MAX_FREE or not (fixed == fx).all():
        return np.minimum(np.maximum(r, zl), zu), np.zeros(K, dtype=bool)
    if K > _ENUM_CHUNK:
        parts = [solve_batch_enum(spec, r[a:a + _ENUM_CHUNK], zl[a:a + _ENUM_CHUNK],
                                  zu[a:a + _ENUM_CHUNK], G[a:a + _ENUM_CHUNK],
                                  b[a:a + _ENUM_CHUNK]) for a in range(0, K, _ENUM_CHUNK)]
        return np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts])
    w = np.asarray(spec.w, dtype=float)
    rho1 = linear_weights(spec, r, zl, zu)
    z0 = np.minimum(np.maximum(r, zl), zu)
    live = b > INACTIVE
    # rows with the fixed components moved to the right-hand side; absent rows never bind
    bb = np.where(live, b - np.einsum("kin,kn->ki", G[:, :, fx], z0[:, fx]), -_BIG)
    row_tol = 1e-10 * (1.0 + np.abs(np.where(live, bb, 0.0)))
    best = z0.copy()
    found = (np.einsum("kin,kn->ki", G, z0) >= np.where(live, b, -_BIG) - row_tol).all(axis=1)
    if m == 0:
        return best, found
    Gf = G[:, :, free_c]
    lo_f, hi_f, r_f, w_f = zl[:, free_c], zu[:, free_c], r[:, free_c], w[free_c]
    tol = 1e-10
    todo = np.flatnonzero(~found)
    for R, B, S in _enum_sets(m, N):
        if todo.size == 0:
            break
        C, nr = R.shape
        nb = B.shape[1]
        GA = Gf[todo][:, R]  # (k, C, nr, m)
        bA = bb[todo][:, R]  # (k, C, nr)
        rr = np.repeat(r_f[todo][:, None, :], C, axis=1)  # δ with the bound components set
        freemask = np.ones((C, m), dtype=bool)
        ok = np.all(live[todo][:, R], axis=-1)
        if nb:
            cc = np.arange(C)[:, None]
            freemask[cc, B] = False
            bnd = np.where(S == 0, lo_f[todo][:, B], hi_f[todo][:, B])  # (k, C, nb)
            ok &= np.isfinite(bnd).all(axis=-1)
            rr[:, cc, B] = np.where(np.isfinite(bnd), bnd, 0.0)
        invw = np.where(freemask, 1.0 / w_f, 0.0)  # (C, m)
        rhs = bA - np.einsum("kcim,kcm->kci", GA, rr)
        GW = GA * invw[None, :, None, :]
        M = np.einsum("kcim,kcjm->kcij", GW, GA)
        if nr == 1:
            d = M[..., 0, 0]
            ok &= d > 1e-12
            lam = (rhs[..., 0] / np.where(ok, d, 1.0))[..., None]
        else:  # nr == 2 (m <= 2)
            a, c2, e = M[..., 0, 0], M[..., 0, 1], M[..., 1, 1]
            det = a * e - c2 * c2
            ok &= det > 1e-12 * np.maximum(a * e, TINY)
            ds = np.where(ok, det, 1.0)
            lam = np.stack(((e * rhs[..., 0] - c2 * rhs[..., 1]) / ds,
                            (a * rhs[..., 1] - c2 * rhs[..., 0]) / ds), axis=-1)
        rt = rho1[todo][:, None, None]
        ok &= ((lam >= -tol) & (lam <= rt + tol * (1.0 + rt))).all(axis=-1)
        ki, ci = np.nonzero(ok)  # only the candidates that pass the dual test go on
        if ki.size == 0:
            continue
        lam_p = lam[ki, ci]
        dlt = rr[ki, ci] + np.einsum("pim,pi->pm", GW[ki, ci], lam_p)
        kt = todo[ki]
        good = ((dlt >= lo_f[kt] - tol) & (dlt <= hi_f[kt] + tol)).all(axis=-1)
        if nb:
            mu = w_f * (dlt - r_f[kt]) - np.einsum("pim,pi->pm", GA[ki, ci], lam_p)
            muB = np.take_along_axis(mu, B[ci], axis=1)
            good &= np.where(S[ci] == 0, muB >= -tol, muB <= tol).all(axis=-1)
        good &= (np.einsum("pjm,pm->pj", Gf[kt], dlt) >= bb[kt] - row_tol[kt]).all(axis=-1)
        ks = kt[good]
        best[np.ix_(ks, free_c)] = dlt[good]
        found[ks] = True
        todo = np.flatnonzero(~found)
    return best, found
