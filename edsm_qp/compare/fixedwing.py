r"""Fixed-wing scenarios of the comparison: the UAV guidance laws flying a JSBSim aircraft.

Scenario kind ``"fixedwing"`` (built-ins ``fixedwing-case1``, constant-velocity target, and
``fixedwing-case2``, weaving target, in ``edsm_qp/scenarios/fixedwing/*.toml``).  Each UAV
guidance law of the registry (``pn``, ``pn+edsm``, ``pn+edsm+qp``, ``pn+cbf-qp``) is built by
its public name with :func:`~edsm_qp.guidance.make_law` and flown at 100 Hz by
:func:`edsm_qp.sim.fly_fixedwing` on the measured state of a trimmed JSBSim ``c172x`` through
our autopilot (:mod:`edsm_qp.sim.autopilot`).  Collisions are judged on the true geometry
(the aircraft's position against each moving safety sphere, at every JSBSim step).

**Safety margin for the autopilot's lag.**  The laws keep
``Γ_i = k (d_i - R_i - α) + ḋ_i >= 0`` for the point-mass model ``v̇ = a`` (the normal
acceleration applied at once).  The aircraft flies ``v̇ = a + e`` instead, ``e`` the
acceleration-tracking error of the autopilot (roll and pitch lag, gusts), so ``Γ̇_i`` picks up
``u_i^T e`` (``u_i`` the unit vector from the obstacle).  Along a boundary episode ``Γ_i`` can
fall to ``-δv``, ``δv = |∫ u_i^T e dt|`` the velocity deficit of the achieved acceleration, and
then ``ḋ >= -k (d - R - α) - δv`` gives

.. math::  d \;\ge\; R + \alpha - \delta v / k .

The margin that keeps the true ``d >= R`` is ``α = δv / k``.  The deficit is measured:
:func:`edsm_qp.sim.fixedwing_lag` returns ``τ`` with ``δv ≈ τ Δa`` for a step ``Δa`` of the
command: 0.78 s for a lateral step (bank), 0.35 s for a vertical one (load factor) on the
``c172x`` at 45 m/s, both under :data:`~edsm_qp.sim.autopilot.STATED_LAG` = 0.9 s.
``margin = "auto"`` in ``[barrier]`` sets ``α = τ · a_brake / k`` with ``τ = lag`` (default
:data:`~edsm_qp.sim.autopilot.STATED_LAG`) and ``a_brake`` (default the law's cap ``n_max g``)
the acceleration change of an avoidance manoeuvre; a number sets ``α`` [m].  The built-ins:
``k = 1`` 1/s, ``τ = 0.8`` s, ``a_brake = 1 g``: ``α = 7.85`` m.  ``a_brake`` is an
assumption, checked by the seeded study, not a bound (a command that flips sign asks for
``2 n_max g``), so this is a margin, not a guarantee: the invariance argument of the laws holds
for the point-mass model only.

Schema (lengths in m, times in s, angles in degrees)::

    name = "fixedwing-case1"
    kind = "fixedwing"
    description = "..."
    aircraft = "c172x"             # edsm_qp.sim.AIRCRAFT
    speed = 45.0                   # trim and commanded airspeed [m/s]
    altitude = 1000.0              # start altitude above sea level [m] (local up = 0 there)
    heading_deg = 0.0              # start track from east, counter-clockwise [deg]
    n_cap = 2.5                    # autopilot load-factor cap [g] (<= the airframe's limit)
    turbulence = 3                 # MIL-F-8785C severity (0 off), every seed (with [random])
    t_final = 60.0
    dt = 0.01                      # guidance period [s] (100 Hz)
    substeps = 1                   # JSBSim steps per period
    hit_radius = 2.0               # interception radius [m]

    [target]                       # kinematic target
    position = [1100.0, 300.0, 30.0]
    speed = 10.0
    heading_deg = 150.0
    climb_deg = 0.0
    weave_amplitude_deg = 0.0      # heading weave (0: constant velocity)
    weave_period = 8.0

    [[obstacles]]                  # moving safety spheres
    position = [300.0, 60.0, 6.0]  # centre at t = 0 [m]
    radius = 20.0
    velocity = [0.0, -5.0, 0.0]    # [m/s]

    [guidance]                     # the laws' parameters (edsm_qp.guidance.make_law)
    N = 4.0
    k = 1.0
    tau = 1.0
    n_max = 1.0                    # the laws' cap on |a| [g]
    gamma = 1.0

    [barrier]
    margin = "auto"                # or a number >= 0 [m]: the laws' alpha
    lag = 0.8                      # tau [s] used by "auto" (default STATED_LAG = 0.9)
    brake = 9.81                   # a_brake [m/s^2] used by "auto" (default n_max g)

    [random]                       # seeded perturbations (seed 0: the nominal start)
    position = 10.0                # start offset across the track and in height, uniform +- [m]
    heading_deg = 2.0              # start track, uniform +- [deg]
    speed = 1.5                    # start / commanded airspeed, uniform +- [m/s]
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ScenarioError
from .metrics import timing_stats, trace_indices
from .scenarios import builtin_files, builtin_tomls, check_numbers, read_toml

__all__ = [
    "FixedWingScenario",
    "builtin_fixedwing_scenarios",
    "default_fixedwing_scenarios",
    "fixedwing_files",
    "fixedwing_listing",
    "fixedwing_scenario_from_dict",
    "load_fixedwing_scenario",
    "require_jsbsim",
    "run_fixedwing",
]

G0 = 9.80665


@dataclass(frozen=True)
class FixedWingScenario:
    """A fixed-wing scenario (plain data, picklable; the schema is in the module docstring)."""

    name: str
    description: str
    #: ``[target]``: position [m], speed [m/s], heading / climb / weave amplitude [deg], period [s]
    target: dict[str, Any] = field(hash=False)
    #: ``[[obstacles]]``: position [m], radius [m], velocity [m/s]
    obstacles: tuple[dict[str, Any], ...] = field(default=(), hash=False)
    #: a name of :data:`edsm_qp.sim.AIRCRAFT`
    aircraft: str = "c172x"
    #: trim and commanded airspeed [m/s]
    speed: float = 45.0
    #: start altitude above sea level [m]
    altitude: float = 1000.0
    #: start track from east [deg]
    heading_deg: float = 0.0
    #: autopilot load-factor cap [g]
    n_cap: float = 2.5
    #: turbulence severity (every seed of a scenario with [random]; 0 off) [-]
    turbulence: float = 0.0
    #: longest flight [s]
    t_final: float = 60.0
    #: guidance period [s]
    dt: float = 0.01
    #: JSBSim steps per guidance period
    substeps: int = 1
    #: interception radius [m]
    hit_radius: float = 2.0
    #: the laws' parameters (``[guidance]``)
    guidance: dict[str, Any] = field(default_factory=dict, hash=False)
    #: ``[barrier]``: margin, lag, brake
    barrier: dict[str, Any] = field(default_factory=dict, hash=False)
    #: ``[random]``: the seeded perturbations
    random: dict[str, Any] | None = field(default=None, hash=False)
    source: str = "built-in"
    kind: str = "fixedwing"

    @property
    def is_random(self) -> bool:
        """True when the seed changes the flight (a ``[random]`` table)."""
        return self.random is not None

    @property
    def k(self) -> float:
        """The laws' ``k`` [1/s]."""
        return float(self.guidance.get("k", 1.0))

    @property
    def margin(self) -> float:
        """The laws' ``α`` [m] (``"auto"``: lag × brake / k, see the module docstring)."""
        from ..sim.autopilot import STATED_LAG

        m = self.barrier.get("margin", "auto")
        if m == "auto":
            lag = float(self.barrier.get("lag", STATED_LAG))
            brake = float(self.barrier.get("brake", float(self.guidance.get("n_max", 2.5)) * G0))
            return lag * brake / self.k
        return float(m)

    def flight(self, seed: int = 0) -> dict[str, Any]:
        """Keyword arguments of :func:`edsm_qp.sim.fly_fixedwing` for ``seed`` (no law)."""
        from ..sim.fixedwing import KinematicTarget, MovingSphere

        hd = math.radians(self.heading_deg)
        start = np.zeros(3)
        V = self.speed
        turb = 0.0
        if self.random is not None and seed != 0:
            rng = np.random.default_rng(seed)
            r = self.random
            dp = float(r.get("position", 0.0))
            off = rng.uniform(-dp, dp, 2)
            start = np.array([-math.sin(hd) * off[0], math.cos(hd) * off[0], off[1]])
            hd += math.radians(float(rng.uniform(-1.0, 1.0)) * float(r.get("heading_deg", 0.0)))
            V += float(rng.uniform(-1.0, 1.0)) * float(r.get("speed", 0.0))
        if self.random is not None:
            turb = self.turbulence
        tg = self.target
        target = KinematicTarget(
            _xyz(tg["position"]),
            float(tg.get("speed", 10.0)), math.radians(float(tg.get("heading_deg", 0.0))),
            math.radians(float(tg.get("climb_deg", 0.0))),
            math.radians(float(tg.get("weave_amplitude_deg", 0.0))),
            float(tg.get("weave_period", 8.0)))
        obstacles = tuple(MovingSphere(_xyz(o["position"]), float(o["radius"]),
                                       _xyz(o.get("velocity", (0.0, 0.0, 0.0))))
                          for o in self.obstacles)
        return dict(target=target, obstacles=obstacles, t_final=self.t_final,
                    aircraft=self.aircraft, speed=V, altitude=self.altitude, heading=hd,
                    start=start, dt=self.dt, substeps=self.substeps, n_cap=self.n_cap,
                    hit_radius=self.hit_radius, turbulence=turb, seed=int(seed))

    def law_params(self, method: str, overrides: Mapping[str, Any] | None = None
                   ) -> dict[str, Any]:
        """Parameters of law ``method``: the ``[guidance]`` table, ``alpha`` = :attr:`margin`,
        the ``overrides`` (a sweep's), restricted to what the law accepts."""
        from ..guidance import law_parameters

        accepted = law_parameters(method)
        p = {**self.guidance, "alpha": self.margin, **dict(overrides or {})}
        return {k: v for k, v in p.items() if k in accepted}

    def check_law(self, method: str, overrides: Mapping[str, Any] | None = None) -> None:
        """Build law ``method`` with ``overrides`` once (a sweep's values checked before
        anything flies).

        Raises
        ------
        InputError
            For a parameter the law rejects.
        """
        from ..guidance import make_law

        make_law(method, radii=[float(o["radius"]) for o in self.obstacles],
                 **self.law_params(method, overrides))


def _xyz(v: Any) -> tuple[float, float, float]:
    return float(v[0]), float(v[1]), float(v[2])


# -- loading ---------------------------------------------------------------------------------
def _vec3(v: Any, what: str, where: str) -> list[float]:
    try:
        arr = np.asarray(v, dtype=float)
    except (TypeError, ValueError):
        arr = np.zeros(0)
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise ScenarioError(f"{where}: {what} must be a list of 3 finite numbers, got {v!r}")
    return [float(a) for a in arr]


def fixedwing_scenario_from_dict(data: Mapping[str, Any],
                                 source: str = "dict") -> FixedWingScenario:
    """Validate a fixed-wing scenario dictionary (schema in the module docstring).

    Raises
    ------
    ScenarioError
        Naming the bad key or value and what was expected (an unknown aircraft, a load-factor
        cap above the airframe's limit included).
    """
    from ..sim.fixedwing import AIRCRAFT

    name = str(data.get("name", "")).strip()
    where = f"scenario {name or '?'} ({source})"
    if not name:
        raise ScenarioError(f"{where}: missing 'name'")
    if data.get("kind") != "fixedwing":
        raise ScenarioError(f"{where}: kind must be 'fixedwing', got {data.get('kind')!r}")
    aircraft = data.get("aircraft", "c172x")
    if aircraft not in AIRCRAFT:
        raise ScenarioError(f"{where}: unknown aircraft {aircraft!r}; expected one of "
                            f"{', '.join(AIRCRAFT)}")
    frame = AIRCRAFT[aircraft]
    check_numbers(data, "scenario", where,
                  positive=("speed", "altitude", "n_cap", "t_final", "dt", "hit_radius"),
                  real=("heading_deg", "turbulence"))
    n_cap = float(data.get("n_cap", 2.5))
    if n_cap > frame.n_limit:
        raise ScenarioError(f"{where}: n_cap = {n_cap} g is above the limit load factor of "
                            f"{aircraft!r}, {frame.n_limit} g")
    turb = float(data.get("turbulence", 0.0))
    if not 0 <= turb <= 7:
        raise ScenarioError(f"{where}: turbulence must be a severity in [0, 7], got {turb!r}")
    t_final = float(data.get("t_final", 60.0))
    dt = float(data.get("dt", 0.01))
    if dt > t_final:
        raise ScenarioError(f"{where}: need dt <= t_final [s], got dt={dt}, t_final={t_final}")
    substeps = data.get("substeps", 1)
    if isinstance(substeps, bool) or not isinstance(substeps, int) or substeps < 1:
        raise ScenarioError(f"{where}: substeps must be an integer >= 1, got {substeps!r}")
    target = dict(data.get("target") or {})
    if "position" not in target:
        raise ScenarioError(f"{where}: missing [target] table with a position")
    target["position"] = _vec3(target["position"], "target.position", where)
    check_numbers(target, "target", where, positive=("speed", "weave_period"),
                  real=("heading_deg", "climb_deg", "weave_amplitude_deg"))
    obstacles = []
    for i, o in enumerate(data.get("obstacles", [])):
        o = dict(o)
        w = f"{where}: obstacles[{i}]"
        o["position"] = _vec3(o.get("position"), "position", w)
        o["velocity"] = _vec3(o.get("velocity", [0.0, 0.0, 0.0]), "velocity", w)
        r = o.get("radius")
        if isinstance(r, bool) or not isinstance(r, (int, float)) or not math.isfinite(r) \
                or r <= 0:
            raise ScenarioError(f"{w}: radius must be a finite number > 0 [m], got {r!r}")
        obstacles.append(o)
    guidance = dict(data.get("guidance", {}))
    check_numbers(guidance, "guidance", where, positive=("N", "k", "tau", "n_max", "gamma"),
                  real=("g_min",))
    barrier = dict(data.get("barrier", {}))
    check_numbers(barrier, "barrier", where, positive=("lag", "brake"), real=())
    margin = barrier.get("margin", "auto")
    if margin != "auto" and (isinstance(margin, bool) or not isinstance(margin, (int, float))
                             or not math.isfinite(margin) or margin < 0):
        raise ScenarioError(f"{where}: barrier.margin must be 'auto' or a number >= 0 [m], "
                            f"got {margin!r}")
    random = data.get("random")
    if random is not None:
        random = dict(random)
        check_numbers(random, "random", where, positive=(),
                      real=("position", "heading_deg", "speed"))
        for key in ("position", "heading_deg", "speed"):
            if float(random.get(key, 0.0)) < 0:
                raise ScenarioError(f"{where}: random.{key} must be >= 0")
        if float(random.get("speed", 0.0)) >= 0.5 * float(data.get("speed", frame.speed)):
            raise ScenarioError(f"{where}: random.speed must be below half the speed")
    return FixedWingScenario(
        name=name, description=str(data.get("description", "")), target=target,
        obstacles=tuple(obstacles), aircraft=str(aircraft),
        speed=float(data.get("speed", frame.speed)), altitude=float(data.get("altitude", 1000.0)),
        heading_deg=float(data.get("heading_deg", 0.0)), n_cap=n_cap, turbulence=turb,
        t_final=t_final, dt=dt, substeps=int(substeps),
        hit_radius=float(data.get("hit_radius", 2.0)), guidance=guidance, barrier=barrier,
        random=random, source=source,
    )


def load_fixedwing_scenario(path: str | Path) -> FixedWingScenario:
    """Load a fixed-wing scenario from a TOML file.

    Raises
    ------
    ScenarioError
        Missing file, invalid TOML or schema.
    """
    return fixedwing_scenario_from_dict(read_toml(path), source=str(path))


@cache
def builtin_fixedwing_scenarios() -> dict[str, FixedWingScenario]:
    """The built-in fixed-wing scenarios by name (``edsm_qp/scenarios/fixedwing``)."""
    scens = [fixedwing_scenario_from_dict(d, source=f"built-in:{f}")
             for f, d in builtin_tomls("fixedwing")]
    return {s.name: s for s in scens}


def default_fixedwing_scenarios() -> list[FixedWingScenario]:
    """The built-in fixed-wing scenarios when jsbsim is installed (else none)."""
    from ..sim import jsbsim_available

    return list(builtin_fixedwing_scenarios().values()) if jsbsim_available() else []


def require_jsbsim(scen: FixedWingScenario) -> FixedWingScenario:
    """``scen`` when jsbsim is installed and trims the scenario's aircraft at its speed and
    altitude (checked once per combination, before anything runs).

    Raises
    ------
    ScenarioError
        With the install hint when jsbsim is missing; with JSBSim's answer when the trim
        fails.
    """
    from ..sim import jsbsim_available

    if not jsbsim_available():
        raise ScenarioError(f"scenario {scen.name!r} flies a JSBSim aircraft: "
                            'pip install "edsm_qp[sim]"')
    _check_trim(scen.name, scen.aircraft, scen.speed, scen.altitude)
    return scen


@cache
def _check_trim(name: str, aircraft: str, speed: float, altitude: float) -> None:
    from ..sim import TrimError, trim

    try:
        trim(aircraft, speed, altitude)
    except TrimError as exc:
        raise ScenarioError(f"scenario {name!r}: {exc}") from None


def fixedwing_listing() -> list[tuple[str, str]]:
    """``(name, description)`` of each built-in fixed-wing scenario."""
    return [(s.name, f"{s.description} (needs the sim extra: jsbsim)")
            for s in builtin_fixedwing_scenarios().values()]


def fixedwing_files() -> dict[str, Path]:
    """Built-in fixed-wing scenario name -> its TOML file."""
    return builtin_files(builtin_fixedwing_scenarios().values(), "fixedwing")


# -- running one task -------------------------------------------------------------------------
def run_fixedwing(task: Any, row: dict[str, Any]) -> dict[str, Any] | None:
    """Fly ``task.method`` on ``task.scenario`` (seed ``task.seed``); fill ``row``; return the
    trace (or ``None``).  A departure from controlled flight is the row's ``status``."""
    from ..guidance import make_law
    from ..sim import fly_fixedwing

    scen: FixedWingScenario = task.scenario
    kw = scen.flight(task.seed)
    radii = [o.radius for o in kw["obstacles"]]
    law = make_law(task.method, radii=radii, **scen.law_params(task.method, dict(task.params)))
    fl = fly_fixedwing(law, **kw)
    clear = fl.min_clearance
    collided = bool(clear.size and float(clear.min()) < 0.0)
    row["n_traj"] = 1
    row["collisions"] = int(collided)
    row["collision_free"] = 0.0 if collided else 1.0
    row["min_clearance"] = float(clear.min()) if clear.size else None
    row["clearance_measure"] = "distance" if clear.size else None
    row["intercepted"] = fl.intercept_time is not None
    row["intercept_time"] = fl.intercept_time
    row["miss_distance"] = float(fl.miss_distance)
    row["peak_load_factor"] = float(fl.peak_load_factor)
    row["peak_bank"] = float(np.degrees(fl.peak_bank))
    ae = fl.accel_error
    row["accel_error"] = float(np.sqrt(np.mean(ae * ae))) if ae.size else 0.0
    a2 = np.sum(fl.a_cmd * fl.a_cmd, axis=1)
    row["effort"] = float(np.sum(a2) * scen.dt)
    row["path_length"] = float(np.sum(np.linalg.norm(np.diff(fl.p, axis=0), axis=1)))
    row["peak_overload_g"] = float(np.sqrt(a2.max()) / G0) if a2.size else 0.0
    row["limit_violation"] = float(fl.peak_load_factor / _n_limit(scen.aircraft))
    row["calls"] = int(fl.compute_s.size)
    row.update(timing_stats(fl.compute_s))
    if "qp" in task.method:
        row["solver_failures"] = fl.solver_failures
        row["max_slack"] = fl.max_slack
    if fl.status.startswith("departed"):
        row["status"] = f"stopped: {fl.status}"
    if not task.trace:
        return None
    idx = trace_indices(len(fl.t))
    n_a = len(fl.a_cmd)
    ia = idx[idx < n_a]
    return {
        "kind": "fixedwing",
        "scenario": scen.name,
        "method": task.method,
        "status": fl.status,
        "obstacles": [{"position": list(o.center), "radius": o.radius,
                       "velocity": list(o.velocity)} for o in kw["obstacles"]],
        "t": fl.t[idx],
        "p": fl.p[idx],
        "target": fl.target[idx],
        "clearance": fl.clearance[idx],
        "load_factor": fl.load_factor[idx],
        "bank_deg": np.degrees(fl.bank[idx]),
        "t_a": fl.t[ia],
        "a_cmd": fl.a_cmd[ia],
        "a_flown": fl.a_flown[ia],
        "n_limit": _n_limit(scen.aircraft),
    }


def _n_limit(name: str) -> float:
    """The limit load factor [g] of aircraft ``name``."""
    from ..sim.fixedwing import airframe

    return airframe(name).n_limit
