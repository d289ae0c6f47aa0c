r"""The paper's rule (``selection="nearest"``): this is the reference for §3 (EDSM) and §3b (The
paper's rule) of docs/mathematics.rst.

Of the obstacles within influence and approaching, the ``m`` nearest whose unit normals are
independent of each other and of the upper vectors (greedy, nearest first, Gram–Schmidt with
tolerance ``indep_tol``) are the normal rows of

.. math::  H = [\hat n_1; \dots; \hat n_m;\ \bar e_1; \dots; \bar e_l;\ e_1; \dots],\quad
           \Lambda = \mathrm{diag}(\xi_1 \dots \xi_m, 1 \dots 1, \eta \dots \eta),\quad
           \dot x = H^{-1} (\Lambda H f + c)

with ``c_i = -(1 - ξ_i) ∂_t h_i / |n_i|`` on the normal rows and, for moving obstacles, the free
rows scaling the velocity relative to the nearest selected obstacle.

* :func:`reference` — the explicit form: the selection above, an explicit free basis (SVD,
  oriented by ``det H > 0`` with the normals in index order; biased rows ``t + β n̄``) and one
  linear solve with ``H`` per state.  It is what :meth:`EDSM.reference <edsm_qp.EDSM.reference>`,
  :meth:`~edsm_qp.EDSM.rows` and :meth:`~edsm_qp.EDSM.diagnostics` use.
* :func:`one` (one state) and :func:`batch` (``K`` states) are the fast paths of
  :meth:`EDSM.modulate <edsm_qp.EDSM.modulate>`: no free basis is formed (the free block is
  ``η I``: ``ẋ = η P_T f + Qᵀ z`` with a small triangular system for ``z``), and the one-row case
  ``l = 0, m = 1`` in closed form.  :func:`run` with ``matrix=True`` also forms ``G = H⁻¹ Λ H``.

:data:`PATHS` names every path; ``tests/test_paths_modulation.py`` holds each equal to
:func:`reference`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .._validate import FloatArray
from ..constants import GRAD_EPS, TINY
from .common import (
    Settings,
    bias_direction_rows,
    orthogonal_residual,
    unit_normals,
)
from .safe import SCALE_HI, SCALE_LO, exponents, unscale

__all__ = ["GRAD_HI", "PATHS", "Work", "batch", "one", "ordinary", "reference", "run",
           "tame_rows"]

#: Largest gradient the single-state paths take as it is (**[our choice]**): with
#: ``|∂h/∂x|_F <= 2^200`` (all rows together) and ``|f|`` in ``[SCALE_LO, SCALE_HI]`` no
#: product of the rule overflows.  Past it (a tiny obstacle seen from far away) the batch
#: path answers, with the gradient rows scaled by a power of two (:func:`tame_rows`).
GRAD_HI = 2.0**200


def ordinary(G: FloatArray, f: FloatArray) -> bool:
    """Whether one state's gradients ``G (N, n)`` and nominal ``f (n,)`` are of ordinary
    scale: ``|G|_F <= GRAD_HI`` and ``|f|`` in ``[SCALE_LO, SCALE_HI]`` (or ``f = 0``).  Cheap
    (``math.hypot``: no numpy warning, ``inf`` on overflow); where it is False the scale-safe
    batch path answers."""
    if not math.hypot(*G.ravel().tolist()) <= GRAD_HI:
        return False
    fn = math.hypot(*f.tolist())
    return SCALE_LO <= fn <= SCALE_HI or fn == 0.0


def tame_rows(G: FloatArray, Ht: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Gradient rows ``G (..., N, n)`` with an entry past :data:`GRAD_HI`, and their
    ``∂_t h`` ``Ht (..., N)``, multiplied by the power of two ``2^-k`` that brings the row's
    largest entry into ``[1/2, 1)`` (exact).  The rules read a gradient only through its
    direction ``n̂ = n/|n|``, ``∂_t h/|n|`` and the sign of ``n^\top f + ∂_t h``, all
    unchanged by a common positive factor; this only removes the overflow of ``|n|²`` and
    ``n^\top f``.  Returns the inputs themselves when no row is that large."""
    gm = np.abs(G).max(axis=-1)
    big = ~(gm <= GRAD_HI)
    if not big.any():
        return G, Ht
    k = np.where(big, np.frexp(gm)[1], 0)
    return np.ldexp(G, -k[..., None]), np.ldexp(Ht, -k)


@dataclass
class Work:
    """Intermediate arrays of one batched evaluation of the paper's rule.

    ``sel (K, m)`` holds the selected obstacles (nearest first, -1 past ``nsel``); ``G`` and
    ``Hm`` are formed only when asked for (``matrix``, ``explicit``).
    """

    H: FloatArray
    xi: FloatArray
    approaching: NDArray[np.bool_]
    influence: NDArray[np.bool_]
    sel: Any
    nsel: Any
    dependent: NDArray[np.bool_]
    unreachable: NDArray[np.bool_]
    zero_grad: NDArray[np.bool_]
    eta: FloatArray
    Y: FloatArray
    G: FloatArray | None
    Hm: FloatArray | None


# -- one state: the hot path -------------------------------------------------------------------
def one(st: Settings, x: FloatArray, f: FloatArray, t: float) -> FloatArray:
    """One state; the mathematics of :func:`reference` (tested equal), no explicit ``H``."""
    if st.beta is not None:
        return run(st, x[None, :], f[None, :], t, matrix=False).Y[0]
    oset = st.oset
    h, G, ht = oset.evaluate_one(x, t)
    if not ordinary(G, f):  # extreme scale: the batch path scales f and the gradients
        return run(st, x[None, :], f[None, :], t, matrix=False).Y[0]
    gn2 = (G * G).sum(axis=1)
    if not gn2.min() > GRAD_EPS * GRAD_EPS:  # vanishing gradient: the batch path's fallback
        return run(st, x[None, :], f[None, :], t, matrix=False).Y[0]
    free_term = st.free_term
    raw = G @ f + ht if free_term else G @ f
    sc = st.scaling
    xi = sc.xi_fn(np.maximum(h, 0.0))
    idx = np.flatnonzero((raw < 0.0) & (xi < 1.0 - st.influence_eps))
    if idx.size == 0:
        return f.copy()
    gn = np.sqrt(gn2)
    two_minus = sc.eta_is_two_minus_xi
    l = len(st.upper)
    n = st.dim
    if idx.size > 1 and not (l == 0 and st.m == 1):
        idx = idx[np.argsort(h[idx], kind="stable")]
    if l == 0 and st.m == 1:
        i = int(idx[np.argmin(h[idx])]) if idx.size > 1 else int(idx[0])
        gi = float(gn[i])
        v = G[i] / gi
        vf = float(v @ f)
        xi_i = float(xi[i])
        b = xi_i * vf - (1.0 - xi_i) * float(ht[i]) / gi
        eta = 2.0 - xi_i if two_minus else float(sc.eta_fn(np.array([max(float(h[i]), 0.0)]))[0])
        y = eta * (f - vf * v) + b * v
        if free_term:  # free rows: relative velocity scaled too
            co = oset.velocities(t, i, v, ht[i] / gn[i])
            y += (1.0 - eta) * (co - float(v @ co) * v)
        return y
    nh = G / gn[:, None]
    Q = np.zeros((n, n))
    A = np.zeros((n, n))
    bvec = np.zeros(n)
    if l:
        Q[:l] = st.EU
        A[:l] = st.EU
        bvec[:l] = f[list(st.upper)]
    q = l
    first = -1
    taken = 0
    for i in idx.tolist():
        v = nh[i]
        if q:
            r = orthogonal_residual(Q[:q], v)
            rn = float(np.sqrt(r @ r))
        else:
            r, rn = v, 1.0
        if rn <= st.indep_tol:
            continue
        Q[q] = r / rn
        A[q] = v
        xi_i = float(xi[i])
        bvec[q] = xi_i * float(v @ f) - (1.0 - xi_i) * float(ht[i]) / float(gn[i])
        if first < 0:
            first = int(i)
        q += 1
        taken += 1
        if taken == st.m:
            break
    if first < 0:
        return f.copy()
    Qq = Q[:q]
    L = A[:q] @ Qq.T
    z = np.linalg.solve(L, bvec[:q]) if q > 1 else bvec[:1] / L[0, 0]
    eta = 2.0 - float(xi[first]) if two_minus else float(
        sc.eta_fn(np.array([max(float(h[first]), 0.0)]))[0])
    y = eta * (f - (Qq @ f) @ Qq) + z @ Qq
    if free_term:
        co = oset.velocities(t, first, nh[first], ht[first] / gn[first])
        y += (1.0 - eta) * (co - (Qq @ co) @ Qq)
    return y


# -- batches -----------------------------------------------------------------------------------
def run(
    st: Settings, X: FloatArray, F: FloatArray, t: float, *, matrix: bool,
    explicit: bool = False, inv: FloatArray | None = None,
) -> Work:
    """``K`` states: select the rows, then solve grouped by the number of normal rows.

    ``explicit=True`` is :func:`reference` (explicit ``H``, also stored in ``Work.Hm``);
    otherwise the fast solve.  ``matrix=True`` also forms ``G = H⁻¹ Λ H`` (``Work.G``).

    Scale-safe (**[our choice]**, as the safe rule, :mod:`edsm_qp.modulation.safe`): the rule
    is homogeneous of degree one in ``(f, ∂_t h, ċ)``, so a row whose ``|f|`` lies outside
    ``[SCALE_LO, SCALE_HI]`` is computed with ``f`` multiplied by a power of two ``inv``
    (internal argument; ``∂_t h`` and the obstacle velocities scaled alike) and the answer
    scaled back (shrunk along its direction to ``SATURATE`` past the float range); gradient
    rows past :data:`GRAD_HI` are scaled by :func:`tame_rows`.
    """
    if inv is None:
        e = exponents(F)
        if e.any():
            w = run(st, X, np.ldexp(F, -e[:, None]), t, matrix=matrix, explicit=explicit,
                    inv=np.ldexp(1.0, -e))
            w.Y = unscale(w.Y, e)[0]
            return w
    K, n = X.shape
    l = len(st.upper)
    oset = st.oset
    Hh, Gr, Ht = oset.evaluate_batch(X, t)
    Gr, Ht = tame_rows(Gr, Ht)
    Ht0 = Ht  # ∂_t h in the caller's units (the obstacle velocities)
    if inv is not None:
        Ht = Ht * inv[:, None]
    gn2 = np.einsum("kij,kij->ki", Gr, Gr)
    zero_grad = ~(gn2 > GRAD_EPS * GRAD_EPS)
    nhat: FloatArray | None
    if zero_grad.any():
        nhat, gnorm, zero_grad = unit_normals(oset, Gr)
        rate = np.einsum("kij,kj->ki", nhat, F) + Ht / gnorm
    else:  # same sign as the normalised rate; normals formed only where needed
        nhat, gnorm = None, np.sqrt(gn2)
        rate = np.einsum("kij,kj->ki", Gr, F) + Ht
    xi = st.scaling.xi(Hh)
    approaching = rate < 0.0
    influence = xi < 1.0 - st.influence_eps
    cand = approaching & influence

    w = Work(
        H=Hh, xi=xi, approaching=approaching, influence=influence,
        sel=np.full((K, st.m), -1, dtype=int), nsel=np.zeros(K, dtype=int),
        dependent=np.zeros(Hh.shape, dtype=bool), unreachable=np.zeros(Hh.shape, dtype=bool),
        zero_grad=zero_grad, eta=np.ones(K), Y=F.copy(),
        G=np.broadcast_to(np.eye(n), (K, n, n)).copy() if matrix else None,
        Hm=np.broadcast_to(np.eye(n), (K, n, n)).copy() if explicit else None,
    )
    ncand = cand.sum(axis=1)
    if not np.any(ncand):
        return w

    if st.m == 1 and l == 0:
        # one row, nothing to be independent of: the nearest candidate (ties: lowest index)
        ks = np.flatnonzero(ncand > 0)
        i0 = np.argmin(np.where(cand[ks], Hh[ks], np.inf), axis=1)
        w.sel[ks, 0] = i0
        w.nsel[ks] = 1
        g0 = gnorm[ks, i0]
        v = nhat[ks, i0] if nhat is not None else Gr[ks, i0] / g0[:, None]
        if not (matrix or explicit or st.beta is not None):
            x0 = xi[ks, i0]
            ht0 = Ht[ks, i0]
            eta = 2.0 - x0 if st.scaling.eta_is_two_minus_xi else st.scaling.eta(Hh[ks, i0])
            Co = _velocities(st, t, i0, v, Ht0[ks, i0] / g0, inv, ks) if st.free_term else None
            w.Y[ks] = _one_row(v, F[ks], x0, -(1.0 - x0) * ht0 / g0, eta, Co)
            w.eta[ks] = eta
            return w
        Q = np.zeros((K, 1, n))
        Q[ks, 0] = v
        _solve(st, w, ks, 1, Q, Q, gnorm, Ht, F, t, matrix, explicit, Ht0, inv)
        return w
    if nhat is None:
        nhat = Gr / gnorm[..., None]
    Q, A = _select(st, w, cand, ncand, nhat)
    for s in range(1, st.m + 1):
        ks = np.flatnonzero(w.nsel == s)
        if ks.size:
            _solve(st, w, ks, s, Q, A, gnorm, Ht, F, t, matrix, explicit, Ht0, inv)
    return w


def _velocities(
    st: Settings, t: float, i: Any, nh: FloatArray, rate: FloatArray, inv: FloatArray | None,
    ks: Any,
) -> FloatArray:
    """The obstacles' velocities (``rate = ∂_t h / |n|`` in the caller's units), in the units
    of the scaled rows ``ks`` (``inv``, :func:`run`)."""
    co = st.oset.velocities(t, i, nh, rate)
    return co if inv is None else co * inv[ks, None]


def _select(
    st: Settings, w: Work, cand: NDArray[np.bool_], ncand: Any, nhat: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Greedy selection, nearest first, with independence (Gram–Schmidt); fills ``w.sel``,
    ``w.nsel``, ``w.dependent``, ``w.unreachable``.  Returns ``Q`` (orthonormal rows spanning
    the chosen rows) and ``A`` (the chosen rows: upper vectors, then unit normals)."""
    K, _, n = nhat.shape
    l = len(st.upper)
    key = np.where(cand, w.H, np.inf)
    order = np.argsort(key, axis=1, kind="stable")
    Q = np.zeros((K, n, n))
    A = np.zeros((K, n, n))
    if l:
        Q[:, :l] = st.EU
        A[:, :l] = st.EU
    q = np.full(K, l)
    rows_k = np.arange(K)
    target = np.minimum(ncand, st.m)
    for j in range(int(ncand.max())):
        idx = order[:, j]
        valid = cand[rows_k, idx] & (w.nsel < st.m)
        if not np.any(valid):
            if np.all(w.nsel >= target):
                break
            continue
        v = nhat[rows_k, idx]
        if j == 0 and l == 0:
            r, rn = v, np.ones(K)
        else:
            r = orthogonal_residual(Q, v)
            rn = np.sqrt(np.einsum("kn,kn->k", r, r))
        acc = valid & (rn > st.indep_tol)
        rej = valid & ~acc
        if np.any(rej):
            w.dependent[rows_k[rej], idx[rej]] = True
            if l:
                vu = v[rej]
                ru = vu - (vu @ st.EU.T) @ st.EU
                in_upper = np.sqrt(np.einsum("kn,kn->k", ru, ru)) <= st.indep_tol
                kr = rows_k[rej][in_upper]
                w.unreachable[kr, idx[rej][in_upper]] = True
                w.dependent[kr, idx[rej][in_upper]] = False
        if np.any(acc):
            ka = rows_k[acc]
            Q[ka, q[acc]] = r[acc] / rn[acc, None]
            A[ka, q[acc]] = v[acc]
            w.sel[ka, w.nsel[acc]] = idx[acc]
            w.nsel[acc] += 1
            q[acc] += 1
    return Q, A


def _one_row(
    v: FloatArray, Fk: FloatArray, xi: FloatArray, c: FloatArray, eta: FloatArray,
    Co: FloatArray | None,
) -> FloatArray:
    """One orthonormal row ``v`` (``l = 0``, one obstacle), ``K`` states:
    ``ẋ = η (f - (v·f) v) + (ξ v·f + c) v`` (+ ``(1 - η) P_T ċ`` for moving obstacles)."""
    vf = np.einsum("kn,kn->k", v, Fk)
    Yk = eta[:, None] * Fk + (xi * vf + c - eta * vf)[:, None] * v
    if Co is not None:
        Yk += (1.0 - eta)[:, None] * (Co - np.einsum("kn,kn->k", v, Co)[:, None] * v)
    return Yk


def _solve(
    st: Settings, w: Work, ks: Any, s: int, Q: FloatArray, A: FloatArray, gnorm: FloatArray,
    Ht: FloatArray, F: FloatArray, t: float, matrix: bool, explicit: bool,
    Ht0: FloatArray, inv: FloatArray | None,
) -> None:
    """States ``ks`` with ``s`` normal rows: rows ``[ē; n̂_sel]`` of ``A`` with orthonormal
    span ``Q``; the free space is the complement.  Fills ``w.Y`` (and ``w.G``, ``w.Hm``)."""
    n = st.dim
    l = len(st.upper)
    qd = l + s
    idx = w.sel[ks, :s]
    kk = ks[:, None]
    Qk = Q[ks, :qd]  # (Kg, qd, n)
    Ak = A[ks, :qd]
    Fk = F[ks]
    lam = np.ones((ks.size, qd))
    lam[:, l:] = w.xi[kk, idx]
    c = np.zeros((ks.size, qd))
    c[:, l:] = -(1.0 - lam[:, l:]) * Ht[kk, idx] / gnorm[kk, idx]
    eta = st.scaling.eta(w.H[ks, idx[:, 0]]) if qd < n else np.ones(ks.size)
    w.eta[ks] = eta
    i0 = idx[:, 0]
    # free rows scale the velocity relative to the nearest selected obstacle (moving sets)
    moving = st.free_term and qd < n
    Co = (_velocities(st, t, i0, A[ks, l], Ht0[ks, i0] / gnorm[ks, i0], inv, ks)
          if moving else None)
    if explicit:
        Yk = _solve_explicit(st, w, ks, idx, Qk, Ak, Fk, lam, c, eta, Co, matrix)
    elif st.beta is None and qd == 1 and not matrix:
        Yk = _one_row(Qk[:, 0], Fk, lam[:, 0], c[:, 0], eta, Co)
    else:
        Yk = _solve_implicit(st, w, ks, idx, Qk, Ak, Fk, lam, c, eta, Co, matrix)
    bad = ~np.all(np.isfinite(Yk), axis=1)
    if np.any(bad):  # cannot happen with indep_tol > 0; keep the nominal, never NaN
        Yk[bad] = Fk[bad]
    w.Y[ks] = Yk


def _solve_implicit(
    st: Settings, w: Work, ks: Any, idx: Any, Qk: FloatArray, Ak: FloatArray, Fk: FloatArray,
    lam: FloatArray, c: FloatArray, eta: FloatArray, Co: FloatArray | None, matrix: bool,
) -> FloatArray:
    """``H⁻¹ (Λ H f + c)`` without forming the free basis: the free block is ``η I``, so
    ``ẋ = η P_T f + Qᵀ z`` with ``(A Qᵀ) z = Λ A f + c`` (``A Qᵀ`` lower triangular)."""
    n = st.dim
    l = len(st.upper)
    qd = Qk.shape[1]
    L = np.einsum("kab,kcb->kac", Ak, Qk)
    b = lam * np.einsum("kab,kb->ka", Ak, Fk) + c
    z = b / L[:, 0, :1] if qd == 1 else np.linalg.solve(L, b[..., None])[..., 0]
    Pf = Fk - np.einsum("kq,kqn->kn", np.einsum("kqn,kn->kq", Qk, Fk), Qk)
    Yk = eta[:, None] * Pf + np.einsum("kq,kqn->kn", z, Qk)
    if Co is not None:
        Pc = Co - np.einsum("kq,kqn->kn", np.einsum("kqn,kn->kq", Qk, Co), Qk)
        Yk += (1.0 - eta)[:, None] * Pc
    G = w.G
    if matrix and G is not None:
        Linv_lam_A = np.linalg.solve(L, lam[..., None] * Ak)
        P = np.eye(n) - np.einsum("kqa,kqb->kab", Qk, Qk)
        G[ks] = eta[:, None, None] * P + np.einsum("kqa,kqb->kab", Qk, Linv_lam_A)
    if st.beta is not None and qd < n:
        # biased free vectors: y = y0 + B d, B = β(η n̄ᵀ(f - ċ) + n̄ᵀċ - n̄ᵀ y0)
        d = bias_direction_rows(st, Qk, Ak[:, l:], idx)
        nb = Ak[:, l:].sum(axis=1)
        nb /= np.maximum(np.linalg.norm(nb, axis=1, keepdims=True), TINY)
        nco = np.einsum("kn,kn->k", nb, Co) if Co is not None else 0.0
        B = st.beta * (
            eta * np.einsum("kn,kn->k", nb, Fk) + (1.0 - eta) * nco
            - np.einsum("kn,kn->k", nb, Yk)
        )
        if matrix and G is not None:
            G0 = G[ks]
            row = eta[:, None] * nb - np.einsum("kab,ka->kb", G0, nb)
            G[ks] = G0 + st.beta * np.einsum("ka,kb->kab", d, row)
        Yk = Yk + B[:, None] * d
    return Yk


def _solve_explicit(
    st: Settings, w: Work, ks: Any, idx: Any, Qk: FloatArray, Ak: FloatArray, Fk: FloatArray,
    lam: FloatArray, c: FloatArray, eta: FloatArray, Co: FloatArray | None, matrix: bool,
) -> FloatArray:
    """The reference solve: ``H = [n̂_sel; ē; e]`` with an explicit free basis, one solve."""
    n = st.dim
    l = len(st.upper)
    qd = Qk.shape[1]
    s = qd - l
    r = n - qd
    Nrows = Ak[:, l:]
    parts = [Nrows, Ak[:, :l]]
    if r:
        _, _, Vt = np.linalg.svd(Qk, full_matrices=True)
        T = Vt[:, qd:, :].copy()
        # deterministic orientation [our choice]: det H > 0, normals in index order
        perm = np.argsort(idx, axis=1)
        Hdet = np.concatenate(
            [np.take_along_axis(Nrows, perm[..., None], axis=1), Ak[:, :l], T], axis=1
        )
        T[np.linalg.det(Hdet) < 0.0, -1] *= -1.0
        if st.beta is not None:
            nb = Nrows.sum(axis=1)
            nb /= np.maximum(np.linalg.norm(nb, axis=1, keepdims=True), TINY)
            if r == 1:
                T = T + st.beta * nb[:, None, :]
            else:  # first free row along d = P_T s, the others orthogonal to it
                d = bias_direction_rows(st, Qk, Nrows, idx)
                dn = np.linalg.norm(d, axis=1)
                use = dn > GRAD_EPS
                dh = d / np.where(use, dn, 1.0)[:, None]
                T2 = T - np.einsum("kr,kn->krn", np.einsum("krn,kn->kr", T, dh), dh)
                _, _, V2 = np.linalg.svd(T2, full_matrices=False)
                Tb = np.concatenate(
                    [(dh + st.beta * dn[:, None] * nb)[:, None, :], V2[:, : r - 1]], axis=1)
                T = np.where(use[:, None, None], Tb, T)
        parts.append(T)
    Hm = np.concatenate(parts, axis=1)
    lam_full = np.concatenate([lam[:, l:], lam[:, :l], np.repeat(eta[:, None], r, 1)], 1)
    c_full = np.concatenate([c[:, l:], np.zeros((ks.size, n - s))], axis=1)
    rhs = lam_full * np.einsum("kij,kj->ki", Hm, Fk) + c_full
    if Co is not None and r:
        rhs[:, qd:] += (1.0 - eta)[:, None] * np.einsum("kij,kj->ki", Hm[:, qd:], Co)
    Yk = np.linalg.solve(Hm, rhs[..., None])[..., 0]
    if matrix and w.G is not None:
        w.G[ks] = np.linalg.solve(Hm, lam_full[..., None] * Hm)
    if w.Hm is not None:
        w.Hm[ks] = Hm
    return Yk


# -- the paths, by name ------------------------------------------------------------------------
def reference(st: Settings, X: FloatArray, F: FloatArray, t: float) -> FloatArray:
    """The paper's rule for ``K`` states ``(K, n)`` by the explicit form (see module docstring)."""
    return run(st, X, F, t, matrix=False, explicit=True).Y


def batch(st: Settings, X: FloatArray, F: FloatArray, t: float) -> FloatArray:
    """The fast batch path of :meth:`EDSM.modulate <edsm_qp.EDSM.modulate>` ``(K, n)``."""
    return run(st, X, F, t, matrix=False).Y


def _one_path(st: Settings, X: FloatArray, F: FloatArray, t: float) -> FloatArray:
    """Adapter: :func:`one` state by state."""
    return np.array([one(st, x, f, t) for x, f in zip(X, F)]).reshape(X.shape)


def _matrix_path(st: Settings, X: FloatArray, F: FloatArray, t: float) -> FloatArray:
    """Adapter: the solve of :meth:`EDSM.matrix <edsm_qp.EDSM.matrix>` (``matrix=True``: the
    triangular solve also for one row; ``G f`` itself equals it for static obstacles)."""
    return run(st, X, F, t, matrix=True).Y


#: Every path of the paper's rule, by name: ``(settings, X (K, n), F (K, n), t) -> (K, n)``.
PATHS: dict[str, Callable[[Settings, FloatArray, FloatArray, float], FloatArray]] = {
    "reference": reference,
    "one": _one_path,
    "batch": batch,
    "matrix": _matrix_path,
}
