r"""Limit-aware barriers of the QP filter: full-braking barriers under box input limits.

``SafetyFilter(..., input_limits=(lb, ub), limit_aware=True)`` replaces each static
:class:`~edsm_qp.ExpandedObstacle` (barrier ``k (d − R − α) + ḋ``, whose ``k``, ``α`` and the
limit are independent settings, so the limited input need not be able to keep it) by the
:class:`~edsm_qp.BrakingBall` of the same ball,

.. math::  h_i(p, v) = \operatorname{dist}\bigl(c_i, [p,\ p + v (|v|/(2 a_{max}) + \tau)]\bigr)
           - R_i - \alpha_i,

with ``a_max = min_j min(−lb_j, ub_j)`` over the velocity components of the box and the
look-ahead ``τ =`` :data:`DEFAULT_LOOKAHEAD` (BrakingBall obstacles keep their own ``a_max``,
at most the box's, and ``τ``).  The rows are written on the input
(:func:`edsm_qp.qp.rows.input_rows`).  The
theorem (stated and proved in :class:`~edsm_qp.BrakingBall`, and on the mathematics page,
"Input limits: braking barriers"): the brake ``a = −a_max v/|v|`` lies in the box and keeps
every ``h_i`` non-decreasing at once, so wherever all ``h_i >= 0`` the filter's rows
(``β_i <= −γ h_i <= 0``) are jointly feasible within the limits, and the closed loop keeps
``h_i(t) >= h_i(0) e^{−γ t}``: no ball is entered from a start in the set (the
:attr:`~edsm_qp.qp.result.FilterResult.viable` flag of every call).

Compared with the per-obstacle braking-distance barrier ``d − R − α − max(0, −ḋ)²/(2 a_max)``
**[our choice]**: that barrier is kept by braking *along the line to one centre*; with two
balls the two brakes differ and need not be jointly admissible, so its argument covers one
obstacle only.  The straight-line brake is one input for all balls.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from edsm_qp.errors import InputError

__all__ = ["DEFAULT_LOOKAHEAD", "VIABLE_TOL", "BrakingSet", "braking_set"]

#: A braking barrier at or above ``−VIABLE_TOL`` [m] counts as kept (round-off of the
#: closed loop's integration) by the ``viable`` flag
VIABLE_TOL = 1e-9
#: the look-ahead ``τ`` [s] of the braking barriers a limit-aware filter makes of
#: ExpandedObstacle balls (:class:`~edsm_qp.BrakingBall`: why ``τ > 0``) **[our choice]**;
#: pass BrakingBall obstacles for another
DEFAULT_LOOKAHEAD = 0.1
#: relative tolerance of the check ``f_U(x) = v`` (the theorem's ``ṗ = v``) [dimensionless]
_PHYSICS_TOL = 1e-12


class BrakingSet(NamedTuple):
    """The braking barriers of a limit-aware filter: ``oset`` (an
    :class:`~edsm_qp.ObstacleSet` of :class:`~edsm_qp.BrakingBall`), ``a_max`` [m/s^2] and the
    position / speed indices ``pos``, ``spd`` of the state."""

    oset: Any
    a_max: float
    pos: np.ndarray
    spd: np.ndarray

    def viable_one(self, H: np.ndarray, x: np.ndarray, f: np.ndarray) -> bool:
        """The state is in the set the filter keeps: every barrier ``H (N,)`` at least
        ``−VIABLE_TOL`` and ``f_U(x) = v`` (to ``1e-12 (1 + |v|_∞)``)."""
        xl, fl = x.tolist(), f.tolist()
        v = [abs(xl[j]) for j in self.spd.tolist()]
        gap = max(abs(fl[i] - xl[j]) for i, j in zip(self.pos.tolist(), self.spd.tolist()))
        return min(H.tolist()) >= -VIABLE_TOL and gap <= _PHYSICS_TOL * (1.0 + max(v))

    def mark(self, res: Any, H: np.ndarray, x: np.ndarray, f: np.ndarray) -> None:
        """Set ``res.viable`` (a frozen :class:`~edsm_qp.qp.result.FilterResult` the filter has
        just made and not yet returned: written once, before anyone sees it)."""
        object.__setattr__(res, "viable", self.viable_one(H, x, f))

    def viable_batch(self, H: np.ndarray, X: np.ndarray, F: np.ndarray) -> np.ndarray:
        """:meth:`viable_one` for ``K`` states: ``H (K, N)``, ``X, F (K, n)``; ``(K,)`` bool."""
        V = X[:, self.spd]
        gap = np.abs(F[:, self.pos] - V).max(axis=1)
        return (H.min(axis=1) >= -VIABLE_TOL) & (gap <= _PHYSICS_TOL * (1.0 + np.abs(V).max(
            axis=1)))


def braking_set(oset: Any, upper: tuple[int, ...], lower: tuple[int, ...],
                box: tuple[np.ndarray, np.ndarray]) -> BrakingSet:
    """The braking barriers of ``oset``'s balls for the filter's ``upper`` / ``lower`` parts
    and input box ``(lb, ub)`` (each ``(len(lower),)``).

    Raises
    ------
    InputError
        An obstacle that is not a static ExpandedObstacle or BrakingBall, balls on different
        position / speed indices, positions not all in ``upper`` or velocities not all in the
        lower part, or a box that does not contain ``[−a, a]`` for some finite ``a > 0`` on
        every velocity component.
    """
    from edsm_qp.obstacles import BrakingBall, ExpandedObstacle, ObstacleSet

    obs = oset.obstacles
    kinds = {(o.position, o.speed) for o in obs if isinstance(o, (ExpandedObstacle,
                                                                   BrakingBall))}
    bad = [o for o in obs if not isinstance(o, (ExpandedObstacle, BrakingBall))]
    if bad:
        raise InputError(f"limit_aware needs ExpandedObstacle or BrakingBall obstacles (balls "
                         f"of a [p; v] state), got {bad[0]!r}")
    if len(kinds) != 1:
        raise InputError(f"limit_aware needs every ball on the same position / speed indices, "
                         f"got {sorted(kinds)}")
    pos, spd = kinds.pop()
    if not set(pos) <= set(upper) or not set(spd) <= set(lower):
        raise InputError(f"limit_aware needs the positions {list(pos)} in upper (ṗ = v) and "
                         f"the velocities {list(spd)} in the lower part, got upper "
                         f"{list(upper)}")
    lb, ub = box
    at = [lower.index(j) for j in spd]
    bound = np.minimum(-lb[at], ub[at])
    a_max = float(bound.min())
    if not (np.isfinite(bound).all() and a_max > 0.0):
        raise InputError(f"limit_aware needs finite input_limits with lb < 0 < ub on the "
                         f"velocity components {list(spd)}, got lb {lb[at].tolist()}, "
                         f"ub {ub[at].tolist()} [state units/s^2]")
    over = [o for o in obs if isinstance(o, BrakingBall) and o.a_max > a_max]
    if over:
        raise InputError(f"limit_aware: {over[0]!r} brakes at a_max = {over[0].a_max:g}, more "
                         f"than input_limits allow ({a_max:g} [state units/s^2])")
    balls = [o if isinstance(o, BrakingBall)
             else BrakingBall.from_expanded(o, a_max, DEFAULT_LOOKAHEAD) for o in obs]
    return BrakingSet(ObstacleSet(balls), a_max, np.asarray(pos, dtype=int),
                      np.asarray(spd, dtype=int))
