r"""Spurious equilibria of a modulated system (the paper, Section 3).

On an obstacle surface the modulation matrix loses rank (``ξ = 0``); where the nominal field is
parallel to the normal and points into the obstacle (``f ∥ n``, ``nᵀ f < 0``) the modulated field
vanishes: ``G f = 0``.  Such points are saddles or local minima of the modulated system and can
stop a trajectory short of the attractor.  :func:`find_spurious_equilibria` locates them on
the surfaces of :class:`~edsm_qp.Ellipsoid` obstacles.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ._validate import (
    FloatArray,
    as_time,
    as_vector,
    bounded_count,
    field_output,
    index_tuple,
    positive,
)
from .errors import InputError, NonFiniteError
from .obstacles import Ellipsoid, Obstacle, ObstacleSet

__all__ = ["MAX_SAMPLES", "SpuriousEquilibrium", "find_spurious_equilibria"]

#: The most ``samples`` one search takes [count] (each is a root or least-squares solve).
MAX_SAMPLES = 1_000_000


@dataclass(frozen=True)
class SpuriousEquilibrium:
    """A surface point where the nominal field points straight into an obstacle.

    Attributes
    ----------
    obstacle
        Index of the obstacle.
    point
        The point on its surface ``(n,)``.
    residual
        ``|f - (n̂ᵀf) n̂| / |f|`` there: the sine of the angle (0 = exactly parallel).
    active
        With ``near=`` (:func:`find_spurious_equilibria`): every obstacle whose barrier is
        active at the point (``obstacle`` is the nearest of them).
    """

    obstacle: int
    point: FloatArray
    residual: float
    active: tuple[int, ...] = ()


def _surface_point(obs: Ellipsoid, u: FloatArray, t: float) -> FloatArray:
    """Point of the surface in body direction ``u`` (unit), found by a 1-D root solve."""
    from scipy.optimize import brentq

    c = obs.center_at(t)
    R = obs.rotation if obs.rotation is not None else np.eye(obs.dim)

    def h(s: float) -> float:
        return float(obs._evaluate((c + R @ (s * u))[None, :], t)[0][0])

    hi = float(np.max(obs.axes)) * 2.0
    while h(hi) < 0:
        hi *= 2.0
    s = brentq(h, 0.0, hi, xtol=1e-14 * hi)
    return c + R @ (s * u)


def _field_at(field: Callable[[FloatArray, float], FloatArray], p: FloatArray,
              t: float) -> FloatArray:
    """``f(p, t) / max_j |f_j|`` (0 where ``f = 0``): the direction without overflow.

    Raises :class:`~edsm_qp.errors.NonFiniteError` naming the point when ``f`` is NaN/inf
    there (no search can say anything about such a field).
    """
    f = field_output(field(p, t), field, p.shape)
    if not np.isfinite(f).all():
        raise NonFiniteError(f"field {getattr(field, '__qualname__', type(field).__name__)} "
                             f"returned {f.tolist()} at x = {p.tolist()}: expected finite "
                             "values")
    big = float(np.abs(f).max())
    return f / big if big > 0.0 else f


def _residual(obs: Ellipsoid, field: Callable[[FloatArray, float], FloatArray],
              p: FloatArray, t: float) -> tuple[float, float]:
    """``(|f - (n̂ᵀf) n̂| / |f|, n̂ᵀf / |f|)`` at ``p``."""
    _, g, _ = obs._evaluate(p[None, :], t)
    n = g[0] / max(np.linalg.norm(g[0]), 1e-300)
    f = _field_at(field, p, t)
    fn = np.linalg.norm(f)
    if fn == 0.0:
        return 0.0, -1.0
    cosv = float(n @ f) / fn
    return float(np.linalg.norm(f - (n @ f) * n) / fn), cosv


def find_spurious_equilibria(
    field: Callable[[FloatArray, float], FloatArray],
    obstacles: Sequence[Obstacle],
    t: float = 0.0,
    samples: int = 720,
    tol: float = 1e-7,
    seed: int = 0,
    *,
    near: ArrayLike | None = None,
    upper: Sequence[int] = (),
    h_tol: float = 1e-3,
) -> list[SpuriousEquilibrium]:
    """Find the surface points where ``f`` points straight into an obstacle (``f ∥ -n``).

    In 2-D the surface is parametrised by angle and every sign change of ``n × f`` is refined
    with a root solve. In ``n > 2`` dimensions ``samples`` seeded random directions start a local
    least-squares solve of ``f/|f| + n̂ = 0``.

    With ``near=x`` the question is local and holds for any obstacle type and several obstacles
    at once: is the state ``x`` (where a trajectory stopped) a spurious equilibrium?  The
    obstacles with ``h <= h_tol`` are *active*; ``x`` is reported when the nominal field pushes
    straight into them — ``f_L = -Σ λ_i n̂_{i,L}`` with ``λ >= 0`` (the multi-obstacle form of
    ``f ∥ -n``, on the lower part ``L`` when ``upper`` lists an upper part, which must then be
    at rest, ``f_U ≈ 0``) — to within ``tol`` relative to ``|f|``.  The answer is a list with
    that one point (``residual`` the relative distance of ``f`` from the cone, ``active`` the
    obstacles), or empty.

    Parameters
    ----------
    field
        Nominal field ``f(x, t)``.
    obstacles
        Obstacles; each must be an :class:`~edsm_qp.Ellipsoid` (or :class:`~edsm_qp.Sphere`).
    t
        Time [s].
    samples
        Angle samples (2-D) or random starts (n-D). Default 720.
    tol
        Residual (sine of the angle) below which a point is reported. Default 1e-7.
    seed
        Seed of the random starts (n-D).

    Returns
    -------
    list of SpuriousEquilibrium
        Deduplicated, sorted by obstacle index.
    """
    t = as_time(t)
    tol = positive(tol, "tol", " [-]")
    if isinstance(obstacles, (str, bytes)) or not isinstance(obstacles, (Sequence, ObstacleSet)):
        raise InputError(f"obstacles must be a sequence of obstacles, got {obstacles!r}")
    if near is not None:
        return _certify(field, obstacles, near, t, tol, upper, positive(h_tol, "h_tol"))
    samples = bounded_count(samples, "samples", 1, MAX_SAMPLES, " (each is a root solve)")
    seed = bounded_count(seed, "seed", 0, 2**63 - 1, " (numpy.random.default_rng)")
    with np.errstate(over="ignore", invalid="ignore"):  # huge geometry: no warning leaks
        return _search(field, obstacles, t, samples, tol, seed)


def _search(field: Callable[[FloatArray, float], FloatArray], obstacles: Sequence[Obstacle],
            t: float, samples: int, tol: float, seed: int) -> list[SpuriousEquilibrium]:
    """The surface search of :func:`find_spurious_equilibria` (validated arguments)."""
    from scipy.optimize import brentq, least_squares

    out: list[SpuriousEquilibrium] = []
    for i, obs in enumerate(obstacles):
        if not isinstance(obs, Ellipsoid):
            raise InputError(
                f"obstacles[{i}] is a {type(obs).__name__}: the search needs Ellipsoid/Sphere"
            )
        found: list[FloatArray] = []
        if obs.dim == 2:
            def cross(a: float, obs: Ellipsoid = obs) -> float:
                p = _surface_point(obs, np.array([np.cos(a), np.sin(a)]), t)
                _, g, _ = obs._evaluate(p[None, :], t)
                f = _field_at(field, p, t)
                return float(g[0, 0] * f[1] - g[0, 1] * f[0])

            angles = np.linspace(0.0, 2 * np.pi, int(samples) + 1)
            vals = np.array([cross(a) for a in angles])
            for j in range(len(angles) - 1):
                if vals[j] == 0.0 or vals[j] * vals[j + 1] < 0:
                    a = angles[j] if vals[j] == 0.0 else brentq(
                        cross, angles[j], angles[j + 1], xtol=1e-14)
                    p = _surface_point(obs, np.array([np.cos(a), np.sin(a)]), t)
                    res, cosv = _residual(obs, field, p, t)
                    if cosv < 0 and res < max(tol, 1e-6):
                        found.append(p)
        else:
            rng = np.random.default_rng(seed)
            n = obs.dim

            def vec(z: FloatArray, obs: Ellipsoid = obs) -> FloatArray:
                u = z / max(float(np.linalg.norm(z)), 1e-300)
                p = _surface_point(obs, u, t)
                _, g, _ = obs._evaluate(p[None, :], t)
                nn = g[0] / max(np.linalg.norm(g[0]), 1e-300)
                f = _field_at(field, p, t)
                # 0 when f is anti-parallel to n
                return f / max(float(np.linalg.norm(f)), 1e-300) + nn

            for _ in range(max(int(samples) // 20, 8)):
                r = least_squares(vec, rng.normal(size=n), xtol=1e-15, ftol=1e-15, gtol=1e-15)
                u = r.x / np.linalg.norm(r.x)
                p = _surface_point(obs, u, t)
                res, cosv = _residual(obs, field, p, t)
                if cosv < 0 and res < max(tol, 1e-6):
                    found.append(p)
        scale = float(np.max(obs.axes))
        for p in found:
            if all(np.linalg.norm(p - e.point) > 1e-6 * scale for e in out if e.obstacle == i):
                out.append(SpuriousEquilibrium(i, p, _residual(obs, field, p, t)[0]))
    return out


def _certify(
    field: Callable[[FloatArray, float], FloatArray], obstacles: Sequence[Obstacle],
    near: ArrayLike, t: float, tol: float, upper: Sequence[int], h_tol: float,
) -> list[SpuriousEquilibrium]:
    from scipy.optimize import nnls

    oset = ObstacleSet(obstacles)
    x = as_vector(near, "near", oset.dim)
    up = index_tuple(upper, "upper", oset.dim)
    h, G, _ = oset.evaluate_batch(x[None, :], t)
    h, G = h[0], G[0]
    act = np.flatnonzero(h <= h_tol)
    f = _field_at(field, x, t)  # the cone test is scale-free: f / max|f_j|
    fn = float(np.linalg.norm(f))
    if act.size == 0 or fn == 0.0:
        return []
    low = np.ones(oset.dim)
    low[list(up)] = 0.0
    N = G[act] * low
    N /= np.maximum(np.linalg.norm(N, axis=1, keepdims=True), 1e-300)
    lam = nnls(N.T, -f * low)[0]
    res = float(np.linalg.norm(f * low + N.T @ lam)) + float(np.linalg.norm(f * (1.0 - low)))
    if res > tol * fn:
        return []
    i0 = int(act[np.argmin(h[act])])
    return [SpuriousEquilibrium(i0, x.copy(), res / fn, tuple(int(i) for i in act))]
