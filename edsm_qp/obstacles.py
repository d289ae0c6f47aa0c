r"""Obstacles: one small contract shared by the modulation methods and the QP filter.

Every obstacle gives, for a state ``x`` of shape ``(n,)`` (or a batch ``X`` of shape
``(K, n)``) and a time ``t`` [s]:

* the barrier value :math:`h(x, t)`: 0 on the surface, > 0 outside, < 0 inside
  (DSM's distance function is :math:`\Gamma = 1 + h`);
* its gradient :math:`n = \partial h / \partial x` (not necessarily unit);
* its time rate :math:`\partial h / \partial t` (non-zero for moving obstacles).

:meth:`Obstacle.evaluate` returns all three.  :func:`evaluate_obstacles` evaluates a list at
once (vectorised over quadric obstacles) and is what the hot paths call.

Numerics: far away (h up to 1e300) nothing overflows — large powers are formed in the log
domain and clipped below the float range; where the gradient vanishes (at the centre of an
ellipsoid) :meth:`Obstacle.unit_normal` returns a documented fallback direction, never NaN.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, cast

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._validate import (
    FloatArray,
    as_finite,
    as_index,
    as_indices,
    as_matrix,
    as_real_array,
    as_states,
    as_time,
    as_vector,
    nonnegative,
    positive,
    readonly,
    unit_vector,
)
from .errors import InputError, ShapeError

__all__ = [
    "BrakingBall",
    "Ellipsoid",
    "ExpandedObstacle",
    "FastQuadrics",
    "HalfSpace",
    "HalfSpaces",
    "Obstacle",
    "ObstacleSet",
    "Sphere",
    "braking_barrier",
    "evaluate_obstacles",
    "viable_start",
]

CenterSpec = ArrayLike | Callable[[float], ArrayLike]

#: Largest log of a power term; exp(690) ~ 1e299 keeps sums of a few terms finite.
_LOG_CAP = 690.0
#: Largest log of a gradient entry; exp(340) ~ 1e147 keeps squared norms finite.
_GRAD_LOG_CAP = 340.0
#: The semi-axes / radii an obstacle may have [state units] (smaller or larger is an
#: InputError): within it the gradient 2 s / a and its squared norm stay in the float range at
#: every state within ~1e100 of the centre (a 1e-300 radius overflowed at any state).
AXES_RANGE = (1e-50, 1e50)
#: The largest |entry| of a centre, a velocity or a half-space offset [state units]: below
#: half an ulp of the largest float (~1e292), so that ``x - c`` and ``n·x - b`` never overflow
#: for a finite state ``x`` (a centre at 1e308 and a state at -1e308 did, with a warning).
COORD_LIMIT = 1e290
#: Step [s] of the central difference used for ``velocity`` of a callable centre.
_FD_STEP = 1e-6


def _coords(value: FloatArray, name: str) -> FloatArray:
    """``value`` (a checked finite array), or an :class:`InputError` if an entry is beyond
    :data:`COORD_LIMIT`."""
    if not (np.abs(value) <= COORD_LIMIT).all():
        raise InputError(f"{name} must have entries within +-{COORD_LIMIT:g} [state units] (then "
                         f"x - {name} cannot overflow), got {np.asarray(value).tolist()}")
    return value


def _ball(center: ArrayLike, radius: float, alpha: float) -> tuple[FloatArray, float, float]:
    """The checked ``(centre (d,) read-only, R > 0, α >= 0)`` of a ball [m]."""
    return (readonly(_coords(as_vector(center, "center"), "center")),
            positive(radius, "radius", " [m]"), nonnegative(alpha, "alpha", " [m]"))


def _state_indices(d: int, position: Sequence[int] | None, speed: Sequence[int] | None,
                   dim: int | None) -> tuple[tuple[int, ...], tuple[int, ...], int]:
    """The checked ``(position, speed, dim)`` of a ball in a ``[p; v]`` state (``d``
    indices each, distinct, ``>= 0``; ``dim`` at least one more than the largest)."""
    pos = tuple(range(d)) if position is None else as_indices(position, "position")
    spd = tuple(range(d, 2 * d)) if speed is None else as_indices(speed, "speed")
    if len(pos) != d or len(spd) != d:
        raise ShapeError(
            f"position and speed must list {d} indices each (len(center)), "
            f"got {len(pos)} and {len(spd)}"
        )
    if len(set(pos + spd)) != 2 * d or min(pos + spd) < 0:
        raise InputError(f"position {pos} and speed {spd} must be distinct indices >= 0")
    need = max(pos + spd) + 1
    n = need if dim is None else as_index(dim, "dim")
    if n < need:
        raise InputError(f"dim must be >= {need} for indices {pos + spd}, got {dim}")
    return pos, spd, n


class Obstacle(ABC):
    """Base class: the obstacle contract (``h``, ``∂h/∂x``, ``∂h/∂t``).

    Subclasses implement :meth:`_evaluate` on a validated ``(K, n)`` batch.
    """

    dim: int

    @abstractmethod
    def _evaluate(self, X: FloatArray, t: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Return ``h (K,)``, ``grad (K, n)``, ``dhdt (K,)`` for a finite batch ``X``."""

    def fallback_normal(self) -> FloatArray:
        """Unit direction used where the gradient vanishes (default: first state axis)."""
        e = np.zeros(self.dim)
        e[0] = 1.0
        return e

    def evaluate(
        self, x: ArrayLike, t: float = 0.0
    ) -> tuple[FloatArray, FloatArray, FloatArray] | tuple[float, FloatArray, float]:
        """Barrier value, gradient and time rate at ``x`` and time ``t`` [s].

        Returns ``(h, grad, dhdt)``: shapes ``()``, ``(n,)``, ``()`` for one state ``(n,)``;
        ``(K,)``, ``(K, n)``, ``(K,)`` for a batch ``(K, n)``.
        """
        X, single = as_states(x, "x", self.dim)
        h, g, ht = self._evaluate(X, as_time(t))
        if single:
            return float(h[0]), g[0], float(ht[0])
        return h, g, ht

    def h(self, x: ArrayLike, t: float = 0.0) -> FloatArray | float:
        """Barrier value ``h`` (0 on the surface, > 0 outside, < 0 inside)."""
        return self.evaluate(x, t)[0]

    def gradient(self, x: ArrayLike, t: float = 0.0) -> FloatArray:
        """Gradient ``∂h/∂x``, shape ``(n,)`` or ``(K, n)``."""
        return self.evaluate(x, t)[1]

    def dhdt(self, x: ArrayLike, t: float = 0.0) -> FloatArray | float:
        """Time rate ``∂h/∂t`` [1/s] (0 for a static obstacle)."""
        return self.evaluate(x, t)[2]

    def unit_normal(self, x: ArrayLike, t: float = 0.0) -> FloatArray:
        """``∂h/∂x`` normalised; :meth:`fallback_normal` where the gradient vanishes."""
        g = np.atleast_2d(np.asarray(self.gradient(x, t), dtype=float))
        norm = np.linalg.norm(g, axis=1, keepdims=True)
        out = np.where(norm > 0.0, g / np.where(norm > 0.0, norm, 1.0), self.fallback_normal())
        return out[0] if np.ndim(x) == 1 else out


class Ellipsoid(Obstacle):
    r"""Superquadric of any dimension, optionally rotated and moving.

    .. math::  h(x, t) = \sum_j \left(\frac{y_j}{a_j}\right)^{2 p_j} - 1,
               \qquad y = R^\top (x - c(t))

    Parameters
    ----------
    center
        Centre ``c`` [state units], shape ``(n,)``, or a callable ``c(t)``.
    axes
        Semi-axes ``a > 0`` [state units], scalar or ``(n,)``.
    exponents
        Integer exponents ``p >= 1`` [-], scalar or ``(n,)``; 1 is an ellipsoid. Default 1.
    rotation
        Orthogonal matrix ``R`` ``(n, n)`` whose columns are the body axes in the world frame.
        Default: identity.
    velocity
        Centre velocity ``ċ`` [state units/s]: ``(n,)`` constant, or a callable ``ċ(t)``.
        Default: 0, or a central difference of a callable centre.
    """

    def __init__(
        self,
        center: CenterSpec,
        axes: ArrayLike,
        exponents: ArrayLike = 1,
        rotation: ArrayLike | None = None,
        velocity: CenterSpec | None = None,
    ) -> None:
        if callable(center):
            self._center_fn: Callable[[float], ArrayLike] | None = center
            c0 = _coords(as_vector(center(0.0), "center(0)"), "center(0)")
        else:
            self._center_fn = None
            c0 = _coords(as_vector(center, "center"), "center")
        n = c0.shape[0]
        self.dim = n
        self._c0 = readonly(c0)
        axr = as_real_array(axes, "axes", "a positive number or (n,) positive numbers")
        ax = np.full(n, float(axr)) if axr.ndim == 0 else as_vector(axr, "axes", n)
        if not np.all(np.isfinite(ax)) or np.any(ax <= 0):
            raise InputError(f"axes must be finite and > 0 [state units], got {ax.tolist()}")
        if np.any(ax < AXES_RANGE[0]) or np.any(ax > AXES_RANGE[1]):
            raise InputError(  # beyond it the barrier's gradient (~ 1/a) leaves the float range
                f"axes must lie in [{AXES_RANGE[0]:g}, {AXES_RANGE[1]:g}] [state units], got "
                f"{ax.tolist()}")
        self.axes = readonly(ax)
        pf = as_real_array(exponents, "exponents", "integers >= 1")
        pf = np.full(n, float(pf)) if pf.ndim == 0 else pf
        if pf.shape != (n,):
            raise ShapeError(f"exponents must be a scalar or shape ({n},), got shape {pf.shape}")
        if not np.all(np.isfinite(pf)) or np.any(pf < 1) or np.any(pf != np.round(pf)):
            raise InputError(f"exponents must be integers >= 1, got {pf.tolist()}")
        self.exponents = readonly(pf.copy())
        if rotation is None:
            self.rotation: FloatArray | None = None
        else:
            R = as_matrix(rotation, "rotation", (n, n))
            if not np.allclose(R.T @ R, np.eye(n), atol=1e-9):
                raise InputError("rotation must be an orthogonal matrix (R^T R = I to 1e-9)")
            self.rotation = readonly(R.copy())
        if velocity is None:
            self._vel_fn: Callable[[float], ArrayLike] | None = None
            self._v0 = readonly(np.zeros(n))
        elif callable(velocity):
            if self._center_fn is None:
                raise InputError(
                    "a callable velocity needs a callable center(t); for constant velocity "
                    "pass an array"
                )
            self._vel_fn = velocity
            self._v0 = readonly(_coords(as_vector(velocity(0.0), "velocity(0)", n),
                                        "velocity(0)"))
        else:
            if self._center_fn is not None:
                raise InputError(
                    "with a callable center(t) give the velocity as a callable velocity(t) "
                    "(or leave it out for a central difference), got a constant array"
                )
            self._vel_fn = None
            self._v0 = readonly(_coords(as_vector(velocity, "velocity", n), "velocity"))
        self._quadric = bool(np.all(self.exponents == 1.0))

    # -- motion -----------------------------------------------------------------------------
    @property
    def is_linear_motion(self) -> bool:
        """True when the centre is ``c0 + ċ t`` with constant ``ċ`` (vectorisable)."""
        return self._center_fn is None and self._vel_fn is None

    def center_at(self, t: float = 0.0) -> FloatArray:
        """Centre ``c(t)`` [state units], shape ``(n,)``."""
        if self._center_fn is not None:
            return as_vector(self._center_fn(t), "center(t)", self.dim)
        return self._c0 + self._v0 * t

    def velocity_at(self, t: float = 0.0) -> FloatArray:
        """Centre velocity ``ċ(t)`` [state units/s], shape ``(n,)``."""
        if self._vel_fn is not None:
            return as_vector(self._vel_fn(t), "velocity(t)", self.dim)
        if self._center_fn is not None:
            cp = as_vector(self._center_fn(t + _FD_STEP), "center(t)", self.dim)
            cm = as_vector(self._center_fn(t - _FD_STEP), "center(t)", self.dim)
            return (cp - cm) / (2 * _FD_STEP)
        return self._v0

    @property
    def center(self) -> FloatArray:
        """Centre at ``t = 0``."""
        return self._c0

    def fallback_normal(self) -> FloatArray:
        """First body axis (where the gradient vanishes, i.e. at the centre)."""
        if self.rotation is not None:
            return self.rotation[:, 0].copy()
        return super().fallback_normal()

    # -- contract ---------------------------------------------------------------------------
    def _evaluate(self, X: FloatArray, t: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        c = self.center_at(t)
        v = self.velocity_at(t)
        d = X - c
        with np.errstate(over="ignore"):  # far beyond the axes s is inf: clipped / capped below
            y = d @ self.rotation if self.rotation is not None else d
            s = y / self.axes
        if self._quadric:
            s = np.clip(s, -1e149, 1e149)
            gamma = np.einsum("kj,kj->k", s, s)
            gl = 2.0 * s / self.axes
        else:
            p = self.exponents
            with np.errstate(divide="ignore"):
                ls = np.log(np.abs(s))
            gamma = np.exp(np.minimum(2.0 * p * ls, _LOG_CAP)).sum(axis=1)
            gl = (2.0 * p / self.axes) * np.exp(np.minimum((2.0 * p - 1.0) * ls, _GRAD_LOG_CAP))
            gl *= np.sign(s)
        g = gl @ self.rotation.T if self.rotation is not None else gl
        return gamma - 1.0, g, -(g @ v)

    def __repr__(self) -> str:
        return (
            f"{type(self).__name__}(center={self._c0.tolist()}, axes={self.axes.tolist()}, "
            f"exponents={self.exponents.astype(int).tolist()})"
        )


class Sphere(Ellipsoid):
    r"""Sphere / circle: :math:`h = |x - c(t)|^2 / R^2 - 1`.

    Parameters
    ----------
    center
        Centre [state units], ``(n,)`` or a callable ``c(t)``.
    radius
        Radius ``R > 0`` [state units].
    velocity
        Centre velocity [state units/s], ``(n,)`` or callable. Default 0.
    """

    def __init__(
        self, center: CenterSpec, radius: float, velocity: CenterSpec | None = None
    ) -> None:
        self.radius = positive(radius, "radius", " [state units]")
        if not AXES_RANGE[0] <= self.radius <= AXES_RANGE[1]:
            raise InputError(f"radius must lie in [{AXES_RANGE[0]:g}, {AXES_RANGE[1]:g}] "
                             f"[state units], got {radius!r}")
        super().__init__(center, self.radius, 1, None, velocity)

    def __repr__(self) -> str:
        return f"Sphere(center={self._c0.tolist()}, radius={self.radius:g})"


class HalfSpace(Obstacle):
    r"""Half-space obstacle :math:`\{x : \hat n^\top x < b\}`: :math:`h = \hat n^\top x - b`.

    ``normal`` and ``offset`` are divided by ``|normal|`` so that ``h`` is the signed distance.

    Parameters
    ----------
    normal
        Outward normal (pointing into free space), shape ``(n,)``, non-zero.
    offset
        Offset ``b`` [state units · ``|normal|``]; the surface is ``normal·x = offset``.
    """

    def __init__(self, normal: ArrayLike, offset: float) -> None:
        unit, big, ns = unit_vector(normal, "normal")  # |normal| never overflows (1e308 entries)
        off = as_finite(offset, "offset")
        self.dim = unit.shape[0]
        self.normal = readonly(unit)
        self.offset = (off / big) / ns
        if not abs(self.offset) <= COORD_LIMIT:  # b / |normal|: the signed distance's offset
            raise InputError(f"offset / |normal| must lie within +-{COORD_LIMIT:g} [state units] "
                             f"(then n·x - b cannot overflow), got {offset!r} / {big * ns:g}")

    def fallback_normal(self) -> FloatArray:
        return self.normal.copy()

    def _evaluate(self, X: FloatArray, t: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        K = X.shape[0]
        # einsum, not @: a product beyond the float range is inf without a warning (the
        # offset's bound keeps the subtraction finite whenever the product is)
        return (np.einsum("kj,j->k", X, self.normal) - self.offset, np.tile(self.normal, (K, 1)),
                np.zeros(K))

    def __repr__(self) -> str:
        return f"HalfSpace(normal={self.normal.tolist()}, offset={self.offset:g})"


class ExpandedObstacle(Obstacle):
    r"""Expanded obstacle for second-order states (the paper's Section 4; MATH §4).

    For a state holding a position ``p`` and a velocity ``v`` and a ball of radius ``R`` with
    centre ``c(t) = c_0 + ċ t``:

    .. math::  h = k\,(\rho - R - \alpha) + u^\top (v - \dot c),
               \qquad \rho = |p - c|,\ u = (p - c)/\rho

    i.e. ``h = k (d - R - α) + ḋ``.  ``h >= 0`` for all time implies
    ``d - R - α >= (d(0) - R - α) e^{-k t}``.  Its normal is never parallel to the upper
    vectors of ``ṗ = v``, so EDSM can keep ``ṗ = v`` exactly.

    Parameters
    ----------
    center
        Ball centre at ``t = 0`` [m], shape ``(d,)``.
    radius
        Ball (safety) radius ``R > 0`` [m].
    k
        Convergence rate ``k > 0`` [1/s]. Default 1.
    alpha
        Expansion / safety margin ``α >= 0`` [m]. Default 0.
    velocity
        Constant centre velocity ``ċ`` [m/s], shape ``(d,)``. Default 0.
    position, speed
        State indices of ``p`` and ``v`` (``d`` each). Default ``0..d-1`` and ``d..2d-1``.
    dim
        State dimension ``n``. Default: one more than the largest index used.
    """

    def __init__(
        self,
        center: ArrayLike,
        radius: float,
        k: float = 1.0,
        alpha: float = 0.0,
        velocity: ArrayLike | None = None,
        position: Sequence[int] | None = None,
        speed: Sequence[int] | None = None,
        dim: int | None = None,
    ) -> None:
        self.center, self.radius, self.alpha = _ball(center, radius, alpha)
        d = self.center.shape[0]
        self.k = positive(k, "k", " [1/s]")
        self.velocity = readonly(
            np.zeros(d) if velocity is None
            else _coords(as_vector(velocity, "velocity", d), "velocity")
        )
        self.position, self.speed, self.dim = _state_indices(d, position, speed, dim)

    def center_at(self, t: float = 0.0) -> FloatArray:
        """Ball centre ``c(t)`` [m]."""
        return self.center + self.velocity * t

    def fallback_normal(self) -> FloatArray:
        e = np.zeros(self.dim)
        e[self.speed[0]] = 1.0
        return e

    def _evaluate(self, X: FloatArray, t: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        cd = self.velocity
        P = X[:, self.position] - self.center_at(t)
        W = X[:, self.speed] - cd
        tiny = 1e-12 * max(self.radius, 1.0)
        rho, U, rho_s = _radial(P, tiny)
        uw = np.einsum("kj,kj->k", U, W)
        h = self.k * (rho - self.radius - self.alpha) + uw
        # (I - u u^T) w / rho : derivative of u.w with respect to p
        tang = (W - uw[:, None] * U) / rho_s[:, None]
        g = np.zeros_like(X)
        g[:, self.position] = self.k * U + tang
        g[:, self.speed] = U
        # d/dt with c(t) = c0 + cd t: drho/dt = -u.cd, du/dt = -(I - u u^T) cd / rho
        ht = -self.k * (U @ cd) - tang @ cd
        return h, g, ht

    def __repr__(self) -> str:
        return (
            f"ExpandedObstacle(center={self.center.tolist()}, radius={self.radius:g}, "
            f"k={self.k:g}, alpha={self.alpha:g})"
        )


class BrakingBall(Obstacle):
    r"""The braking barrier of a static ball for a double integrator with box-limited input.

    For a state holding a position ``p`` and a velocity ``v`` (``ṗ = v``, ``v̇ = a``) whose
    input is bounded by ``|a_j| <= a_max`` on every component, and a static ball of centre
    ``c`` and radius ``R`` with margin ``α``:

    .. math::  h(p, v) = \operatorname{dist}\bigl(c, [p, e]\bigr) - R - \alpha,
               \qquad e = p + v \Bigl(\frac{|v|}{2 a_{max}} + \tau\Bigr)

    the distance from the centre to the straight stopping segment of full braking, lengthened
    by the look-ahead ``τ |v|``, less ``R + α``.  ``h >= 0`` implies ``|p − c| >= R + α``
    (``p`` is on the segment).

    **Theorem (full braking keeps every such barrier; MATH "Input limits: braking
    barriers").**  The brake ``a_b = −a_max v/|v|`` (``0`` at ``v = 0``) is admissible
    (``|a_b,j| = a_max |v_j|/|v| <= a_max``).  Under it ``d(v|v|)/dt = −2 a_max v`` and
    ``d(τ v)/dt = −τ a_max v/|v|``, so ``ė = −τ a_max v/|v|``: the end ``e`` moves back along
    the segment towards ``p`` while ``p`` moves along it towards ``e`` (at ``v = 0`` both
    rest).  The segment at a later time is a subset of the earlier one, so
    ``dist(c, [p, e])`` — hence ``h`` — is non-decreasing, for *every* ball at once (the
    brake does not depend on the ball).  Where ``v ≠ 0`` and ``c ∉ [p, e]``, ``h`` is C¹
    (distance to a convex set, envelope theorem): ``∇_p h = n̂``,
    ``∇_v h = s* Jᵀ n̂``, with ``n̂`` the unit vector from ``c`` to the closest point
    ``p + s* (e − p)`` and ``J = ∂e/∂v = (|v|/(2 a_max) + τ) I + v vᵀ/(2 a_max |v|)``; along
    the brake ``ḣ = (1 − s*) n̂ᵀ v − s* τ a_max n̂ᵀ v/|v| >= 0`` (the rate of the distance to
    a shrinking, nested segment).  At ``v = 0`` the segment is the point ``p`` and ``h`` is
    ``min(|p − c|, |e − c|) − R − α`` near it, a minimum of two C¹ pieces; the piece of ``e``
    is the binding one (its ``∇_v h = τ n̂``; the piece of ``p`` has ``ḣ = n̂ᵀ v = 0``
    there), and it is the one evaluated (``s* = 1``), so a row keeps the minimum (Glotfelter,
    Cortés & Egerstedt, "Nonsmooth barrier functions", IEEE L-CSS 2017).  Hence at any state
    with every ``h_i >= 0``, the rate bounds ``∇h_iᵀ ẋ >= β_i`` with ``β_i <= 0``
    (``β_i = −γ h_i`` of ``rows="cbf"``, ``min(ξ ḣ_i⁰, −γ h_i)`` of ``rows="edsm"``) are met
    together by ``ẋ = (v, a_b)`` within the box, for any number of balls: the filter's QP is
    feasible without slack and the closed loop keeps ``ḣ_i >= −γ h_i``, so
    ``h_i(t) >= h_i(0) e^{−γ t} >= 0`` (comparison lemma) and no ball is entered.
    ``{x : h_i(x) >= 0 ∀ i}`` is the set of starts the filter certifies
    (:func:`viable_start`).  Assumptions: ``ṗ = v`` exactly (the filter's upper part is the
    positions, with ``f_U(x) = v``), ``v̇ = a`` with ``|a_j| <= a_max``, static balls.  A
    start outside the set may still be saved (the set is part of the viability kernel:
    straight-line braking only); there the filter may need slack, and says so.

    **Why the look-ahead ``τ`` [our choice].**  With ``τ = 0`` the barrier's input gradient
    ``∇_v h`` vanishes at ``v = 0``: a state at rest on ``h = 0`` with the nominal pushing
    into the ball is a sliding stop whose brake switches sign at ``v = 0``, and a sampled
    loop chatters through it (RK4 at dt = 0.02 s dipped to ``h = −0.02``, shrinking only like
    dt).  ``τ > 0`` gives the rows authority ``τ`` at rest, so the stop is approached
    smoothly; it costs a ``τ |v|`` longer segment.

    Parameters
    ----------
    center
        Ball centre [m], shape ``(d,)``.
    radius
        Ball radius ``R > 0`` [m].
    a_max
        Braking acceleration ``a_max > 0`` [m/s^2]: at most the smallest bound of the input box
        over the velocity components.
    alpha
        Margin ``α >= 0`` [m]. Default 0.
    lookahead
        ``τ >= 0`` [s]. Default 0.1.
    position, speed, dim
        The state's indices of ``p`` and ``v`` and its dimension, as for
        :class:`ExpandedObstacle`.
    """

    def __init__(
        self,
        center: ArrayLike,
        radius: float,
        a_max: float,
        alpha: float = 0.0,
        lookahead: float = 0.1,
        *,
        position: Sequence[int] | None = None,
        speed: Sequence[int] | None = None,
        dim: int | None = None,
    ) -> None:
        self.center, self.radius, self.alpha = _ball(center, radius, alpha)
        self.a_max = positive(a_max, "a_max", " [m/s^2]")
        self.lookahead = nonnegative(lookahead, "lookahead", " [s]")
        self.position, self.speed, self.dim = _state_indices(self.center.shape[0], position,
                                                             speed, dim)

    @classmethod
    def from_expanded(cls, obstacle: ExpandedObstacle, a_max: float,
                      lookahead: float = 0.1) -> BrakingBall:
        """The braking barrier of a static :class:`ExpandedObstacle`'s ball (same centre,
        radius, ``α`` and state indices; its ``k`` has no part in it)."""
        if not isinstance(obstacle, ExpandedObstacle):
            raise InputError(f"a braking barrier needs an ExpandedObstacle, got {obstacle!r}")
        if np.any(obstacle.velocity != 0.0):
            raise InputError(f"a braking barrier needs a static ball, {obstacle!r} moves with "
                             f"velocity {obstacle.velocity.tolist()}")
        return cls(obstacle.center, obstacle.radius, a_max, obstacle.alpha, lookahead,
                   position=obstacle.position, speed=obstacle.speed, dim=obstacle.dim)

    fallback_normal = ExpandedObstacle.fallback_normal

    def _evaluate(self, X: FloatArray, t: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        h, gp, gv = braking_barrier(X[:, None, self.position] - self.center,
                                    X[:, None, self.speed], self.radius + self.alpha,
                                    self.a_max, self.lookahead)
        g = np.zeros_like(X)
        g[:, self.position] = gp[:, 0]
        g[:, self.speed] = gv[:, 0]
        return h[:, 0], g, np.zeros(X.shape[0])

    def __repr__(self) -> str:
        return (
            f"BrakingBall(center={self.center.tolist()}, radius={self.radius:g}, "
            f"a_max={self.a_max:g}, alpha={self.alpha:g}, lookahead={self.lookahead:g})"
        )


def braking_barrier(
    P: FloatArray, V: FloatArray, margin: ArrayLike, a_max: ArrayLike, lookahead: ArrayLike
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The braking barrier of :class:`BrakingBall` and its gradient, vectorised (the
    reference; the single state's fast path is held equal to it by a test).

    ``P (..., d)`` the positions relative to the centres, ``V (..., d)`` the velocities (each
    broadcast against the other), ``margin = R + α`` [m], ``a_max`` [m/s^2] and
    ``lookahead`` ``τ`` [s] broadcast against ``P[..., 0]``.  Returns ``h (...)``,
    ``∂h/∂p (..., d)``, ``∂h/∂v (..., d)``.  At ``v = 0`` the end piece (``s* = 1``) is
    evaluated (the class docstring); where the centre lies on the segment
    (``h = −R − α``) the gradient is the unit vector of the first axis (never NaN).
    """
    with np.errstate(invalid="ignore", divide="ignore"):
        sp = np.sqrt(np.einsum("...j,...j->...", V, V))[..., None]
        inv_2a = 0.5 / np.asarray(a_max, dtype=float)[..., None]
        cv = sp * inv_2a + np.asarray(lookahead, dtype=float)[..., None]
        W = V * cv  # e − p
        ww = np.einsum("...j,...j->...", W, W)
        rw = np.einsum("...j,...j->...", P, W)
        s = np.where(ww > 0.0, np.clip(-rw / np.where(ww > 0.0, ww, 1.0), 0.0, 1.0), 1.0)
        Q = P + s[..., None] * W
        rho, U, _ = _radial(Q, 1e-300)
        vu = np.einsum("...j,...j->...", V, U)[..., None]
        gv = s[..., None] * (cv * U + V * vu * inv_2a / np.where(sp > 0.0, sp, 1.0))
    return rho - np.asarray(margin, dtype=float), U, gv


def _index(ix: list[int]) -> slice | list[int]:
    """A slice for contiguous increasing indices (cheaper than a fancy index), else them."""
    return slice(ix[0], ix[-1] + 1) if ix == list(range(ix[0], ix[-1] + 1)) else ix


def _braking_one(
    x: FloatArray, pos: slice | list[int], spd: slice | list[int], C: FloatArray,
    margin: FloatArray, inv_2a: FloatArray, tau: FloatArray, N: int, n: int,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """:func:`braking_barrier` of ``N`` balls at one state ``x (n,)`` (the single call's fast
    path, held equal to it in ``tests/test_limits_braking.py``): ``h (N,)``, ``grad (N, n)``,
    ``dhdt (N,)`` (zeros)."""
    P = x[pos] - C
    v = x[spd]
    sp = math.sqrt(float(v @ v))
    cv = sp * inv_2a + tau  # (N,): e − p = cv v
    if sp > 0.0:
        # s* = clip(−P·(e − p) / |e − p|², 0, 1) = clip(−P·v / (cv |v|²), 0, 1)
        s = np.clip((P @ v) / (-(sp * sp) * cv), 0.0, 1.0)
        Q = P + (s * cv)[:, None] * v
    else:  # at rest: the end piece, Q = P
        s, Q = np.ones(N), P
    rho = np.sqrt((Q * Q).sum(axis=1))
    if not rho.min() > 0.0:  # a centre on the segment: the reference (first axis, no NaN)
        h, gp, gv = braking_barrier(P, v, margin, 0.5 / inv_2a, tau)
        U, gvel = gp, gv
    else:
        h = rho - margin
        U = Q / rho[:, None]
        gvel = (s * cv)[:, None] * U
        if sp > 0.0:
            gvel += (s * inv_2a * (U @ v) / sp)[:, None] * v
    G = np.zeros((N, n))
    G[:, pos] = U
    G[:, spd] = gvel
    return h, G, np.zeros(N)


def viable_start(obstacles: Sequence[Obstacle] | ObstacleSet, x: ArrayLike, a_max: float,
                 t: float = 0.0, tol: float = 0.0,
                 lookahead: float = 0.1) -> bool | NDArray[np.bool_]:
    """Whether ``x`` (``(n,)``, or a batch ``(K, n)``) lies in the set that full braking at
    ``a_max`` [m/s^2] keeps clear of every ball (:class:`BrakingBall`'s theorem): every
    braking barrier (look-ahead ``lookahead`` [s]) ``>= −tol`` [m].  ``obstacles``: static
    :class:`ExpandedObstacle` (their balls) or :class:`BrakingBall` (their own ``a_max`` and
    look-ahead).  Use it for EDSM or any controller whose acceleration is bounded by
    ``a_max``: from a start where it is False, braking alone cannot be shown to avoid
    every ball."""
    a = positive(a_max, "a_max", " [m/s^2]")
    obs = obstacles.obstacles if isinstance(obstacles, ObstacleSet) else tuple(obstacles)
    balls = [o if isinstance(o, BrakingBall)
             else BrakingBall.from_expanded(o, a, lookahead)  # type: ignore[arg-type]
             for o in obs]
    H = evaluate_obstacles(balls, x, t)[0]
    ok = np.asarray(np.asarray(H >= -nonnegative(tol, "tol", " [m]")).all(axis=-1))
    return bool(ok) if ok.ndim == 0 else ok


@dataclass(frozen=True)
class FastQuadrics:
    """The stacked data of a set whose obstacles are all axis-aligned quadric ellipsoids or
    spheres in linear motion (:meth:`ObstacleSet.fast_data`): obstacle ``i`` has centre
    ``C0[i] + V[i] t`` and ``h_i(x, t) = Σ_j ((x_j − c_ij(t)) · inv_a[i, j])² − 1``.

    ``C0 (N, n)`` centres at ``t = 0`` [state units], ``V (N, n)`` centre velocities [state
    units/s], ``inv_a (N, n)`` inverse semi-axes [1/state units] (read-only arrays);
    ``moving``: some ``V`` is non-zero.
    """

    C0: FloatArray
    V: FloatArray
    inv_a: FloatArray
    moving: bool


@dataclass(frozen=True)
class HalfSpaces:
    """The stacked data of a set whose obstacles are all :class:`HalfSpace`
    (:meth:`ObstacleSet.halfspace_data`): ``h_i(x) = normals[i]·x − offsets[i]``.

    ``normals (N, n)`` unit normals, ``offsets (N,)`` [state units] (read-only arrays, in the
    set's order).
    """

    normals: FloatArray
    offsets: FloatArray


class ObstacleSet:
    """A fixed list of obstacles of one state dimension, evaluated together.

    Quadric :class:`Ellipsoid` / :class:`Sphere` obstacles that are axis-aligned and move with
    constant velocity are stacked and evaluated with one set of numpy operations; the others
    are evaluated one by one through their own contract.
    """

    def __init__(self, obstacles: Sequence[Obstacle] | ObstacleSet) -> None:
        obs: tuple[Obstacle, ...] = (
            obstacles.obstacles if isinstance(obstacles, ObstacleSet) else tuple(obstacles)
        )
        for i, o in enumerate(obs):
            if not isinstance(o, Obstacle):
                raise InputError(f"obstacles[{i}] must be an Obstacle, got {type(o).__name__}")
        dims = {o.dim for o in obs}
        if len(dims) > 1:
            raise ShapeError(f"all obstacles must have the same dimension, got {sorted(dims)}")
        self.obstacles: tuple[Obstacle, ...] = obs
        self.dim = dims.pop() if dims else 0
        fast = [
            i for i, o in enumerate(obs)
            if isinstance(o, Ellipsoid) and o._quadric and o.rotation is None
            and o.is_linear_motion
        ]
        self._fast = np.array(fast, dtype=int)
        # expanded balls sharing position/speed indices: one vectorised evaluation
        exp = [i for i, o in enumerate(obs) if type(o) is ExpandedObstacle]
        groups: dict[tuple[tuple[int, ...], tuple[int, ...]], list[int]] = {}
        for i in exp:
            o = cast(ExpandedObstacle, obs[i])  # type(o) is ExpandedObstacle (above)
            groups.setdefault((o.position, o.speed), []).append(i)
        self._exp_groups = [
            (np.array(ix, dtype=int), list(pos), list(spd),
             np.array([obs[i].center for i in ix]),  # type: ignore[attr-defined]
             np.array([obs[i].velocity for i in ix]),  # type: ignore[attr-defined]
             np.array([obs[i].radius for i in ix]),  # type: ignore[attr-defined]
             np.array([obs[i].alpha for i in ix]),  # type: ignore[attr-defined]
             np.array([obs[i].k for i in ix]))  # type: ignore[attr-defined]
            for (pos, spd), ix in groups.items()
        ]
        # braking barriers sharing position/speed indices: one vectorised evaluation
        brk: dict[tuple[tuple[int, ...], tuple[int, ...]], list[int]] = {}
        for i, o in enumerate(obs):
            if type(o) is BrakingBall:
                brk.setdefault((o.position, o.speed), []).append(i)
        self._brake_groups = [
            (np.array(ix, dtype=int), list(pos), list(spd),
             np.array([obs[i].center for i in ix]),  # type: ignore[attr-defined]
             np.array([obs[i].radius + obs[i].alpha for i in ix]),  # type: ignore[attr-defined]
             np.array([obs[i].a_max for i in ix]),  # type: ignore[attr-defined]
             np.array([obs[i].lookahead for i in ix]))  # type: ignore[attr-defined]
            for (pos, spd), ix in brk.items()
        ]
        brake = {i for ix in brk.values() for i in ix}
        #: every obstacle a braking barrier on the same indices: the single state's own path
        self._one_brake: tuple[Any, ...] | None = None
        if len(brk) == 1 and len(brake) == len(obs):
            _, pos_b, spd_b, C_b, m_b, a_b, tau_b = self._brake_groups[0]
            self._one_brake = (_index(pos_b), _index(spd_b), C_b, m_b, 0.5 / a_b, tau_b,
                               len(obs), self.dim)
        # rotated ellipsoids and superquadrics with linear motion: one vectorised evaluation
        gen = [
            i for i, o in enumerate(obs)
            if isinstance(o, Ellipsoid) and o.is_linear_motion and i not in set(fast)
        ]
        self._gen: tuple[Any, ...] | None = None
        if gen:
            el = [obs[i] for i in gen]
            n = self.dim
            self._gen = (
                np.array(gen, dtype=int),
                np.array([e._c0 for e in el]),  # type: ignore[attr-defined]
                np.array([e._v0 for e in el]),  # type: ignore[attr-defined]
                np.array([np.eye(n) if e.rotation is None else e.rotation  # type: ignore
                          for e in el]),
                np.array([e.axes for e in el]),  # type: ignore[attr-defined]
                np.array([e.exponents for e in el]),  # type: ignore[attr-defined]
                np.array([e._quadric for e in el]),  # type: ignore[attr-defined]
            )
        hs = [i for i, o in enumerate(obs) if type(o) is HalfSpace]
        self._half: tuple[Any, ...] | None = None
        if hs:
            self._half = (
                np.array(hs, dtype=int),
                np.array([obs[i].normal for i in hs]),  # type: ignore[attr-defined]
                np.array([obs[i].offset for i in hs]),  # type: ignore[attr-defined]
            )
        self._slow = sorted(set(range(len(obs))) - set(fast) - set(exp) - set(gen) - set(hs)
                            - brake)
        self._moving = False
        self._last: tuple[tuple[bytes, float], tuple[FloatArray, FloatArray, FloatArray]] | None
        self._last = None
        if fast:
            el = [cast(Ellipsoid, obs[i]) for i in fast]  # isinstance checked above
            self._C0 = np.array([e._c0 for e in el])  # type: ignore[attr-defined]
            self._V = np.array([e._v0 for e in el])  # type: ignore[attr-defined]
            self._inv_a = 1.0 / np.array([e.axes for e in el])  # type: ignore[attr-defined]
            self._moving = bool(np.any(self._V != 0.0))
            self._two_inv_a = 2.0 * self._inv_a
            #: |x - c| per axis beyond which |s| = |x - c| / a passes 1e149 (clipped there,
            #: before the division can overflow)
            self._clip_d = 1e149 / self._inv_a
            self._clip_min = float(self._clip_d.min())
            self._c0_max = float(np.abs(self._C0).max())
        self._all_fast = len(self._slow) == 0 and not exp and not gen and not hs and not brake
        #: every obstacle is a HalfSpace (then ``_half[0]`` is ``0, 1, ..., N - 1``)
        self._all_half = bool(hs) and len(hs) == len(obs)
        #: some obstacle may have ∂h/∂t != 0 (moving quadrics or balls, or any other kind)
        self._rates = bool(
            self._moving or self._slow
            or any(np.any(g[4] != 0.0) for g in self._exp_groups)
            or (self._gen is not None and np.any(self._gen[2] != 0.0))
        )

    def __len__(self) -> int:
        return len(self.obstacles)

    @property
    def moving(self) -> bool:
        """True if some stacked quadric moves (a non-zero velocity)."""
        return self._moving

    @property
    def all_fast(self) -> bool:
        """True if every obstacle is an axis-aligned quadric in linear motion (then one
        vectorised evaluation serves the whole set)."""
        return self._all_fast

    @property
    def has_rates(self) -> bool:
        """True if some obstacle may have ``∂h/∂t != 0`` (moving quadrics or balls, or any
        other kind)."""
        return self._rates

    def evaluate_finite(self, i: int, X: FloatArray, t: float) -> tuple[FloatArray, FloatArray,
                                                                        FloatArray]:
        """Obstacle ``i``'s ``h (K,)``, ``grad (K, n)``, ``dhdt (K,)`` for a validated, finite
        batch ``X`` (no input checks: the caller's hot path has done them)."""
        return self.obstacles[i]._evaluate(X, t)

    def fast_data(self) -> FastQuadrics | None:
        """The stacked quadrics (:class:`FastQuadrics`) when *every* obstacle is an
        axis-aligned quadric ellipsoid or sphere in linear motion (one vectorised
        evaluation, and the compiled filter's own), else None."""
        if not (self._all_fast and len(self._fast)):
            return None
        return FastQuadrics(readonly(self._C0.copy()), readonly(self._V.copy()),
                            readonly(self._inv_a.copy()), self._moving)

    def halfspace_data(self) -> HalfSpaces | None:
        """The stacked half-spaces (:class:`HalfSpaces`) when *every* obstacle is a
        :class:`HalfSpace`, else None."""
        if not self._all_half or self._half is None:
            return None
        return HalfSpaces(readonly(np.array(self._half[1], dtype=np.float64)),
                          readonly(np.array(self._half[2], dtype=np.float64)))

    def evaluate_batch(self, X: FloatArray, t: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``h (K, N)``, ``grad (K, N, n)``, ``dhdt (K, N)`` for a validated batch ``X``."""
        K, n = X.shape
        N = len(self.obstacles)
        if self._all_fast:
            return self._eval_fast(X, t)
        H = np.empty((K, N))
        Gr = np.empty((K, N, n))
        Ht = np.empty((K, N))
        if self._fast.size:
            h, g, ht = self._eval_fast(X, t)
            H[:, self._fast] = h
            Gr[:, self._fast] = g
            Ht[:, self._fast] = ht
        if self._gen is not None:
            ix = self._gen[0]
            H[:, ix], Gr[:, ix], Ht[:, ix] = _eval_general(X, t, *self._gen[1:])
        if self._half is not None:
            ix, Nh, bh = self._half
            H[:, ix] = np.einsum("kj,ij->ki", X, Nh) - bh  # no warning (HalfSpace._evaluate)
            Gr[:, ix] = Nh
            Ht[:, ix] = 0.0
        for grp in self._exp_groups:
            ix = grp[0]
            H[:, ix], Gr[:, ix], Ht[:, ix] = _eval_expanded(X, t, *grp[1:])
        for ix, pos, spd, C, margin, a, tau in self._brake_groups:
            H[:, ix], gp, gv = braking_barrier(X[:, None, pos] - C, X[:, None, spd], margin, a,
                                               tau)
            g = np.zeros((K, ix.size, n))
            g[:, :, pos] = gp
            g[:, :, spd] = gv
            Gr[:, ix] = g
            Ht[:, ix] = 0.0
        for i in self._slow:
            h1, g1, ht1 = self.obstacles[i]._evaluate(X, t)
            H[:, i] = h1
            Gr[:, i] = g1
            Ht[:, i] = ht1
        return H, Gr, Ht

    def evaluate_one(self, x: FloatArray, t: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``h (N,)``, ``grad (N, n)``, ``dhdt (N,)`` for one validated state ``x (n,)``.

        The last result is kept (read-only arrays): a reference method and a QP filter that
        share this set evaluate the obstacles once per control step.
        """
        key = (x.tobytes(), t)
        last = self._last
        if last is not None and last[0] == key:
            return last[1]
        out = self._evaluate_one(x, t)
        for a in out:
            a.setflags(write=False)
        self._last = (key, out)
        return out

    def _evaluate_one(self, x: FloatArray, t: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        if self._one_brake is not None:
            return _braking_one(x, *self._one_brake)
        if self._all_fast:
            C = self._C0 + self._V * t if self._moving else self._C0
            D = x - C  # never overflows (COORD_LIMIT)
            if not np.all(np.abs(D) < self._clip_d):  # |s| >= 1e149: clip before scaling
                D = np.clip(D, -self._clip_d, self._clip_d)
            S = D * self._inv_a
            G = self._two_inv_a * S
            H = (S * S).sum(axis=1) - 1.0
            Ht = -(G * self._V).sum(axis=1) if self._moving else np.zeros(H.shape[0])
            return H, G, Ht
        H2, G2, Ht2 = self.evaluate_batch(x[None, :], t)
        return H2[0], G2[0], Ht2[0]

    def _eval_fast(self, X: FloatArray, t: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        C = self._C0 + self._V * t if self._moving else self._C0
        K, n = X.shape
        # |x - c| < clip_min bounds every |s| = |x - c| / a below 1e149: nothing to clip
        xmax = (max(map(abs, X.ravel().tolist()), default=0.0) if X.size <= 64  # (cheaper)
                else float(np.abs(X).max()))
        near = xmax + (float(np.abs(C).max()) if self._moving else self._c0_max) < self._clip_min
        if n <= 4 and K > 64 and near:  # few coordinates: one (K, N) array per coordinate
            G = np.empty((K, C.shape[0], n))
            H = np.full((K, C.shape[0]), -1.0)
            for j in range(n):
                Sj = np.subtract.outer(X[:, j], C[:, j])
                Sj *= self._inv_a[:, j]
                H += Sj * Sj
                G[:, :, j] = Sj
            G *= 2.0 * self._inv_a
            Ht = -np.einsum("kij,ij->ki", G, self._V) if self._moving else np.zeros(H.shape)
            return H, G, Ht
        return self._eval_fast_general(X, C, near)

    def _eval_fast_general(
        self, X: FloatArray, C: FloatArray, near: bool
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        D = X[:, None, :] - C  # never overflows (COORD_LIMIT)
        if not near:  # some |s| may pass 1e149: clip |x - c| first (no overflow, H finite)
            D = np.clip(D, -self._clip_d, self._clip_d)
        S = D * self._inv_a
        H = np.einsum("kij,kij->ki", S, S) - 1.0
        G = (2.0 * self._inv_a) * S
        Ht = -np.einsum("kij,ij->ki", G, self._V) if self._moving else np.zeros(H.shape)
        return H, G, Ht

    def native_table(self) -> tuple[NDArray[np.int32], NDArray[np.int32], FloatArray] | None:
        """The obstacles packed for the compiled single-state safe rule (``edsm_qp/_native.c``,
        ``SafeKernel``), or ``None`` if some obstacle is of a kind it does not evaluate.

        Covered: axis-aligned quadric :class:`Ellipsoid` / :class:`Sphere` in linear motion
        (kind 0), :class:`ExpandedObstacle` (kind 1), :class:`HalfSpace` (kind 2), evaluated
        by the formulas of their ``_evaluate``.  Returns ``kinds (N,)``, ``ix (N, 2n + 1)`` (an
        expanded ball's ``d``, position and speed indices) and ``P (N, 3n + 4)`` (centre or
        normal, velocity, ``1/axes``, then ``R``, ``α``, ``k``, offset).
        """
        n, N = self.dim, len(self.obstacles)
        fast = set(self._fast.tolist())
        kinds = np.zeros(N, dtype=np.int32)
        ix = np.zeros((N, 2 * n + 1), dtype=np.int32)
        P = np.zeros((N, 3 * n + 4))
        for i, o in enumerate(self.obstacles):
            if i in fast:
                e = cast(Ellipsoid, o)
                P[i, :n], P[i, n:2 * n] = e._c0, e._v0  # type: ignore[attr-defined]
                P[i, 2 * n:3 * n] = 1.0 / np.asarray(e.axes, dtype=float)
            elif type(o) is ExpandedObstacle:
                d = o.center.shape[0]
                kinds[i] = 1
                ix[i, 0] = d
                ix[i, 1:1 + d], ix[i, 1 + d:1 + 2 * d] = o.position, o.speed
                P[i, :d], P[i, n:n + d] = o.center, o.velocity
                P[i, 3 * n:3 * n + 3] = o.radius, o.alpha, o.k
            elif type(o) is HalfSpace:
                kinds[i] = 2
                P[i, :n], P[i, 3 * n + 3] = o.normal, o.offset
            else:
                return None
        return kinds, ix, P

    def fallback_normals(self) -> FloatArray:
        """``(N, n)`` unit directions used where a gradient vanishes."""
        if not self.obstacles:
            return np.zeros((0, self.dim))
        return np.array([o.fallback_normal() for o in self.obstacles])

    def velocities(
        self, t: float, idx: int | NDArray[np.intp], nhat: FloatArray, rate: ArrayLike
    ) -> FloatArray:
        """Velocities of obstacles ``idx`` (any shape ``S``) at time ``t`` [s], shape ``S + (n,)``.

        A rigid obstacle (:class:`Ellipsoid`: its centre velocity; :class:`HalfSpace`: 0) gives its
        own; any other gives the normal projection ``-rate n̂`` of its ``∂h/∂t`` (``nhat`` the unit
        normals ``S + (n,)``, ``rate = ∂h/∂t / |n|`` shape ``S``).
        """
        V = np.zeros((len(self.obstacles), self.dim))
        rigid = np.ones(len(self.obstacles), dtype=bool)
        for i, o in enumerate(self.obstacles):
            if isinstance(o, Ellipsoid):
                V[i] = o.velocity_at(t)
            elif not isinstance(o, HalfSpace):
                rigid[i] = False
        if rigid.all():
            return np.broadcast_to(V[idx], np.shape(nhat))
        r = rigid[idx]
        return np.where(np.asarray(r)[..., None], V[idx], -np.asarray(rate)[..., None] * nhat)


def _eval_general(
    X: FloatArray, t: float, C0: FloatArray, V: FloatArray, R: FloatArray, axes: FloatArray,
    p: FloatArray, quadric: NDArray[np.bool_],
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Vectorised :meth:`Ellipsoid._evaluate` of a group ``(K, Ng)`` (same formulas)."""
    d = X[:, None, :] - (C0 + V * t)
    with np.errstate(over="ignore"):  # far beyond the axes s is inf: clipped / capped below
        s = np.einsum("kgn,gnm->kgm", d, R) / axes
    gamma = np.empty(s.shape[:2])
    gl = np.empty_like(s)
    q = quadric
    if q.any():
        sq = np.clip(s[:, q], -1e149, 1e149)
        gamma[:, q] = np.einsum("kgj,kgj->kg", sq, sq)
        gl[:, q] = 2.0 * sq / axes[q]
    if not q.all():
        nq = ~q
        sn = s[:, nq]
        pn = p[nq]
        with np.errstate(divide="ignore"):
            ls = np.log(np.abs(sn))
        gamma[:, nq] = np.exp(np.minimum(2.0 * pn * ls, _LOG_CAP)).sum(axis=2)
        g2 = (2.0 * pn / axes[nq]) * np.exp(np.minimum((2.0 * pn - 1.0) * ls, _GRAD_LOG_CAP))
        gl[:, nq] = g2 * np.sign(sn)
    g = np.einsum("kgm,gnm->kgn", gl, R)
    return gamma - 1.0, g, -np.einsum("kgn,gn->kg", g, V)


def _radial(
    P: FloatArray, tiny: float | FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``|P|``, ``P/|P|`` and ``max(|P|, tiny)`` over the last axis of ``P``, without overflow.

    The unit vector is the first axis where ``|P| <= tiny`` (the third output is then
    ``tiny``).  Beyond ``|P| ~ 1e154`` the norm is formed on ``P / max|P_j|`` (the direction
    stays exact; ``|P|`` is ``inf`` only beyond the float range).
    """
    rho = np.sqrt(np.einsum("...j,...j->...", P, P))
    e0 = np.zeros(P.shape[-1])
    e0[0] = 1.0
    if float(rho.max(initial=0.0)) < math.inf:
        ok = rho > tiny
        rho_s = np.where(ok, rho, tiny)
        return rho, np.where(ok[..., None], P / rho_s[..., None], e0), rho_s
    m = np.abs(P).max(axis=-1)
    Q = P / np.where(m > 0.0, m, 1.0)[..., None]
    q = np.sqrt(np.einsum("...j,...j->...", Q, Q))
    with np.errstate(over="ignore"):
        rho = m * q
    ok = rho > tiny
    return rho, np.where(ok[..., None], Q / np.where(ok, q, 1.0)[..., None], e0), \
        np.where(ok, rho, tiny)


def _eval_expanded(
    X: FloatArray, t: float, pos: list[int], spd: list[int], C0: FloatArray, V: FloatArray,
    R: FloatArray, alpha: FloatArray, k: FloatArray,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Vectorised :meth:`ExpandedObstacle._evaluate` of a group ``(K, Ne)`` (same formulas)."""
    K, n = X.shape
    P = X[:, None, pos] - (C0 + V * t)  # (K, Ne, d)
    W = X[:, None, spd] - V
    tiny = 1e-12 * np.maximum(R, 1.0)
    rho, U, rho_s = _radial(P, tiny)
    uw = np.einsum("kij,kij->ki", U, W)
    h = k * (rho - R - alpha) + uw
    tang = (W - uw[..., None] * U) / rho_s[..., None]
    g = np.zeros((K, C0.shape[0], n))
    g[:, :, pos] = k[:, None] * U + tang
    g[:, :, spd] = U
    ht = -k * np.einsum("kij,ij->ki", U, V) - np.einsum("kij,ij->ki", tang, V)
    return h, g, ht


def evaluate_obstacles(
    obstacles: Sequence[Obstacle] | ObstacleSet, x: ArrayLike, t: float = 0.0
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Evaluate every obstacle at ``x`` (``(n,)``) or a batch ``X`` (``(K, n)``) at time ``t``.

    Returns ``h``, ``grad``, ``dhdt`` of shapes ``(N,)``, ``(N, n)``, ``(N,)`` for one state and
    ``(K, N)``, ``(K, N, n)``, ``(K, N)`` for a batch.
    """
    oset = obstacles if isinstance(obstacles, ObstacleSet) else ObstacleSet(obstacles)
    if len(oset) == 0:
        raise InputError("obstacles must hold at least one Obstacle")
    X, single = as_states(x, "x", oset.dim)
    H, G, Ht = oset.evaluate_batch(X, as_time(t))
    if single:
        return H[0], G[0], Ht[0]
    return H, G, Ht
