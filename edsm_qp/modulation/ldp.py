r"""Least-distance projection onto half-spaces (exact): this is the reference for the safety
completion, step (c) of §3b (Many obstacles: the safe rule) of docs/mathematics.rst.

The safe EDSM rule ends with a *safety completion*: the smallest change ``δ`` of the modulated
velocity that meets every obstacle's rate bound, ``min ½|δ|²  s.t.  G δ >= c``.  This is
Lawson & Hanson's *least distance programming* (LDP, *Solving Least Squares Problems*, 1974,
ch. 23), solved exactly through one non-negative least-squares problem:

.. math::  \min_{u \ge 0} \| E u - e \|, \qquad E = \begin{bmatrix} G^\top \\ c^\top
           \end{bmatrix},\ e = [0, \dots, 0, 1]^\top,\qquad
           r = E u - e,\ \ \delta = -r_{1:n} / r_{n+1}

(``r = 0`` means the half-spaces have no common point).  :func:`ldp` is the reference (one
problem, :func:`scipy.optimize.nnls`); :func:`ldp_batch` is the fast path for ``K`` small problems
at once (every candidate active set tried, vectorised).  :data:`PATHS` names both;
``tests/test_paths_modulation.py`` holds them equal.  scipy is imported on first use only (not
when ``edsm_qp`` is imported, and not on the hot path, where :func:`ldp_batch` answers).
"""

from __future__ import annotations

from collections.abc import Callable
from itertools import combinations
from math import comb

import numpy as np
from numpy.typing import NDArray

from .._validate import FloatArray
from ..constants import TINY

__all__ = ["PATHS", "ldp", "ldp_batch", "n_candidates", "nnls"]

#: Slack weight of the infeasible case: violation costs this many times more than change.
SLACK_WEIGHT = 1e3

#: Tolerance of the enumeration: a candidate active set is used when its Gram determinant is
#: above this times the product of its row norms² and its multipliers are above ``-ENUM_TOL``.
ENUM_TOL = 1e-12


def nnls(E: FloatArray, e: FloatArray) -> FloatArray:
    """Non-negative least squares ``argmin_{u>=0} |E u - e|``: :func:`scipy.optimize.nnls`."""
    from scipy.optimize import nnls as scipy_nnls

    return np.asarray(scipy_nnls(E, e)[0], dtype=float)


def ldp(G: FloatArray, c: FloatArray) -> tuple[FloatArray, bool]:
    """``argmin ½|δ|² s.t. G δ >= c`` — returns ``(δ, feasible)``.

    Exact (active set) when the half-spaces intersect; otherwise ``feasible`` is False and ``δ``
    minimises ``|δ|² + 1e3 |σ|²`` over ``G δ + σ >= c`` (the least violation, always defined).
    Where round-off at extreme scales defeats the check of that slack problem (always feasible in
    exact arithmetic), its unchecked NNLS answer is returned, still with ``feasible = False``
    (zero if that is not finite) **[our choice]**: a status, never an exception.
    """
    p, n = G.shape
    if p == 0 or np.all(c <= 0.0):
        return np.zeros(n), True
    delta = _ldp_exact(G, c)
    if delta is not None:
        return delta, True
    Ga = np.concatenate([G, np.eye(p) / np.sqrt(SLACK_WEIGHT)], axis=1)
    da = _ldp_exact(Ga, c)
    if da is None:
        da = _ldp_exact(Ga, c, check=False)
    return (da[:n] if da is not None else np.zeros(n)), False


def _ldp_exact(G: FloatArray, c: FloatArray, check: bool = True) -> FloatArray | None:
    """The LDP answer through NNLS, or ``None`` where the half-spaces do not intersect (with
    ``check=False``: the unchecked answer, ``None`` only if it is not finite)."""
    p, n = G.shape
    s = max(float(np.abs(G).max()), float(c.max()), TINY)  # the bounds that bind: c > 0
    Gs, cs = G / s, c / s  # same solution; keeps NNLS well scaled
    E = np.concatenate([Gs.T, cs[None, :]], axis=0)
    e = np.zeros(n + 1)
    e[n] = 1.0
    u = nnls(E, e)
    r = E @ u - e
    if not check:
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            delta = -r[:n] / r[n]
        return delta if np.all(np.isfinite(delta)) else None
    if not abs(r[n]) > 1e-10:
        return None
    delta = -r[:n] / r[n]
    # round-off of δ grows like eps / |r_n| (|r_n| small: the bounds barely intersect)
    tol = 1e-9 * (1.0 + np.abs(cs)) + 1e-13 / abs(r[n])
    if np.any(Gs @ delta < cs - tol):
        return None
    return delta


_COMBOS: dict[tuple[int, int], NDArray[np.intp]] = {}


def _combos(p: int, s: int) -> NDArray[np.intp]:
    key = (p, s)
    if key not in _COMBOS:
        _COMBOS[key] = np.array(list(combinations(range(p), s)), dtype=np.intp).reshape(-1, s)
    return _COMBOS[key]


def n_candidates(p: int, r: int) -> int:
    """Active sets the enumeration of :func:`ldp_batch` tries: ``Σ_{s<=r} C(p, s)``."""
    return sum(comb(p, s) for s in range(1, min(r, p) + 1))


def ldp_batch(G: FloatArray, c: FloatArray, rank: int) -> tuple[FloatArray, NDArray[np.bool_]]:
    """:func:`ldp` for ``K`` problems at once: ``G (K, p, n)``, ``c (K, p)`` -> ``(δ, feasible)``.

    ``rank`` bounds the rank of every ``G`` (the lower-part dimension).  The unique optimum has
    an active set of at most ``rank`` independent rows with non-negative multipliers (KKT and
    Carathéodory), so for small problems every such set is tried at once, vectorised: the
    feasible candidate of least norm is the exact answer.  Rows with ``c = -inf`` are absent.
    Large problems (more than 4096 candidate sets) and infeasible ones go to :func:`ldp`.
    """
    K, p, n = G.shape
    out = np.zeros((K, n))
    feasible = np.ones(K, dtype=bool)
    need = np.any(c > 0.0, axis=1)
    ks = np.flatnonzero(need)
    if ks.size == 0:
        return out, feasible
    # keep only the rows that are present (finite c), packed to the left
    present = np.isfinite(c[ks])
    p_eff = int(present.sum(axis=1).max())
    if p_eff < p:
        order = np.argsort(~present, axis=1, kind="stable")[:, :p_eff]
        G = G[ks[:, None], order]
        c = np.take_along_axis(c[ks], order, axis=1)
        sub_out, sub_feas = ldp_batch(G, c, rank)
        out[ks], feasible[ks] = sub_out, sub_feas
        return out, feasible
    if n_candidates(p, rank) > 4096:
        for k in ks:
            rows = np.isfinite(c[k])
            out[k], feasible[k] = ldp(G[k][rows], c[k][rows])
        return out, feasible
    Gk, ck = G[ks], np.where(np.isfinite(c[ks]), c[ks], -1e300)
    scale = np.maximum(np.abs(Gk).max(axis=(1, 2)), np.maximum(ck, 0.0).max(1))  # c > 0 binds
    scale = np.where(scale > 0.0, scale, 1.0)
    Gs, cs = Gk / scale[:, None, None], ck / scale[:, None]
    tol = 1e-9 * (1.0 + np.abs(np.where(cs > -1e299, cs, 0.0)))
    best = np.full(ks.size, np.inf)
    bestd = np.zeros((ks.size, n))
    for s in range(1, min(rank, p) + 1):
        cmb = _combos(p, s)  # (C, s)
        GA = Gs[:, cmb]  # (k, C, s, n)
        cA = cs[:, cmb]  # (k, C, s)
        M = np.einsum("kcin,kcjn->kcij", GA, GA)
        det = np.linalg.det(M)
        gram = np.einsum("kcin,kcin->kci", GA, GA).prod(axis=-1)
        ok = (det > ENUM_TOL * np.maximum(gram, TINY)) & np.all(cA > -1e299, axis=-1)
        Msafe = np.where(ok[..., None, None], M, np.eye(s))
        lam = np.linalg.solve(Msafe, np.where(ok[..., None], cA, 0.0)[..., None])[..., 0]
        ok &= np.all(lam >= -ENUM_TOL, axis=-1)
        D = np.einsum("kci,kcin->kcn", lam, GA)
        ok &= np.all(np.einsum("kpn,kcn->kcp", Gs, D) >= cs[:, None, :] - tol[:, None, :],
                     axis=-1)
        nrm = np.where(ok, np.einsum("kcn,kcn->kc", D, D), np.inf)
        j = np.argmin(nrm, axis=1)
        v = nrm[np.arange(ks.size), j]
        better = v < best
        best = np.where(better, v, best)
        bestd[better] = D[np.arange(ks.size), j][better]
    found = np.isfinite(best)
    out[ks[found]] = bestd[found]
    for i in np.flatnonzero(~found):  # no exact candidate: incompatible bounds (or round-off)
        k = ks[i]
        rows = np.isfinite(c[k])
        out[k], feasible[k] = ldp(G[k][rows], c[k][rows])
    return out, feasible


# -- the paths, by name ------------------------------------------------------------------------
def _reference_path(
    G: FloatArray, c: FloatArray, rank: int
) -> tuple[FloatArray, NDArray[np.bool_]]:
    """Adapter: :func:`ldp` problem by problem (rows with ``c = -inf`` absent)."""
    K, _, n = G.shape
    out = np.zeros((K, n))
    feasible = np.ones(K, dtype=bool)
    for k in range(K):
        rows = np.isfinite(c[k])
        out[k], feasible[k] = ldp(G[k][rows], c[k][rows])
    return out, feasible


#: Both paths of the least-distance projection, by name:
#: ``(G (K, p, n), c (K, p), rank) -> (δ (K, n), feasible (K,))``.
PATHS: dict[str, Callable[[FloatArray, FloatArray, int], tuple[FloatArray, NDArray[np.bool_]]]] = {
    "reference": _reference_path,
    "enumeration": ldp_batch,
}
