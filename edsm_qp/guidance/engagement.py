"""UAV-target-obstacle engagement kinematics in 2 or 3 dimensions (Zhang, Wang & Yu 2022, Sec. 4).

**One model for d = 2 and d = 3.**  The UAV is a point of constant speed ``v`` [m/s] whose
velocity direction ``v_hat`` is turned by an acceleration normal to it, ``a = sum_j a_j e_j``
(``d - 1`` components in the orthonormal basis ``e_j`` of the plane normal to ``v_hat``,
:func:`normal_basis`).  In 3-D the direction is given by the heading ``psi`` and the flight-path
angle ``gamma`` (climb positive)::

    v_hat = (cos g cos psi, cos g sin psi, sin g)
    e_1   = (-sin psi, cos psi, 0)                     (horizontal, to the left)
    e_2   = (-sin g cos psi, -sin g sin psi, cos g)    (up, in the normal plane)
    psi_dot = a_1 / (v cos g),   gamma_dot = a_2 / v   (v_hat, e_1, e_2 right-handed)

and the planar model is the case ``d = 2``: ``v_hat = (cos psi, sin psi)``, ``e_1`` the left
normal, ``psi_dot = a_1 / v`` -- exactly the 3-D model restricted to ``gamma = 0``, ``a_2 = 0``
(every expression below reduces to its planar form with the same floating-point operations;
``tests/test_guidance_3d.py`` checks a 3-D run in a plane against the planar run).  The
point-mass parametrisation is singular at ``gamma = +-90 deg`` (vertical flight), as usual.
For a body at distance ``d`` with unit LOS ``e`` and relative velocity ``w = v_body - v_uav``::

    d_dot = w . e,     Omega = (e x w) / d     (LOS rate vector)
    d_ddot = b + g . a,   g_j = -e_j . e,   b = a_body . e + |e x w|^2 / d

The rest of this docstring describes the planar (``d = 2``) names, which the 3-D forms
generalise (``theta`` the LOS azimuth, ``theta_dot`` the vector ``Omega``, ``g`` a vector).

Planar (d = 2) form.

The UAV is a point of constant speed ``v`` [m/s] and heading ``sigma`` [rad] turned by a
normal acceleration ``a`` [m/s^2] (``sigma_dot = a / v``, positive ``a`` turns left).  Every
other body (the target, obstacle ``i``) is described by its position, velocity and
acceleration.  For a body at line-of-sight (LOS) distance ``d`` and angle ``theta`` with unit LOS
``e_theta``, left normal ``e_perp`` and relative velocity ``w = v_body - v_uav``::

    d_dot = w . e_theta,          d theta_dot = w . e_perp
    d_ddot = b + g a,             g = sin(sigma - theta),
    b = a_body . e_theta + (w . e_perp)^2 / d

For the target the same quantities are the range ``r``, LOS angle ``q``, ``r_dot`` and
``q_dot``.  Everything is computed here, once, by :func:`relative_kinematics` (vectorised over
bodies and any leading batch axes, e.g. time) and by :func:`body_terms` (the scalar form used
by the guidance laws' hot path; tests check that both agree).

Degenerate geometry: a body at zero distance (``d <`` :data:`COINCIDENT_DISTANCE` = 1e-12 m) has
no LOS; there the LOS is
taken along the UAV heading (``theta = sigma``, so ``g = 0``) and the ``1/d`` terms
(``theta_dot`` and the centripetal part of ``b``) are set to 0 **[our choice]**, so no NaN or
inf ever leaves this module.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .._validate import as_real_array
from ..errors import InputError, NonFiniteError, ShapeError

__all__ = [
    "COINCIDENT_DISTANCE",
    "PATHS",
    "Engagement",
    "RelativeKinematics",
    "body_terms",
    "body_terms_2d",
    "body_terms_3d",
    "engagement",
    "frame_2d",
    "frame_3d",
    "kinematics_reference",
    "normal_basis",
    "relative_kinematics",
]

#: Distance [m] below which a body is treated as coincident with the UAV (it then has no LOS:
#: module docstring).  A floor on a distance in metres, not a divisor guard: it is far above
#: :data:`edsm_qp.constants.TINY` and the same number as ``GRAD_EPS`` by chance only.
COINCIDENT_DISTANCE = 1e-12


@dataclass(frozen=True)
class RelativeKinematics:
    """LOS kinematics of ``K`` bodies relative to the UAV; every array has shape ``(..., K)``.

    Attributes
    ----------
    d : ndarray
        Distance [m].
    theta : ndarray
        LOS angle from the x-axis, counter-clockwise [rad].
    d_dot : ndarray
        Distance rate [m/s].
    theta_dot : ndarray
        LOS rate [rad/s].
    b : ndarray
        Drift of ``d_ddot = b + g a`` [m/s^2].
    g : ndarray
        Input gain of ``d_ddot = b + g a`` [-], ``g = sin(sigma - theta)``.

    Notes
    -----
    In 3-D ``theta`` is the LOS azimuth, ``theta_dot`` the LOS-rate vector ``Omega``
    ``(..., K, 3)`` and ``g`` the gain vector ``(..., K, 2)`` of ``d_ddot = b + g . a``.
    """

    d: np.ndarray
    theta: np.ndarray
    d_dot: np.ndarray
    theta_dot: np.ndarray
    b: np.ndarray
    g: np.ndarray


@dataclass(frozen=True)
class Engagement:
    """UAV-target and UAV-obstacle kinematics; shapes ``(...)`` and ``(..., N)``.

    Attributes
    ----------
    r, q, r_dot, q_dot : ndarray
        Range [m], LOS angle [rad], range rate [m/s] and LOS rate [rad/s] to the target, ``(...)``.
    d, theta, d_dot, theta_dot, b, g : ndarray
        Per-obstacle distance [m], LOS angle [rad], distance rate [m/s], LOS rate [rad/s], drift
        ``b`` [m/s^2] and input gain ``g`` [-] of ``d_ddot = b + g a``, ``(..., N)``.

    Notes
    -----
    In 3-D ``q`` / ``theta`` are LOS azimuths, ``q_dot`` / ``theta_dot`` the LOS-rate vectors
    ``(..., 3)`` / ``(..., N, 3)`` and ``g`` has shape ``(..., N, 2)``.
    """

    r: np.ndarray
    q: np.ndarray
    r_dot: np.ndarray
    q_dot: np.ndarray
    d: np.ndarray
    theta: np.ndarray
    d_dot: np.ndarray
    theta_dot: np.ndarray
    b: np.ndarray
    g: np.ndarray

    def gamma(self, radius: ArrayLike, k: ArrayLike = 1.0, alpha: ArrayLike = 0.0) -> np.ndarray:
        """Expanded-obstacle value ``Gamma_i = k_i (d_i - R_i - alpha) + d_dot_i`` [m/s], (..., N).

        Parameters
        ----------
        radius : float or (N,) array
            Safety radius ``R_i`` [m].
        k : float or (N,) array
            Surface slope ``k_i`` [1/s].
        alpha : float or (N,) array
            Expansion (safety) parameter ``alpha`` [m].
        """
        return np.asarray(k) * (self.d - np.asarray(radius) - np.asarray(alpha)) + self.d_dot


def normal_basis(heading: ArrayLike,
                 flight_path: ArrayLike | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Velocity direction and normal-plane basis of the UAV (module docstring), vectorised.

    Parameters
    ----------
    heading : float or (...) array
        Heading ``psi`` [rad].
    flight_path : float or (...) array, optional
        Flight-path angle ``gamma`` [rad]; ``None`` gives the planar (``d = 2``) basis.

    Returns
    -------
    v_hat : (..., d) ndarray
        Unit velocity direction.
    E : (..., d - 1, d) ndarray
        Rows ``e_1`` (left, horizontal) and, in 3-D, ``e_2`` (up): the basis in which the
        normal acceleration ``a`` is given.
    """
    psi = np.asarray(heading, dtype=float)
    cs, sn = np.cos(psi), np.sin(psi)
    if flight_path is None:
        return np.stack((cs, sn), axis=-1), np.stack((-sn, cs), axis=-1)[..., None, :]
    gam = np.broadcast_to(np.asarray(flight_path, dtype=float), psi.shape)
    cg, sg = np.cos(gam), np.sin(gam)
    v_hat = np.stack((cg * cs, cg * sn, sg), axis=-1)
    e1 = np.stack((-sn, cs, np.zeros_like(cs)), axis=-1)
    e2 = np.stack((-sg * cs, -sg * sn, cg), axis=-1)
    return v_hat, np.stack((e1, e2), axis=-2)


#: The largest |entry| of a kinematic input (positions [m], velocities [m/s], accelerations
#: [m/s²], angles [rad]): its squares and products of two stay in the float range.
KINEMATIC_LIMIT = 1e150


def _finite(**arrays: ArrayLike) -> None:
    """Raise :class:`~edsm_qp.errors.NonFiniteError` naming the first non-finite input, and
    :class:`~edsm_qp.errors.InputError` for one that is not real numbers (complex, strings)
    or beyond :data:`KINEMATIC_LIMIT`."""
    for name, value in arrays.items():
        arr = as_real_array(value, name)
        if not np.all(np.isfinite(arr)):
            raise NonFiniteError(f"{name} must be finite, got {arr.tolist()!r}")
        if not (np.abs(arr) <= KINEMATIC_LIMIT).all():
            raise InputError(f"{name} must have entries within +-{KINEMATIC_LIMIT:g} (squares "
                             f"must stay in the float range), got {arr.tolist()!r}")


def _same_dim(dim: int, **arrays: ArrayLike | None) -> None:
    """Raise :class:`~edsm_qp.errors.ShapeError` unless each array ends in ``dim`` entries."""
    for name, value in arrays.items():
        if value is None:
            continue
        shape = np.shape(value)
        if not shape or shape[-1] != dim:
            raise ShapeError(f"{name} must end in {dim} components (the dimension of uav_pos), "
                             f"got shape {shape}")


def relative_kinematics(
    uav_pos: ArrayLike,
    heading: ArrayLike,
    speed: ArrayLike,
    body_pos: ArrayLike,
    body_vel: ArrayLike,
    body_acc: ArrayLike | None = None,
    flight_path: ArrayLike | None = None,
) -> RelativeKinematics:
    """LOS kinematics of bodies relative to the UAV, in 2 or 3 dimensions (vectorised).

    Parameters
    ----------
    uav_pos : (..., d) array
        UAV position [m], ``d`` = 2 or 3 (sets the dimension).
    heading : float or (...) array
        UAV heading ``psi`` [rad].
    speed : float or (...) array
        UAV speed ``v`` [m/s].
    body_pos, body_vel : (..., K, d) arrays
        Body positions [m] and velocities [m/s].
    body_acc : (..., K, d) array, optional
        Body accelerations [m/s^2]; zero if omitted.
    flight_path : float or (...) array, optional
        UAV flight-path angle ``gamma`` [rad] (3-D only; default 0).

    Returns
    -------
    RelativeKinematics
        Arrays of shape ``(..., K)``; in 3-D ``theta`` is the LOS azimuth, ``theta_dot`` the
        LOS-rate vector ``Omega`` ``(..., K, 3)`` and ``g`` has shape ``(..., K, 2)``.

    Raises
    ------
    ShapeError
        ``uav_pos`` does not end in 2 or 3 components, or ``flight_path`` given in 2-D.
    NonFiniteError
        NaN or inf in any input (named).
    """
    p = as_real_array(uav_pos, "uav_pos")
    _finite(uav_pos=p, heading=heading, speed=speed, body_pos=body_pos, body_vel=body_vel,
            body_acc=0.0 if body_acc is None else body_acc,
            flight_path=0.0 if flight_path is None else flight_path)
    dim = p.shape[-1] if p.ndim else 0
    if dim not in (2, 3):
        raise ShapeError(f"uav_pos must end in 2 or 3 components [m], got shape {p.shape}")
    _same_dim(dim, body_pos=body_pos, body_vel=body_vel, body_acc=body_acc)
    if dim == 2 and flight_path is not None:
        raise ShapeError("flight_path is a 3-D quantity; the positions are planar (d = 2)")
    if dim == 3 and flight_path is None:
        flight_path = 0.0
    v_hat, E = normal_basis(heading, flight_path)
    v = np.asarray(speed, dtype=float)
    bp = np.asarray(body_pos, dtype=float)
    bv = np.asarray(body_vel, dtype=float)
    vh = v_hat[..., None, :]
    r = bp - p[..., None, :]
    d = np.sqrt(np.sum(r * r, axis=-1))
    coincident = d < COINCIDENT_DISTANCE
    safe_d = np.where(coincident, 1.0, d)
    e = np.where(coincident[..., None], vh, r / safe_d[..., None])
    w = bv - v[..., None, None] * vh
    d_dot = np.sum(w * e, axis=-1)
    inv_d = np.where(coincident, 0.0, 1.0 / safe_d)
    if dim == 2:
        cross = e[..., 0] * w[..., 1] - e[..., 1] * w[..., 0]  # (e x w) . z
        cross2 = cross * cross
        omega = cross * inv_d
    else:
        cvec = np.cross(e, w)
        cross2 = np.sum(cvec * cvec, axis=-1)
        omega = cvec * inv_d[..., None]
    b = cross2 * inv_d
    if body_acc is not None:
        b = b + np.sum(np.asarray(body_acc, dtype=float) * e, axis=-1)
    g = -np.einsum("...jd,...kd->...kj", E, e)
    if dim == 2:
        g = g[..., 0]
    theta = np.arctan2(e[..., 1], e[..., 0])
    return RelativeKinematics(d=d, theta=theta, d_dot=d_dot, theta_dot=omega, b=b, g=g)


def engagement(
    uav_pos: ArrayLike,
    heading: ArrayLike,
    speed: ArrayLike,
    target_pos: ArrayLike,
    target_vel: ArrayLike,
    obstacle_pos: ArrayLike,
    obstacle_vel: ArrayLike,
    obstacle_acc: ArrayLike | None = None,
    flight_path: ArrayLike | None = None,
) -> Engagement:
    """Target and obstacle kinematics relative to the UAV (vectorised over leading axes).

    Parameters
    ----------
    uav_pos : (..., d) array
        UAV position [m], ``d`` = 2 or 3.
    heading : float or (...) array
        UAV heading [rad].
    speed : float or (...) array
        UAV speed [m/s].
    target_pos, target_vel : (..., d) arrays
        Target position [m] and velocity [m/s].
    obstacle_pos, obstacle_vel : (..., N, d) arrays
        Obstacle centre positions [m] and velocities [m/s].
    obstacle_acc : (..., N, d) array, optional
        Obstacle accelerations [m/s^2]; zero if omitted.
    flight_path : float or (...) array, optional
        UAV flight-path angle [rad] (3-D only; default 0).

    Returns
    -------
    Engagement
        In 3-D ``q`` is the LOS azimuth, ``q_dot`` / ``theta_dot`` the LOS-rate vectors
        ``(..., 3)`` / ``(..., N, 3)`` and ``g`` has shape ``(..., N, 2)``.
    """
    _finite(target_pos=target_pos, target_vel=target_vel, obstacle_pos=obstacle_pos,
            obstacle_vel=obstacle_vel,
            obstacle_acc=0.0 if obstacle_acc is None else obstacle_acc)
    dim_uav = np.shape(uav_pos)[-1] if np.ndim(uav_pos) else 0
    if np.size(obstacle_pos):
        _same_dim(dim_uav, target_pos=target_pos, target_vel=target_vel,
                  obstacle_pos=obstacle_pos, obstacle_vel=obstacle_vel, obstacle_acc=obstacle_acc)
    else:
        _same_dim(dim_uav, target_pos=target_pos, target_vel=target_vel)
    tp = np.asarray(target_pos, dtype=float)[..., None, :]
    tv = np.asarray(target_vel, dtype=float)[..., None, :]
    op = np.asarray(obstacle_pos, dtype=float)
    ov = np.asarray(obstacle_vel, dtype=float)
    dim = tp.shape[-1]
    if op.size == 0:
        op = op.reshape(op.shape[:-1] + (dim,)) if op.ndim >= 2 else np.zeros((0, dim))
        ov = ov.reshape(op.shape)
    shape = np.broadcast_shapes(tp.shape[:-2], op.shape[:-2])
    tp = np.broadcast_to(tp, shape + (1, dim))
    tv = np.broadcast_to(tv, shape + (1, dim))
    op = np.broadcast_to(op, shape + op.shape[-2:])
    ov = np.broadcast_to(ov, shape + ov.shape[-2:])
    bp = np.concatenate((tp, op), axis=-2)
    bv = np.concatenate((tv, ov), axis=-2)
    ba = None
    if obstacle_acc is not None:
        oa = np.broadcast_to(np.asarray(obstacle_acc, dtype=float), op.shape)
        ba = np.concatenate((np.zeros_like(tp), oa), axis=-2)
    rk = relative_kinematics(uav_pos, heading, speed, bp, bv, ba, flight_path)
    return Engagement(
        r=rk.d[..., 0],
        q=rk.theta[..., 0],
        r_dot=rk.d_dot[..., 0],
        q_dot=rk.theta_dot[..., 0, :] if dim == 3 else rk.theta_dot[..., 0],
        d=rk.d[..., 1:],
        theta=rk.theta[..., 1:],
        d_dot=rk.d_dot[..., 1:],
        theta_dot=rk.theta_dot[..., 1:, :] if dim == 3 else rk.theta_dot[..., 1:],
        b=rk.b[..., 1:],
        g=rk.g[..., 1:, :] if dim == 3 else rk.g[..., 1:],
    )


def body_terms(
    px: float, py: float, cs: float, sn: float, v: float,
    bx: float, by: float, bvx: float, bvy: float, bax: float = 0.0, bay: float = 0.0,
) -> tuple[float, float, float, float, float]:
    """Scalar LOS kinematics of one body (the hot-path form of :func:`relative_kinematics`).

    Parameters
    ----------
    px, py : float
        UAV position [m].
    cs, sn : float
        ``cos(sigma)``, ``sin(sigma)`` of the UAV heading.
    v : float
        UAV speed [m/s].
    bx, by, bvx, bvy, bax, bay : float
        Body position [m], velocity [m/s] and acceleration [m/s^2].

    Returns
    -------
    tuple of float
        ``(d, d_dot, theta_dot, b, g)`` in [m], [m/s], [rad/s], [m/s^2], [-].
    """
    rx = bx - px
    ry = by - py
    d = math.hypot(rx, ry)
    wx = bvx - v * cs
    wy = bvy - v * sn
    if d < COINCIDENT_DISTANCE:
        return d, wx * cs + wy * sn, 0.0, bax * cs + bay * sn, 0.0
    ex = rx / d
    ey = ry / d
    w_perp = wy * ex - wx * ey
    return (
        d,
        wx * ex + wy * ey,
        w_perp / d,
        bax * ex + bay * ey + w_perp * w_perp / d,
        sn * ex - cs * ey,
    )


def frame_2d(heading: float, flight_path: float = 0.0) -> tuple[float, ...]:
    """Scalar planar basis in the layout of :func:`frame_3d` (the plane ``z = 0``, ``gamma = 0``).

    Parameters
    ----------
    heading : float
        Heading ``sigma`` [rad].
    flight_path : float
        Ignored (a planar UAV has none); there for the signature of :func:`frame_3d`.

    Returns
    -------
    tuple of float
        ``(cos s, sin s, 0, -sin s, cos s, 0, 0, 0, 1)``: ``v_hat``, ``e_1`` (left) and
        ``e_2 = z`` (normal to the plane) [-].
    """
    cs = math.cos(heading)
    sn = math.sin(heading)
    return (cs, sn, 0.0, -sn, cs, 0.0, 0.0, 0.0, 1.0)


def body_terms_2d(
    p: Sequence[float], f: Sequence[float], v: float,
    bp: Sequence[float], bv: Sequence[float], ba: Sequence[float] = (0.0, 0.0),
) -> tuple[float, float, float, float, float, float, float, float]:
    """Scalar planar LOS kinematics of one body, in the layout of :func:`body_terms_3d`.

    The planar body as a 3-D one in the plane ``z = 0``: ``Omega = (0, 0, theta_dot)`` and
    ``g = (g, 0)``, the numbers of :func:`body_terms`, so that the n-D law kernel
    (:mod:`edsm_qp.guidance.kernel`) serves both dimensions.

    Parameters and return values as for :func:`body_terms_3d`, with 2 floats for ``p``, ``bp``,
    ``bv``, ``ba``; of the basis ``f`` only ``f[0], f[1] = cos(sigma), sin(sigma)`` are read
    (:func:`frame_2d`).  The result is ``(d, d_dot, 0, 0, theta_dot, b, g, 0)``.

    Raises
    ------
    TypeError
        A body vector without exactly 2 components (the laws report it as a
        :class:`~edsm_qp.errors.ShapeError`).
    """
    d, dd, thd, b, g = body_terms(p[0], p[1], f[0], f[1], v, *bp, *bv, *ba)
    return d, dd, 0.0, 0.0, thd, b, g, 0.0


def frame_3d(heading: float, flight_path: float) -> tuple[float, ...]:
    """Scalar 3-D basis ``(v_hat, e_1, e_2)`` as 9 floats (the hot-path :func:`normal_basis`).

    Parameters
    ----------
    heading, flight_path : float
        Heading ``psi`` and flight-path angle ``gamma`` [rad].

    Returns
    -------
    tuple of float
        ``(vx, vy, vz, e1x, e1y, e1z, e2x, e2y, e2z)`` [-].
    """
    cs = math.cos(heading)
    sn = math.sin(heading)
    cg = math.cos(flight_path)
    sg = math.sin(flight_path)
    return (cg * cs, cg * sn, sg, -sn, cs, 0.0, -sg * cs, -sg * sn, cg)


def body_terms_3d(
    p: Sequence[float], f: Sequence[float], v: float,
    bp: Sequence[float], bv: Sequence[float], ba: Sequence[float] = (0.0, 0.0, 0.0),
) -> tuple[float, float, float, float, float, float, float, float]:
    """Scalar 3-D LOS kinematics of one body (the hot-path form of :func:`relative_kinematics`).

    In a plane (``z`` components and the flight-path angle zero) every returned value equals
    :func:`body_terms`' with the same floating-point operations: ``Omega = (0, 0, theta_dot)``,
    ``g = (g, 0)``.

    Parameters
    ----------
    p : 3 floats
        UAV position [m].
    f : 9 floats
        The UAV basis from :func:`frame_3d`.
    v : float
        UAV speed [m/s].
    bp, bv, ba : 3 floats each
        Body position [m], velocity [m/s] and acceleration [m/s^2].

    Returns
    -------
    tuple of float
        ``(d, d_dot, Omega_x, Omega_y, Omega_z, b, g_1, g_2)`` in [m], [m/s], [rad/s] (three),
        [m/s^2], [-], [-].
    """
    rx = bp[0] - p[0]
    ry = bp[1] - p[1]
    rz = bp[2] - p[2]
    d = math.sqrt(rx * rx + ry * ry + rz * rz)
    wx = bv[0] - v * f[0]
    wy = bv[1] - v * f[1]
    wz = bv[2] - v * f[2]
    if d < COINCIDENT_DISTANCE:
        return (d, wx * f[0] + wy * f[1] + wz * f[2], 0.0, 0.0, 0.0,
                ba[0] * f[0] + ba[1] * f[1] + ba[2] * f[2], 0.0, 0.0)
    ex = rx / d
    ey = ry / d
    ez = rz / d
    cx = ey * wz - ez * wy
    cy = ez * wx - ex * wz
    cz = ex * wy - ey * wx
    return (
        d,
        wx * ex + wy * ey + wz * ez,
        cx / d, cy / d, cz / d,
        ba[0] * ex + ba[1] * ey + ba[2] * ez + (cx * cx + cy * cy + cz * cz) / d,
        -(f[3] * ex + f[4] * ey + f[5] * ez),
        -(f[6] * ex + f[7] * ey + f[8] * ez),
    )


def _scalar_path(terms: Callable[..., tuple[float, ...]],
                 frame: Callable[[float, float], tuple[float, ...]],
                 layout: str) -> Callable[..., tuple[np.ndarray, ...]]:
    """A scalar kinematics function as a :data:`PATHS` entry (loop over the bodies)."""

    def path(uav_pos: ArrayLike, heading: float, speed: float, body_pos: ArrayLike,
             body_vel: ArrayLike, body_acc: ArrayLike | None = None,
             flight_path: float | None = None) -> tuple[np.ndarray, ...]:
        p = np.asarray(uav_pos, dtype=float).tolist()
        bp = np.asarray(body_pos, dtype=float)
        ba = np.zeros_like(bp) if body_acc is None else np.asarray(body_acc, dtype=float)
        f = frame(heading, 0.0 if flight_path is None else flight_path)
        rows: list[tuple[Any, ...]] = []
        for q, w, c in zip(bp.tolist(), np.asarray(body_vel, float).tolist(), ba.tolist(),
                           strict=True):
            if layout == "planar":
                rows.append(body_terms(p[0], p[1], f[0], f[1], speed, *q, *w, *c))
                continue
            d, dd, ox, oy, oz, b, g1, g2 = terms(p, f, speed, q, w, c)
            if layout == "2d":
                rows.append((d, dd, oz, b, g1))
            else:
                rows.append((d, dd, (ox, oy, oz), b, (g1, g2)))
        return tuple(np.array([r[j] for r in rows], dtype=float) for j in range(5))

    return path


def kinematics_reference(uav_pos: ArrayLike, heading: float, speed: float, body_pos: ArrayLike,
                         body_vel: ArrayLike, body_acc: ArrayLike | None = None,
                         flight_path: float | None = None) -> tuple[np.ndarray, ...]:
    """The reference of :data:`PATHS`: :func:`relative_kinematics` of one UAV state as
    ``(d, d_dot, theta_dot, b, g)`` (``theta_dot`` ``(K, 3)`` and ``g`` ``(K, 2)`` in 3-D)."""
    rk = relative_kinematics(uav_pos, heading, speed, body_pos, body_vel, body_acc,
                             flight_path)
    return rk.d, rk.d_dot, rk.theta_dot, rk.b, rk.g


#: The scalar (hot-path) forms of :func:`kinematics_reference`, each adapted to its call
#: signature (one UAV state, ``K`` bodies): ``body_terms`` and ``body_terms_2d`` for planar
#: arrays, ``body_terms_3d`` for 3-D ones (``tests/test_paths_guidance.py`` holds every entry
#: equal to the reference).
PATHS: dict[str, Callable[..., tuple[np.ndarray, ...]]] = {
    "body_terms": _scalar_path(body_terms_2d, frame_2d, "planar"),
    "body_terms_2d": _scalar_path(body_terms_2d, frame_2d, "2d"),
    "body_terms_3d": _scalar_path(body_terms_3d, frame_3d, "3d"),
}
