"""Planar UAV-target-obstacle engagement kinematics (Zhang, Wang & Yu 2022, Section 4).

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

Degenerate geometry: a body at zero distance (``d < 1e-12`` m) has no LOS; there the LOS is
taken along the UAV heading (``theta = sigma``, so ``g = 0``) and the ``1/d`` terms
(``theta_dot`` and the centripetal part of ``b``) are set to 0 **[our choice]**, so no NaN or
inf ever leaves this module.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

__all__ = [
    "Engagement",
    "RelativeKinematics",
    "body_terms",
    "engagement",
    "relative_kinematics",
]

#: distance [m] below which a body is treated as coincident with the UAV
_TINY = 1e-12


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


def relative_kinematics(
    uav_pos: ArrayLike,
    heading: ArrayLike,
    speed: ArrayLike,
    body_pos: ArrayLike,
    body_vel: ArrayLike,
    body_acc: ArrayLike | None = None,
) -> RelativeKinematics:
    """LOS kinematics of bodies relative to the UAV (vectorised).

    Parameters
    ----------
    uav_pos : (..., 2) array
        UAV position [m].
    heading : float or (...) array
        UAV heading ``sigma`` [rad].
    speed : float or (...) array
        UAV speed ``v`` [m/s].
    body_pos, body_vel : (..., K, 2) arrays
        Body positions [m] and velocities [m/s].
    body_acc : (..., K, 2) array, optional
        Body accelerations [m/s^2]; zero if omitted.

    Returns
    -------
    RelativeKinematics
        Arrays of shape ``(..., K)``.
    """
    p = np.asarray(uav_pos, dtype=float)
    sig = np.asarray(heading, dtype=float)
    v = np.asarray(speed, dtype=float)
    bp = np.asarray(body_pos, dtype=float)
    bv = np.asarray(body_vel, dtype=float)
    cs = np.cos(sig)[..., None]
    sn = np.sin(sig)[..., None]
    rx = bp[..., 0] - p[..., None, 0]
    ry = bp[..., 1] - p[..., None, 1]
    d = np.hypot(rx, ry)
    coincident = d < _TINY
    safe_d = np.where(coincident, 1.0, d)
    ex = np.where(coincident, cs, rx / safe_d)
    ey = np.where(coincident, sn, ry / safe_d)
    vu = v[..., None]
    wx = bv[..., 0] - vu * cs
    wy = bv[..., 1] - vu * sn
    d_dot = wx * ex + wy * ey
    w_perp = wy * ex - wx * ey
    inv_d = np.where(coincident, 0.0, 1.0 / safe_d)
    b = w_perp * w_perp * inv_d
    if body_acc is not None:
        ba = np.asarray(body_acc, dtype=float)
        b = b + ba[..., 0] * ex + ba[..., 1] * ey
    g = sn * ex - cs * ey
    theta = np.arctan2(ey, ex)
    return RelativeKinematics(
        d=d, theta=theta, d_dot=d_dot, theta_dot=w_perp * inv_d, b=b, g=g
    )


def engagement(
    uav_pos: ArrayLike,
    heading: ArrayLike,
    speed: ArrayLike,
    target_pos: ArrayLike,
    target_vel: ArrayLike,
    obstacle_pos: ArrayLike,
    obstacle_vel: ArrayLike,
    obstacle_acc: ArrayLike | None = None,
) -> Engagement:
    """Target and obstacle kinematics relative to the UAV (vectorised over leading axes).

    Parameters
    ----------
    uav_pos : (..., 2) array
        UAV position [m].
    heading : float or (...) array
        UAV heading [rad].
    speed : float or (...) array
        UAV speed [m/s].
    target_pos, target_vel : (..., 2) arrays
        Target position [m] and velocity [m/s].
    obstacle_pos, obstacle_vel : (..., N, 2) arrays
        Obstacle centre positions [m] and velocities [m/s].
    obstacle_acc : (..., N, 2) array, optional
        Obstacle accelerations [m/s^2]; zero if omitted.

    Returns
    -------
    Engagement
    """
    tp = np.asarray(target_pos, dtype=float)[..., None, :]
    tv = np.asarray(target_vel, dtype=float)[..., None, :]
    op = np.asarray(obstacle_pos, dtype=float)
    ov = np.asarray(obstacle_vel, dtype=float)
    shape = np.broadcast_shapes(tp.shape[:-2], op.shape[:-2])
    tp = np.broadcast_to(tp, shape + (1, 2))
    tv = np.broadcast_to(tv, shape + (1, 2))
    op = np.broadcast_to(op, shape + op.shape[-2:])
    ov = np.broadcast_to(ov, shape + ov.shape[-2:])
    bp = np.concatenate((tp, op), axis=-2)
    bv = np.concatenate((tv, ov), axis=-2)
    ba = None
    if obstacle_acc is not None:
        oa = np.broadcast_to(np.asarray(obstacle_acc, dtype=float), op.shape)
        ba = np.concatenate((np.zeros_like(tp), oa), axis=-2)
    rk = relative_kinematics(uav_pos, heading, speed, bp, bv, ba)
    return Engagement(
        r=rk.d[..., 0],
        q=rk.theta[..., 0],
        r_dot=rk.d_dot[..., 0],
        q_dot=rk.theta_dot[..., 0],
        d=rk.d[..., 1:],
        theta=rk.theta[..., 1:],
        d_dot=rk.d_dot[..., 1:],
        theta_dot=rk.theta_dot[..., 1:],
        b=rk.b[..., 1:],
        g=rk.g[..., 1:],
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
    if d < _TINY:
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
