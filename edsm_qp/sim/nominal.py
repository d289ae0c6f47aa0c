r"""The nominal field the methods modulate on a flown multirotor, with integral action.

The multirotor scenarios' nominal system is the PD attractor
:math:`a^0 = -k_p (\hat p - p^*) - k_d \hat v` (:class:`~edsm_qp.SecondOrderSystem`).  It has no
integral action, so a steady force the methods do not model — rotor drag in a steady wind,
:math:`c\,w` with :math:`c` the vehicle's drag rate (:func:`~edsm_qp.sim.margin.drag_rate`) —
leaves the vehicle :math:`c\,w / k_p` off the goal: 0.18 m for the Crazyflie in a 1.5 m/s
crosswind with :math:`k_p = 2`, more than the 0.15 m ``goal_tol``.

:class:`IntegralPD` (**our choice**, opt-in: ``[system] ki`` of a multirotor scenario) adds an
integral of the position error, with two anti-windup rules:

.. math::

   a^0 = -k_p e - k_d \hat v - k_i I, \qquad e = \hat p - p^*, \qquad
   \dot I = \begin{cases} e & |e| \le r_I \\ 0 & \text{otherwise} \end{cases},
   \qquad |k_i I| \le a_I ,

*conditional integration* (only within ``radius`` :math:`r_I` of the goal, where the PD term no
longer saturates the flight and no obstacle is met in the random scenes, whose ``keep_out`` is
0.5 m) and *clamping* (``I`` is scaled back onto :math:`|k_i I| = a_I`, ``limit``).  ``I`` is
stepped once per new time ``t`` (backward Euler, :math:`I \mathrel{+}= e\,(t - t_\text{prev})`),
so a repeated time (the first ``L`` periods of a latency ``L``) adds nothing.

*Steady state.* With a constant acceleration disturbance :math:`-\delta` the loop rests where
:math:`k_i I = -\delta` and :math:`e = 0`: the bias is removed when :math:`|\delta| \le a_I`.
*Stability.* On the vehicle modelled as a first-order acceleration lag :math:`\tau`
(:data:`~edsm_qp.sim.VEHICLE_LAG`) the error obeys
:math:`\tau s^4 + s^3 + k_d s^2 + k_p s + k_i = 0`; by Routh–Hurwitz it is stable iff
:math:`k_d > \tau k_p` and

.. math:: 0 < k_i < (k_d - \tau k_p)\, k_p

(:func:`integral_gain_bound`; 5.4 1/s³ for :math:`k_p = 2`, :math:`k_d = 3`, :math:`\tau` =
0.15 s).  The scenario loader refuses a ``ki`` at or above it.

*Safety.* Nothing in the invariance of the expanded barrier (MATH §4, §4.1) depends on the
nominal field: EDSM and the QP filter keep :math:`h \ge 0` for any :math:`a^0`, so the integral
changes where the vehicle goes, not whether it stays out.  The derived margin's speed bound
``V`` is the PD flight's; the integral acts only within :math:`r_I` of the goal, with
:math:`|k_i I| \le a_I`.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from .._validate import FloatArray, as_finite, nonnegative, positive
from ..errors import InputError, ShapeError
from ..systems import SecondOrderSystem

__all__ = ["IntegralPD", "integral_gain_bound"]


def integral_gain_bound(kp: float, kd: float, tau: float) -> float:
    """The largest stable ``k_i`` [1/s³] of :class:`IntegralPD` behind a lag ``tau`` [s].

    Routh–Hurwitz on :math:`\\tau s^4 + s^3 + k_d s^2 + k_p s + k_i`:
    :math:`(k_d - \\tau k_p)\\,k_p`, or 0 when :math:`k_d \\le \\tau k_p` (no ``k_i > 0`` is
    stable).  ``tau = 0`` gives :math:`k_d k_p`, the ideal double integrator's bound.
    """
    kp = positive(kp, "kp", " [1/s^2]")
    kd = positive(kd, "kd", " [1/s]")
    tau = nonnegative(tau, "tau", " [s]")
    return max(kd - tau * kp, 0.0) * kp


class IntegralPD(SecondOrderSystem):
    r"""PD attractor plus a clamped, conditionally integrated position-error integral.

    ``f(x, t) -> [v̂; a⁰]`` for one measured state ``x = [p̂; v̂]`` (``(2 d,)``), stepping the
    integral ``I`` [m·s] when ``t`` [s] is later than the previous call's (module docstring).
    Stateful: one instance per flight (the multirotor scenarios build one per realisation).
    :meth:`control` is the nominal input with the current integral, stepping nothing.

    Parameters
    ----------
    dim
        Dimension ``d`` of the position (3 for the multirotor).
    kp, kd
        PD gains [1/s²], [1/s] (as :class:`~edsm_qp.SecondOrderSystem`).
    ki
        Integral gain :math:`k_i > 0` [1/s³].
    goal
        Goal :math:`p^*` ``(d,)`` [m].
    limit
        Anti-windup clamp :math:`a_I > 0`: :math:`|k_i I| \le a_I` [m/s²]. Default 1.
    radius
        Conditional integration radius :math:`r_I > 0` [m]: ``I`` grows only while
        :math:`|\hat p - p^*| \le r_I`. Default 0.5.

    Raises
    ------
    InputError
        A gain, ``limit`` or ``radius`` not finite and > 0; a time earlier than the last one.
    ShapeError
        A state that is not one ``(2 d,)`` vector.
    """

    def __init__(self, dim: int, kp: float, kd: float, ki: float, goal: ArrayLike,
                 limit: float = 1.0, radius: float = 0.5) -> None:
        super().__init__(dim, kp=kp, kd=kd, goal=goal)
        self.ki = positive(ki, "ki", " [1/s^3]")
        self.limit = positive(limit, "limit", " [m/s^2]")
        self.radius = positive(radius, "radius", " [m]")
        self._I = np.zeros(self.d)
        self._t: float | None = None

    @property
    def integral(self) -> FloatArray:
        """The integral ``I`` [m·s], ``(d,)`` (a copy)."""
        return self._I.copy()

    @property
    def bias(self) -> FloatArray:
        """The integral term :math:`-k_i I` of the acceleration [m/s²], ``(d,)``."""
        return -self.ki * self._I

    def reset(self) -> None:
        """Forget the integral and the last time (a new flight)."""
        self._I[:] = 0.0
        self._t = None

    def __call__(self, x: ArrayLike, t: float = 0.0) -> FloatArray:
        X = np.asarray(x, dtype=float)
        if X.shape != (self.dim,):
            raise ShapeError(f"IntegralPD takes one state of shape ({self.dim},) (it is "
                             f"stateful: one flight), got shape {X.shape}")
        t = as_finite(t, "t", " [s]")
        out = np.asarray(super().__call__(X, t), dtype=float).copy()  # validates x
        e = X[: self.d] - self.goal
        if self._t is not None:
            if t < self._t:
                raise InputError(f"t must not decrease (one IntegralPD per flight; reset() "
                                 f"starts another), got t={t} after t={self._t} [s]")
            if t > self._t and float(np.linalg.norm(e)) <= self.radius:
                self._I += e * (t - self._t)
                n = self.ki * float(np.linalg.norm(self._I))
                if n > self.limit:
                    self._I *= self.limit / n
        self._t = t
        out[self.d :] -= self.ki * self._I
        return out

    def control(self, x: ArrayLike) -> FloatArray:
        """Nominal input ``a⁰`` [m/s²] with the current integral, ``(d,)`` or ``(K, d)``."""
        return np.asarray(super().control(x), dtype=float) - self.ki * self._I

    def __repr__(self) -> str:
        return (f"IntegralPD(dim={self.d}, kp={self.kp:g}, kd={self.kd:g}, ki={self.ki:g}, "
                f"limit={self.limit:g}, radius={self.radius:g})")
