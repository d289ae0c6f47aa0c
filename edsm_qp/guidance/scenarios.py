"""Guidance scenarios: UAV, target, obstacles, law defaults and simulation settings.

A scenario is a TOML file (or a dict of the same schema) with ``kind = "uav"`` (optional; it
tells the comparison CLI the file is a guidance scenario), the tables ``[uav]``,
``[target]``, ``[[obstacles]]``, ``[guidance]`` (default law parameters), ``[simulation]`` and an
optional ``[sweep]``.  Angles are given in degrees in the file (``heading_deg``,
``turn_rate_deg`` [deg/s], ``weave_amplitude_deg``) and held in radians here.  The built-in
scenarios live in ``edsm_qp/guidance/scenarios/`` and load by name::

    from edsm_qp.guidance import load_scenario, list_scenarios
    sc = load_scenario("paper-case1")

The paper's Tables 2-6 (its scenario values) are lost: every built-in scenario holds our own
design values in their spirit and says so in its ``notes``.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from .._validate import MAX_STEPS
from ..errors import ScenarioError
from .parameters import LAW_NAMES, XI_FORMS

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on Python 3.10 only
    import tomli as tomllib

__all__ = [
    "GuidanceScenario",
    "LawParameters",
    "ObstacleSpec",
    "SimulationSpec",
    "SweepSpec",
    "TargetSpec",
    "UAVSpec",
    "list_scenarios",
    "load_scenario",
    "scenario_dir",
]

_GUIDANCE_KEYS = {
    "N": float, "k": float, "alpha": float, "tau": float, "m": int, "g_min": float,
    "side": str, "n_max": float, "gamma": float, "slack_weight": float, "xi_form": str,
    "polygon": int,
}
_SWEEP_PARAMETERS = ("alpha", "tau", "k", "N", "n_max", "gamma")


def scenario_dir() -> Path:
    """Directory of the built-in scenario files."""
    return Path(__file__).with_name("scenarios")


# ----------------------------------------------------------------------------- validation
def _table(data: Any, where: str) -> Mapping[str, Any]:
    if not isinstance(data, Mapping):
        raise ScenarioError(f"{where} must be a table, got {type(data).__name__}")
    return data


def _check_keys(data: Mapping[str, Any], allowed: set[str], where: str) -> None:
    extra = sorted(set(data) - allowed)
    if extra:
        raise ScenarioError(f"{where}: unknown field(s) {extra}; allowed: {sorted(allowed)}")


def _number(data: Mapping[str, Any], key: str, where: str, default: float | None = None,
            minimum: float | None = None, strict: bool = False) -> float:
    if key not in data:
        if default is None:
            raise ScenarioError(f"{where}.{key} is missing (a number is required)")
        return default
    val = data[key]
    if isinstance(val, bool) or not isinstance(val, (int, float)):
        raise ScenarioError(f"{where}.{key} must be a number, got {val!r}")
    v = float(val)
    if not math.isfinite(v):
        raise ScenarioError(f"{where}.{key} must be finite, got {val!r}")
    if minimum is not None and (v <= minimum if strict else v < minimum):
        rel = ">" if strict else ">="
        raise ScenarioError(f"{where}.{key} must be {rel} {minimum}, got {val!r}")
    return v


def _point(data: Mapping[str, Any], key: str, where: str) -> tuple[float, ...]:
    if key not in data:
        raise ScenarioError(f"{where}.{key} is missing (a pair [x, y] or a triple [x, y, z] "
                            "in m is required)")
    val = data[key]
    if not isinstance(val, (list, tuple)) or len(val) not in (2, 3):
        raise ScenarioError(f"{where}.{key} must be a pair [x, y] or a triple [x, y, z] [m], "
                            f"got {val!r}")
    out = []
    for j, c in enumerate(val):
        if isinstance(c, bool) or not isinstance(c, (int, float)) or not math.isfinite(c):
            raise ScenarioError(f"{where}.{key}[{j}] must be a finite number [m], got {c!r}")
        out.append(float(c))
    return tuple(out)


# ----------------------------------------------------------------------------- specs
@dataclass(frozen=True)
class UAVSpec:
    """UAV initial state: position [m] (2 or 3 numbers), heading [rad], constant speed [m/s]
    (> 0) and, in 3-D, flight-path angle [rad] (``climb_deg`` in the file, of magnitude
    < 90 deg)."""

    position: tuple[float, ...]
    heading: float
    speed: float
    flight_path: float = 0.0

    @classmethod
    def from_dict(cls, data: Any, where: str = "uav") -> UAVSpec:
        """Build from the ``[uav]`` table (``position``, ``heading_deg``, ``speed``,
        ``climb_deg``)."""
        d = _table(data, where)
        _check_keys(d, {"position", "heading_deg", "speed", "climb_deg"}, where)
        climb = _number(d, "climb_deg", where, 0.0)
        if abs(climb) >= 90.0:
            raise ScenarioError(f"{where}.climb_deg must lie in (-90, 90) [deg] (the model is "
                                f"singular in vertical flight), got {climb!r}")
        return cls(
            position=_point(d, "position", where),
            heading=math.radians(_number(d, "heading_deg", where, 0.0)),
            speed=_number(d, "speed", where, minimum=0.0, strict=True),
            flight_path=math.radians(climb),
        )

    def to_dict(self) -> dict[str, Any]:
        """The ``[uav]`` table."""
        out = {"position": list(self.position), "heading_deg": math.degrees(self.heading),
               "speed": self.speed}
        if len(self.position) == 3:
            out["climb_deg"] = math.degrees(self.flight_path)
        return out


@dataclass(frozen=True)
class TargetSpec:
    """Target: position [m], heading [rad], speed [m/s] (>= 0), and manoeuvre.

    The heading follows ``sigma_t(t) = sigma_t0 + turn_rate t + A sin(2 pi t / P)``
    (``A = weave_amplitude`` [rad], ``P = weave_period`` [s]; ``P = 0``: no weave).  In 3-D the
    flight-path angle follows ``gamma_t(t) = gamma_t0 + A_v sin(2 pi t / P_v)``
    (``climb_weave_amplitude``, ``climb_weave_period``; ``climb_deg`` in the file sets
    ``gamma_t0``), the velocity being ``speed (cos g cos s, cos g sin s, sin g)``.
    """

    position: tuple[float, ...]
    heading: float
    speed: float
    turn_rate: float = 0.0
    weave_amplitude: float = 0.0
    weave_period: float = 0.0
    flight_path: float = 0.0
    climb_weave_amplitude: float = 0.0
    climb_weave_period: float = 0.0

    @classmethod
    def from_dict(cls, data: Any, where: str = "target") -> TargetSpec:
        """Build from the ``[target]`` table."""
        d = _table(data, where)
        _check_keys(d, {"position", "heading_deg", "speed", "turn_rate_deg",
                        "weave_amplitude_deg", "weave_period", "climb_deg",
                        "climb_weave_amplitude_deg", "climb_weave_period"}, where)
        amp = math.radians(_number(d, "weave_amplitude_deg", where, 0.0))
        period = _number(d, "weave_period", where, 0.0, minimum=0.0)
        if amp != 0.0 and period == 0.0:
            raise ScenarioError(f"{where}.weave_period must be > 0 [s] when "
                                f"weave_amplitude_deg is set, got {period!r}")
        climb = _number(d, "climb_deg", where, 0.0)
        vamp = _number(d, "climb_weave_amplitude_deg", where, 0.0)
        vper = _number(d, "climb_weave_period", where, 0.0, minimum=0.0)
        if vamp != 0.0 and vper == 0.0:
            raise ScenarioError(f"{where}.climb_weave_period must be > 0 [s] when "
                                f"climb_weave_amplitude_deg is set, got {vper!r}")
        if abs(climb) + abs(vamp) >= 90.0:
            raise ScenarioError(f"{where}: |climb_deg| + |climb_weave_amplitude_deg| must be "
                                f"< 90 [deg], got {climb!r} and {vamp!r}")
        return cls(
            position=_point(d, "position", where),
            heading=math.radians(_number(d, "heading_deg", where, 0.0)),
            speed=_number(d, "speed", where, 0.0, minimum=0.0),
            turn_rate=math.radians(_number(d, "turn_rate_deg", where, 0.0)),
            weave_amplitude=amp,
            weave_period=period,
            flight_path=math.radians(climb),
            climb_weave_amplitude=math.radians(vamp),
            climb_weave_period=vper,
        )

    def climb_rate(self, t: float) -> float:
        """``gamma_t_dot(t)`` [rad/s] (3-D)."""
        if self.climb_weave_period > 0.0 and self.climb_weave_amplitude != 0.0:
            w = 2.0 * math.pi / self.climb_weave_period
            return self.climb_weave_amplitude * w * math.cos(w * t)
        return 0.0

    def heading_rate(self, t: float) -> float:
        """``sigma_t_dot(t)`` [rad/s]."""
        if self.weave_period > 0.0 and self.weave_amplitude != 0.0:
            w = 2.0 * math.pi / self.weave_period
            return self.turn_rate + self.weave_amplitude * w * math.cos(w * t)
        return self.turn_rate

    def to_dict(self) -> dict[str, Any]:
        """The ``[target]`` table."""
        out = {"position": list(self.position), "heading_deg": math.degrees(self.heading),
               "speed": self.speed, "turn_rate_deg": math.degrees(self.turn_rate),
               "weave_amplitude_deg": math.degrees(self.weave_amplitude),
               "weave_period": self.weave_period}
        if len(self.position) == 3:
            out.update(climb_deg=math.degrees(self.flight_path),
                       climb_weave_amplitude_deg=math.degrees(self.climb_weave_amplitude),
                       climb_weave_period=self.climb_weave_period)
        return out


@dataclass(frozen=True)
class ObstacleSpec:
    """Circular (spherical in 3-D) obstacle: centre [m], safety radius [m] (> 0), horizontal
    speed [m/s], heading [rad], turn rate [rad/s] and, in 3-D, a constant vertical speed [m/s]
    (velocity ``(speed cos h, speed sin h, vertical_speed)``)."""

    position: tuple[float, ...]
    radius: float
    speed: float = 0.0
    heading: float = 0.0
    turn_rate: float = 0.0
    vertical_speed: float = 0.0

    @classmethod
    def from_dict(cls, data: Any, where: str = "obstacles[0]") -> ObstacleSpec:
        """Build from one ``[[obstacles]]`` entry."""
        d = _table(data, where)
        _check_keys(d, {"position", "radius", "speed", "heading_deg", "turn_rate_deg",
                        "vertical_speed"}, where)
        return cls(
            position=_point(d, "position", where),
            radius=_number(d, "radius", where, minimum=0.0, strict=True),
            speed=_number(d, "speed", where, 0.0, minimum=0.0),
            heading=math.radians(_number(d, "heading_deg", where, 0.0)),
            turn_rate=math.radians(_number(d, "turn_rate_deg", where, 0.0)),
            vertical_speed=_number(d, "vertical_speed", where, 0.0),
        )

    def to_dict(self) -> dict[str, Any]:
        """The ``[[obstacles]]`` entry."""
        out = {"position": list(self.position), "radius": self.radius, "speed": self.speed,
               "heading_deg": math.degrees(self.heading),
               "turn_rate_deg": math.degrees(self.turn_rate)}
        if len(self.position) == 3:
            out["vertical_speed"] = self.vertical_speed
        return out


@dataclass(frozen=True)
class SimulationSpec:
    """Simulation settings.

    Attributes
    ----------
    control_rate : float
        Guidance-law rate [Hz] (zero-order hold between calls); default 100 (the paper's).
    substeps : int
        RK4 steps per control period (>= 1); default 4.
    t_max : float
        Time limit [s]; default 60.
    hit_radius : float
        Range below which the target counts as intercepted [m]; default 1.
    """

    control_rate: float = 100.0
    substeps: int = 4
    t_max: float = 60.0
    hit_radius: float = 1.0

    @classmethod
    def from_dict(cls, data: Any, where: str = "simulation") -> SimulationSpec:
        """Build from the ``[simulation]`` table (every field optional)."""
        d = _table(data, where)
        _check_keys(d, {"control_rate", "substeps", "t_max", "hit_radius"}, where)
        sub = d.get("substeps", 4)
        if isinstance(sub, bool) or not isinstance(sub, int) or sub < 1:
            raise ScenarioError(f"{where}.substeps must be an integer >= 1, got {sub!r}")
        rate = _number(d, "control_rate", where, 100.0, minimum=0.0, strict=True)
        t_max = _number(d, "t_max", where, 60.0, minimum=0.0, strict=True)
        if rate * t_max < 1.0:  # one control period would fly past t_max
            raise ScenarioError(f"{where}: control_rate = {rate:g} Hz gives a control period "
                                f"of {1 / rate:.3g} s, longer than t_max = {t_max:g} s; need "
                                "control_rate * t_max >= 1")
        if not rate * t_max * sub <= MAX_STEPS:
            raise ScenarioError(f"{where}: t_max * control_rate * substeps = {t_max:g} s * "
                                f"{rate:g} Hz * {sub} is {rate * t_max * sub:.3g} RK4 steps; "
                                f"at most {MAX_STEPS:,} fit in memory and time")
        return cls(control_rate=rate, substeps=sub, t_max=t_max,
                   hit_radius=_number(d, "hit_radius", where, 1.0, minimum=0.0, strict=True))

    def to_dict(self) -> dict[str, Any]:
        """The ``[simulation]`` table."""
        return {"control_rate": self.control_rate, "substeps": self.substeps,
                "t_max": self.t_max, "hit_radius": self.hit_radius}


@dataclass(frozen=True)
class SweepSpec:
    """A parameter sweep: law ``law`` run once per value of ``parameter``."""

    parameter: str
    values: tuple[float, ...]
    law: str = "pn+edsm"

    @classmethod
    def from_dict(cls, data: Any, where: str = "sweep") -> SweepSpec:
        """Build from the ``[sweep]`` table (``parameter``, ``values``, ``law``)."""
        d = _table(data, where)
        _check_keys(d, {"parameter", "values", "law"}, where)
        par = d.get("parameter")
        if par not in _SWEEP_PARAMETERS:
            raise ScenarioError(f"{where}.parameter must be one of {_SWEEP_PARAMETERS}, "
                                f"got {par!r}")
        vals = d.get("values")
        if not isinstance(vals, list) or not vals:
            raise ScenarioError(f"{where}.values must be a non-empty list of numbers, "
                                f"got {vals!r}")
        out = []
        for j, v in enumerate(vals):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ScenarioError(f"{where}.values[{j}] must be a finite number, got {v!r}")
            out.append(float(v))
        law = d.get("law", "pn+edsm")
        if law not in LAW_NAMES:
            raise ScenarioError(f"{where}.law must be one of {LAW_NAMES}, got {law!r}")
        return cls(parameter=str(par), values=tuple(out), law=str(law))

    def to_dict(self) -> dict[str, Any]:
        """The ``[sweep]`` table."""
        return {"parameter": self.parameter, "values": list(self.values), "law": self.law}


class LawParameters(Mapping[str, Any]):
    """Read-only, hashable and picklable mapping of default law parameters."""

    __slots__ = ("_data",)

    def __init__(self, data: Mapping[str, Any] | None = None) -> None:
        self._data = dict(data or {})

    def __getitem__(self, key: str) -> Any:
        return self._data[key]

    def __iter__(self) -> Iterator[str]:
        return iter(self._data)

    def __len__(self) -> int:
        return len(self._data)

    def __hash__(self) -> int:
        return hash(tuple(sorted(self._data.items())))

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Mapping) and dict(self._data) == dict(other)

    def __repr__(self) -> str:
        return f"LawParameters({self._data!r})"

    def __reduce__(self) -> tuple[Any, ...]:
        return (LawParameters, (self._data,))


def _guidance(data: Any, where: str = "guidance") -> LawParameters:
    d = _table(data, where)
    _check_keys(d, set(_GUIDANCE_KEYS), where)
    out: dict[str, Any] = {}
    for key, val in d.items():
        kind = _GUIDANCE_KEYS[key]
        if kind is str:
            if not isinstance(val, str):
                raise ScenarioError(f"{where}.{key} must be a string, got {val!r}")
            if key == "xi_form":
                if val not in XI_FORMS:
                    raise ScenarioError(f"{where}.xi_form must be one of {XI_FORMS}, "
                                        f"got {val!r}")
            out[key] = val
        elif kind is int:
            if isinstance(val, bool) or not isinstance(val, int) or val < 1:
                raise ScenarioError(f"{where}.{key} must be an integer >= 1, got {val!r}")
            out[key] = val
        elif key == "n_max" and isinstance(val, float) and val == math.inf:
            out[key] = math.inf
        else:
            out[key] = _number(d, key, where, minimum=0.0, strict=key not in ("alpha",))
    return LawParameters(out)


@dataclass(frozen=True)
class GuidanceScenario:
    """A guidance engagement.

    Attributes
    ----------
    name : str
        Short name.
    description : str
        One line saying what the scenario is.
    uav : UAVSpec
    target : TargetSpec
    obstacles : tuple of ObstacleSpec
    guidance : Mapping[str, Any]
        Default law parameters (``N``, ``k`` [1/s], ``alpha`` [m], ``tau`` [-] (``[s/m]`` with
        ``xi_form = "exp"``), ``xi_form``, ``m``, ``g_min``, ``side``, ``n_max`` [g], ``gamma``
        [1/s], ``slack_weight``); read-only.
    simulation : SimulationSpec
    sweep : SweepSpec or None
    notes : str
        Provenance of the values (our design values; the paper's tables are lost).
    """

    name: str
    description: str
    uav: UAVSpec
    target: TargetSpec
    obstacles: tuple[ObstacleSpec, ...]
    guidance: Mapping[str, Any] = field(default_factory=LawParameters)
    simulation: SimulationSpec = field(default_factory=SimulationSpec)
    sweep: SweepSpec | None = None
    notes: str = ""

    def __post_init__(self) -> None:
        if not isinstance(self.guidance, LawParameters):
            object.__setattr__(self, "guidance", _guidance(dict(self.guidance)))
        object.__setattr__(self, "obstacles", tuple(self.obstacles))
        dim = len(self.uav.position)
        if dim not in (2, 3):
            raise ScenarioError(f"uav.position must have 2 or 3 components, got {dim}")
        for where, pos in (("target", self.target.position),
                           *((f"obstacles[{j}]", o.position)
                             for j, o in enumerate(self.obstacles))):
            if len(pos) != dim:
                want = "a pair [x, y]" if dim == 2 else "a triple [x, y, z]"
                raise ScenarioError(f"{where}.position must be {want} [m] like uav.position "
                                    f"(every position 2-D or every one 3-D), got {len(pos)} "
                                    "components")
        if dim == 2:
            planar_bad = [name for name, val in (
                ("uav.climb_deg", self.uav.flight_path),
                ("target.climb_deg", self.target.flight_path),
                ("target.climb_weave_amplitude_deg", self.target.climb_weave_amplitude),
                *((f"obstacles[{j}].vertical_speed", o.vertical_speed)
                  for j, o in enumerate(self.obstacles))) if val != 0.0]
            if planar_bad:
                raise ScenarioError(f"{planar_bad} are 3-D fields; give [x, y, z] positions "
                                    "to use them")

    @property
    def dim(self) -> int:
        """Dimension of the engagement: 2 (planar) or 3, from the positions' length."""
        return len(self.uav.position)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], name: str | None = None) -> GuidanceScenario:
        """Build from a dict of the TOML schema; errors name the offending field.

        Raises
        ------
        ScenarioError
            A field is missing, unknown, of the wrong type, non-finite or out of range.
        """
        d = _table(data, "scenario")
        _check_keys(d, {"kind", "name", "description", "notes", "uav", "target", "obstacles",
                        "guidance", "simulation", "sweep"}, "scenario")
        if d.get("kind", "uav") != "uav":
            raise ScenarioError(f"scenario.kind must be 'uav' for a guidance scenario, "
                                f"got {d.get('kind')!r}")
        for key in ("uav", "target"):
            if key not in d:
                raise ScenarioError(f"scenario.{key} is missing (a [{key}] table is required)")
        obs = d.get("obstacles", [])
        if not isinstance(obs, list):
            raise ScenarioError(f"obstacles must be a list of tables ([[obstacles]]), "
                                f"got {type(obs).__name__}")
        nm = d.get("name", name if name is not None else "custom")
        for key, val in (("name", nm), ("description", d.get("description", "")),
                         ("notes", d.get("notes", ""))):
            if not isinstance(val, str):
                raise ScenarioError(f"scenario.{key} must be a string, got {val!r}")
        return cls(
            name=str(nm),
            description=str(d.get("description", "")),
            uav=UAVSpec.from_dict(d["uav"]),
            target=TargetSpec.from_dict(d["target"]),
            obstacles=tuple(ObstacleSpec.from_dict(o, f"obstacles[{j}]")
                            for j, o in enumerate(obs)),
            guidance=_guidance(d.get("guidance", {})),
            simulation=SimulationSpec.from_dict(d.get("simulation", {})),
            sweep=SweepSpec.from_dict(d["sweep"]) if "sweep" in d else None,
            notes=str(d.get("notes", "")),
        )

    def to_dict(self) -> dict[str, Any]:
        """The scenario as a dict of the TOML schema (round-trips through :meth:`from_dict`)."""
        out: dict[str, Any] = {
            "kind": "uav", "name": self.name, "description": self.description, "notes": self.notes,
            "uav": self.uav.to_dict(), "target": self.target.to_dict(),
            "obstacles": [o.to_dict() for o in self.obstacles],
            "guidance": dict(self.guidance), "simulation": self.simulation.to_dict(),
        }
        if self.sweep is not None:
            out["sweep"] = self.sweep.to_dict()
        return out

    def with_guidance(self, **params: Any) -> GuidanceScenario:
        """A copy with some default law parameters replaced (validated)."""
        merged = dict(self.guidance)
        merged.update(params)
        return replace(self, guidance=_guidance(merged))

    def with_simulation(self, **settings: Any) -> GuidanceScenario:
        """A copy with some simulation settings replaced (validated)."""
        merged = self.simulation.to_dict()
        merged.update(settings)
        return replace(self, simulation=SimulationSpec.from_dict(merged))


def list_scenarios() -> list[str]:
    """Names of the built-in guidance scenarios, sorted."""
    return sorted(p.stem for p in scenario_dir().glob("*.toml"))


def load_scenario(name_or_path: str | Path) -> GuidanceScenario:
    """Load a built-in scenario by name or a TOML file by path.

    Raises
    ------
    ScenarioError
        Unknown name, unreadable file, TOML syntax error, or a bad field (named).
    """
    text = str(name_or_path)
    path = Path(text)
    if not (path.suffix == ".toml" or path.exists()):
        path = scenario_dir() / f"{text}.toml"
        if not path.is_file():
            raise ScenarioError(f"unknown guidance scenario {text!r}; built-in ones are "
                                f"{list_scenarios()} (or give a path to a .toml file)")
    try:
        with open(path, "rb") as fh:
            data = tomllib.load(fh)
    except OSError as exc:
        raise ScenarioError(f"cannot read scenario file {str(path)!r}: {exc}") from exc
    except (tomllib.TOMLDecodeError, ValueError) as exc:  # also bad UTF-8, over-long integers
        raise ScenarioError(f"scenario file {str(path)!r} is not valid TOML: {exc}") from None
    try:
        return GuidanceScenario.from_dict(data, name=path.stem)
    except ScenarioError as exc:
        raise ScenarioError(f"{path.name}: {exc}") from exc
