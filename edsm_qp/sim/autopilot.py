r"""Our fixed-wing autopilot: commanded normal acceleration → control surfaces (a plain cascade).

The guidance law commands the normal acceleration ``a = a_1 e_1 + a_2 e_2`` [m/s²] of the
point-mass model of :mod:`edsm_qp.guidance` (``e_1`` horizontal to the left, ``e_2`` up in the
plane normal to the velocity, :func:`~edsm_qp.guidance.normal_basis`).  An aircraft makes normal
acceleration with its lift, tilted by its bank; gravity acts too.  The cascade, outer to inner:

1. **Lift vector.**  The specific lift the command needs is ``f = a - g_⊥`` with
   ``g_⊥ = -g cos γ e_2`` the part of gravity normal to the velocity, so
   ``f = a_1 e_1 + (a_2 + g cos γ) e_2``.  Its direction is the bank of a coordinated turn and
   its length the load factor::

       φ_c = atan2(-a_1, a_2 + g cos γ)       (right wing down positive, as JSBSim's φ)
       n_c = |f| / g

   ``a_2 + g cos γ`` is floored at ``n_min g`` (no inverted flight), ``|φ_c| <= φ_max`` and
   ``n_c`` is clipped to ``[n_min, n_allow]``; ``n_cap`` must not exceed the airframe's limit
   load factor (:class:`~edsm_qp.errors.InputError` otherwise).  **Stall protection (our
   choice):** ``n_allow = min(n_cap, (V / V_s)² / s_m)``, ``V_s`` the 1-g stall speed and
   ``s_m`` = :attr:`AutopilotGains.stall_margin` (lift available grows as ``V²``): a
   manoeuvre that bleeds the airspeed (a sustained turn beyond what the engine holds) is
   flown at a smaller load factor instead of into the stall.
2. **Roll loop** (ailerons): a roll-rate command ``p_c = k_φ (φ_c - φ)`` (clipped to
   ``±p_max``) tracked by ``δ_a = δ_a,trim + k_p (p_c - p)``.
3. **Load-factor loop** (elevator): a pitch-rate command with the steady-turn feed-forward,
   ``q_c = (g / V)(n_c - cos γ cos φ) + k_n (g / V)(n_c - n_z)``, tracked by
   ``δ_e = δ_e,trim - k_q (q_c - q) - k_i ∫ (n_c - n_z) dt`` (JSBSim: positive elevator is nose
   down; the integral removes the steady load-factor error).
4. **Turn coordination** (rudder): ``δ_r = δ_r,trim + k_β β + k_r (r - r_c)``,
   ``r_c = (g / V) sin φ cos θ`` the yaw rate of the coordinated turn.
5. **Airspeed** (throttle): ``δ_t = δ_t,trim + k_V (V_c - V) + k_Vi ∫ (V_c - V) dt``,
   clipped to ``[0, 1]``.

Every surface command is clipped to JSBSim's normalised range ``[-1, 1]``.  The gains
(:class:`AutopilotGains`) are ours, tuned on the ``c172x`` at 45 m/s; what the cascade achieves
is measured, not assumed: :func:`edsm_qp.sim.fixedwing_lag` flies a step of commanded normal
acceleration and returns the lag ``τ`` of the achieved one (the velocity deficit per unit
step), and ``tests/test_fixedwing.py`` checks the step response against the stated bandwidth
(:data:`STATED_LAG`).

This module is pure Python (no JSBSim): :meth:`Autopilot.update` maps a measured
:class:`AircraftState` and a command to surface positions, so it can be read, tested and reused
in front of another simulator.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._validate import FloatArray
from ..errors import InputError, NonFiniteError

__all__ = ["STATED_LAG", "AircraftState", "Autopilot", "AutopilotGains", "Surfaces"]

#: Gravity [m/s²].
G = 9.80665
#: The lag [s] of the achieved normal acceleration behind a step command that the cascade is
#: designed to meet on the ``c172x`` (first-order equivalent: bandwidth ``1 / STATED_LAG``
#: rad/s); checked by ``tests/test_fixedwing.py``.
STATED_LAG = 0.9


@dataclass(frozen=True)
class AircraftState:
    """The measured state the autopilot and the guidance law see (SI units, ENU frame).

    Attributes
    ----------
    t
        Time [s].
    p
        Position ``(east, north, up)`` [m], ``(3,)``.
    v
        Inertial velocity [m/s], ``(3,)``.
    phi, theta, psi
        Bank (right wing down positive), pitch (nose up) and true heading (from north,
        clockwise) [rad], as JSBSim's Euler angles.
    p_rate, q_rate, r_rate
        Body roll, pitch and yaw rates [rad/s].
    alpha, beta
        Angle of attack and sideslip [rad].
    airspeed
        True airspeed [m/s].
    nz
        Load factor along the body's up axis [g] (1 in level flight).
    """

    t: float
    p: FloatArray
    v: FloatArray
    phi: float
    theta: float
    psi: float
    p_rate: float
    q_rate: float
    r_rate: float
    alpha: float
    beta: float
    airspeed: float
    nz: float

    def check(self) -> None:
        """Raise :class:`~edsm_qp.errors.NonFiniteError` naming the first non-finite field."""
        total = (self.t + self.phi + self.theta + self.psi + self.p_rate + self.q_rate
                 + self.r_rate + self.alpha + self.beta + self.airspeed + self.nz)
        try:
            total += float(self.p[0] + self.p[1] + self.p[2] + self.v[0] + self.v[1] + self.v[2])
        except (TypeError, IndexError, ValueError):
            total = math.nan
        if math.isfinite(total):
            return
        for name in ("t", "phi", "theta", "psi", "p_rate", "q_rate", "r_rate", "alpha", "beta",
                     "airspeed", "nz"):
            if not math.isfinite(getattr(self, name)):
                raise NonFiniteError(f"measured aircraft state: {name} = {getattr(self, name)!r}"
                                     f" at t = {self.t!r} s; expected a finite number")
        for name in ("p", "v"):
            arr = np.asarray(getattr(self, name), dtype=float).reshape(-1)
            if arr.shape != (3,) or not np.all(np.isfinite(arr)):
                raise NonFiniteError(f"measured aircraft state: {name} = {arr.tolist()!r} at "
                                     f"t = {self.t!r} s; expected 3 finite numbers")

    @property
    def speed(self) -> float:
        """Inertial speed ``|v|`` [m/s]."""
        v = self.v
        return math.sqrt(float(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]))

    @property
    def heading(self) -> float:
        """Track angle of the velocity from east, counter-clockwise [rad] (guidance's ``ψ``)."""
        return float(math.atan2(self.v[1], self.v[0]))

    @property
    def flight_path(self) -> float:
        """Flight-path angle of the velocity, climb positive [rad] (guidance's ``γ``)."""
        s = self.speed
        return float(math.asin(max(-1.0, min(1.0, self.v[2] / s)))) if s > 0 else 0.0


@dataclass(frozen=True)
class Surfaces:
    """Normalised control commands (JSBSim's ``fcs/*-cmd-norm``) and the loops' set-points.

    Attributes
    ----------
    aileron, elevator, rudder
        In ``[-1, 1]`` (positive: roll right, nose down, yaw left).
    throttle
        In ``[0, 1]``.
    bank_cmd
        ``φ_c`` [rad].
    load_cmd
        ``n_c`` [g].
    """

    aileron: float
    elevator: float
    rudder: float
    throttle: float
    bank_cmd: float
    load_cmd: float


@dataclass(frozen=True)
class AutopilotGains:
    """Gains and limits of the cascade (module docstring; our values for the ``c172x``).

    Attributes
    ----------
    k_phi
        Bank → roll-rate command [1/s].
    k_p
        Roll-rate error → aileron [s/rad].
    p_max
        Largest roll-rate command [rad/s].
    k_n
        Load-factor error → pitch-rate command [-] (times ``g / V``).
    k_q
        Pitch-rate error → elevator [s/rad].
    k_i
        Integral of the load-factor error → elevator [1/(g s)].
    k_beta
        Sideslip → rudder [1/rad].
    k_r
        Yaw-rate error → rudder [s/rad].
    k_v, k_vi
        Airspeed error → throttle [s/m] and its integral [1/m].
    phi_max
        Largest bank command [rad].
    n_min
        Smallest load-factor command [g].
    stall_margin
        ``s_m`` of the stall protection [-]: ``n_c <= (V / V_s)² / s_m``.
    """

    k_phi: float = 3.5
    k_p: float = 3.0
    p_max: float = 1.2
    k_n: float = 1.0
    k_q: float = 4.0
    k_i: float = 1.2
    k_beta: float = 1.0
    k_r: float = 1.0
    k_v: float = 0.15
    k_vi: float = 0.05
    phi_max: float = math.radians(65.0)
    n_min: float = 0.3
    stall_margin: float = 1.3


@dataclass(frozen=True)
class Trim:
    """Surface positions of the trimmed aircraft (the cascade's offsets)."""

    aileron: float = 0.0
    elevator: float = 0.0
    rudder: float = 0.0
    throttle: float = 0.5


class Autopilot:
    """The cascade of the module docstring, stepped at the simulator's rate.

    Parameters
    ----------
    speed
        Commanded airspeed ``V_c`` [m/s].
    n_cap
        Load-factor cap ``n_cap`` [g].
    n_limit
        The airframe's limit load factor [g]; ``n_cap`` above it raises.
    trim
        Surface positions at trim.
    gains
        :class:`AutopilotGains`.
    v_stall
        1-g stall speed ``V_s`` [m/s] of the stall protection (0: none).

    Raises
    ------
    InputError
        For ``n_cap`` above ``n_limit`` or at most ``n_min``, or a non-positive ``speed``.
    """

    def __init__(self, speed: float, n_cap: float, n_limit: float, trim: Trim | None = None,
                 gains: AutopilotGains | None = None, v_stall: float = 0.0) -> None:
        self.gains = gains or AutopilotGains()
        if not (math.isfinite(speed) and speed > 0):
            raise InputError(f"autopilot speed must be a finite number > 0 [m/s], got {speed!r}")
        if not (math.isfinite(n_cap) and n_cap > self.gains.n_min):
            raise InputError(f"load-factor cap must be a finite number > n_min = "
                             f"{self.gains.n_min} [g], got {n_cap!r}")
        if n_cap > n_limit:
            raise InputError(f"load-factor cap {n_cap} g is above the airframe's limit load "
                             f"factor {n_limit} g; expected n_cap <= {n_limit}")
        self.speed = float(speed)
        self.n_cap = float(n_cap)
        self.n_limit = float(n_limit)
        self.v_stall = float(v_stall)
        self.trim = trim or Trim()
        self.reset()

    def reset(self) -> None:
        """Zero the integrators."""
        self._int_n = 0.0
        self._int_v = 0.0

    def lift_command(self, a: tuple[float, float] | FloatArray, gamma: float,
                     airspeed: float | None = None) -> tuple[float, float]:
        """Step 1: ``(φ_c [rad], n_c [g])`` of a commanded normal acceleration ``a`` [m/s²]
        (components along ``e_1``, ``e_2``) at flight-path angle ``gamma`` [rad] and
        ``airspeed`` [m/s] (``None``: no stall protection)."""
        gn = self.gains
        cap = self.n_cap
        if airspeed is not None and self.v_stall > 0:
            cap = max(gn.n_min, min(cap, (airspeed / self.v_stall) ** 2 / gn.stall_margin))
        a1, a2 = float(a[0]), float(a[1])
        up = max(a2 + G * math.cos(gamma), gn.n_min * G)
        phi = math.atan2(-a1, up)
        phi = max(-gn.phi_max, min(gn.phi_max, phi))
        n = math.hypot(a1, up) / G
        # above the cap: the same direction (bank), a shorter lift vector
        return phi, max(gn.n_min, min(cap, n))

    def update(self, s: AircraftState, a: tuple[float, float] | FloatArray,
               dt: float) -> Surfaces:
        """One step of the cascade: measured state ``s``, commanded normal acceleration ``a``
        [m/s²] ``(a_1, a_2)``, step ``dt`` [s] → :class:`Surfaces`.

        Raises
        ------
        NonFiniteError
            When the measured state or the command holds NaN or inf (one line, naming it).
        """
        s.check()
        if not (math.isfinite(float(a[0])) and math.isfinite(float(a[1]))):
            raise NonFiniteError(f"commanded normal acceleration {tuple(a)!r} at t = {s.t} s; "
                                 "expected two finite numbers [m/s^2]")
        gn, tr = self.gains, self.trim
        gamma = s.flight_path
        phi_c, n_c = self.lift_command(a, gamma, s.airspeed)
        V = max(s.airspeed, 1.0)
        # roll
        p_c = max(-gn.p_max, min(gn.p_max, gn.k_phi * (phi_c - s.phi)))
        ail = tr.aileron + gn.k_p * (p_c - s.p_rate)
        # load factor
        en = n_c - s.nz
        q_c = (G / V) * (n_c - math.cos(gamma) * math.cos(s.phi)) + gn.k_n * (G / V) * en
        self._int_n = max(-1.0 / gn.k_i, min(1.0 / gn.k_i, self._int_n + en * dt))
        ele = tr.elevator - gn.k_q * (q_c - s.q_rate) - gn.k_i * self._int_n
        # coordination
        r_c = (G / V) * math.sin(s.phi) * math.cos(s.theta)
        rud = tr.rudder + gn.k_beta * s.beta + gn.k_r * (s.r_rate - r_c)
        # airspeed
        ev = self.speed - s.airspeed
        self._int_v = max(-20.0 / gn.k_vi, min(20.0 / gn.k_vi, self._int_v + ev * dt))
        thr = tr.throttle + gn.k_v * ev + gn.k_vi * self._int_v
        return Surfaces(
            aileron=_clip(ail, -1.0, 1.0), elevator=_clip(ele, -1.0, 1.0),
            rudder=_clip(rud, -1.0, 1.0), throttle=_clip(thr, 0.0, 1.0),
            bank_cmd=phi_c, load_cmd=n_c,
        )


def _clip(x: float, lo: float, hi: float) -> float:
    return lo if x < lo else hi if x > hi else x
