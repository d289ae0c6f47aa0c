r"""Multirotor scenarios of the comparison: the DS methods flying a rotorpy vehicle.

Scenario kind ``"multirotor"`` (built-ins ``quadrotor-forest`` and ``quadrotor-moving`` in
``edsm_qp/scenarios/multirotor/*.toml``).  Each DS method of the registry (``nominal``, ``dsm``,
``edsm``, ``dsm+qp``, ``edsm+qp``, ``cbf-qp``) is built exactly as for a second-order DS scenario
(:func:`~edsm_qp.compare.methods.build_ds_step`: state ``[p; v]``, ``upper`` = position, a PD
attractor to the goal as nominal system, one :class:`~edsm_qp.ExpandedObstacle` per obstacle)
and flown by :func:`edsm_qp.sim.fly` at 100 Hz on a rotorpy multirotor tracked by rotorpy's
``SE3Control``.  Collisions are judged on the true geometry (sphere / finite vertical column)
against the true vehicle position and its radius, never on the model's barriers.

**Obstacle model and safety margin.**  A true obstacle of radius ``R`` is seen by the methods
as an expanded ball (a sphere) or an expanded vertical cylinder (a column: the same barrier on
the horizontal position only) of radius ``R + r`` (``r`` the vehicle's radius) and margin ``α``:

.. math::  h = k\,(d - R - r - \alpha) + \dot d .

EDSM (and the QP filter with EDSM rows) keep ``h >= 0`` for the *ideal* model
``ṗ = v, v̇ = a``.  The vehicle flies ``v̇ = a + e`` instead, ``e`` the acceleration tracking
error (lag of attitude loop and motors, rotor drag), so :math:`\dot h` picks up
:math:`u^\top e` (``u`` the unit vector from the obstacle).  Along a boundary episode ``h`` can
therefore fall to :math:`-\delta v`, with :math:`\delta v = |\int u^\top e\,dt|` the velocity
deficit, and then :math:`\dot d \ge -k (d - R - r - \alpha) - \delta v` gives

.. math::  d \;\ge\; R + r + \alpha - \delta v / k .

The margin that keeps the *true* distance ``d >= R + r`` is ``α = δv / k``.
``margin = "auto"`` in a scenario's ``[barrier]`` table takes ``α`` from
:func:`edsm_qp.sim.margin` (MATH §4.1): the identified lag ``τ`` of the vehicle
(``barrier.lag``, default :data:`edsm_qp.sim.VEHICLE_LAG`), the control period, the latency, a
bound ``V`` on the approach speed (``barrier.speed``, default: the nominal PD flight's peak
speed over the start–goal distance plus the fastest obstacle), the sensor noise, the vehicle's
drag rate and the wind bound (:func:`~edsm_qp.sim.disturbances.wind_speed_bound`) and the
command's rate limit.  A number sets ``α`` directly [m]; ``margin = 0`` is the ideal-model
inflation (the vehicle's radius only): with it EDSM entered an obstacle in 7 of 40 seeded
flights (README).

**Disturbances** (optional tables): ``[wind]`` — rotorpy's own models (``model = "constant"``,
``"sinusoid"``, ``"dryden"``; :mod:`edsm_qp.sim.disturbances`), the gusts seeded by the task's
seed; ``[sensor]`` — Gaussian noise on the measured ``[p; v]`` (``sigma_p`` [m], ``sigma_v``
[m/s], a number or 3 per axis) and ``latency`` [control periods]; ``rate_limit`` [m/s³] bounds
how fast every method's command may change.

Schema (lengths in m, times in s)::

    name = "quadrotor-forest"
    kind = "multirotor"
    description = "..."
    vehicle = "crazyflie"          # rotorpy parameter set ("crazyflie", "hummingbird")
    radius = 0.1                   # vehicle radius r [m] (Crazyflie rotor tips: 0.066 m)
    t_final = 12.0                 # longest flight [s]
    dt = 0.01                      # control period [s] (100 Hz)
    substeps = 1                   # rotorpy integration steps per period
    goal_tol = 0.15                # "reached" radius [m]
    start = [-2.5, 0.0, 1.0]
    goal = [2.5, 0.0, 1.0]

    [system]                       # nominal PD attractor a = -kp (p - goal) - kd v
    kp = 1.0                       # [1/s^2]
    kd = 2.0                       # [1/s]
    ki = 0.0                       # optional integral gain [1/s^3] (0: none; edsm_qp.sim.nominal)
    integral_limit = 1.0           # anti-windup clamp |ki I| <= this [m/s^2]
    integral_radius = 0.5          # integrate only within this distance of the goal [m]

    rate_limit = 200.0             # optional bound on the command's rate [m/s^3]

    [barrier]                      # the expanded obstacles' k [1/s] and margin alpha [m]
    k = 1.0
    margin = "auto"                # derived (edsm_qp.sim.margin), or a number >= 0 [m]
    lag = 0.15                     # tau [s] used by "auto" (default: VEHICLE_LAG[vehicle])
    speed = 3.0                    # approach-speed bound V [m/s] (default: see above)
    z = 3.0                        # noise standard deviations covered (default 3)

    [wind]                         # optional: rotorpy's wind (edsm_qp.sim.disturbances)
    model = "dryden"               # "none", "constant", "sinusoid", "dryden"
    mean = [0.0, 0.0, 0.0]         # [m/s]
    sigma = [1.0, 1.0, 0.3]        # dryden: turbulence intensity [m/s]
    altitude = 2.0                 # dryden: sets the length scales [m]
    # sinusoid: amplitude (3) [m/s], frequency (3) [Hz], phase (3) [s]

    [sensor]                       # optional: what the methods measure
    sigma_p = 0.02                 # position noise, per axis [m] (a number or 3)
    sigma_v = 0.05                 # velocity noise, per axis [m/s]
    latency = 1                    # control periods between measurement and command

    [[obstacles]]                  # fixed obstacles (any number)
    type = "sphere"                # center (3), radius, optional velocity (3) [m/s]
    # type = "column": center = [x, y], radius, height (from z = 0) [m]

    [random]                       # seeded variations (the seed changes the scene)
    jitter = 0.3                   # start / goal offsets in y and z [m] (uniform +-)
    n_spheres = 6                  # static spheres, radius in sphere_radius
    n_columns = 4                  # vertical columns, radius in column_radius
    n_crossing = 0                 # spheres crossing the path, speed in speed [m/s]
    on_path = 2                    # of the spheres, how many sit on the straight path
    box = [[-1.5, 1.5], [-1.0, 1.0], [0.5, 1.5]]
    gap = 0.4                      # least free gap between obstacle surfaces [m]

    [modulation]   # as for DS scenarios
    [filter]       # as for DS scenarios (input_limits on the acceleration [m/s^2])
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np

from .._validate import step_count
from ..errors import InputError, ScenarioError
from ..obstacles import ExpandedObstacle
from ..systems import SecondOrderSystem
from .kinds import KINDS
from .methods import build_ds_step
from .metrics import timing_stats, trace_indices
from .scenarios import ALLOWED_KEYS as DS_KEYS
from .scenarios import (
    MAX_RANDOM_OBSTACLES,
    DSScenario,
    Realization,
    builtin_files,
    builtin_tomls,
    check_filter,
    check_keys,
    check_modulation,
    check_numbers,
    read_toml,
)

__all__ = [
    "MULTIROTOR_METHODS",
    "MULTIROTOR_SUMMARY",
    "MultirotorScenario",
    "builtin_multirotor_scenarios",
    "default_multirotor_scenarios",
    "load_multirotor_scenario",
    "multirotor_files",
    "multirotor_listing",
    "multirotor_scenario_from_dict",
    "require_rotorpy",
    "run_multirotor",
    "true_clearance",
]


#: The DS methods flown on multirotor scenarios (the ``"multirotor"`` kind's record).
MULTIROTOR_METHODS: tuple[str, ...] = KINDS["multirotor"].only or ()
#: Summary columns of multirotor scenarios in the report: (row key, header, aggregation),
#: from the kind's record and the metric table.
MULTIROTOR_SUMMARY: tuple[tuple[str, str, str], ...] = KINDS["multirotor"].summary_columns

_OBSTACLE_TYPES = ("sphere", "column")
#: The largest |coordinate| a scenario's box may hold [m] (a finite float, with room for the
#: placement's arithmetic).
_MAX_COORD = 1e150

#: Every key a multirotor scenario file may hold, per table (anything else is a ScenarioError).
ALLOWED_KEYS: dict[str, tuple[str, ...]] = {
    "": ("name", "description", "kind", "vehicle", "radius", "t_final", "dt", "substeps",
         "goal_tol", "start", "goal", "rate_limit", "system", "barrier", "obstacles", "random",
         "modulation", "filter", "wind", "sensor"),
    "system": ("kp", "kd", "ki", "integral_limit", "integral_radius"),
    "barrier": ("k", "margin", "lag", "speed", "z"),
    "obstacles.sphere": ("type", "center", "radius", "velocity"),
    "obstacles.column": ("type", "center", "radius", "height"),
    "random": ("jitter", "n_spheres", "n_columns", "n_crossing", "on_path", "sphere_radius",
               "column_radius", "speed", "height", "box", "gap", "keep_out"),
    "sensor": ("sigma_p", "sigma_v", "latency"),
}


@dataclass(frozen=True)
class MultirotorScenario:
    """A multirotor scenario (plain data: picklable; see the module docstring for the schema).

    :meth:`realize` builds the DS view of one seed (what the methods see);
    :attr:`obstacle_specs` of the realisation hold the true geometry.
    """

    name: str
    description: str
    start: tuple[float, ...]
    goal: tuple[float, ...]
    t_final: float
    dt: float = 0.01
    substeps: int = 1
    vehicle: str = "crazyflie"
    radius: float = 0.1
    goal_tol: float = 0.15
    system: dict[str, Any] = field(default_factory=dict, hash=False)
    barrier: dict[str, Any] = field(default_factory=dict, hash=False)
    obstacles: tuple[dict[str, Any], ...] = field(default=(), hash=False)
    random: dict[str, Any] | None = field(default=None, hash=False)
    modulation: dict[str, Any] = field(default_factory=dict, hash=False)
    filter: dict[str, Any] = field(default_factory=dict, hash=False)
    wind: dict[str, Any] | None = field(default=None, hash=False)
    sensor: dict[str, Any] = field(default_factory=dict, hash=False)
    rate_limit: float | None = None
    source: str = "built-in"
    kind: str = "multirotor"

    @property
    def is_random(self) -> bool:
        """True when the seed changes the scene (a ``[random]`` table)."""
        return self.random is not None

    @property
    def dim(self) -> int:
        """State dimension of the DS view (``[p; v]``)."""
        return 6

    @property
    def k(self) -> float:
        """Rate ``k`` of the expanded obstacles [1/s]."""
        return float(self.barrier.get("k", 1.0))

    @property
    def noise(self) -> tuple[float, float]:
        """Largest per-axis noise ``(σ_p [m], σ_v [m/s])`` on the measured ``[p; v]``."""
        return (float(np.max(self.sensor.get("sigma_p", 0.0))),
                float(np.max(self.sensor.get("sigma_v", 0.0))))

    @property
    def latency(self) -> int:
        """Control periods between measurement and command."""
        return int(self.sensor.get("latency", 0))

    @property
    def approach_speed(self) -> float:
        """Bound ``V`` on the approach speed [m/s] used by the derived margin (module docstring)."""
        if "speed" in self.barrier:
            return float(self.barrier["speed"])
        kp = float(self.system.get("kp", 1.0))
        kd = float(self.system.get("kd", 2.0))
        dist = float(np.linalg.norm(np.subtract(self.goal, self.start)))
        fastest = 0.0
        if self.random is not None:
            dist += 2.0 * math.sqrt(2.0) * float(self.random.get("jitter", 0.0))
            if int(self.random.get("n_crossing", 0)):
                fastest = float(self.random.get("speed", [0.3, 1.0])[1])
        for o in self.obstacles:
            fastest = max(fastest, float(np.linalg.norm(o.get("velocity", [0.0, 0.0, 0.0]))))
        return dist * _pd_peak_speed(kp, kd) + fastest

    @property
    def margin_parts(self) -> Any:
        """The derived :class:`~edsm_qp.sim.margin.Margin` (``margin = "auto"``)."""
        from ..sim.disturbances import wind_speed_bound
        from ..sim.margin import margin
        from ..sim.rotorpy_loop import VEHICLE_DRAG, VEHICLE_LAG

        sp, sv = self.noise
        return margin(
            self.k, self.approach_speed,
            float(self.barrier.get("lag", VEHICLE_LAG[self.vehicle])), self.dt,
            latency=self.latency, sigma_p=sp, sigma_v=sv, z=float(self.barrier.get("z", 3.0)),
            drag=VEHICLE_DRAG[self.vehicle],
            wind=wind_speed_bound(self.wind, dt=self.dt / self.substeps,
                                  duration=self.t_final) if self.wind else 0.0,
            rate_limit=self.rate_limit)

    @property
    def margin(self) -> float:
        """Tracking margin ``α`` [m] (``"auto"``: :func:`edsm_qp.sim.margin`, MATH §4.1)."""
        m = self.barrier.get("margin", "auto")
        if m == "auto":
            return float(self.margin_parts.total)
        return float(m)

    def scene(self, seed: int = 0) -> tuple[np.ndarray, np.ndarray, list[dict[str, Any]]]:
        """Start [m], goal [m] and the true obstacle specs of ``seed``."""
        start = np.array(self.start, dtype=float)
        goal = np.array(self.goal, dtype=float)
        specs = [dict(o) for o in self.obstacles]
        if self.random is not None:
            rng = np.random.default_rng(seed)
            jit = float(self.random.get("jitter", 0.0))
            start = start + np.array([0.0, *rng.uniform(-jit, jit, 2)])
            goal = goal + np.array([0.0, *rng.uniform(-jit, jit, 2)])
            specs += _random_obstacles(self, start, goal, rng)
        return start, goal, specs

    def realize(self, seed: int = 0) -> Realization:
        """The DS view of ``seed``: PD system, inflated expanded obstacles, start state."""
        start, goal, specs = self.scene(seed)
        grow = self.radius
        k, alpha = self.k, self.margin
        obs: list[Any] = []
        for s in specs:
            vel = s.get("velocity")
            if s["type"] == "sphere":
                obs.append(ExpandedObstacle(s["center"], float(s["radius"]) + grow, k=k,
                                            alpha=alpha, velocity=vel, dim=6))
            else:
                obs.append(ExpandedObstacle(s["center"], float(s["radius"]) + grow, k=k,
                                            alpha=alpha, position=(0, 1), speed=(3, 4), dim=6))
        system: Any = SecondOrderSystem(3, kp=float(self.system.get("kp", 1.0)),
                                        kd=float(self.system.get("kd", 2.0)), goal=goal)
        if float(self.system.get("ki", 0.0)) > 0.0:  # integral action (one per flight)
            from ..sim.nominal import IntegralPD

            system = IntegralPD(3, system.kp, system.kd, float(self.system["ki"]), goal,
                                limit=float(self.system.get("integral_limit", 1.0)),
                                radius=float(self.system.get("integral_radius", 0.5)))
        x0 = np.concatenate([start, np.zeros(3)])[None, :]
        return Realization(system, tuple(obs), tuple(specs), x0,
                           np.concatenate([goal, np.zeros(3)]), (0, 1, 2))


# -- true geometry -------------------------------------------------------------------------
def true_clearance(specs: Sequence[Mapping[str, Any]], p: np.ndarray, t: float,
                   radius: float) -> np.ndarray:
    """Distance from a vehicle ball (centre ``p`` [m], ``radius`` [m]) to each true obstacle.

    Spheres at their position at time ``t`` [s]; columns as finite vertical cylinders from
    ``z = 0`` to ``height``.  Negative = overlap (a collision).  Returns ``(N,)`` [m].
    """
    out = np.empty(len(specs))
    for j, s in enumerate(specs):
        c = np.asarray(s["center"], dtype=float)
        R = float(s["radius"])
        if s["type"] == "sphere":
            vel = np.asarray(s.get("velocity", np.zeros(3)), dtype=float)
            out[j] = float(np.linalg.norm(p - (c + vel * t))) - R - radius
        else:
            H = float(s.get("height", 3.0))
            rho = float(np.linalg.norm(p[:2] - c))
            z = float(p[2])
            if rho <= R and 0.0 <= z <= H:
                out[j] = -min(R - rho, z, H - z) - radius
            else:
                dr = max(rho - R, 0.0)
                dz = max(z - H, -z, 0.0)
                out[j] = math.hypot(dr, dz) - radius
    return out


@cache
def _pd_peak_speed(kp: float, kd: float) -> float:
    """Peak speed per metre of the PD attractor ``s'' = -kp (s - 1) - kd s'`` from rest [1/s]."""
    s, v, peak, dt = 0.0, 0.0, 0.0, 1e-3
    for _ in range(int(60.0 / dt)):
        v += (-kp * (s - 1.0) - kd * v) * dt
        s += v * dt
        peak = max(peak, abs(v))
    return peak if math.isfinite(s) else math.inf  # gains the 1 ms Euler steps cannot resolve


# -- random scenes -------------------------------------------------------------------------
def _nominal_arrival(scen: MultirotorScenario, start: np.ndarray, goal: np.ndarray,
                     station: float) -> float:
    """Time [s] the ideal PD attractor reaches ``station`` (fraction of the way to the goal)."""
    kp = float(scen.system.get("kp", 1.0))
    kd = float(scen.system.get("kd", 2.0))
    s, v, dt = 0.0, 0.0, 0.01
    for k in range(int(scen.t_final / dt)):
        if s >= station:
            return k * dt
        a = -kp * (s - 1.0) - kd * v
        v += a * dt
        s += v * dt
    return scen.t_final


def _random_obstacles(scen: MultirotorScenario, start: np.ndarray, goal: np.ndarray,
                      rng: np.random.Generator) -> list[dict[str, Any]]:
    r = dict(scen.random or {})
    box = np.asarray(r.get("box", [[-1.5, 1.5], [-1.0, 1.0], [0.5, 1.5]]), dtype=float)
    gap = float(r.get("gap", 0.4))
    keep = float(r.get("keep_out", 0.5))
    s_lo, s_hi = (float(a) for a in r.get("sphere_radius", [0.15, 0.3]))
    c_lo, c_hi = (float(a) for a in r.get("column_radius", [0.08, 0.15]))
    v_lo, v_hi = (float(a) for a in r.get("speed", [0.3, 1.0]))
    height = float(r.get("height", 2.5))
    placed: list[dict[str, Any]] = []

    def free(c: np.ndarray, R: float, column: bool) -> bool:
        for q in (start, goal):
            d = float(np.linalg.norm((q - c)[:2]) if column else np.linalg.norm(q - c))
            if d < R + keep:
                return False
        for o in placed:
            if o.get("velocity") is not None:
                continue  # crossing spheres are timed, not separated
            oc = np.asarray(o["center"], dtype=float)
            if column or o["type"] == "column":
                d = float(np.linalg.norm(c[:2] - oc[:2]))
            else:
                d = float(np.linalg.norm(c - oc))
            if d < R + float(o["radius"]) + gap:
                return False
        return True

    # spheres on the straight path (the nominal flight hits them), then anywhere in the box
    n_on = int(r.get("on_path", 0))
    stations = np.linspace(0.3, 0.7, max(n_on, 1)) if n_on > 1 else np.array([0.5])
    for i in range(n_on):
        for _ in range(200):
            R = float(rng.uniform(s_lo, s_hi))
            frac = float(stations[i] + rng.uniform(-0.05, 0.05))
            c = start + frac * (goal - start) + rng.uniform(-0.3, 0.3, 3) * R
            if free(c, R, False):
                placed.append({"type": "sphere", "center": c.tolist(), "radius": R})
                break
    for kind, n in (("sphere", int(r.get("n_spheres", 0)) - n_on),
                    ("column", int(r.get("n_columns", 0)))):
        count = 0
        for _ in range(400 * max(n, 1)):
            if count >= n:
                break
            c = rng.uniform(box[:, 0], box[:, 1])
            if kind == "sphere":
                R = float(rng.uniform(s_lo, s_hi))
                if free(c, R, False):
                    placed.append({"type": "sphere", "center": c.tolist(), "radius": R})
                    count += 1
            else:
                R = float(rng.uniform(c_lo, c_hi))
                if free(c, R, True):
                    placed.append({"type": "column", "center": c[:2].tolist(), "radius": R,
                                   "height": height})
                    count += 1
    n_cross = int(r.get("n_crossing", 0))
    if n_cross:
        stations = np.linspace(0.3, 0.7, n_cross) if n_cross > 1 else np.array([0.5])
        for i in range(n_cross):
            R = float(rng.uniform(s_lo, s_hi))
            frac = float(stations[i])
            meet = start + frac * (goal - start)
            t_meet = _nominal_arrival(scen, start, goal, frac) + float(rng.uniform(-0.3, 0.3))
            speed = float(rng.uniform(v_lo, v_hi))
            side = 1.0 if rng.uniform() < 0.5 else -1.0
            direction = np.array([0.0, side, float(rng.uniform(-0.2, 0.2))])
            direction /= np.linalg.norm(direction)
            vel = speed * direction
            c0 = meet - vel * t_meet
            placed.append({"type": "sphere", "center": c0.tolist(), "radius": R,
                           "velocity": vel.tolist()})
    return placed


# -- loading ---------------------------------------------------------------------------------
def _num(d: Mapping[str, Any], key: str, default: float | None, where: str, *,
         positive: bool = True) -> float:
    if key not in d:
        if default is None:
            raise ScenarioError(f"{where}: missing required key {key!r}")
        return default
    v = d[key]
    ok = isinstance(v, (int, float)) and not isinstance(v, bool) and abs(v) < math.inf
    if not ok or (positive and v <= 0) or (not positive and v < 0):
        want = "> 0" if positive else ">= 0"
        raise ScenarioError(f"{where}: {key} must be a finite number {want}, got {v!r}")
    if v > _MAX_COORD:
        raise ScenarioError(f"{where}: {key} must be at most {_MAX_COORD:g}, got {v!r}")
    return float(v)


def _vec(d: Mapping[str, Any], key: str, n: int, where: str,
         limit: float = _MAX_COORD) -> tuple[float, ...]:
    v = d.get(key)
    try:
        arr = np.asarray(v, dtype=float)
    except (TypeError, ValueError, OverflowError):
        arr = np.zeros(0)
    if arr.shape != (n,) or not np.all(np.abs(arr) <= limit):
        raise ScenarioError(f"{where}: {key} must be a list of {n} finite numbers of magnitude "
                            f"<= {limit:g} [m], got {v!r}")
    return tuple(float(a) for a in arr)


def _range(d: Mapping[str, Any], key: str, where: str) -> None:
    if key not in d:
        return
    v = d[key]
    ok = (isinstance(v, list) and len(v) == 2
          and all(isinstance(a, (int, float)) and not isinstance(a, bool) for a in v)
          and 0 < v[0] <= v[1] <= _MAX_COORD)
    if not ok:
        raise ScenarioError(f"{where}: random.{key} must be [lo, hi] with 0 < lo <= hi <= "
                            f"{_MAX_COORD:g}, got {v!r}")


def _box(random: Mapping[str, Any], where: str) -> None:
    """``random.box``: three ``[lo, hi]`` pairs of finite numbers with ``lo <= hi`` [m]."""
    if "box" not in random:
        return
    v = random["box"]
    ok = (isinstance(v, list) and len(v) == 3
          and all(isinstance(r, list) and len(r) == 2 for r in v)
          and all(isinstance(a, (int, float)) and not isinstance(a, bool)
                  and abs(a) <= _MAX_COORD for r in v for a in r))
    if not ok:
        raise ScenarioError(f"{where}: random.box must be [[x_lo, x_hi], [y_lo, y_hi], "
                            f"[z_lo, z_hi]] of finite numbers [m], got {v!r}")
    for axis, (lo, hi) in zip("xyz", v):
        if lo > hi:
            raise ScenarioError(f"{where}: random.box must have lo <= hi on every axis, got "
                                f"{axis}: [{lo!r}, {hi!r}] (lo > hi) [m]")


def _check_keys(data: Mapping[str, Any], where: str) -> None:
    """Raise :class:`ScenarioError` naming a key or table the schema does not have."""
    check_keys(data, ALLOWED_KEYS[""], "", where)
    for name in ("system", "barrier", "random", "sensor", "modulation", "filter"):
        if name in data:
            check_keys(data[name], ALLOWED_KEYS.get(name) or DS_KEYS[name], name, where)
    if "wind" in data and not isinstance(data["wind"], Mapping):  # its keys: check_wind
        raise ScenarioError(f"{where}: wind must be a table [wind], got {data['wind']!r}")
    obstacles = data.get("obstacles", [])
    if not isinstance(obstacles, list):
        raise ScenarioError(f"{where}: obstacles must be an array of tables [[obstacles]]")
    for i, o in enumerate(o for o in obstacles if isinstance(o, Mapping)):
        kind = f"obstacles.{o.get('type')}"
        if kind in ALLOWED_KEYS:
            check_keys(o, ALLOWED_KEYS[kind], f"obstacles[{i}] ({o['type']})", where)


def _sensor(table: Mapping[str, Any], where: str) -> dict[str, Any]:
    """The validated ``[sensor]`` table: ``sigma_p`` [m], ``sigma_v`` [m/s], ``latency``."""
    out: dict[str, Any] = {}
    for key, unit in (("sigma_p", "m"), ("sigma_v", "m/s")):
        if key not in table:
            continue
        v = table[key]
        vals = v if isinstance(v, list) else [v]
        ok = len(vals) in (1, 3) and all(
            isinstance(a, (int, float)) and not isinstance(a, bool) and math.isfinite(a)
            and a >= 0 for a in vals)
        if not ok or (isinstance(v, list) and len(v) != 3):
            raise ScenarioError(f"{where}: sensor.{key} must be a number >= 0 or a list of 3 "
                                f"[{unit}], got {v!r}")
        out[key] = [float(a) for a in vals] if isinstance(v, list) else float(v)
    if "latency" in table:
        L = table["latency"]
        if isinstance(L, bool) or not isinstance(L, int) or L < 0:
            raise ScenarioError(f"{where}: sensor.latency must be an integer >= 0 [periods], "
                                f"got {L!r}")
        out["latency"] = int(L)
    return out


def _integral_gain(system: Mapping[str, Any], data: Mapping[str, Any], where: str) -> None:
    """Refuse a ``[system] ki`` < 0 or at / above the Routh bound behind the vehicle's lag
    (:func:`edsm_qp.sim.nominal.integral_gain_bound`, lag ``τ + (L + 1/2) Δt``)."""
    ki = _num(system, "ki", 0.0, f"{where}: system", positive=False)
    if ki == 0.0:
        return
    from ..sim.nominal import integral_gain_bound
    from ..sim.rotorpy_loop import VEHICLE_LAG

    barrier, sensor = data.get("barrier", {}), data.get("sensor", {})
    lag = float(barrier.get("lag", VEHICLE_LAG.get(str(data.get("vehicle", "crazyflie")), 0.15)))
    latency = sensor.get("latency", 0) if isinstance(sensor.get("latency", 0), int) else 0
    lag += (latency + 0.5) * float(data.get("dt", 0.01))
    top = integral_gain_bound(float(system.get("kp", 1.0)), float(system.get("kd", 2.0)), lag)
    if ki >= top:
        raise ScenarioError(f"{where}: system.ki must be below {top:.3g} [1/s^3] (the stable "
                            f"bound (kd - lag kp) kp behind the lag {lag:.3g} s), got {ki!r}")


def multirotor_scenario_from_dict(data: Mapping[str, Any],
                                  source: str = "dict") -> MultirotorScenario:
    """Validate a multirotor scenario dictionary (schema in the module docstring).

    Raises
    ------
    ScenarioError
        Naming the bad key or value and what was expected.
    """
    name = str(data.get("name", "")).strip()
    where = f"scenario {name or '?'} ({source})"
    if not name:
        raise ScenarioError(f"{where}: missing 'name'")
    for key in ("name", "description"):
        if not isinstance(data.get(key, ""), str):
            raise ScenarioError(f"{where}: {key} must be a string, got {data[key]!r}")
    if data.get("kind") != "multirotor":
        raise ScenarioError(f"{where}: kind must be 'multirotor', got {data.get('kind')!r}")
    _check_keys(data, where)
    t_final = _num(data, "t_final", None, where)
    dt = _num(data, "dt", 0.01, where)
    if dt > t_final:
        raise ScenarioError(f"{where}: need dt <= t_final [s], got dt={dt}, t_final={t_final}")
    substeps = data.get("substeps", 1)
    if isinstance(substeps, bool) or not isinstance(substeps, int) or substeps < 1:
        raise ScenarioError(f"{where}: substeps must be an integer >= 1, got {substeps!r}")
    try:  # every period takes `substeps` rotorpy steps: their total must fit in time
        periods = step_count(t_final, dt, "t_final / dt")
        step_count(t_final, dt / substeps, "t_final / (dt / substeps)")
    except InputError as exc:
        raise ScenarioError(f"{where}: {exc}") from None
    from ..sim.rotorpy_loop import MAX_POSITION, VEHICLES

    vehicle = data.get("vehicle", "crazyflie")
    if not isinstance(vehicle, str) or vehicle not in VEHICLES:
        raise ScenarioError(f"{where}: vehicle must be one of {', '.join(VEHICLES)}, "
                            f"got {vehicle!r}")
    system = dict(data.get("system", {}))
    check_numbers(system, "system", where,
                  positive=("kp", "kd", "integral_limit", "integral_radius"), real=())
    barrier = dict(data.get("barrier", {}))
    check_numbers(barrier, "barrier", where, positive=("k", "lag", "speed"), real=())
    if "z" in barrier:
        _num(barrier, "z", None, f"{where}: barrier", positive=False)
    margin = barrier.get("margin", "auto")
    if margin != "auto" and (isinstance(margin, bool) or not isinstance(margin, (int, float))
                             or not math.isfinite(margin) or margin < 0):
        raise ScenarioError(f"{where}: barrier.margin must be 'auto' or a number >= 0 [m], "
                            f"got {margin!r}")
    obstacles = []
    for i, o in enumerate(data.get("obstacles", [])):
        o = dict(o)
        w = f"{where}: obstacles[{i}]"
        if o.get("type") not in _OBSTACLE_TYPES:
            raise ScenarioError(f"{w}.type must be one of {_OBSTACLE_TYPES}, got {o.get('type')!r}")
        col = o["type"] == "column"
        o["center"] = list(_vec(o, "center", 2 if col else 3, w))
        o["radius"] = _num(o, "radius", None, w)
        if col:
            o["height"] = _num(o, "height", 3.0, w)
        elif "velocity" in o:
            o["velocity"] = list(_vec(o, "velocity", 3, w))
        obstacles.append(o)
    random = data.get("random")
    if random is not None:
        random = dict(random)
        for key in ("n_spheres", "n_columns", "n_crossing", "on_path"):
            v = random.get(key, 0)
            if (isinstance(v, bool) or not isinstance(v, int)
                    or not 0 <= v <= MAX_RANDOM_OBSTACLES):
                raise ScenarioError(f"{where}: random.{key} must be an integer in "
                                    f"[0, {MAX_RANDOM_OBSTACLES}], got {v!r}")
        total = sum(int(random.get(key, 0)) for key in ("n_spheres", "n_columns", "n_crossing"))
        if total > MAX_RANDOM_OBSTACLES:
            raise ScenarioError(f"{where}: random.n_spheres + n_columns + n_crossing must be at "
                                f"most {MAX_RANDOM_OBSTACLES}, got {total}")
        if random.get("on_path", 0) > random.get("n_spheres", 0):
            raise ScenarioError(f"{where}: random.on_path must not exceed random.n_spheres")
        for key in ("sphere_radius", "column_radius", "speed"):
            _range(random, key, where)
        check_numbers(random, "random", where, positive=("gap", "height", "keep_out"),
                       real=("jitter",))
        for key in ("jitter", "gap", "height", "keep_out"):
            if key in random and not 0 <= random[key] <= _MAX_COORD:
                raise ScenarioError(f"{where}: random.{key} must be a number in [0, "
                                    f"{_MAX_COORD:g}] [m], got {random[key]!r}")
        _box(random, where)
    modulation = dict(data.get("modulation", {}))
    check_modulation(modulation, where)
    filt = dict(data.get("filter", {}))
    check_filter(filt, where, "m/s^2")
    rate_limit = None
    if "rate_limit" in data:
        rate_limit = _num(data, "rate_limit", None, where)
    wind = None
    if data.get("wind") is not None:
        from ..sim.disturbances import check_wind

        try:
            wind = check_wind(data["wind"])
        except InputError as exc:
            raise ScenarioError(f"{where}: {exc}") from None
        if wind["model"] == "none":
            wind = None
    sensor = _sensor(data.get("sensor", {}), where)
    if sensor.get("latency", 0) >= periods:
        raise ScenarioError(f"{where}: sensor.latency must be below the flight's {periods} "
                            f"control periods (t_final / dt), got {sensor['latency']!r}")
    _integral_gain(system, data, where)
    scen = MultirotorScenario(
        name=name,
        description=str(data.get("description", "")),
        start=_vec(data, "start", 3, where, MAX_POSITION),
        goal=_vec(data, "goal", 3, where, MAX_POSITION),
        t_final=t_final,
        dt=dt,
        substeps=int(substeps),
        vehicle=str(vehicle),
        radius=_num(data, "radius", 0.1, where),
        goal_tol=_num(data, "goal_tol", 0.15, where),
        system=system,
        barrier=barrier,
        obstacles=tuple(obstacles),
        random=random,
        modulation=modulation,
        filter=filt,
        wind=wind,
        sensor=sensor,
        rate_limit=rate_limit,
        source=source,
    )
    if scen.goal_tol >= float(np.linalg.norm(np.subtract(scen.goal, scen.start))):
        raise ScenarioError(f"{where}: goal_tol = {scen.goal_tol!r} [m] must be below the "
                            "start-goal distance (every flight would be 'reached' at t = 0)")
    start, goal, specs = scen.scene(0)
    if random is not None:
        wanted = sum(int(random.get(key, 0)) for key in ("n_spheres", "n_columns", "n_crossing"))
        placed = len(specs) - len(obstacles)
        if placed < wanted:
            raise ScenarioError(f"{where}: [random] placed only {placed} of the {wanted} "
                                f"obstacles asked for in seed 0 (box, gap = "
                                f"{random.get('gap', 0.4)!r}, keep_out = "
                                f"{random.get('keep_out', 0.5)!r} [m]): enlarge the box or "
                                "ask for fewer")
    try:
        alpha = scen.margin
    except ImportError:  # a Dryden wind bound needs rotorpy: check without the wind part
        alpha = 0.0
    except InputError as exc:  # e.g. no finite approach-speed bound: kp, kd too large
        raise ScenarioError(f"{where}: the derived margin (barrier.margin = 'auto'): {exc}; "
                            "check system.kp, system.kd and barrier.speed") from None
    if not math.isfinite(alpha):
        raise ScenarioError(f"{where}: the derived margin (barrier.margin = 'auto') is {alpha}: "
                            f"the nominal PD flight (system.kp = {scen.system.get('kp', 1.0)!r},"
                            f" kd = {scen.system.get('kd', 2.0)!r}) has no finite speed bound; "
                            "give barrier.speed or smaller gains")
    for p, what in ((start, "start"), (goal, "goal")):
        c = true_clearance(specs, p, 0.0, scen.radius + alpha)
        if c.size and float(c.min()) <= 0.0:
            j = int(np.argmin(c))
            raise ScenarioError(f"{where}: {what} {p.tolist()} is inside obstacles[{j}] "
                                f"(inflated by the vehicle radius and margin)")
    _build_once(scen, where)
    return scen


def _build_once(scen: MultirotorScenario, where: str) -> None:
    """Build seed 0's DS view and every method's step, so that a value the obstacles, EDSM or
    the QP filter refuse (a length outside the geometry's range, a bad ``[modulation]`` or
    ``[filter]`` setting) is a :class:`ScenarioError` at load time, not a failed row."""
    from typing import cast

    try:
        real = scen.realize(0)
        for method in MULTIROTOR_METHODS:
            build_ds_step(method, cast(DSScenario, scen), real, {})
    except ImportError:  # a Dryden wind bound needs rotorpy (require_rotorpy says so later)
        return
    except (InputError, ValueError, TypeError) as exc:
        raise ScenarioError(f"{where}: {exc}") from None


def load_multirotor_scenario(path: str | Path) -> MultirotorScenario:
    """Load a multirotor scenario from a TOML file.

    Raises
    ------
    ScenarioError
        Missing file, invalid TOML or schema.
    """
    return multirotor_scenario_from_dict(read_toml(path), source=str(path))


@cache
def builtin_multirotor_scenarios() -> dict[str, MultirotorScenario]:
    """The built-in multirotor scenarios by name (``edsm_qp/scenarios/multirotor``)."""
    out: dict[str, MultirotorScenario] = {}
    for fname, data in builtin_tomls("multirotor"):
        scen = multirotor_scenario_from_dict(data, source=f"built-in:{fname}")
        out[scen.name] = scen
    return out


def default_multirotor_scenarios() -> list[MultirotorScenario]:
    """The built-in multirotor scenarios when rotorpy is installed (else none)."""
    from ..sim import rotorpy_available

    return list(builtin_multirotor_scenarios().values()) if rotorpy_available() else []


def require_rotorpy(scen: MultirotorScenario) -> MultirotorScenario:
    """``scen`` when rotorpy is installed.

    Raises
    ------
    ScenarioError
        With the install hint when rotorpy is missing.
    """
    from ..sim import rotorpy_available

    if not rotorpy_available():
        raise ScenarioError(
            f"scenario {scen.name!r} flies a rotorpy multirotor: pip install \"edsm_qp[sim]\""
        )
    return scen


def multirotor_listing() -> list[tuple[str, str]]:
    """``(name, description)`` of each built-in multirotor scenario."""
    return [(m.name, f"{m.description} (needs the sim extra: rotorpy)")
            for m in builtin_multirotor_scenarios().values()]


def multirotor_files() -> dict[str, Path]:
    """Built-in multirotor scenario name -> its TOML file (``scenarios --show NAME``)."""
    return builtin_files(builtin_multirotor_scenarios().values(), "multirotor")


# -- running one task -------------------------------------------------------------------------
def run_multirotor(task: Any, row: dict[str, Any]) -> dict[str, Any] | None:
    """Fly ``task.method`` on ``task.scenario``; fill ``row``; return the trace (or ``None``)."""
    from typing import cast

    from ..sim import fly

    scen: MultirotorScenario = task.scenario
    real = scen.realize(task.seed)
    # build_ds_step reads .modulation, .filter and .dt only
    step = build_ds_step(task.method, cast(DSScenario, scen), real, dict(task.params))
    specs = list(real.obstacle_specs)
    goal = np.asarray(real.goal, dtype=float)[:3]
    start = real.x0[0, :3]
    clear: list[float] = [float(np.min(true_clearance(specs, start, 0.0, scen.radius)))
                          if specs else math.inf]

    def stop(t: float, p: np.ndarray, v: np.ndarray) -> str | None:
        c = float(np.min(true_clearance(specs, p, t, scen.radius))) if specs else math.inf
        clear.append(c)
        return "collision" if c < 0.0 else None

    sp = scen.sensor.get("sigma_p", 0.0)
    sv = scen.sensor.get("sigma_v", 0.0)
    fl = fly(step, start, scen.t_final, dt=scen.dt, substeps=scen.substeps,
             vehicle=scen.vehicle, goal=goal, goal_tol=scen.goal_tol, stop=stop,
             wind=scen.wind, noise=(sp, sv), latency=scen.latency, rate_limit=scen.rate_limit,
             seed=int(task.seed))
    for tk, pk in zip(fl.t[len(clear):], fl.p[len(clear):]):  # a flight stopped as diverged
        clear.append(float(np.min(true_clearance(specs, pk, float(tk), scen.radius)))
                     if specs else math.inf)
    C = np.asarray(clear[: len(fl.t)])
    collided = bool(C.size and C.min() < 0.0)
    row["n_traj"] = 1
    row["collisions"] = int(collided)
    row["collision_free"] = 0.0 if collided else 1.0
    row["min_clearance"] = float(C.min()) if C.size else None
    reached = fl.status == "reached"
    row["converged"] = 1.0 if reached else 0.0
    row["final_error"] = float(np.linalg.norm(fl.p[-1] - goal))
    row["time_to_goal"] = float(fl.t[-1]) if reached else None
    row["tracking_error"] = float(fl.tracking_error.max()) if fl.tracking_error.size else 0.0
    ae = fl.accel_error
    row["accel_error"] = float(np.sqrt(np.mean(ae * ae))) if ae.size else 0.0
    row["peak_thrust"] = float(fl.thrust.max() / fl.weight)
    row["peak_tilt"] = float(np.degrees(fl.tilt.max()))
    if fl.z_upper.size:  # against the velocity the method was given (noisy, late)
        row["upper_violation"] = float(np.max(np.abs(fl.z_upper - fl.measured[:, 3:])))
    row["wind_max"] = float(np.max(np.linalg.norm(fl.wind, axis=1))) if fl.wind.size else 0.0
    row["noise_p"], row["noise_v"] = scen.noise
    row["latency"] = scen.latency
    row["margin"] = scen.margin
    a2 = np.sum(fl.a_cmd * fl.a_cmd, axis=1)
    row["effort"] = float(np.sum(a2) * scen.dt)
    row["path_length"] = float(np.sum(np.linalg.norm(np.diff(fl.p, axis=0), axis=1)))
    row["calls"] = int(fl.compute_s.size)
    row.update(timing_stats(fl.compute_s))
    if fl.status == "diverged":
        row["status"] = "stopped: the vehicle diverged"
    qp = [i for i in fl.infos if i is not None]
    if qp:
        row["solver_failures"] = sum(
            1 for i in qp
            if (not bool(getattr(i, "solved", True))) or bool(getattr(i, "fallback", False)))
        slack = [float(np.max(s)) for i in qp
                 if np.size(s := np.asarray(getattr(i, "slack", np.zeros(0)), dtype=float))]
        row["max_slack"] = max(slack) if slack else 0.0
        row["violated_steps"] = sum(
            1 for i in qp if getattr(i, "violated", None) is not None
            and np.size(i.violated) and bool(np.any(i.violated)))
    if not task.trace:
        return None
    idx = trace_indices(len(fl.t))
    return {
        "kind": "multirotor",
        "scenario": scen.name,
        "method": task.method,
        "obstacles": [dict(s) for s in specs],
        "radius": scen.radius,
        "start": start.tolist(),
        "goal": goal.tolist(),
        "status": fl.status,
        "t": fl.t[idx],
        "p": fl.p[idx],
        "clearance": C[idx],
        "tilt_deg": np.degrees(fl.tilt[idx]),
    }
