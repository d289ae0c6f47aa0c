r"""Dynamical-system (DS) scenarios of the comparison: built-in TOML files and a loader.

A DS scenario is a nominal system :math:`\dot x = f(x)`, a set of obstacles, a bundle of initial
states, a horizon and a step, plus the modulation and filter settings every method of the
comparison shares.  The built-in ones live in ``edsm_qp/scenarios/*.toml``; a user adds their
own by writing a TOML file with the same schema and passing its path wherever a scenario name
is accepted.

Schema (every number in the units given; ``[state units]`` are the units of ``x``)::

    name = "my-case"                 # unique name
    description = "one line"
    kind = "ds"                      # "ds" (this module) or "uav" (edsm_qp.guidance)
    dim = 2                          # state dimension n
    t_final = 10.0                   # horizon [s]
    dt = 0.01                        # integration and control step [s]
    control_period = 0.05            # optional: the answer is held for this period [s] (a
                                     # multiple of dt; zero-order hold), and the sample-aware
                                     # methods get it as sample_time (default: every step)
    goal_tol = 0.05                  # "converged" radius around the goal [state units]
    x0 = [[-10.0, 1.0], [-10.0, -1.0]]   # initial states, (K, n)

    [system]                         # the nominal system f
    type = "linear"                  # xdot = A (x - x_star)
    A = [[-1.0, 0.0], [0.0, -1.0]]   # [1/s]
    x_star = [0.0, 0.0]              # [state units]
    # type = "second-order": state [p; v], f = [v; -kp (p - goal) - kd v]; upper = p rows
    #     dim_p = 1, kp = 1.0 [1/s^2], kd = 1.0 [1/s], goal = [0.0]
    # type = "uniform": xdot = velocity (no equilibrium), velocity = [1.0, 0.0] [state units/s]

    [[obstacles]]                    # any number of these
    type = "sphere"                  # "sphere" (center, radius), "ellipsoid" (center, axes,
    center = [-4.0, 1.0]             #  exponents, rotation) or "halfspace" (normal, offset)
    radius = 1.0
    velocity = [0.0, 0.0]            # optional [state units/s]

    [modulation]                     # shared by dsm / edsm (and their QP versions)
    scaling = "power"                # "power" (rho) or "exponential" (tau)
    rho = 1.0                        # reactivity [-]
    free = "orthogonal"              # or "biased" with beta [-]
    beta = 1.0

    [filter]                         # shared by the QP methods
    gamma = 1.0                      # CBF rate [1/s]
    input_limits = [-1.5, 1.5]       # box on the lower part of xdot [state units/s^2]
    rate_limit = 5.0                 # |z - z_prev| <= rate_limit * dt (first-order DS)

    [random]                         # optional: a seeded random obstacle field (Monte Carlo)
    # kind = "clutter": instead, the scene of edsm_qp.clutter_scene(order, d, seed) — 2-6
    #     disjoint spheres / rotated ellipsoids / superquadrics (order 1) or expanded balls
    #     (system type "second-order"), tight gaps; n_starts only
    n_obstacles = 6
    radius = [0.5, 1.2]              # [state units] uniform range
    start_radius = 8.0               # initial states on this sphere around the goal
    n_starts = 4
    field_radius = 6.0               # obstacle centres inside this ball ...
    keep_out = 1.0                   # ... at least this far from goal and starts [state units]

Scenarios marked ``paper = "..."`` are set up in the spirit of the paper's figure of that name
(Zhang, Wang & Yu 2022); its Table 1 values did not survive, so the numbers here are ours.
"""

from __future__ import annotations

import sys
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import cache
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from .._validate import as_index, as_real_array, real_number, step_count
from ..errors import InputError, ScenarioError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on 3.10 only
    import tomli as tomllib

__all__ = [
    "DSScenario",
    "Realization",
    "UniformFlow",
    "builtin_ds_scenarios",
    "default_ds_scenarios",
    "ds_files",
    "ds_listing",
    "load_ds_scenario",
    "ds_scenario_from_dict",
]

_SYSTEM_TYPES = ("linear", "second-order", "uniform")
_OBSTACLE_TYPES = ("sphere", "ellipsoid", "halfspace", "expanded")

#: Every key a DS scenario file may hold, per table (anything else is a ScenarioError).
ALLOWED_KEYS: dict[str, tuple[str, ...]] = {
    "": ("name", "description", "kind", "dim", "t_final", "dt", "goal_tol", "x0", "paper",
         "system", "obstacles", "modulation", "filter", "random", "control_period"),
    "system.linear": ("type", "A", "x_star"),
    "system.second-order": ("type", "dim_p", "kp", "kd", "goal"),
    "system.uniform": ("type", "velocity"),
    "obstacles.sphere": ("type", "center", "radius", "velocity"),
    "obstacles.ellipsoid": ("type", "center", "axes", "exponents", "rotation", "velocity"),
    "obstacles.halfspace": ("type", "normal", "offset"),
    "obstacles.expanded": ("type", "center", "radius", "k", "alpha"),
    "modulation": ("scaling", "rho", "tau", "free", "beta", "m", "tail_effect"),
    "filter": ("gamma", "input_limits", "rate_limit", "slack_weight"),
    "random": ("kind", "n_obstacles", "radius", "start_radius", "n_starts", "field_radius",
               "keep_out"),
}
_TABLES = ("system", "obstacles", "modulation", "filter", "random")
#: Limits of a scenario file, checked at load [count]: the state dimension (A is dim x dim),
#: the obstacles and the starts of a random field.
MAX_DIM = 1000
MAX_RANDOM_OBSTACLES = 1000
MAX_RANDOM_STARTS = 100_000


def check_keys(table: Any, allowed: Sequence[str], label: str, where: str) -> None:
    """Raise :class:`ScenarioError` unless ``table`` is a table holding only ``allowed`` keys.

    The message names the key, the file (in ``where``) and the keys allowed there, so a typo
    such as ``roh =`` or ``[filtre]`` is an error instead of a silently ignored setting.
    ``label`` names the table (``""``: the top level).
    """
    if not isinstance(table, Mapping):
        raise ScenarioError(f"{where}: {label} must be a table, got {table!r}")
    unknown = [k for k in table if k not in allowed]
    if unknown:
        import difflib

        k = unknown[0]
        close = difflib.get_close_matches(k, allowed, n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        what = "table" if label == "" and isinstance(table[k], Mapping) else "key"
        place = f"[{label}]" if label else "the top level"
        raise ScenarioError(f"{where}: unknown {what} {k!r} in {place}{hint}; allowed: "
                            f"{', '.join(allowed)}")


def _check_keys(data: Mapping[str, Any], where: str) -> None:
    """Raise :class:`ScenarioError` for a key or table the DS schema does not have."""
    def check(table: Mapping[str, Any], allowed_at: str, label: str) -> None:
        check_keys(table, ALLOWED_KEYS[allowed_at], label, where)

    check(data, "", "")
    for name in ("system", "modulation", "filter", "random"):
        if name in data and not isinstance(data[name], Mapping):
            raise ScenarioError(f"{where}: {name} must be a table [{name}], got {data[name]!r}")
    system = data.get("system", {})
    if system.get("type") in _SYSTEM_TYPES:
        check(system, f"system.{system['type']}", f"system ({system['type']})")
    obstacles = data.get("obstacles", [])
    if not isinstance(obstacles, list):
        raise ScenarioError(f"{where}: obstacles must be an array of tables [[obstacles]]")
    for i, o in enumerate(obstacles):
        if isinstance(o, Mapping) and o.get("type") in _OBSTACLE_TYPES:
            check(o, f"obstacles.{o['type']}", f"obstacles[{i}] ({o['type']})")
    for name in ("modulation", "filter", "random"):
        if name in data:
            check(data[name], name, name)


class UniformFlow:
    r"""Constant flow :math:`\dot x = v` (a nominal DS without equilibrium).

    Parameters
    ----------
    velocity
        Flow velocity ``v`` [state units/s], shape ``(n,)``.
    """

    def __init__(self, velocity: Sequence[float]) -> None:
        v = np.asarray(velocity, dtype=float)
        if v.ndim != 1 or not np.all(np.isfinite(v)):
            raise ScenarioError(f"uniform flow velocity must be a finite vector, got {velocity!r}")
        self.velocity = v
        self.velocity.setflags(write=False)

    def __call__(self, x: np.ndarray, t: float = 0.0) -> np.ndarray:
        """Return ``v`` (``(n,)``) or ``v`` repeated for a batch ``(K, n)``."""
        x = np.asarray(x, dtype=float)
        return np.broadcast_to(self.velocity, x.shape).copy()


@dataclass(frozen=True)
class Realization:
    """A scenario made concrete for one seed: objects ready to simulate.

    Attributes
    ----------
    system
        The nominal field ``f(x, t) -> (n,)``.
    obstacles
        Tuple of :class:`edsm_qp.obstacles.Obstacle`.
    obstacle_specs
        The obstacle dictionaries they were built from (for plotting).
    x0
        Initial states, ``(K, n)`` [state units].
    goal
        Equilibrium the system should reach ``(n,)``, or ``None`` (uniform flow).
    upper
        Indices of the upper part (``ẋ_U = f_U`` must hold).
    """

    system: Any
    obstacles: tuple[Any, ...]
    obstacle_specs: tuple[dict[str, Any], ...]
    x0: np.ndarray
    goal: np.ndarray | None
    upper: tuple[int, ...]


@dataclass(frozen=True)
class DSScenario:
    """A dynamical-system scenario (plain data: picklable, hashable by name).

    Build one from TOML with :func:`load_ds_scenario` or from a dictionary with
    :func:`ds_scenario_from_dict`; :meth:`realize` turns it into objects for one seed.
    """

    name: str
    description: str
    dim: int
    t_final: float
    dt: float
    system: dict[str, Any] = field(hash=False)
    obstacles: tuple[dict[str, Any], ...] = field(hash=False)
    x0: tuple[tuple[float, ...], ...] = ()
    modulation: dict[str, Any] = field(default_factory=dict, hash=False)
    filter: dict[str, Any] = field(default_factory=dict, hash=False)
    random: dict[str, Any] | None = field(default=None, hash=False)
    goal_tol: float = 0.05
    paper: str = ""
    source: str = "built-in"
    kind: str = "ds"
    control_period: float | None = None

    @property
    def is_random(self) -> bool:
        """True for a seeded random obstacle field (the seed changes the scene)."""
        return self.random is not None

    @property
    def upper(self) -> tuple[int, ...]:
        """Indices of the upper part, from the system type."""
        if self.system["type"] == "second-order":
            return tuple(range(int(self.system.get("dim_p", self.dim // 2))))
        return ()

    def realize(self, seed: int = 0) -> Realization:
        """Build the system, obstacles and initial states for ``seed``.

        Deterministic scenarios ignore the seed; random fields draw obstacles and initial
        states from ``numpy.random.default_rng(seed)``.
        """
        system, goal = _build_system(self.system, self.dim)
        specs = list(self.obstacles)
        x0 = np.array(self.x0, dtype=float).reshape(-1, self.dim) if self.x0 else None
        if self.random is not None and self.random.get("kind") == "clutter":
            return self._realize_clutter(seed, system, goal)
        if self.random is not None:
            rng = np.random.default_rng(seed)
            centre = goal if goal is not None else np.zeros(self.dim)
            starts, extra = _random_field(self.random, self.dim, centre, rng)
            specs.extend(extra)
            x0 = starts if x0 is None else np.vstack([x0, starts])
        if x0 is None or x0.shape[0] == 0:
            raise ScenarioError(f"scenario {self.name!r}: no initial states (x0 or [random])")
        obstacles = tuple(build_obstacle(s, self.dim, self.name) for s in specs)
        return Realization(system, obstacles, tuple(specs), x0, goal, self.upper)


    def _realize_clutter(self, seed: int, system: Any, goal: Any) -> Realization:
        """``[random] kind = "clutter"``: the scene of :func:`edsm_qp.clutter_scene`."""
        from ..clutter import clutter_scene

        order = 2 if self.system["type"] == "second-order" else 1
        d = self.dim // order
        n_starts = int((self.random or {}).get("n_starts", 2))
        sc = clutter_scene(order, d, int(seed), n_starts=n_starts)
        # the scene's own nominal system (its PD gains are drawn per seed for order 2)
        return Realization(sc.system, sc.obstacles, sc.specs, sc.x0, sc.goal, sc.upper)


# -- construction ---------------------------------------------------------------------------
def _float(d: Mapping[str, Any], key: str, default: float | None, where: str) -> float:
    if key not in d:
        if default is None:
            raise ScenarioError(f"{where}: missing required key {key!r}")
        return default
    try:
        v = real_number(d[key], key)  # no bools or strings: a real number
    except InputError:
        raise ScenarioError(f"{where}: {key} must be a number, got {d[key]!r}") from None
    if not np.isfinite(v):
        raise ScenarioError(f"{where}: {key} must be finite, got {v}")
    return v


def _vector(d: Mapping[str, Any], key: str, n: int | None, where: str) -> list[float]:
    if key not in d:
        raise ScenarioError(f"{where}: missing required key {key!r}")
    try:
        v = as_real_array(d[key], key)  # no bools or strings: real numbers
    except InputError:
        raise ScenarioError(f"{where}: {key} must be a list of numbers, got {d[key]!r}") from None
    if v.ndim != 1 or (n is not None and v.shape[0] != n) or not np.all(np.isfinite(v)):
        want = f"{n} finite numbers" if n is not None else "finite numbers"
        raise ScenarioError(f"{where}: {key} must be a list of {want}, got {d[key]!r}")
    return [float(a) for a in v]


def ds_scenario_from_dict(data: Mapping[str, Any], source: str = "dict") -> DSScenario:
    """Validate a scenario dictionary (the TOML schema above) and build a :class:`DSScenario`.

    Raises
    ------
    ScenarioError
        Naming the bad key or value and what was expected.
    """
    name = str(data.get("name", "")).strip()
    where = f"scenario {name or '?'} ({source})"
    _check_keys(data, where)
    if not name:
        raise ScenarioError(f"{where}: missing 'name'")
    kind = str(data.get("kind", "ds"))
    if kind != "ds":
        raise ScenarioError(f"{where}: kind must be 'ds' here, got {kind!r}")
    try:
        dim = as_index(data["dim"], "dim")  # 2.5 or true is an error, not 2 or 1
    except (KeyError, InputError):
        raise ScenarioError(f"{where}: 'dim' must be an integer >= 1, got "
                            f"{data.get('dim')!r}") from None
    if not 1 <= dim <= MAX_DIM:
        raise ScenarioError(f"{where}: 'dim' must be in [1, {MAX_DIM}], got {dim}")
    t_final = _float(data, "t_final", None, where)
    dt = _float(data, "dt", 0.01, where)
    if t_final <= 0 or dt <= 0 or dt > t_final:
        raise ScenarioError(f"{where}: need 0 < dt <= t_final [s], got dt={dt}, t_final={t_final}")
    try:
        step_count(t_final, dt, "t_final / dt")
    except InputError as exc:
        raise ScenarioError(f"{where}: {exc}") from None
    control_period = None
    if "control_period" in data:
        control_period = _float(data, "control_period", None, where)
        steps = control_period / dt
        if not (dt <= control_period <= t_final and abs(steps - round(steps)) <= 1e-9 * steps):
            raise ScenarioError(f"{where}: control_period must be a multiple of dt = {dt} in "
                                f"[dt, t_final] [s], got {data['control_period']!r}")
    system = dict(data.get("system", {}))
    stype = system.get("type")
    if stype not in _SYSTEM_TYPES:
        raise ScenarioError(f"{where}: system.type must be one of {_SYSTEM_TYPES}, got {stype!r}")
    obstacles = []
    for i, o in enumerate(data.get("obstacles", [])):
        o = dict(o)
        if o.get("type") not in _OBSTACLE_TYPES:
            raise ScenarioError(
                f"{where}: obstacles[{i}].type must be one of {_OBSTACLE_TYPES}, "
                f"got {o.get('type')!r}"
            )
        if o["type"] == "expanded" and stype != "second-order":
            raise ScenarioError(f"{where}: obstacles[{i}] is 'expanded' (a ball seen by a "
                                f"state [p; v]): it needs system.type 'second-order', got "
                                f"{stype!r}")
        obstacles.append(o)
    x0_raw = data.get("x0", [])
    try:
        x0 = as_real_array(x0_raw, "x0").reshape(-1, dim) if len(x0_raw) else np.zeros(
            (0, dim)
        )
    except (TypeError, ValueError):  # InputError is a ValueError
        raise ScenarioError(
            f"{where}: x0 must be a list of {dim}-vectors, got {x0_raw!r}"
        ) from None
    if not np.all(np.isfinite(x0)):
        raise ScenarioError(f"{where}: x0 must be finite")
    random = data.get("random")
    if random is not None:
        random = dict(random)
        if random.get("kind", "field") not in ("field", "clutter"):
            raise ScenarioError(f"{where}: random.kind must be 'clutter' (or absent: a random "
                                f"sphere field), got {random.get('kind')!r}")
        for key, low, high in (("n_obstacles", 0, MAX_RANDOM_OBSTACLES),
                               ("n_starts", 1, MAX_RANDOM_STARTS)):
            try:
                count = as_index(random.get(key, 1), f"random.{key}")
            except InputError:
                raise ScenarioError(f"{where}: random.{key} must be an integer, got "
                                    f"{random.get(key)!r}") from None
            if not low <= count <= high:
                raise ScenarioError(f"{where}: random.{key} must be in [{low}, {high:,}], got "
                                    f"{random.get(key)!r}")
    if x0.shape[0] == 0 and random is None:
        raise ScenarioError(f"{where}: needs initial states 'x0' (a list of {dim}-vectors)")
    modulation = dict(data.get("modulation", {}))
    check_modulation(modulation, where)
    filt = dict(data.get("filter", {}))
    check_filter(filt, where, "state units/s^2")
    goal_tol = _float(data, "goal_tol", 0.05, where)
    if goal_tol <= 0.0:
        raise ScenarioError(f"{where}: goal_tol must be > 0 [state units], got {goal_tol!r}")
    scen = DSScenario(
        name=name,
        description=str(data.get("description", "")),
        dim=dim,
        t_final=t_final,
        dt=dt,
        system=system,
        obstacles=tuple(obstacles),
        x0=tuple(tuple(float(a) for a in row) for row in x0),
        modulation=modulation,
        filter=filt,
        random=random,
        goal_tol=goal_tol,
        paper=str(data.get("paper", "")),
        source=source,
        control_period=control_period,
    )
    # build once for seed 0 so that every mistake shows up at load time
    try:
        real = scen.realize(0)
    except ScenarioError as exc:
        if str(exc).startswith(where) or source in str(exc):
            raise
        msg = str(exc).removeprefix(f"scenario {name}: ")
        raise ScenarioError(f"{where}: {msg}") from None
    except (ValueError, TypeError, KeyError) as exc:
        raise ScenarioError(f"{where}: {exc}") from None
    if real.obstacles and x0.shape[0]:
        from ..obstacles import evaluate_obstacles

        H = evaluate_obstacles(real.obstacles, x0, 0.0)[0]
        bad = np.argwhere(H <= 0.0)
        if bad.size:
            k, i = (int(v) for v in bad[0])
            raise ScenarioError(f"{where}: x0[{k}] = {x0[k].tolist()} is not outside "
                                f"obstacles[{i}] (h = {H[k, i]:.3g}); starts must have h > 0")
    return scen


def check_numbers(
    d: Mapping[str, Any], table: str, where: str, *, positive: Sequence[str], real: Sequence[str]
) -> None:
    """Raise :class:`ScenarioError` unless ``d[key]`` is a finite number (> 0 for ``positive``)."""
    for key in (*positive, *real):
        if key not in d:
            continue
        v = d[key]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v) or (
            key in positive and v <= 0
        ):
            want = "a finite number > 0" if key in positive else "a finite number"
            raise ScenarioError(f"{where}: {table}.{key} must be {want}, got {v!r}")


def check_modulation(modulation: Mapping[str, Any], where: str) -> None:
    """Raise :class:`ScenarioError` unless a ``[modulation]`` table holds valid values.

    ``scaling`` is ``"power"`` or ``"exponential"``, ``free`` ``"orthogonal"`` or ``"biased"``,
    ``rho`` and ``tau`` finite and > 0, ``beta`` finite, ``m`` an integer >= 1 and
    ``tail_effect`` a boolean (shared by the DS and the multirotor scenario files).
    """
    if modulation.get("scaling", "power") not in ("power", "exponential"):
        raise ScenarioError(
            f"{where}: modulation.scaling must be 'power' or 'exponential', "
            f"got {modulation.get('scaling')!r}"
        )
    if modulation.get("free", "orthogonal") not in ("orthogonal", "biased"):
        raise ScenarioError(
            f"{where}: modulation.free must be 'orthogonal' or 'biased', "
            f"got {modulation.get('free')!r}"
        )
    check_numbers(modulation, "modulation", where, positive=("rho", "tau"), real=("beta",))
    if "m" in modulation and (isinstance(modulation["m"], bool)
                              or not isinstance(modulation["m"], int) or modulation["m"] < 1):
        raise ScenarioError(f"{where}: modulation.m must be an integer >= 1, got "
                            f"{modulation['m']!r}")
    if "tail_effect" in modulation and not isinstance(modulation["tail_effect"], bool):
        raise ScenarioError(f"{where}: modulation.tail_effect must be true or false, got "
                            f"{modulation['tail_effect']!r}")


def check_filter(filt: Mapping[str, Any], where: str, unit: str) -> None:
    """Raise :class:`ScenarioError` unless a ``[filter]`` table holds valid values.

    ``gamma``, ``rate_limit`` and ``slack_weight`` finite and > 0; ``input_limits`` a pair
    ``[lo, hi]`` of finite numbers with ``lo < hi`` [``unit``] (shared by the DS and the
    multirotor scenario files).
    """
    check_numbers(filt, "filter", where, positive=("gamma", "rate_limit", "slack_weight"),
                   real=())
    if "input_limits" in filt:
        lim = filt["input_limits"]
        ok = (isinstance(lim, list) and len(lim) == 2
              and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in lim)
              and all(np.isfinite(v) for v in lim) and lim[0] < lim[1])
        if not ok:
            raise ScenarioError(f"{where}: filter.input_limits must be [lo, hi] with finite "
                                f"lo < hi [{unit}], got {lim!r}")


def load_ds_scenario(path: str | Path) -> DSScenario:
    """Load a DS scenario from a TOML file.

    Raises
    ------
    ScenarioError
        If the file is missing, not TOML, or does not follow the schema.
    """
    return ds_scenario_from_dict(read_toml(path), source=str(path))


def read_toml(path: str | Path) -> dict[str, Any]:
    """The table of a TOML scenario file.

    Raises
    ------
    ScenarioError
        The file is missing or not valid TOML.
    """
    p = Path(path)
    if not p.is_file():
        raise ScenarioError(f"scenario file not found: {str(p)!r}")
    try:
        return tomllib.loads(p.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, ValueError) as exc:  # also over-long integers, bad UTF-8
        raise ScenarioError(f"scenario file {str(p)!r} is not valid TOML: {exc}") from None


def builtin_tomls(folder: str = "") -> list[tuple[str, dict[str, Any]]]:
    """``(file name, table)`` of every built-in ``edsm_qp/scenarios/<folder>/*.toml``, sorted."""
    root = resources.files("edsm_qp") / "scenarios"
    if folder:
        root = root / folder
    return [(e.name, tomllib.loads(e.read_text(encoding="utf-8")))
            for e in sorted(root.iterdir(), key=lambda e: e.name) if e.name.endswith(".toml")]


def builtin_files(scenarios: Iterable[Any], folder: str) -> dict[str, Path]:
    """Built-in scenario name -> its TOML file under ``edsm_qp/scenarios/<folder>`` (for
    ``scenarios --show NAME``), from scenarios whose ``source`` is ``"built-in:<file>"``."""
    root = Path(str(resources.files("edsm_qp") / "scenarios" / folder))
    return {s.name: root / s.source.split(":", 1)[1] for s in scenarios}


@cache
def builtin_ds_scenarios() -> dict[str, DSScenario]:
    """The built-in DS scenarios (``edsm_qp/scenarios/*.toml``) by name, in file order."""
    out: dict[str, DSScenario] = {}
    for fname, data in builtin_tomls():
        scen = ds_scenario_from_dict(data, source=f"built-in:{fname}")
        out[scen.name] = scen
    return out


def default_ds_scenarios() -> list[DSScenario]:
    """The DS scenarios ``edsm-qp compare`` runs by default: every built-in."""
    return list(builtin_ds_scenarios().values())


def ds_listing() -> list[tuple[str, str]]:
    """``(name, description)`` of each built-in DS scenario (the paper figure it follows)."""
    return [(s.name, s.description + (f" [{s.paper}, in its spirit]" if s.paper else ""))
            for s in builtin_ds_scenarios().values()]


def ds_files() -> dict[str, Path]:
    """Built-in DS scenario name -> its TOML file."""
    root = Path(str(resources.files("edsm_qp") / "scenarios"))
    return {s.name: root / s.source.split(":", 1)[1] for s in builtin_ds_scenarios().values()}


def _build_system(spec: Mapping[str, Any], dim: int) -> tuple[Any, np.ndarray | None]:
    from ..systems import LinearAttractor, SecondOrderSystem

    stype = spec["type"]
    where = f"system ({stype})"
    if stype == "linear":
        try:
            A = as_real_array(spec.get("A", -np.eye(dim)), "A")
        except InputError:
            raise ScenarioError(f"{where}: A must be a finite {dim}x{dim} matrix [1/s], got "
                                f"{spec.get('A')!r}") from None
        if A.shape != (dim, dim) or not np.all(np.isfinite(A)):
            raise ScenarioError(f"{where}: A must be a finite {dim}x{dim} matrix [1/s]")
        x_star = np.asarray(_vector(spec, "x_star", dim, where) if "x_star" in spec
                            else np.zeros(dim))
        return LinearAttractor(x_star=x_star, A=A), x_star
    if stype == "second-order":
        dp = as_index(spec.get("dim_p", dim // 2), f"{where}: dim_p")
        if 2 * dp != dim:
            raise ScenarioError(f"{where}: dim must be 2*dim_p, got dim={dim}, dim_p={dp}")
        goal = np.asarray(_vector(spec, "goal", dp, where) if "goal" in spec else np.zeros(dp))
        kp = _float(spec, "kp", 1.0, where)
        kd = _float(spec, "kd", 1.0, where)
        return SecondOrderSystem(dp, kp=kp, kd=kd, goal=goal), np.concatenate([goal, np.zeros(dp)])
    v = _vector(spec, "velocity", dim, where)
    return UniformFlow(v), None


def build_obstacle(spec: Mapping[str, Any], dim: int, scen: str) -> Any:
    """The obstacle of one ``[[obstacles]]`` table (validated) in ``dim`` dimensions.

    ``scen`` names the scenario in error messages.

    Raises
    ------
    ScenarioError
        Naming the bad key or value.
    """
    from ..obstacles import Ellipsoid, HalfSpace, Sphere

    otype = spec["type"]
    where = f"scenario {scen}: obstacle {otype}"
    vel = _vector(spec, "velocity", dim, where) if "velocity" in spec else None
    if otype == "sphere":
        return Sphere(_vector(spec, "center", dim, where), _float(spec, "radius", None, where),
                      velocity=vel)
    if otype == "ellipsoid":
        rot = spec.get("rotation")
        return Ellipsoid(
            _vector(spec, "center", dim, where),
            spec.get("axes", 1.0),
            exponents=spec.get("exponents", 1),
            rotation=None if rot is None else np.asarray(rot, dtype=float),
            velocity=vel,
        )
    if otype == "expanded":  # a ball seen by a second-order state [p; v] (ExpandedObstacle)
        from ..obstacles import ExpandedObstacle

        c = _vector(spec, "center", None, where)
        R = _float(spec, "radius", None, where)
        if dim == len(c):  # the ball itself, in position space (plots, clearances)
            return Sphere(c, R)
        return ExpandedObstacle(c, R, k=_float(spec, "k", 1.0, where),
                                alpha=_float(spec, "alpha", 0.0, where), dim=dim)
    return HalfSpace(_vector(spec, "normal", dim, where), _float(spec, "offset", None, where))


def _random_field(
    spec: Mapping[str, Any], dim: int, goal: np.ndarray, rng: np.random.Generator
) -> tuple[np.ndarray, list[dict[str, Any]]]:
    """Seeded random field: starts on a sphere, non-overlapping spheres in a ball.

    Obstacles keep ``keep_out`` from the goal, the starts, and each other (plus their radii).
    Rejection sampling with a fixed number of tries, so a seed always gives the same field.
    """
    where = "random field"
    n_obs = int(spec.get("n_obstacles", 6))
    n_starts = int(spec.get("n_starts", 4))
    r_lo, r_hi = _vector(spec, "radius", 2, where) if "radius" in spec else (0.5, 1.2)
    start_r = _float(spec, "start_radius", 8.0, where)
    field_r = _float(spec, "field_radius", 0.75 * start_r, where)
    keep = _float(spec, "keep_out", 1.0, where)
    dirs = rng.normal(size=(n_starts, dim))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    starts = goal + start_r * dirs
    obstacles: list[dict[str, Any]] = []
    centres = np.empty((n_obs, dim))  # the obstacles placed so far: centres and radii
    radii = np.empty(n_obs)
    for _ in range(200 * max(n_obs, 1)):
        if len(obstacles) >= n_obs:
            break
        c = rng.uniform(-field_r, field_r, size=dim) + goal
        r = float(rng.uniform(r_lo, r_hi))
        if np.linalg.norm(c - goal) > field_r:
            continue
        if np.linalg.norm(c - goal) < r + keep or np.any(
            np.linalg.norm(starts - c, axis=1) < r + keep
        ):
            continue
        k = len(obstacles)
        if k and np.any(np.linalg.norm(centres[:k] - c, axis=1) < r + radii[:k] + keep):
            continue
        centres[k], radii[k] = c, r
        obstacles.append({"type": "sphere", "center": [float(a) for a in c], "radius": r})
    return starts, obstacles
