r"""The normalised QP of one filter call: the reference normalisation, its fast paths, ``PATHS``.

A :class:`~edsm_qp.qp.filter.SafetyFilter` call solves its projection QP
(:class:`ProjectionData`: reference, box, unit-normal rows) in the correction
``δ = (z − z₀)/σ`` with ``z₀ = clip(r, zl, zu)`` and ``σ = max_i (b_i − G_i z₀)`` (the filter's
Notes, **[our choice]**).  :func:`normalise` is the plain reference of that step; the filter
does it by one of the fast paths below, each held equal to the reference by name in
``tests/test_paths_qp.py``:

* ``"python_single"`` — :func:`normalise_in_place`, the Python call (in the solver's buffers,
  unbounded entries stored as ``±big``);
* ``"batch_numpy"`` — :func:`normalise_batch`, ``filter_batch``'s numpy reference for ``K``
  states at once;
* ``"c_prepare"`` — ``prepare`` of ``edsm_qp/_native.c`` (the OSQP default and
  ``solver="exact"``), read back from the OSQP vectors it loads.

Every entry of :data:`PATHS` takes a :class:`ProjectionData` and returns a
:class:`NormalisedProblem`; entries that store unbounded values as ``±SOLVER_INF`` are compared
after mapping ``|v| >= SOLVER_INF`` to ``±inf`` (:func:`as_infinite`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from edsm_qp.constants import CODE_SHORTCUT, CODE_SOLVE, ROUNDOFF, SOLVER_INF

__all__ = [
    "PATHS",
    "NormalisedProblem",
    "ProjectionData",
    "as_infinite",
    "normalise",
    "normalise_batch",
    "normalise_in_place",
    "shortcut_floor",
]


class ProjectionData(NamedTuple):
    """The projection QP of one call (normalised rows), see :mod:`edsm_qp.qp.projection`.

    ``r (n,)`` reference, ``zl, zu (n,)`` box, ``G (N, n)`` unit-normal rows, ``b (N,)`` bounds
    (``-inf`` = inactive, e.g. a vanishing gradient), ``row_scale (N,)`` the ``|n_i|`` the rows
    were divided by.
    """

    r: np.ndarray
    zl: np.ndarray
    zu: np.ndarray
    G: np.ndarray
    b: np.ndarray
    row_scale: np.ndarray


class NormalisedProblem(NamedTuple):
    """The QP a :class:`SafetyFilter` call solves, in the correction ``δ = (z − z0)/scale``.

    ``r, zl, zu (n,)``, ``G (N, n)``, ``b (N,)`` as in :class:`ProjectionData` (``±inf`` for
    absent bounds); ``z0 (n,)`` the clipped reference; ``scale`` the call's ``σ`` (``<= 0``:
    ``z0`` meets every row and is the answer, the other fields are then the raw data).
    """

    r: np.ndarray
    zl: np.ndarray
    zu: np.ndarray
    G: np.ndarray
    b: np.ndarray
    z0: np.ndarray
    scale: float


def shortcut_floor(z0: np.ndarray, b: np.ndarray, gap: np.ndarray) -> float:
    """The round-off floor of a call's scale [state units/s]: ``ROUNDOFF · (|z0|_∞ + |b_i*|)``
    with ``i*`` the row of the largest shortfall ``gap``; a ``σ`` at or below it is round-off."""
    return ROUNDOFF * (float(np.abs(z0).max()) + abs(float(b[int(gap.argmax())])))


def normalise(d: ProjectionData) -> NormalisedProblem:
    """The normalised QP of one call (the plain reference of what :meth:`SafetyFilter.filter`
    does in place): ``z0 = clip(r, zl, zu)``, ``σ = max_i (b_i − G_i z0)`` (reported as
    ``scale = σ`` but treated as feasible, ``z0`` the answer, when ``σ`` is at most
    ``1e-13 (|z0|_∞ + |b_i*|)`` with ``i*`` the row of the largest shortfall: round-off) and
    every quantity
    in units of ``σ`` relative to ``z0``: ``(r − z0)/σ``, ``(zl − z0)/σ``, ``(zu − z0)/σ``,
    ``(b − G z0)/σ``; the answer is ``z = z0 + σ δ``."""
    z0 = np.clip(d.r, d.zl, d.zu)
    gap = d.b - d.G @ z0
    sigma = float(gap.max()) if gap.size else 0.0
    floor = shortcut_floor(z0, d.b, gap)
    if not sigma > floor:
        return NormalisedProblem(d.r.copy(), d.zl.copy(), d.zu.copy(), d.G.copy(), d.b.copy(),
                                 z0, sigma)
    with np.errstate(invalid="ignore"):
        zl = np.where(np.isfinite(d.zl), (d.zl - z0) / sigma, d.zl)
        zu = np.where(np.isfinite(d.zu), (d.zu - z0) / sigma, d.zu)
    return NormalisedProblem((d.r - z0) / sigma, zl, zu, d.G.copy(), gap / sigma, z0, sigma)


def normalise_in_place(
    r: np.ndarray, zl: np.ndarray, zu: np.ndarray, G: np.ndarray, b: np.ndarray,
    inf_l: np.ndarray, inf_u: np.ndarray, big: float, absent: float, shortcut_tol: float,
) -> tuple[np.ndarray, float, float, np.ndarray | None, tuple[np.ndarray, np.ndarray] | None]:
    """The single call's normalisation (fast path ``"python_single"``), in the buffers.

    ``zl, zu, b`` are overwritten with the normalised box and bounds (clamped to ``±big``,
    the components flagged ``inf_l`` / ``inf_u`` set to ``∓absent``: ``big`` in OSQP's
    vectors, ``inf`` otherwise); ``shortcut_tol`` [dimensionless] widens the round-off floor
    to ``shortcut_tol · |z0|_∞`` (``feasible_shortcut``).  Returns ``(z0, σ, |z0|_∞, rn, box)``
    with ``rn`` the normalised reference (clamped to ``±big``) and ``box`` copies of the
    physical ``zl, zu``; ``rn`` and ``box`` are None when ``z0`` is the answer (``σ`` at the
    floor, or not finite), and then nothing was overwritten.
    """
    z0 = np.minimum(np.maximum(r, zl), zu)
    gap = b - G @ z0
    sigma = float(gap.max())
    mag = float(np.abs(z0).max())
    tol = ROUNDOFF * (mag + abs(float(b[int(gap.argmax())])))
    if shortcut_tol:
        tol = max(tol, shortcut_tol * mag)
    if not sigma > tol or not math.isfinite(sigma):
        return z0, sigma, mag, None, None
    inv = 1.0 / sigma
    box = (zl.copy(), zu.copy())
    zl -= z0
    zl *= inv
    zu -= z0
    zu *= inv
    np.maximum(zl, -big, out=zl)
    np.minimum(zu, big, out=zu)
    if inf_l.any():
        zl[inf_l] = -absent
    if inf_u.any():
        zu[inf_u] = absent
    np.multiply(gap, inv, out=b)
    np.maximum(b, -big, out=b)
    rn = r - z0
    rn *= inv
    np.maximum(rn, -big, out=rn)
    np.minimum(rn, big, out=rn)
    return z0, sigma, mag, rn, box


class BatchProblems(NamedTuple):
    """:func:`normalise_batch`'s answer for ``K`` states: ``z0 (K, n)``, ``gap (K, N)`` the
    shortfalls at ``z0``, ``sigma (K,)``, ``solve (K,)`` (``σ`` above the floor) and, for the
    ``idx = flatnonzero(solve)`` states only, ``r, zl, zu (k, n)`` and ``b (k, N)``
    normalised."""

    z0: np.ndarray
    gap: np.ndarray
    sigma: np.ndarray
    solve: np.ndarray
    r: np.ndarray
    zl: np.ndarray
    zu: np.ndarray
    b: np.ndarray


def normalise_batch(
    R: np.ndarray, zl: np.ndarray, zu: np.ndarray, G: np.ndarray, b: np.ndarray
) -> BatchProblems:
    """``K`` calls' normalisation at once (fast path ``"batch_numpy"``): ``R, zl, zu (K, n)``,
    ``G (K, N, n)`` unit rows, ``b (K, N)`` (``-inf`` inactive)."""
    K = R.shape[0]
    z0 = np.minimum(np.maximum(R, zl), zu)
    gap = b - np.einsum("kin,kn->ki", G, z0)
    sigma = gap.max(axis=1)
    istar = gap.argmax(axis=1)
    floor = ROUNDOFF * (np.abs(z0).max(axis=1) + np.abs(b[np.arange(K), istar]))
    solve = sigma > floor
    idx = np.flatnonzero(solve)
    sg = sigma[idx, None]
    with np.errstate(invalid="ignore"):
        rn = (R[idx] - z0[idx]) / sg
        zln = np.where(np.isfinite(zl[idx]), (zl[idx] - z0[idx]) / sg, zl[idx])
        zun = np.where(np.isfinite(zu[idx]), (zu[idx] - z0[idx]) / sg, zu[idx])
    return BatchProblems(z0, gap, sigma, solve, rn, zln, zun, gap[idx] / sg)


def as_infinite(a: np.ndarray) -> np.ndarray:
    """``a`` with entries at or beyond ``±SOLVER_INF`` (the solvers' stand-in) as ``±inf``."""
    return np.where(a >= SOLVER_INF, np.inf, np.where(a <= -SOLVER_INF, -np.inf, a))


# ------------------------------------------------------------------------------------------
# PATHS: adapters with the reference's call signature
def _path_single(d: ProjectionData) -> NormalisedProblem:
    """``"python_single"``: :func:`normalise_in_place` on copies, as a call without OSQP's
    buffers stores them (``big = SOLVER_INF``, absent bounds ``±inf``)."""
    zl, zu, b = d.zl.copy(), d.zu.copy(), d.b.copy()
    inf_l, inf_u = ~np.isfinite(zl), ~np.isfinite(zu)
    z0, sigma, _, rn, _ = normalise_in_place(d.r, zl, zu, d.G, b, inf_l, inf_u, SOLVER_INF,
                                             np.inf, 0.0)
    if rn is None:
        return NormalisedProblem(d.r.copy(), zl, zu, d.G.copy(), b, z0, sigma)
    return NormalisedProblem(rn, zl, zu, d.G.copy(), b, z0, sigma)


def _path_batch(d: ProjectionData) -> NormalisedProblem:
    """``"batch_numpy"``: :func:`normalise_batch` with ``K = 1``."""
    p = normalise_batch(d.r[None], d.zl[None], d.zu[None], d.G[None], d.b[None])
    sigma = float(p.sigma[0])
    if not p.solve[0]:
        return NormalisedProblem(d.r.copy(), d.zl.copy(), d.zu.copy(), d.G.copy(), d.b.copy(),
                                 p.z0[0], sigma)
    return NormalisedProblem(p.r[0], p.zl[0], p.zu[0], d.G.copy(), p.b[0], p.z0[0], sigma)


def _path_c_prepare(d: ProjectionData) -> NormalisedProblem:
    """``"c_prepare"``: the compiled ``prepare`` (through ``prepare_osqp_rows``, unit weights,
    the rows given as ``Gr = G``, ``target = b``), read back from the OSQP vectors it loads
    (layout of :func:`edsm_qp.qp.core.osqp_problem`).  Where C answers by the shortcut the
    answer is ``z0 = value`` with ``scale = 0``; where it hands the call back
    (``CODE_NONFINITE``) the filter's Python path normalises it: that path's answer.  Without
    the extension, :func:`edsm_qp.qp.exact.workspace` is None and this raises."""
    from edsm_qp.qp import exact

    n, N = d.G.shape[1], d.G.shape[0]
    ws = exact.workspace(n, N, np.ones(n), 1.0, 0.0, 1.0, 1e-6, 0.0)
    if ws is None:  # pragma: no cover - the extension is built where a compiler is
        raise RuntimeError("edsm_qp._native is not built")
    out = np.empty(n + N)
    outb = np.empty(2 * N, dtype=bool)
    Ax = np.zeros(n * (N + 1) + 2 * N + 1)
    q = np.zeros(n + N + 1)
    lo = np.zeros(n + 2 * N + 1)
    up = np.zeros(n + 2 * N + 1)
    code, scale, _ = ws.prepare_osqp_rows(
        np.ascontiguousarray(d.G, dtype=np.float64), np.ascontiguousarray(d.b, dtype=np.float64),
        np.ascontiguousarray(d.r, dtype=np.float64), np.ascontiguousarray(d.zl, dtype=np.float64),
        np.ascontiguousarray(d.zu, dtype=np.float64), out, outb, Ax, q, lo, up, math.inf)
    if code == CODE_SHORTCUT:
        return NormalisedProblem(d.r.copy(), d.zl.copy(), d.zu.copy(), d.G.copy(), d.b.copy(),
                                 out[:n].copy(), 0.0)
    if code != CODE_SOLVE:  # handed back to Python
        return _path_single(d)
    G = Ax[: n * (N + 1)].reshape(n, N + 1)[:, 1:].T.copy()
    z0 = np.minimum(np.maximum(d.r, d.zl), d.zu)
    return NormalisedProblem(-q[:n], lo[:n].copy(), up[:n].copy(), G, lo[n:n + N].copy(), z0,
                             float(scale))


#: The normalisation's fast paths (name → adapter with :func:`normalise`'s signature).
PATHS: dict[str, Callable[[ProjectionData], NormalisedProblem]] = {
    "python_single": _path_single,
    "batch_numpy": _path_batch,
    "c_prepare": _path_c_prepare,
}
