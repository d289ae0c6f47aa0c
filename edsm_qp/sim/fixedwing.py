r"""Closed loop on a JSBSim fixed-wing aircraft: a guidance law in front of our autopilot.

The loop (one guidance period ``dt``, 100 Hz by default)::

    measured  s = AircraftState of JSBSim's aircraft (ENU position, velocity, attitude, rates)
    law       a = law(Snapshot(s, target, obstacles))     (a_1, a_2) [m/s²], edsm_qp.guidance
    autopilot surfaces = Autopilot.update(s, a, h)        every JSBSim step h = dt / substeps
    plant     FGFDMExec.run()                              × substeps

Choices (documented here, tested in ``tests/test_fixedwing.py``):

* **The law sees the aircraft's measured state** as the point-mass engagement of
  :mod:`edsm_qp.guidance` does: position, the track angle ``ψ`` and flight-path angle ``γ`` of
  the inertial velocity, and its speed (a fixed-wing aircraft flies at nearly constant speed;
  the autopilot holds the airspeed with the throttle).  The target is kinematic (constant
  velocity, or a heading weave as in ``paper-case2``); the obstacles are spheres moving at
  constant velocity, their positions and velocities known to the law (as in ``paper-case1/2``).
* **JSBSim integrates the aircraft** (six degrees of freedom, aerodynamics, propeller and engine)
  at ``substeps`` steps per guidance period; the autopilot (:mod:`edsm_qp.sim.autopilot`) runs
  at every JSBSim step, the law's command held between its calls.  JSBSim's Dryden turbulence
  (``turbulence`` = MIL-F-8785C severity 1-7, seeded by ``seed``) is off by default.
* **The aircraft is trimmed** by JSBSim (``simulation/do_simple_trim``) in wings-level flight at
  the start speed and altitude; a trim that fails raises :class:`TrimError`.
* **Departure from controlled flight ends the run with a status**, never an exception: bank
  beyond 100°, angle of attack beyond :attr:`Airframe.alpha_max` (stall), airspeed below
  :attr:`Airframe.v_min`, altitude below 50 m above the start's ground level, or a non-finite
  JSBSim state all give ``status = "departed: <why>"``.
* **The lag is measured.**  The loop records the commanded ``a`` and the achieved normal
  acceleration, ``(v[k+1] - v[k]) / dt`` projected on ``e_1``, ``e_2`` of tick ``k``;
  :func:`fixedwing_lag` is the velocity deficit per unit of a commanded step (as
  :func:`~edsm_qp.sim.acceleration_lag` for the multirotor).  How the margin covers it is in
  :mod:`edsm_qp.compare.fixedwing`.

Positions are local ENU [m] from the start point: JSBSim's geodetic latitude, longitude and
altitude converted with the WGS-84 radii of curvature at the start (flat-earth over the few km
of an engagement: the curvature drop over 2 km is 0.3 m).
"""

from __future__ import annotations

import contextlib
import math
import os
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .._validate import FloatArray, as_index, as_vector, positive
from ..errors import EDSMError, InputError, NonFiniteError
from .autopilot import AircraftState, Autopilot, AutopilotGains, Trim

__all__ = [
    "AIRCRAFT",
    "Airframe",
    "FixedWingFlight",
    "KinematicTarget",
    "MovingSphere",
    "TrimError",
    "airframe",
    "fixedwing_lag",
    "fly_fixedwing",
    "jsbsim_available",
    "trim",
]

_HINT = 'the fixed-wing simulator needs jsbsim: pip install "edsm_qp[sim]"'
_FT = 0.3048
_KT = 0.514444


class TrimError(EDSMError, RuntimeError):
    """JSBSim could not trim the aircraft at the requested speed and altitude."""


@dataclass(frozen=True)
class Airframe:
    """A JSBSim aircraft the loop knows, with the limits we state for it.

    Attributes
    ----------
    model
        JSBSim model name (shipped with the ``jsbsim`` wheel).
    n_limit
        Positive limit load factor [g] (the type's certification category).
    speed
        Default trim airspeed [m/s].
    v_stall
        1-g stall speed [m/s] (the autopilot's stall protection).
    v_min
        Below this airspeed [m/s] the run is a departure (near the 1-g stall).
    alpha_max
        Above this angle of attack [rad] the run is a departure (stall).
    description
        One line.
    """

    model: str
    n_limit: float
    speed: float
    v_stall: float
    v_min: float
    alpha_max: float
    description: str


#: The aircraft the loop flies, by name.  Limits: the Cessna 172's normal-category limit load
#: factor (3.8 g, FAR 23.337), its clean 1-g stall about 48 KCAS (25 m/s).
AIRCRAFT: dict[str, Airframe] = {
    "c172x": Airframe("c172x", n_limit=3.8, speed=45.0, v_stall=25.0, v_min=24.0,
                      alpha_max=math.radians(16.0),
                      description="Cessna 172 (JSBSim c172x), limit load factor 3.8 g"),
}


def jsbsim_available() -> bool:
    """True when jsbsim can be imported (the ``sim`` extra)."""
    import importlib.util

    return importlib.util.find_spec("jsbsim") is not None


def airframe(name: str) -> Airframe:
    """The :class:`Airframe` named ``name``.

    Raises
    ------
    InputError
        For a name not in :data:`AIRCRAFT` (the message lists them).
    """
    if not isinstance(name, str) or name not in AIRCRAFT:
        raise InputError(f"unknown aircraft {name!r}; expected one of {', '.join(AIRCRAFT)}")
    return AIRCRAFT[name]


@contextlib.contextmanager
def _quiet() -> Iterator[None]:
    """Send file descriptor 1 (JSBSim's C++ ``cout``: trim reports) to ``os.devnull``."""
    try:
        sys.stdout.flush()
        saved = os.dup(1)
    except (OSError, ValueError, AttributeError):  # no real stdout (e.g. captured): leave it
        yield
        return
    null = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(null, 1)
        yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)
        os.close(null)


def _jsbsim() -> Any:
    try:
        import jsbsim
    except ImportError:
        raise ImportError(_HINT) from None
    return jsbsim


@dataclass(frozen=True)
class KinematicTarget:
    """A point target at constant speed: constant heading, or a sinusoidal heading weave.

    ``ψ(t) = ψ_0 + A sin(2π t / T)`` (``A = weave_amplitude``, ``T = weave_period``), constant
    climb angle; position integrated by RK4 at the loop's period (:meth:`advance`).

    Attributes
    ----------
    position
        Start ``(east, north, up)`` [m].
    speed
        [m/s].
    heading
        ``ψ_0`` from east, counter-clockwise [rad].
    climb
        Climb angle [rad].
    weave_amplitude
        ``A`` [rad] (0: constant velocity).
    weave_period
        ``T`` [s].
    """

    position: tuple[float, float, float]
    speed: float
    heading: float
    climb: float = 0.0
    weave_amplitude: float = 0.0
    weave_period: float = 8.0

    def velocity(self, t: float) -> FloatArray:
        """Velocity at time ``t`` [m/s], ``(3,)``."""
        return np.array(self._vel(t))

    def _vel(self, t: float) -> tuple[float, float, float]:
        psi = self.heading
        if self.weave_amplitude:
            psi += self.weave_amplitude * math.sin(2.0 * math.pi * t / self.weave_period)
        c = self.speed * math.cos(self.climb)
        return c * math.cos(psi), c * math.sin(psi), self.speed * math.sin(self.climb)

    def advance(self, p: FloatArray, t: float, dt: float) -> FloatArray:
        """Position at ``t + dt`` from ``p`` at ``t`` (RK4 of the velocity: Simpson) [m]."""
        k1 = self._vel(t)
        k2 = self._vel(t + 0.5 * dt) if self.weave_amplitude else k1
        k4 = self._vel(t + dt) if self.weave_amplitude else k1
        w = dt / 6.0
        return p + np.array([w * (k1[i] + 4.0 * k2[i] + k4[i]) for i in range(3)])


@dataclass(frozen=True)
class MovingSphere:
    """A spherical obstacle (its safety sphere) moving at constant velocity.

    Attributes
    ----------
    center
        Centre at ``t = 0`` [m], ENU.
    radius
        Safety radius ``R`` [m].
    velocity
        [m/s].
    """

    center: tuple[float, float, float]
    radius: float
    velocity: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def at(self, t: float) -> FloatArray:
        """Centre at time ``t`` [m]."""
        return np.asarray(self.center) + t * np.asarray(self.velocity)


@dataclass
class FixedWingFlight:
    """What one closed-loop flight recorded (arrays over the ``T`` guidance ticks).

    Attributes
    ----------
    t
        Tick times [s], ``(T,)``.
    p, v
        Position [m] and velocity [m/s] (ENU), ``(T, 3)``.
    target
        Target position [m], ``(T, 3)``.
    a_cmd
        Commanded normal acceleration ``(a_1, a_2)`` [m/s²], ``(T - 1, 2)``.
    a_flown
        Achieved normal acceleration over each period [m/s²], ``(T - 1, 2)``.
    load_factor
        ``n_z`` [g], ``(T,)``.
    bank
        Bank angle [rad], ``(T,)``.
    clearance
        ``min_i (|p - c_i(t)| - R_i)`` at each tick [m], ``(T,)`` (``inf`` without obstacles).
    min_clearance
        Smallest ``|p - c_i| - R_i`` per obstacle over every JSBSim step [m], ``(N,)``.
    miss_distance
        Smallest range to the target over every JSBSim step (linear in between) [m].
    intercept_time
        First time the range fell to ``hit_radius`` [s], or ``None``.
    compute_s
        Wall time of each law call [s], ``(T - 1,)``.
    status
        ``"intercepted"``, ``"passed"`` (closest approach behind), ``"timeout"`` or
        ``"departed: <why>"``.
    peak_load_factor
        Largest ``n_z`` over every JSBSim step [g].
    peak_bank
        Largest ``|φ|`` over every JSBSim step [rad].
    """

    t: FloatArray
    p: FloatArray
    v: FloatArray
    target: FloatArray
    a_cmd: FloatArray
    a_flown: FloatArray
    load_factor: FloatArray
    bank: FloatArray
    clearance: FloatArray
    min_clearance: FloatArray
    miss_distance: float
    intercept_time: float | None
    compute_s: FloatArray
    status: str
    peak_load_factor: float
    peak_bank: float
    solver_failures: int = 0
    max_slack: float = 0.0
    infos: list[Any] = field(default_factory=list)

    @property
    def accel_error(self) -> FloatArray:
        """``|a_flown - a_cmd|`` [m/s²], ``(T - 1,)``: the autopilot's tracking error."""
        return np.linalg.norm(self.a_flown - self.a_cmd, axis=1)


def _frame(v: FloatArray) -> tuple[FloatArray, FloatArray]:
    """``e_1`` (left, horizontal) and ``e_2`` (up) normal to ``v`` (guidance's basis)."""
    psi = math.atan2(v[1], v[0])
    s = math.sqrt(float(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]))
    g = math.asin(max(-1.0, min(1.0, v[2] / s))) if s > 0 else 0.0
    e1 = np.array([-math.sin(psi), math.cos(psi), 0.0])
    e2 = np.array([-math.sin(g) * math.cos(psi), -math.sin(g) * math.sin(psi), math.cos(g)])
    return e1, e2


class _Plant:
    """A trimmed JSBSim aircraft and the conversion of its state to :class:`AircraftState`."""

    def __init__(self, frame: Airframe, speed: float, altitude: float, heading: float,
                 dt: float, turbulence: float, seed: int) -> None:
        jsbsim = _jsbsim()
        jsbsim.FGJSBBase().debug_lvl = 0
        fdm = jsbsim.FGFDMExec(None)
        fdm.set_debug_level(0)
        if not fdm.load_model(frame.model):
            raise InputError(f"JSBSim could not load aircraft model {frame.model!r}")
        # the model's <output> directive would write JSBout*.csv into the working directory
        try:
            fdm.set_output_filename(0, os.devnull)
        except Exception:  # a model without an <output> directive: nothing to redirect
            pass
        fdm.disable_output()
        fdm.set_dt(dt)
        fdm["ic/h-sl-ft"] = altitude / _FT
        fdm["ic/vt-kts"] = speed / _KT
        fdm["ic/psi-true-deg"] = math.degrees(heading)
        fdm["ic/gamma-deg"] = 0.0
        fdm["ic/lat-geod-deg"] = 45.0
        fdm["ic/long-gc-deg"] = 0.0
        fdm["ic/terrain-elevation-ft"] = 0.0
        fdm["simulation/randomseed"] = int(seed)
        fdm["propulsion/set-running"] = -1
        fdm.run_ic()
        try:
            with _quiet():
                fdm["simulation/do_simple_trim"] = 1
        except Exception as exc:  # JSBSim raises its own TrimFailureException
            raise TrimError(f"JSBSim could not trim {frame.model!r} at {speed:g} m/s, "
                            f"{altitude:g} m: {str(exc).strip() or type(exc).__name__}") from None
        if abs(fdm["velocities/vt-fps"] * _FT - speed) > 0.05 * speed:
            raise TrimError(f"JSBSim could not trim {frame.model!r} at {speed:g} m/s, "
                            f"{altitude:g} m (trimmed airspeed "
                            f"{fdm['velocities/vt-fps'] * _FT:.3g} m/s)")
        self.trim = Trim(aileron=fdm["fcs/aileron-cmd-norm"],
                         elevator=fdm["fcs/elevator-cmd-norm"],
                         rudder=fdm["fcs/rudder-cmd-norm"],
                         throttle=fdm["fcs/throttle-cmd-norm"])
        if turbulence > 0:
            fdm["atmosphere/turb-type"] = 3  # Milspec Dryden
            fdm["atmosphere/turbulence/milspec/windspeed_at_20ft_AGL-fps"] = 25.0
            fdm["atmosphere/turbulence/milspec/severity"] = float(turbulence)
        self.fdm = fdm
        self.lat0 = fdm["position/lat-geod-rad"]
        self.lon0 = fdm["position/long-gc-rad"]
        self.h0 = fdm["position/h-sl-meters"]
        a, e2 = 6378137.0, 6.69437999014e-3
        s = math.sin(self.lat0)
        w = math.sqrt(1.0 - e2 * s * s)
        self.r_north = a * (1.0 - e2) / w ** 3
        self.r_east = a / w * math.cos(self.lat0)
        self.t0 = fdm["simulation/sim-time-sec"]

    def state(self, origin: FloatArray) -> AircraftState:
        f = self.fdm
        p = np.array([(f["position/long-gc-rad"] - self.lon0) * self.r_east + origin[0],
                      (f["position/lat-geod-rad"] - self.lat0) * self.r_north + origin[1],
                      f["position/h-sl-meters"] - self.h0 + origin[2]])
        v = _FT * np.array([f["velocities/v-east-fps"], f["velocities/v-north-fps"],
                            -f["velocities/v-down-fps"]])
        return AircraftState(
            t=f["simulation/sim-time-sec"] - self.t0, p=p, v=v,
            phi=f["attitude/phi-rad"], theta=f["attitude/theta-rad"], psi=f["attitude/psi-rad"],
            p_rate=f["velocities/p-rad_sec"], q_rate=f["velocities/q-rad_sec"],
            r_rate=f["velocities/r-rad_sec"], alpha=f["aero/alpha-rad"],
            beta=f["aero/beta-rad"], airspeed=_FT * f["velocities/vt-fps"],
            nz=f["accelerations/Nz"],
        )

    def apply(self, u: Any) -> None:
        f = self.fdm
        f["fcs/aileron-cmd-norm"] = u.aileron
        f["fcs/elevator-cmd-norm"] = u.elevator
        f["fcs/rudder-cmd-norm"] = u.rudder
        f["fcs/throttle-cmd-norm"] = u.throttle

    def step(self) -> None:
        self.fdm.run()


def _departure(s: AircraftState, frame: Airframe, floor: float) -> str | None:
    vals = (s.phi, s.alpha, s.airspeed, s.p[2], s.nz)
    if not all(math.isfinite(x) for x in vals) or not np.all(np.isfinite(s.v)):
        return "non-finite JSBSim state"
    if abs(s.phi) > math.radians(100.0):
        return f"bank {math.degrees(s.phi):.0f} deg"
    if s.alpha > frame.alpha_max:
        return f"stall: angle of attack {math.degrees(s.alpha):.1f} deg"
    if s.airspeed < frame.v_min:
        return f"airspeed {s.airspeed:.1f} m/s below {frame.v_min:g} m/s"
    if s.p[2] < floor:
        return f"altitude {s.p[2]:.0f} m below the floor {floor:g} m"
    return None


def _snapshot(s: AircraftState, tp: FloatArray, tv: FloatArray, oc0: FloatArray,
              ovel: FloatArray, oacc: FloatArray) -> Any:
    from ..guidance import Snapshot

    return Snapshot(t=s.t, uav_pos=s.p.copy(), heading=s.heading, speed=s.speed,
                    target_pos=tp.copy(), target_vel=tv, obstacle_pos=oc0 + s.t * ovel,
                    obstacle_vel=ovel, obstacle_acc=oacc, flight_path=s.flight_path)


def _seg_min(r0: FloatArray, r1: FloatArray) -> tuple[float, float]:
    """Smallest ``|r0 + s (r1 - r0)|`` on ``s in [0, 1]`` and the ``s`` it is at."""
    a0, a1, a2 = float(r0[0]), float(r0[1]), float(r0[2])
    d0, d1, d2 = float(r1[0]) - a0, float(r1[1]) - a1, float(r1[2]) - a2
    dd = d0 * d0 + d1 * d1 + d2 * d2
    s = 0.0 if dd == 0.0 else min(1.0, max(0.0, -(a0 * d0 + a1 * d1 + a2 * d2) / dd))
    return math.sqrt((a0 + s * d0) ** 2 + (a1 + s * d1) ** 2 + (a2 + s * d2) ** 2), s


def fly_fixedwing(
    law: Callable[[Any], Any],
    target: KinematicTarget,
    obstacles: Sequence[MovingSphere] = (),
    t_final: float = 60.0,
    *,
    aircraft: str = "c172x",
    speed: float | None = None,
    altitude: float = 1000.0,
    heading: float = 0.0,
    start: ArrayLike = (0.0, 0.0, 0.0),
    dt: float = 0.01,
    substeps: int = 1,
    n_cap: float = 2.5,
    hit_radius: float = 5.0,
    turbulence: float = 0.0,
    seed: int = 0,
    gains: AutopilotGains | None = None,
    measure: Callable[[AircraftState], AircraftState] | None = None,
    stop_at_target: bool = True,
) -> FixedWingFlight:
    """Fly a JSBSim aircraft with ``law`` as the 100 Hz guidance layer (module docstring).

    Parameters
    ----------
    law
        ``law(snapshot) -> (a_1, a_2)`` [m/s²] on a 3-D :class:`~edsm_qp.guidance.Snapshot`
        (a :class:`~edsm_qp.guidance.GuidanceLaw`, e.g. ``make_law("pn+edsm", radii=...)``).
    target
        The kinematic target.
    obstacles
        Moving safety spheres (any number).
    t_final
        Longest flight [s].
    aircraft
        A name of :data:`AIRCRAFT`.
    speed
        Trim and commanded airspeed [m/s] (default the airframe's).
    altitude
        Start altitude above sea level [m] (the local ``up`` is measured from it).
    heading
        Start track from east, counter-clockwise [rad] (guidance's ``ψ``).
    start
        Start position ``(east, north, up)`` [m] of the local frame (the aircraft's position
        at ``t = 0``; only shifts the frame).
    dt
        Guidance period [s] (0.01 = 100 Hz).
    substeps
        JSBSim steps per guidance period (the autopilot runs at each) [count].
    n_cap
        Autopilot load-factor cap [g]; above the airframe's limit raises.
    hit_radius
        Interception radius [m].
    turbulence
        MIL-F-8785C turbulence severity (0 off, 1 light, 3 moderate, 4-7 severe) [-].
    seed
        Seed of JSBSim's random generator (turbulence).
    gains
        Autopilot gains (default :class:`~edsm_qp.sim.autopilot.AutopilotGains`).
    measure
        Sensor model ``measure(true_state) -> measured_state`` (default the true state).
    stop_at_target
        Stop at interception / closest approach (``False``: fly to ``t_final``).

    Returns
    -------
    FixedWingFlight

    Raises
    ------
    InputError
        Unknown aircraft, ``n_cap`` above its limit, bad ``dt`` / ``t_final`` / ``substeps``.
    NonFiniteError
        A measured state (from ``measure``) or a law command holding NaN or inf.
    TrimError
        When JSBSim cannot trim the aircraft.
    ImportError
        When jsbsim is not installed.
    """
    frame = airframe(aircraft)
    t_final, dt = positive(t_final, "t_final", " [s]"), positive(dt, "dt", " [s]")
    n_sub = as_index(substeps, "substeps")
    if dt > t_final or n_sub < 1:
        raise InputError(f"need dt <= t_final [s] and substeps >= 1, got dt={dt}, "
                         f"t_final={t_final}, substeps={n_sub}")
    V = frame.speed if speed is None else positive(speed, "speed", " [m/s]")
    origin = as_vector(start, "start", 3)
    hit_radius = positive(hit_radius, "hit_radius", " [m]")
    if not (math.isfinite(turbulence) and 0 <= turbulence <= 7):
        raise InputError(f"turbulence must be a severity in [0, 7], got {turbulence!r}")
    # checked before JSBSim is loaded
    ap = Autopilot(V, n_cap, frame.n_limit, gains=gains, v_stall=frame.v_stall)
    h = dt / n_sub
    plant = _Plant(frame, V, altitude, math.pi / 2 - heading, h, turbulence, seed)
    ap.trim = plant.trim
    ap.reset()
    floor = 50.0 - altitude

    def read() -> tuple[AircraftState, AircraftState]:
        true = plant.state(origin)
        meas = true if measure is None else measure(true)
        meas.check()
        return true, meas

    n_obs = len(obstacles)
    radii = np.array([o.radius for o in obstacles], dtype=float)
    tp = np.asarray(target.position, dtype=float)
    true, meas = read()
    T: list[float] = [0.0]
    P: list[FloatArray] = [true.p]
    Vv: list[FloatArray] = [true.v]
    TP: list[FloatArray] = [tp.copy()]
    NZ: list[float] = [true.nz]
    PHI: list[float] = [true.phi]
    ACMD: list[FloatArray] = []
    AFL: list[FloatArray] = []
    CT: list[float] = []
    infos: list[Any] = []

    oc0 = np.array([o.center for o in obstacles], dtype=float).reshape(n_obs, 3)
    ovel = np.array([o.velocity for o in obstacles], dtype=float).reshape(n_obs, 3)
    ovel.flags.writeable = False
    oacc = np.zeros((n_obs, 3))

    def clear(p: FloatArray, t: float) -> FloatArray:
        if not n_obs:
            return np.zeros(0)
        d = oc0 + t * ovel - p
        return np.sqrt(np.einsum("ij,ij->i", d, d)) - radii

    c0 = clear(true.p, 0.0)
    c_now = c0
    dmin = c0.copy()
    CL: list[float] = [float(c0.min()) if n_obs else math.inf]
    r_prev = tp - true.p
    miss = math.sqrt(float(r_prev @ r_prev))
    t_hit: float | None = None
    status = "timeout"
    peak_n, peak_phi = true.nz, abs(true.phi)
    n_steps = int(math.ceil(t_final / dt - 1e-9))
    if hasattr(law, "reset"):
        law.reset()
    for k in range(n_steps):
        t = k * dt
        tv = np.array(target._vel(t))
        snap = _snapshot(meas, tp, tv, oc0, ovel, oacc)
        w0 = time.perf_counter()
        out = law(snap)
        CT.append(time.perf_counter() - w0)
        a = np.asarray(out, dtype=float).reshape(-1)
        if a.shape != (2,) or not np.all(np.isfinite(a)):
            raise NonFiniteError(f"the guidance law returned {out!r} at t = {t:.3f} s; expected "
                                 "two finite normal-acceleration components [m/s^2]")
        ACMD.append(a)
        e1, e2 = _frame(true.v)
        v_k = true.v
        why = None
        for j in range(n_sub):
            plant.apply(ap.update(meas, a, h))
            plant.step()
            ts = t + (j + 1) * h
            tp_new = target.advance(tp, ts - h, h)
            true, meas = read()
            why = _departure(true, frame, floor)
            if why:
                break
            peak_n, peak_phi = max(peak_n, true.nz), max(peak_phi, abs(true.phi))
            c_now = clear(true.p, ts)
            if n_obs:
                np.minimum(dmin, c_now, out=dmin)
            r_new = tp_new - true.p
            seg, sfrac = _seg_min(r_prev, r_new)
            miss = min(miss, seg)
            if t_hit is None and seg <= hit_radius:
                t_hit = ts - h + sfrac * h
            ahead = float(r_new @ true.v)
            passed = ahead < 0 and float(r_new @ r_new) > float(r_prev @ r_prev)
            tp, r_prev = tp_new, r_new
            if stop_at_target and (t_hit is not None or passed):
                status = "intercepted" if t_hit is not None else "passed"
                break
        T.append(float(true.t))
        P.append(true.p)
        Vv.append(true.v)
        TP.append(tp.copy())
        NZ.append(true.nz)
        PHI.append(true.phi)
        dtk = T[-1] - T[-2]
        dv = (true.v - v_k) / (dtk if dtk > 0 else dt)
        AFL.append(np.array([dv @ e1, dv @ e2]))
        CL.append(float(c_now.min()) if n_obs and not why else
                  float(clear(true.p, T[-1]).min()) if n_obs else math.inf)
        if why:
            status = f"departed: {why}"
            break
        if status != "timeout":
            break
    if status == "timeout" and t_hit is not None:
        status = "intercepted"
    return FixedWingFlight(
        t=np.array(T), p=np.array(P), v=np.array(Vv), target=np.array(TP),
        a_cmd=np.array(ACMD).reshape(-1, 2)[: len(AFL)], a_flown=np.array(AFL).reshape(-1, 2),
        load_factor=np.array(NZ), bank=np.array(PHI), clearance=np.array(CL),
        min_clearance=dmin, miss_distance=miss, intercept_time=t_hit,
        compute_s=np.array(CT), status=status, peak_load_factor=float(peak_n),
        peak_bank=float(peak_phi),
        solver_failures=int(getattr(law, "solver_failures", 0)),
        max_slack=float(getattr(law, "max_slack", 0.0)), infos=infos,
    )


def trim(aircraft: str = "c172x", speed: float | None = None, altitude: float = 1000.0
         ) -> Trim:
    """Trim ``aircraft`` in wings-level flight at ``speed`` [m/s] (default the airframe's) and
    ``altitude`` [m]; return the surface positions (the autopilot's offsets).

    Raises
    ------
    InputError
        Unknown aircraft or a non-positive speed / altitude.
    TrimError
        When JSBSim cannot trim it there.
    """
    frame = airframe(aircraft)
    V = frame.speed if speed is None else positive(speed, "speed", " [m/s]")
    altitude = positive(altitude, "altitude", " [m]")
    return _Plant(frame, V, altitude, 0.0, 0.01, 0.0, 0).trim


def fixedwing_lag(accel: float = 5.0, duration: float = 3.0, aircraft: str = "c172x",
                  speed: float | None = None, dt: float = 0.01) -> float:
    r"""Effective lag of the achieved normal acceleration behind a commanded step.

    Commands a horizontal step ``a_1 = accel`` [m/s²] from trimmed level flight through the loop
    of :func:`fly_fixedwing` and returns :math:`\tau = (a T - \Delta v_1(T)) / a` [s] after
    ``duration`` ``T`` [s], with :math:`\Delta v_1 = \int a_{1,\mathrm{flown}}\,dt` the achieved
    velocity change along ``e_1``: how far (in time) the achieved normal velocity lags the ideal
    one.  The deficit :math:`a\tau` is what the margin of :mod:`edsm_qp.compare.fixedwing`
    covers.

    Raises
    ------
    InputError
        For non-positive ``accel``, ``duration`` or ``dt``, or an unknown aircraft.
    """
    accel = positive(accel, "accel", " [m/s^2]")
    duration = positive(duration, "duration", " [s]")
    far = KinematicTarget((1e6, 0.0, 0.0), 1.0, 0.0)
    fl = fly_fixedwing(lambda s: (accel, 0.0), far, (), duration, aircraft=aircraft,
                       speed=speed, dt=dt, stop_at_target=False)
    dv = float(np.sum(fl.a_flown[:, 0] * np.diff(fl.t)))
    return float((accel * (fl.t[-1] - fl.t[0]) - dv) / accel)
