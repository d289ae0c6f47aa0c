r"""Closed loop on a simulated multirotor: an avoidance method in front of rotorpy's SE(3) control.

The loop (one control period ``dt``, 100 Hz by default)::

    measured  x = [p; v]  (the true rotorpy state: no estimator, no noise)
    method    z = avoidance(x, t)           z = [ṗ; v̇] commanded, a = z[3:6]  [m/s²]
    reference p_ref = p + v dt + a dt²/2,  v_ref = v + a dt,  a_ref = a
    tracking  SE3Control.update(t, state, {x: p_ref, x_dot: v_ref, x_ddot: a_ref, yaw: 0})
    plant     Multirotor.step(state, control, dt / substeps)  × substeps

Choices (documented here, tested in ``tests/test_sim_rotorpy.py``):

* **The method sees the measured state every period.** The reference is the state the ideal
  double integrator ``ṗ = v, v̇ = a`` would reach one period later from the measured state, plus
  the commanded acceleration as feed-forward.  SE3Control's position/velocity feedback thus
  only corrects the last period's deviation; the avoidance method itself closes the outer loop
  (it is a feedback law ``a(p, v, t)``), so no open-loop reference drifts away from the
  vehicle.  ``ṗ = v`` (EDSM's upper part) holds by construction: only ``a`` is realisable, the
  upper part of ``z`` is not used (it is recorded: a method that alters it, DSM, shows it).
* **rotorpy integrates the true dynamics in between** (rigid body, first-order motors with the
  vehicle's ``tau_m``, rotor drag and induced inflow) with its own ``Multirotor.step`` (scipy
  ``solve_ivp``, RK45), the control held constant over a period — as rotorpy's ``simulate``
  does.  We step the vehicle ourselves instead of calling ``simulate`` because the reference is
  computed from the state inside the loop.
* Yaw is held at 0.  Wind, IMU, mocap noise and the estimator are left out (``wind`` accepts a
  rotorpy wind profile).

What the real vehicle adds over the ideal model is *lag*: the flown acceleration follows the
command through the attitude loop and the motors (about 0.1–0.2 s for the Crazyflie, see
:func:`acceleration_lag`).  How that enters the safety argument, and the margin that covers it,
is in :mod:`edsm_qp.compare.multirotor`.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .._validate import FloatArray, as_vector, positive
from ..errors import InputError

__all__ = [
    "Flight",
    "VEHICLES",
    "acceleration_lag",
    "fly",
    "rotorpy_available",
    "vehicle_params",
]

#: rotorpy parameter sets by name (module under ``rotorpy.vehicles``).
VEHICLES: dict[str, str] = {
    "crazyflie": "crazyflie_params",
    "hummingbird": "hummingbird_params",
}
#: Gravity used by rotorpy [m/s²].
G = 9.81
#: A flight is stopped as diverged beyond this speed [m/s] (rotorpy's own OVER_SPEED is 100).
MAX_SPEED = 30.0

_HINT = 'the multirotor simulator needs rotorpy: pip install "edsm_qp[sim]"'


def rotorpy_available() -> bool:
    """True when rotorpy can be imported (the ``sim`` extra)."""
    import importlib.util

    return importlib.util.find_spec("rotorpy") is not None


def _rotorpy() -> tuple[Any, Any]:
    try:
        from rotorpy.controllers.quadrotor_control import SE3Control
        from rotorpy.vehicles.multirotor import Multirotor
    except ImportError:
        raise ImportError(_HINT) from None
    return Multirotor, SE3Control


def vehicle_params(vehicle: str | dict[str, Any] = "crazyflie") -> dict[str, Any]:
    """rotorpy's parameter dictionary of a vehicle.

    Parameters
    ----------
    vehicle
        A name of :data:`VEHICLES` or a rotorpy ``quad_params`` dictionary (returned as is).

    Raises
    ------
    InputError
        For an unknown name.
    ImportError
        When rotorpy is not installed.
    """
    if isinstance(vehicle, dict):
        return vehicle
    if vehicle not in VEHICLES:
        raise InputError(f"unknown vehicle {vehicle!r}; expected one of {', '.join(VEHICLES)}")
    import importlib

    try:
        mod = importlib.import_module(f"rotorpy.vehicles.{VEHICLES[vehicle]}")
    except ImportError:
        raise ImportError(_HINT) from None
    return dict(mod.quad_params)


@dataclass
class Flight:
    """What one closed-loop flight recorded (arrays over the ``T`` control ticks).

    Attributes
    ----------
    t
        Tick times [s], ``(T,)``; the last one is where the flight stopped.
    p, v
        Flown (true) position [m] and velocity [m/s], ``(T, 3)``.
    p_ref
        Reference position issued at tick ``k`` for tick ``k + 1`` [m], ``(T - 1, 3)``.
    a_cmd
        Commanded acceleration [m/s²], ``(T - 1, 3)``.
    a_flown
        Mean flown acceleration over each period, ``(v[k+1] - v[k]) / dt`` [m/s²], ``(T - 1, 3)``.
    z_upper
        Upper part (``ṗ``) of the method's output [m/s], ``(T - 1, 3)``.
    thrust
        Collective thrust of the rotors at each tick [N], ``(T,)``.
    tilt
        Angle between body and world z axes [rad], ``(T,)``.
    compute_s
        Wall time of each avoidance call [s], ``(T - 1,)``.
    infos
        Second return value of each avoidance call (QP results, or ``None``).
    status
        ``"reached"``, ``"timeout"``, ``"stopped: <reason>"`` (from ``stop``) or ``"diverged"``.
    weight
        Vehicle weight [N].
    """

    t: FloatArray
    p: FloatArray
    v: FloatArray
    p_ref: FloatArray
    a_cmd: FloatArray
    a_flown: FloatArray
    z_upper: FloatArray
    thrust: FloatArray
    tilt: FloatArray
    compute_s: FloatArray
    infos: list[Any] = field(default_factory=list)
    status: str = "timeout"
    weight: float = 0.0

    @property
    def tracking_error(self) -> FloatArray:
        """``|p[k+1] - p_ref[k]|`` [m], ``(T - 1,)``: reference vs flown path per period."""
        return np.linalg.norm(self.p[1:] - self.p_ref, axis=1)

    @property
    def accel_error(self) -> FloatArray:
        """``|a_flown - a_cmd|`` [m/s²], ``(T - 1,)``: the lag of the vehicle."""
        return np.linalg.norm(self.a_flown - self.a_cmd, axis=1)


def _tilt_and_thrust(state: dict[str, Any], k_eta: float) -> tuple[float, float]:
    q = np.asarray(state["q"], dtype=float)  # [i, j, k, w]
    x, y, _, _ = q / np.linalg.norm(q)
    r33 = 1.0 - 2.0 * (x * x + y * y)  # world z component of the body z axis
    tilt = float(np.arccos(np.clip(r33, -1.0, 1.0)))
    thrust = float(k_eta * np.sum(np.asarray(state["rotor_speeds"], dtype=float) ** 2))
    return tilt, thrust


def fly(
    avoidance: Callable[[FloatArray, float], Any],
    start: ArrayLike,
    t_final: float,
    *,
    dt: float = 0.01,
    substeps: int = 1,
    vehicle: str | dict[str, Any] = "crazyflie",
    goal: ArrayLike | None = None,
    goal_tol: float = 0.1,
    stop: Callable[[float, FloatArray, FloatArray], str | None] | None = None,
    wind: Any = None,
    integrator: dict[str, Any] | None = None,
) -> Flight:
    """Fly a rotorpy multirotor with ``avoidance`` as the outer loop (see the module docstring).

    Parameters
    ----------
    avoidance
        ``avoidance(x, t) -> z`` or ``-> (z, info)``: the commanded derivative ``z = [ṗ; v̇]``
        ``(6,)`` of the state ``x = [p; v]`` [m, m/s] at time ``t`` [s] (e.g.
        ``lambda x, t: edsm.modulate(x, f(x), t)``, or a :class:`~edsm_qp.SafetyFilter`
        wrapped to return ``(res.velocity, res)``).
    start
        Start position [m], ``(3,)``; the vehicle starts at rest, hovering.
    t_final
        Longest flight time [s].
    dt
        Control period [s] (0.01 = 100 Hz).
    substeps
        rotorpy integration steps per control period (control held constant) [count].
    vehicle
        rotorpy parameter set (:data:`VEHICLES`) or a ``quad_params`` dictionary.
    goal, goal_tol
        Stop with status ``"reached"`` when ``|p - goal| <= goal_tol`` [m].
    stop
        ``stop(t, p, v) -> reason or None``, checked after every period (e.g. a collision test).
    wind
        A rotorpy wind profile (``.update(t, p) -> (3,)`` [m/s]); default none.
    integrator
        ``solve_ivp`` keyword arguments of ``Multirotor`` (default rotorpy's RK45).

    Returns
    -------
    Flight

    Raises
    ------
    InputError
        Bad ``start``, ``dt``, ``t_final``, ``substeps``, ``goal`` or ``goal_tol``.
    ImportError
        When rotorpy is not installed.
    """
    p0 = as_vector(start, "start", 3)
    t_final = positive(t_final, "t_final", " [s]")
    dt = positive(dt, "dt", " [s]")
    if dt > t_final:
        raise InputError(f"dt must not exceed t_final, got dt={dt}, t_final={t_final} [s]")
    if isinstance(substeps, bool) or not isinstance(substeps, (int, np.integer)) or substeps < 1:
        raise InputError(f"substeps must be an integer >= 1, got {substeps!r}")
    g = None if goal is None else as_vector(goal, "goal", 3)
    goal_tol = positive(goal_tol, "goal_tol", " [m]")
    params = vehicle_params(vehicle)
    Multirotor, SE3Control = _rotorpy()
    k_eta = float(params["k_eta"])
    weight = float(params["mass"]) * G
    hover = float(np.sqrt(weight / (params["num_rotors"] * k_eta)))
    state: dict[str, Any] = {
        "x": p0.copy(),
        "v": np.zeros(3),
        "q": np.array([0.0, 0.0, 0.0, 1.0]),
        "w": np.zeros(3),
        "wind": np.zeros(3),
        "rotor_speeds": np.full(int(params["num_rotors"]), hover),
    }
    plant = Multirotor(params, initial_state=state, integrator_kwargs=integrator)
    ctrl = SE3Control(params)
    n_steps = int(np.ceil(t_final / dt - 1e-9))
    h = dt / int(substeps)
    zeros = np.zeros(3)
    T: list[float] = [0.0]
    P: list[FloatArray] = [state["x"].copy()]
    V: list[FloatArray] = [state["v"].copy()]
    tilt0, thrust0 = _tilt_and_thrust(state, k_eta)
    TILT: list[float] = [tilt0]
    THRUST: list[float] = [thrust0]
    PREF: list[FloatArray] = []
    ACMD: list[FloatArray] = []
    ZU: list[FloatArray] = []
    CT: list[float] = []
    infos: list[Any] = []
    status = "timeout"
    if g is not None and np.linalg.norm(p0 - g) <= goal_tol:
        status = "reached"
        n_steps = 0
    for k in range(n_steps):
        t = k * dt
        p = np.array(state["x"], dtype=float)
        v = np.array(state["v"], dtype=float)
        x = np.concatenate([p, v])
        c0 = time.perf_counter()
        out = avoidance(x, t)
        CT.append(time.perf_counter() - c0)
        z, info = out if isinstance(out, tuple) else (out, None)
        z = np.asarray(z, dtype=float).reshape(-1)
        if z.shape != (6,) or not np.all(np.isfinite(z)):
            raise InputError(f"avoidance must return a finite (6,) vector, got {z!r} at t={t}")
        a = z[3:6]
        infos.append(info)
        ZU.append(z[:3].copy())
        ACMD.append(a.copy())
        p_ref = p + v * dt + 0.5 * a * dt * dt
        PREF.append(p_ref)
        flat = {"x": p_ref, "x_dot": v + a * dt, "x_ddot": a, "x_dddot": zeros,
                "x_ddddot": zeros, "yaw": 0.0, "yaw_dot": 0.0}
        control = ctrl.update(t, state, flat)
        for j in range(int(substeps)):
            if wind is not None:
                state["wind"] = np.asarray(wind.update(t + j * h, state["x"]), dtype=float)
            state = plant.step(state, control, h)
        tk = (k + 1) * dt
        T.append(tk)
        P.append(np.array(state["x"], dtype=float))
        V.append(np.array(state["v"], dtype=float))
        tl, th = _tilt_and_thrust(state, k_eta)
        TILT.append(tl)
        THRUST.append(th)
        if not (np.all(np.isfinite(P[-1])) and np.linalg.norm(V[-1]) <= MAX_SPEED):
            status = "diverged"
            break
        if stop is not None:
            reason = stop(tk, P[-1], V[-1])
            if reason:
                status = f"stopped: {reason}"
                break
        if g is not None and np.linalg.norm(P[-1] - g) <= goal_tol:
            status = "reached"
            break
    Va = np.array(V)
    return Flight(
        t=np.array(T),
        p=np.array(P),
        v=Va,
        p_ref=np.array(PREF).reshape(-1, 3),
        a_cmd=np.array(ACMD).reshape(-1, 3),
        a_flown=(np.diff(Va, axis=0) / dt).reshape(-1, 3),
        z_upper=np.array(ZU).reshape(-1, 3),
        thrust=np.array(THRUST),
        tilt=np.array(TILT),
        compute_s=np.array(CT),
        infos=infos,
        status=status,
        weight=weight,
    )


def acceleration_lag(
    accel: float = 3.0, duration: float = 0.3, vehicle: str | dict[str, Any] = "crazyflie",
    dt: float = 0.01,
) -> float:
    r"""Effective lag of the tracked acceleration: velocity deficit per unit of commanded step.

    Commands a horizontal acceleration step of ``accel`` [m/s²] from hover through the loop of
    :func:`fly` and returns :math:`\tau = (a\,T - v(T)) / a` [s] after ``duration`` ``T`` [s]:
    how far (in time) the flown velocity lags the ideal one.  The deficit :math:`a\tau` is the
    velocity error the margin of :mod:`edsm_qp.compare.multirotor` covers.

    Raises
    ------
    InputError
        For non-positive ``accel``, ``duration`` or ``dt``.
    """
    accel = positive(accel, "accel", " [m/s^2]")
    duration = positive(duration, "duration", " [s]")
    step = np.array([0.0, 0.0, 0.0, accel, 0.0, 0.0])
    fl = fly(lambda x, t: np.concatenate([x[3:], step[3:]]), np.zeros(3), duration, dt=dt,
             vehicle=vehicle)
    return float((accel * fl.t[-1] - fl.v[-1, 0]) / accel)
