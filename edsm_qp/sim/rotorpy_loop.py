r"""Closed loop on a simulated multirotor: an avoidance method in front of rotorpy's SE(3) control.

The loop (one control period ``dt``, 100 Hz by default)::

    measured  x̂_k = [p; v]_k + n_k          (n_k Gaussian, σ per axis; 0 by default)
    method    z = avoidance(x̂_{k-L}, t_{k-L})   z = [ṗ; v̇], a = z[3:6] [m/s²] (L periods late)
    limit     |a - a_prev| <= J dt          (only with a rate limit J)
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
* Yaw is held at 0.  The IMU and the estimator are left out.
* **Disturbances (our choice of where they act).** ``wind`` is a rotorpy wind profile, or a
  specification built by :func:`~edsm_qp.sim.disturbances.make_wind` (rotorpy's constant,
  sinusoid and Dryden models, the gusts seeded by ``seed``); rotorpy turns the airspeed into
  rotor drag.  ``noise = (σ_p, σ_v)`` adds seeded Gaussian noise to the ``[p; v]`` the *method*
  sees, and ``latency = L`` hands it the measurement of ``L`` periods earlier (with that
  measurement's time).  The tracking controller and the reference keep the true current state:
  they stand for the vehicle's own fast on-board loop, and what the avoidance layer has to
  cover is the error of *its* inputs (the margin, :func:`~edsm_qp.sim.margin`).  The same
  ``seed`` flies the same noise and gusts.

What the real vehicle adds over the ideal model is *lag*: the flown acceleration follows the
command through the attitude loop and the motors (about 0.1–0.2 s for the Crazyflie, see
:func:`acceleration_lag`).  How that enters the safety argument, and the margin that covers it,
is in :mod:`edsm_qp.compare.multirotor`.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .._validate import (
    FloatArray,
    as_index,
    as_real_array,
    as_vector,
    positive,
    real_number,
    step_count,
)
from ..errors import InputError, NonFiniteError, ShapeError

__all__ = [
    "Flight",
    "VEHICLES",
    "VEHICLE_DRAG",
    "VEHICLE_LAG",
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
#: Identified acceleration lag ``τ`` [s] per vehicle: :func:`acceleration_lag` (3 m/s², 0.3 s),
#: rounded (held to the measurement by ``tests/test_multirotor_disturbances.py``).
VEHICLE_LAG: dict[str, float] = {"crazyflie": 0.15, "hummingbird": 0.085}
#: Rotor-drag rate ``c`` [1/s] per vehicle at hover: :func:`~edsm_qp.sim.margin.drag_rate`.
VEHICLE_DRAG: dict[str, float] = {"crazyflie": 0.2444, "hummingbird": 0.4467}
#: Gravity used by rotorpy [m/s²].
G = 9.81
#: A flight is stopped as diverged beyond this speed [m/s] (rotorpy's own OVER_SPEED is 100).
MAX_SPEED = 30.0
#: The largest entry an avoidance command ``z = [ṗ; v̇]`` may hold [m/s, m/s²]: far beyond any
#: multirotor, and small enough that rotorpy's controller (which squares it) stays finite.
MAX_COMMAND = 1e6
#: The largest |coordinate| of ``start`` and ``goal`` [m]: within it a 100 Hz step of 1 mm/s
#: still moves the vehicle in float64 (at 1e150 m the position would never change).
MAX_POSITION = 1e6
#: ``solve_ivp`` methods and options ``fly(integrator=...)`` passes to rotorpy's plant.
IVP_METHODS = ("RK45", "RK23", "DOP853", "Radau", "BDF", "LSODA")
IVP_OPTIONS = ("method", "rtol", "atol", "max_step", "first_step")
#: Entries of rotorpy's vehicles that neither ``Multirotor`` nor ``SE3Control`` needs (they
#: read them with a default, or not at all): a user dictionary may leave them out (rotorpy 3.0).
_OPTIONAL_PARAMS = ("k_h", "motor_noise_std", "k_w", "k_v", "kp_att", "kd_att", "rI",
                    "ground_friction_beta")
#: Scalar entries of a ``quad_params`` dictionary that must be finite and > 0.
_POSITIVE_PARAMS = ("mass", "Ixx", "Iyy", "Izz", "k_eta", "k_m", "tau_m", "rotor_speed_max")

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
        return _check_params(vehicle)
    if not isinstance(vehicle, str) or vehicle not in VEHICLES:
        raise InputError(f"unknown vehicle {vehicle!r}; expected one of {', '.join(VEHICLES)}")
    import importlib

    try:
        mod = importlib.import_module(f"rotorpy.vehicles.{VEHICLES[vehicle]}")
    except ImportError:
        raise ImportError(_HINT) from None
    return dict(mod.quad_params)


def _check_params(params: dict[str, Any]) -> dict[str, Any]:
    """A user ``quad_params`` dictionary, checked against rotorpy's built-in sets: every key
    they share that rotorpy has no default for is present, the masses, inertias, coefficients
    and the motor constant are finite and > 0, ``num_rotors`` is an integer >= 1
    (:class:`InputError` naming the key)."""
    import importlib

    try:
        sets = [importlib.import_module(f"rotorpy.vehicles.{m}").quad_params
                for m in VEHICLES.values()]
    except ImportError:
        raise ImportError(_HINT) from None
    required = sorted(set.intersection(*(set(q) for q in sets)) - set(_OPTIONAL_PARAMS))
    missing = [k for k in required if k not in params]
    if missing:
        raise InputError(f"vehicle (a quad_params dictionary) misses {', '.join(missing)}; "
                         f"rotorpy needs: {', '.join(required)}")
    for key in _POSITIVE_PARAMS:
        positive(params[key], f"vehicle[{key!r}]")
    n = as_index(params["num_rotors"], "vehicle['num_rotors']")
    if n < 1:
        raise InputError(f"vehicle['num_rotors'] must be an integer >= 1, got {n}")
    if real_number(params["rotor_speed_min"], "vehicle['rotor_speed_min']") >= float(
            params["rotor_speed_max"]):
        raise InputError("vehicle['rotor_speed_min'] must be below rotor_speed_max, got "
                         f"{params['rotor_speed_min']!r} >= {params['rotor_speed_max']!r}")
    return params


def _check_integrator(integrator: Any) -> dict[str, Any] | None:
    """``fly(integrator=...)``: ``None`` or a dictionary of :data:`IVP_OPTIONS`."""
    if integrator is None:
        return None
    if not isinstance(integrator, Mapping):
        raise InputError(f"integrator must be a dictionary of solve_ivp options "
                         f"({', '.join(IVP_OPTIONS)}), got {integrator!r}")
    for key, val in integrator.items():
        if key not in IVP_OPTIONS:
            raise InputError(f"integrator has an unknown option {key!r}; expected some of "
                             f"{', '.join(IVP_OPTIONS)}")
        if key == "method":
            if not isinstance(val, str) or val not in IVP_METHODS:
                raise InputError(f"integrator['method'] must be one of {', '.join(IVP_METHODS)}"
                                 f", got {val!r}")
        else:
            positive(val, f"integrator[{key!r}]")
    return dict(integrator)


def _position(value: ArrayLike, name: str) -> FloatArray:
    """``start`` / ``goal``: a finite ``(3,)`` position within :data:`MAX_POSITION` [m]."""
    p = as_vector(value, name, 3)
    if not (np.abs(p) <= MAX_POSITION).all():
        raise InputError(f"{name} must have coordinates within +-{MAX_POSITION:g} [m], got "
                         f"{p.tolist()}")
    return p


def _check_wind(wind: Any) -> None:
    if wind is not None and not isinstance(wind, Mapping) and not callable(
            getattr(wind, "update", None)):
        raise InputError(f"wind must be None, a specification {{'model': ...}} or a rotorpy wind "
                         f"profile with .update(t, p), got {wind!r}")


def _command(out: Any, t: float) -> tuple[FloatArray, Any]:
    """``(z (6,), info)`` from what ``avoidance`` returned at ``t`` [s], checked: real numbers,
    shape ``(6,)``, finite, entries within :data:`MAX_COMMAND`."""
    if isinstance(out, tuple):
        if len(out) != 2:
            raise InputError(f"avoidance returned a tuple of {len(out)} items at t={t}: expected "
                             f"z (an array (6,)) or (z, info), got {out!r}")
        out, info = out
    else:
        info = None
    z = as_real_array(out, f"avoidance output at t={t}", "a (6,) vector of real numbers")
    if z.shape != (6,):
        raise ShapeError(f"avoidance must return a (6,) vector z = [p'; v'], got shape {z.shape}"
                         f" at t={t}: {out!r}")
    if not (np.abs(z) <= MAX_COMMAND).all():
        if not np.isfinite(z).all():
            raise NonFiniteError(f"avoidance must return a finite (6,) vector, got {z!r} at "
                                 f"t={t}")
        raise InputError(f"avoidance returned {z!r} at t={t}: entries beyond {MAX_COMMAND:g} "
                         "[m/s, m/s^2] cannot be flown")
    return z, info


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
    wind
        Wind at the start of each period [m/s], ``(T - 1, 3)`` (zeros without wind).
    measured
        The ``[p; v]`` the method was given at each tick (noisy, late), ``(T - 1, 6)``.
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
    wind: FloatArray = field(default_factory=lambda: np.zeros((0, 3)))
    measured: FloatArray = field(default_factory=lambda: np.zeros((0, 6)))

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
    noise: tuple[ArrayLike, ArrayLike] | None = None,
    latency: int = 0,
    rate_limit: float | None = None,
    seed: int = 0,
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
        A rotorpy wind profile (``.update(t, p) -> (3,)`` [m/s]), or a specification
        ``{"model": "constant" | "sinusoid" | "dryden", ...}`` for
        :func:`~edsm_qp.sim.disturbances.make_wind`; default none.
    integrator
        ``solve_ivp`` keyword arguments of ``Multirotor`` (default rotorpy's RK45).
    noise
        ``(σ_p, σ_v)``: standard deviation of the Gaussian noise on the measured position [m]
        and velocity [m/s], each a number or ``(3,)`` per axis; default none.
    latency
        ``L``: control periods between a measurement and the command made from it [count].
    rate_limit
        ``J``: the commanded acceleration changes by at most ``J dt`` per period [m/s³];
        default none.
    seed
        Seed of the noise and of the gusts [-].

    Returns
    -------
    Flight

    Raises
    ------
    InputError
        Bad ``avoidance`` (not callable; a command that is not real numbers (a string, complex),
        not ``(6,)`` (:class:`~edsm_qp.errors.ShapeError`), NaN/inf
        (:class:`~edsm_qp.errors.NonFiniteError`) or beyond :data:`MAX_COMMAND`), ``start``,
        ``dt``, ``t_final`` (at most :data:`~edsm_qp._validate.MAX_STEPS` rotorpy steps
        ``t_final / (dt / substeps)``), ``substeps``, ``vehicle`` (a dictionary missing
        rotorpy's keys), ``goal``, ``goal_tol``, ``stop``, ``wind``, ``integrator`` (options
        :data:`IVP_OPTIONS`), ``noise``, ``latency``, ``rate_limit`` or ``seed``.
    ImportError
        When rotorpy is not installed.
    """
    if not callable(avoidance):
        raise InputError(f"avoidance must be a callable avoidance(x, t) -> z or (z, info), got "
                         f"{avoidance!r}")
    if stop is not None and not callable(stop):
        raise InputError(f"stop must be None or a callable stop(t, p, v) -> reason or None, got "
                         f"{stop!r}")
    p0 = _position(start, "start")
    t_final = positive(t_final, "t_final", " [s]")
    dt = positive(dt, "dt", " [s]")
    if dt > t_final:
        raise InputError(f"dt must not exceed t_final, got dt={dt}, t_final={t_final} [s]")
    if isinstance(substeps, bool) or not isinstance(substeps, (int, np.integer)) or substeps < 1:
        raise InputError(f"substeps must be an integer >= 1, got {substeps!r}")
    step_count(t_final, dt / int(substeps), "t_final / (dt / substeps)")  # rotorpy steps
    integrator = _check_integrator(integrator)
    _check_wind(wind)
    g = None if goal is None else _position(goal, "goal")
    goal_tol = positive(goal_tol, "goal_tol", " [m]")
    sig_p, sig_v = _noise(noise)
    if isinstance(latency, bool) or not isinstance(latency, (int, np.integer)) or latency < 0:
        raise InputError(f"latency must be an integer >= 0 [periods], got {latency!r}")
    J = None if rate_limit is None else positive(rate_limit, "rate_limit", " [m/s^3]")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise InputError(f"seed must be an integer >= 0, got {seed!r}")
    seeds = np.random.SeedSequence(int(seed)).spawn(2)
    rng = np.random.default_rng(seeds[0])
    if isinstance(wind, Mapping):
        from .disturbances import make_wind

        wind = make_wind(wind, dt / int(substeps), int(seeds[1].generate_state(1)[0]))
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
    WIND: list[FloatArray] = []
    MEAS: list[FloatArray] = []
    queue: list[tuple[float, FloatArray]] = []
    a_prev = np.zeros(3)
    noisy = bool(np.any(sig_p > 0) or np.any(sig_v > 0))
    status = "timeout"
    if g is not None and np.linalg.norm(p0 - g) <= goal_tol:
        status = "reached"
        n_steps = 0
    for k in range(n_steps):
        t = k * dt
        p = np.array(state["x"], dtype=float)
        v = np.array(state["v"], dtype=float)
        x = np.concatenate([p, v])
        if noisy:
            x = x + np.concatenate([rng.normal(0.0, 1.0, 3) * sig_p,
                                    rng.normal(0.0, 1.0, 3) * sig_v])
        queue.append((t, x))  # the method gets tick max(k - L, 0): the vehicle hovered before
        t_m, x_m = queue[0]
        if len(queue) > latency:
            queue.pop(0)
        MEAS.append(x_m)
        c0 = time.perf_counter()
        out = avoidance(x_m, t_m)
        CT.append(time.perf_counter() - c0)
        z, info = _command(out, t)
        a = z[3:6]
        if J is not None:
            step = a - a_prev
            n = float(np.linalg.norm(step))
            if n > J * dt:
                a = a_prev + step * (J * dt / n)
        a_prev = a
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
                if j == 0:
                    WIND.append(state["wind"].copy())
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
            if reason is not None and not isinstance(reason, str):
                raise InputError(f"stop must return a reason (a string) or None, got {reason!r}"
                                 f" at t={tk}")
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
        wind=np.array(WIND).reshape(-1, 3) if WIND else np.zeros((len(ACMD), 3)),
        measured=np.array(MEAS).reshape(-1, 6),
    )


def _noise(noise: Any) -> tuple[FloatArray, FloatArray]:
    """``(σ_p, σ_v)`` as two ``(3,)`` arrays >= 0 (zeros for ``None``)."""
    if noise is None:
        return np.zeros(3), np.zeros(3)
    try:
        sp, sv = noise
    except (TypeError, ValueError):
        raise InputError(f"noise must be (sigma_p, sigma_v), got {noise!r}") from None
    out = []
    for val, name, unit in ((sp, "sigma_p", "m"), (sv, "sigma_v", "m/s")):
        try:
            arr = np.broadcast_to(np.asarray(val, dtype=float), (3,)).copy()
        except (TypeError, ValueError):
            arr = np.full(3, np.nan)
        if not np.all(np.isfinite(arr)) or np.any(arr < 0):
            raise InputError(f"{name} must be a number >= 0 or 3 of them [{unit}], got {val!r}")
        out.append(arr)
    return out[0], out[1]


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
