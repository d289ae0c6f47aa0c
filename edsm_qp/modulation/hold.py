r"""The zero-order hold: floors on the normalised rates that keep every barrier non-negative
at the next sample (``EDSM(..., sample_time=T)``, ``SafetyFilter(..., sample_time=T)``); the
reference for §3c (The zero-order hold) of docs/mathematics.rst.

A controller that evaluates the field at the samples ``t_k = k T`` and holds its answer for
one period does not integrate the continuous-time field, and the continuous theorem of
:mod:`edsm_qp.modulation.safe` says nothing about it (one 50 Hz step moves 0.19 past a
superquadric half-axis of 0.15).  This module turns the hold into one more lower bound per
obstacle on the normalised rate ``r_i(ẋ) = n̂_iᵀ ẋ + ∂_t h_i/|n_i|`` — a *floor* ``φ^T_i`` —
which the rules combine with their own bound (``β_i ← max(β_i, φ^T_i)``, the same completion,
and every obstacle, within influence or not, whose floor the output breaks joins it).

**First order** (no upper part; the held output ``u`` moves ``x⁺ = x + T u``).  Every
:class:`~edsm_qp.Ellipsoid` (superquadric exponents ``p >= 1``, rotated or not, a
:class:`~edsm_qp.Sphere` too) and :class:`~edsm_qp.HalfSpace` has a barrier ``h(x, t) = g(x -
c(t))`` with ``g`` convex (a sum of ``(y_j/a_j)^{2p_j}``, ``y`` linear in ``x``; affine for a
half-space), so ``g(z + d) >= g(z) + ∇g(z)ᵀ d``.  With ``Δc = c(t + T) - c(t)``:

.. math::  h(x + T u, t + T) \ \ge\ h(x, t) + T\,(\nabla h^\top u + \partial_t h)
           + \nabla h^\top (T \dot c(t) - \Delta c).

The floor ``r_i(u) >= φ^T_i = -c h_i/(T |n_i|) + n̂_iᵀ(Δc_i/T - ċ_i(t))`` therefore gives
``h_i(x_{k+1}) >= (1 - c) h_i(x_k)``: positive at every sample if positive at the first
(``c =`` :data:`HOLD_RATE` ``= 1/2``, **[our choice]**).  The same linear bound holds at every
``s ∈ [0, T]`` of the hold (for a centre in constant velocity), so the whole held segment
stays out: ``h_i >= (1 - c s/T) h_i(x_k)``.  The correction term vanishes for a
constant-velocity centre (the bound is then on the relative rate) and is evaluated exactly
for a callable centre ``c(t)`` (its ``Δc`` is computed, not extrapolated).  *Feasibility*: for
static obstacles ``u = 0`` meets every floor (``φ^T_i = -c h_i/(T|n_i|) <= 0`` outside) and
every bound of the safe rule, so the completion always succeeds; moving obstacles that close
in by more than the gap in one period make the floors incompatible, and the rule returns the
least violation with ``infeasible`` set.  Obstacles with another barrier (a user's
:class:`~edsm_qp.Obstacle` subclass, whose convexity is unknown, or an
:class:`~edsm_qp.ExpandedObstacle` without the double integrator below) are refused at
construction (:class:`~edsm_qp.InputError`).

**Second order** (the double integrator ``x = [p; v]``, ``upper`` = the positions, ``ṗ = v``,
every obstacle an :class:`~edsm_qp.ExpandedObstacle` ``h = k(ρ - R - α) + uᵀw`` on those
positions and speeds; the held acceleration ``a = ẋ_L`` with the exact hold ``p⁺ = p + T v +
T² a/2``, ``v⁺ = v + T a``; the ball moves with its constant velocity ``ċ``).  In relative
coordinates ``P = p - c``, ``w = v - ċ``: ``P⁺ = P₀ + T² a/2`` with ``P₀ = P + T w``, ``w⁺ = w +
T a``, and ``ρ⁺ h⁺ = N(a) = k ρ⁺² - k(R + α) ρ⁺ + P⁺ᵀ w⁺``.  Two exact inequalities make ``N``
a quadratic lower bound: ``ρ⁺ <= (ρ⁺² + s²)/(2 s)`` for any ``s > 0`` (we take ``s = max(|P₀|,
(R + α)/2)``, so ``κ = k(1 - (R + α)/(2 s)) >= 0``), and the expansions of ``|P⁺|²`` and
``P⁺ᵀ w⁺``:

.. math::  N(a) \ \ge\ Q(a) = A + b^\top a + c_2 |a|^2, \quad
           A = \kappa |P_0|^2 - \tfrac{k (R+\alpha) s}{2} + P_0^\top w, \quad
           b = (\kappa T^2 + T) P_0 + \tfrac{T^2}{2} w, \quad
           c_2 = \tfrac{\kappa T^4}{4} + \tfrac{T^3}{2} > 0.

(``A = |P₀| h(P₀, w)`` when ``s = |P₀|``: the bound is exact for ``a = 0``.)  Splitting ``a``
along the unit ``u = P/ρ`` (the lower part of the barrier's gradient, the completion's row)
and minimising over the rest, ``Q(a) >= A - |b_⊥|²/(4 c₂) + b_u (uᵀa)`` with ``b_u = uᵀb``, so
where ``b_u > 0`` the floor ``uᵀ a >= θ = -(A - |b_⊥|²/(4 c₂))/b_u`` gives ``h(x_{k+1}) >= 0``.
As a rate floor: ``φ^T_i = (n_{p,i}ᵀ f_U + θ_i)/|n_i| + ∂_t h_i/|n_i|`` (``n_p`` the position
block of the gradient, ``ẋ_U = f_U = v`` kept exactly).  The term ``|b_⊥|²/(4c₂) ≈ 9 T |w_⊥|²/8``
is the price of the tangential motion during the hold (``O(T)``).  ``b_u <= 0`` — one step of
the coast passes the ball's centre, ``T|ḋ| ≳ ρ`` — leaves the expanded barrier uncertified:
the ball keeps the floor ``θ_p`` below only and the diagnostics say ``infeasible``.
*Feasibility*: each floor alone is met by a large enough outward ``uᵀa``, but balls on
opposite sides can ask for incompatible accelerations (a start too fast for the period); the
completion then returns the least violation and ``infeasible`` is set.  A second floor on the
same row keeps the ball of radius ``R + α`` itself out at the samples: ``ρ⁺ >= uᵀP⁺ = ρ + T ḋ
+ T² uᵀa/2`` (Cauchy–Schwarz, ``ḋ = uᵀw``), so ``uᵀa >= θ_p = (2/T²)(-c(ρ - R - α) - T ḋ)``
gives ``ρ_{k+1} - R - α >= (1 - c)(ρ_k - R - α)``; the floor is ``max(θ, θ_p)`` (``θ_p``
alone where ``θ`` is uncertified).  Between samples the parabola ``p(t)`` is not checked.
Assumption: ``ṗ = v`` (the
:class:`~edsm_qp.SecondOrderSystem`); any other ``f_U`` breaks the hold model.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .._validate import FloatArray, positive
from ..errors import InputError
from ..obstacles import Ellipsoid, ExpandedObstacle, HalfSpace, ObstacleSet

__all__ = ["HOLD_RATE", "Hold", "floor", "lean_floor", "make_hold", "sample_time"]

#: ``c`` of the first-order floor: ``h(x_{k+1}) >= (1 - c) h(x_k)`` (**[our choice]**).
HOLD_RATE = 0.5


@dataclass(frozen=True, eq=False)
class Hold:
    """What the floors need, fixed at construction (:func:`make_hold`).

    ``T`` the sample time [s]; ``order`` 1 (convex barriers, ``x⁺ = x + T u``) or 2 (expanded
    balls, the exact double-integrator hold); ``curved``: indices of obstacles with a callable
    centre (first order: their ``Δc`` is computed); for order 2 the stacked balls ``C0 (N, d)``,
    ``V (N, d)``, ``R``, ``alpha``, ``k`` ``(N,)`` and the ``position`` / ``speed`` indices.
    """

    T: float
    order: int
    oset: ObstacleSet
    neg_rate: float = 0.0  # -c/T: the lean paths' floor is neg_rate · h
    curved: tuple[int, ...] = ()
    position: tuple[int, ...] = ()
    speed: tuple[int, ...] = ()
    C0: FloatArray | None = None
    V: FloatArray | None = None
    moving: bool = False
    Ra: FloatArray | None = None
    kRa2: FloatArray | None = None
    tiny: FloatArray | None = None
    position_ix: slice | list[int] | None = None
    speed_ix: slice | list[int] | None = None
    R: FloatArray | None = None
    alpha: FloatArray | None = None
    k: FloatArray | None = None


def sample_time(value: object, name: str = "sample_time") -> float | None:
    """``None`` (continuous time) or ``value`` as a finite float > 0 [s]; anything else (``<=
    0``, NaN, inf, a bool, not a number) raises :class:`~edsm_qp.InputError` naming it."""
    if value is None:
        return None
    return positive(value, name, " [s]")


def make_hold(oset: ObstacleSet, upper: tuple[int, ...], T: float | None) -> Hold | None:
    """The :class:`Hold` of ``T`` for these obstacles (``None`` for ``T = None``).

    Raises :class:`~edsm_qp.InputError` for obstacles the floors do not cover (see the module
    docstring): with no upper part every obstacle must be an ``Ellipsoid`` / ``Sphere`` /
    ``HalfSpace``; with one, every obstacle an ``ExpandedObstacle`` on the same positions
    (= ``upper``) and speeds, which together make up the state.
    """
    if T is None:
        return None
    obs = oset.obstacles
    if not upper:
        for i, o in enumerate(obs):
            if not isinstance(o, (Ellipsoid, HalfSpace)):
                raise InputError(
                    f"sample_time={T:g}: obstacles[{i}] is a {type(o).__name__}; the first-order "
                    "hold needs barriers known to be convex in x (Ellipsoid, Sphere, HalfSpace); "
                    "an ExpandedObstacle needs upper = its positions (the double integrator)")
        curved = tuple(i for i, o in enumerate(obs)
                       if isinstance(o, Ellipsoid) and not o.is_linear_motion)
        return Hold(T=T, order=1, oset=oset, neg_rate=-HOLD_RATE / T, curved=curved)
    if not all(type(o) is ExpandedObstacle for o in obs):
        bad = next(i for i, o in enumerate(obs) if type(o) is not ExpandedObstacle)
        raise InputError(
            f"sample_time={T:g} with an upper part: obstacles[{bad}] is a "
            f"{type(obs[bad]).__name__}; the second-order hold covers ExpandedObstacle balls "
            "of a double integrator only")
    balls = [o for o in obs if isinstance(o, ExpandedObstacle)]
    pos, spd = balls[0].position, balls[0].speed
    if any(b.position != pos or b.speed != spd for b in balls):
        raise InputError(f"sample_time={T:g}: every ExpandedObstacle must use the same position "
                         "and speed indices")
    n = oset.dim
    if set(pos) != set(upper) or set(pos) | set(spd) != set(range(n)):
        raise InputError(
            f"sample_time={T:g}: the double-integrator hold needs upper = the positions {pos} "
            f"and the state = positions + speeds (n = {n}), got upper = {upper}")
    R, al, k = (np.array([getattr(b, a) for b in balls]) for a in ("radius", "alpha", "k"))
    return Hold(
        T=T, order=2, oset=oset, position=pos, speed=spd,
        Ra=R + al, kRa2=0.5 * k * (R + al), tiny=1e-12 * np.maximum(R, 1.0),
        position_ix=_index(pos), speed_ix=_index(spd),
        C0=np.array([b.center for b in balls]), V=np.array([b.velocity for b in balls]),
        moving=any(bool(np.any(b.velocity != 0.0)) for b in balls),
        R=np.array([b.radius for b in balls]), alpha=np.array([b.alpha for b in balls]),
        k=np.array([b.k for b in balls]))


def _index(ix: tuple[int, ...]) -> slice | list[int]:
    """A slice for contiguous increasing indices (a view, no copy), else the list."""
    if ix == tuple(range(ix[0], ix[0] + len(ix))):
        return slice(ix[0], ix[0] + len(ix))
    return list(ix)


def floor(
    hd: Hold, X: FloatArray, F: FloatArray, Hh: FloatArray, nhat: FloatArray, gn: FloatArray,
    rt: FloatArray, t: float, inv: FloatArray, pad: float = 0.0,
) -> tuple[FloatArray, NDArray[np.bool_]]:
    """The floors ``φ^T`` on the normalised rates of ``K`` states ``(K, N)`` and the obstacles
    left uncertified ``(K, N)`` (second order, ``b_u <= 0`` or at a ball's centre: the floor
    is ``θ_p``'s alone).

    ``X (K, n)`` the states, ``F (K, n)`` the nominal field and ``rt (K, N)`` the rates
    ``∂_t h/|n|`` both already multiplied by ``inv (K,)`` (the power of two of
    :data:`~edsm_qp.modulation.safe.SCALE_LO`), ``Hh (K, N)``, unit normals ``nhat (K, N, n)``
    and gradient norms ``gn (K, N)`` at ``(X, t)``.  The floors are in the scaled units,
    raised by ``pad (|f| + |∂_t h|/|n|)``: the rules accept a rate ``pad`` times that below a
    bound (their round-off tolerance), so a padded floor is met exactly.
    """
    if pad:
        fl, unc = floor(hd, X, F, Hh, nhat, gn, rt, t, inv)
        return fl + pad * (np.sqrt(np.einsum("kn,kn->k", F, F))[:, None] + np.abs(rt)), unc
    T = hd.T
    iv = inv[:, None]
    if hd.order == 1:
        fl = (-HOLD_RATE / T) * Hh / gn * iv
        for i in hd.curved:
            o = hd.oset.obstacles[i]
            if isinstance(o, Ellipsoid):  # curved holds Ellipsoid indices only
                dv = (o.center_at(t + T) - o.center_at(t)) / T - o.velocity_at(t)
                fl[:, i] += (nhat[:, i] @ dv) * inv
        return fl, np.zeros(fl.shape, dtype=bool)
    V, k, Ra, kRa2, tiny = hd.V, hd.k, hd.Ra, hd.kRa2, hd.tiny
    if V is None or k is None or Ra is None or kRa2 is None or tiny is None:  # order 2 sets them
        raise InputError("internal: second-order hold without its balls")
    # u = the speed block of the gradient (exactly P/ρ); w = v - ċ split along and across u:
    # ḋ = uᵀw, |w_⊥|² = |w|² - ḋ², ρ - R - α = (h - ḋ)/k (the barrier itself)
    pix, six = hd.position_ix, hd.speed_ix
    if pix is None or six is None:
        raise InputError("internal: second-order hold without its indices")
    U = nhat[:, :, six] * gn[..., None]
    xv = X[:, six]
    if hd.moving:
        Wr = xv[:, None, :] - V
        dd = np.einsum("kij,kij->ki", U, Wr)
        w2 = np.einsum("kij,kij->ki", Wr, Wr)
    else:
        dd = np.matmul(U, xv[:, :, None])[..., 0]
        w2 = np.einsum("kj,kj->k", xv, xv)[:, None]
    gap = (Hh - dd) / k
    rho = gap + Ra
    wp2 = np.maximum(w2 - dd * dd, 0.0)
    m = rho + T * dd  # uᵀP₀; P₀ = m u + T w_⊥
    r0 = np.sqrt(m * m + (T * T) * wp2)
    sh = np.maximum(r0, 0.5 * Ra)
    kap = k - kRa2 / sh
    g = kap * (T * T) + T
    bu = g * m + (0.5 * T * T) * dd
    gp = g * T + 0.5 * T * T
    cert = (rho > tiny) & (bu > (1e-6 * T) * rho)
    # θ = (|b_⊥|²/(4 c₂) - A)/b_u, c₂ = κT⁴/4 + T³/2 > 0
    theta = (gp * gp * wp2 / (kap * T**4 + 2.0 * T**3)
             - (kap * r0 * r0 - kRa2 * sh + m * dd + T * wp2)) / np.where(cert, bu, 1.0)
    # the ball itself: d⁺ >= uᵀP⁺ = d + T ḋ + T² uᵀa/2 >= (1 - c)(d - R - α) + R + α
    theta_p = (-2.0 * HOLD_RATE / (T * T)) * gap - (2.0 / T) * dd
    theta = np.where(cert, np.maximum(theta, theta_p), theta_p)
    npf = np.matmul(nhat[:, :, pix], F[:, pix, None])[..., 0]
    fl = npf + theta * iv / gn
    if hd.oset.has_rates:
        fl += rt
    return fl, ~cert


def lean_floor(hd: Hold | None, Hh: FloatArray) -> FloatArray | float:
    """The first-order floor multiplied by ``|n|`` (static obstacles, unnormalised rows, the
    lean paths): ``-c h/T`` (the pad of :func:`floor` and the lean paths' tolerance cancel);
    ``-inf`` without a hold."""
    if hd is None:
        return -np.inf
    return hd.neg_rate * Hh


def row_floor(
    hd: Hold, X: FloatArray, F: FloatArray, Hh: FloatArray, Gr: FloatArray, Ht: FloatArray,
    t: float,
) -> FloatArray:
    """The floors as bounds on ``∇h_i·z`` ``(K, N)`` (the QP filter's rows before their
    division by ``|∇h_i|``: ``φ^T_i |∇h_i| - ∂_t h_i``), for states ``X (K, n)``, nominal
    ``F (K, n)`` and the obstacles' ``Hh (K, N)``, ``Gr (K, N, n)``, ``Ht (K, N)`` at ``t``."""
    gn = np.sqrt(np.einsum("kin,kin->ki", Gr, Gr))
    gs = np.where(gn > 0.0, gn, 1.0)
    fl, _ = floor(hd, X, F, Hh, Gr / gs[..., None], gs, Ht / gs, t, np.ones(X.shape[0]))
    return fl * gs - Ht
