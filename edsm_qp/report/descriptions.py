"""What the report says about each scenario and method: one line each, from the registries.

:func:`scenario_description` reads a built-in scenario's record (any kind: the kind's
``builtins`` / ``listing`` in :data:`edsm_qp.compare.kinds.KINDS`) and states its dynamics,
obstacles, limits, goal tolerance and horizon, from whatever of those fields the record has;
:func:`method_description` is the method registry's description.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from ..compare.kinds import KINDS, resolve
from ..compare.methods import METHODS

__all__ = ["method_description", "scenario_description"]


def _record(kind: str, name: str) -> Any:
    """The built-in record of scenario ``name`` (a guidance scenario given by its name is
    loaded), or ``None`` for a user scenario / a kind that cannot be read."""
    spec = KINDS.get(kind)
    if spec is None:
        return None
    try:
        ref = resolve(spec.builtins)().get(name)
        if isinstance(ref, str):
            from ..guidance import load_scenario

            ref = load_scenario(ref)
    except Exception:  # noqa: BLE001 -- a description is optional: never fail the report
        return None
    return ref


def _listing(kind: str) -> dict[str, str]:
    spec = KINDS.get(kind)
    if spec is None:
        return {}
    try:
        return dict(resolve(spec.listing)())
    except Exception:  # noqa: BLE001 -- a description is optional
        return {}


def _system(sys_spec: Mapping[str, Any] | None) -> str:
    if not sys_spec:
        return ""
    t = str(sys_spec.get("type", ""))
    if t == "second-order":
        return "second-order (double integrator: the upper part ẋ_U = velocity is fixed)"
    if t == "linear":
        return "first-order linear attractor ẋ = A (x − x*)"
    return t


def _limits(flt: Mapping[str, Any] | None) -> str:
    if not flt:
        return ""
    parts = []
    if flt.get("input_limits") is not None:
        lo, hi = flt["input_limits"]
        parts.append(f"input limit u ∈ [{lo:g}, {hi:g}]")
    if flt.get("rate_limit") is not None:
        parts.append(f"rate limit {float(flt['rate_limit']):g}/s")
    if flt.get("gamma") is not None:
        parts.append(f"CBF rate γ = {float(flt['gamma']):g} 1/s")
    return ", ".join(parts)


def scenario_description(kind: str, name: str) -> str:
    """One paragraph on scenario ``name`` of ``kind``: its description, dynamics, obstacles,
    limits, tolerances and horizon (whatever its record holds); a user scenario says so."""
    desc = _listing(kind).get(name, "")
    rec = _record(kind, name)
    facts: list[str] = []
    if rec is None:
        return (desc or "a scenario file of the user") + "."
    desc = desc or str(getattr(rec, "description", ""))
    dim = getattr(rec, "dim", None)
    if dim and not getattr(rec, "vehicle", None):
        facts.append(f"{dim}-D")
    system = _system(getattr(rec, "system", None)) if kind != "multirotor" else ""
    if system:
        facts.append(system)
    vehicle = getattr(rec, "vehicle", None)
    if vehicle:
        facts.append(f"vehicle {vehicle} (radius {getattr(rec, 'radius', '?')} m)")
    obstacles = getattr(rec, "obstacles", ())
    random = getattr(rec, "random", None)
    if obstacles:
        facts.append(f"{len(obstacles)} obstacle{'s' if len(obstacles) != 1 else ''}")
    elif random:
        facts.append("obstacles drawn per seed")
    x0 = getattr(rec, "x0", ())
    if x0:
        facts.append(f"{len(x0)} start{'s' if len(x0) != 1 else ''}")
    elif isinstance(random, Mapping) and random.get("n_starts"):
        facts.append(f"{random['n_starts']} start{'s' if random['n_starts'] != 1 else ''} "
                     "per seed")
    limits = _limits(getattr(rec, "filter", None))
    if limits:
        facts.append(limits)
    guidance = getattr(rec, "guidance", None)
    if isinstance(guidance, Mapping) and guidance.get("n_max") is not None:
        facts.append(f"overload limit n_max = {float(guidance['n_max']):g} g")
    sim = getattr(rec, "simulation", None)
    if sim is not None and getattr(sim, "hit_radius", None) is not None:
        facts.append(f"intercept within {float(sim.hit_radius):g} m")
    if getattr(rec, "goal_tol", None) is not None:
        unit = "m" if kind in ("multirotor", "uav") else "state units"
        facts.append(f"goal tolerance {float(rec.goal_tol):g} {unit}")
    horizon = getattr(rec, "t_final", None)
    if horizon is None and sim is not None:
        horizon = getattr(sim, "t_max", None)
    if horizon is not None:
        dt = getattr(rec, "dt", None)
        if dt is None and sim is not None and getattr(sim, "control_rate", None):
            dt = 1.0 / float(sim.control_rate)
        facts.append(f"horizon {float(horizon):g} s" + (f", step {float(dt):g} s" if dt else ""))
    return f"{desc[:1].upper()}{desc[1:]}" + (f" — {'; '.join(facts)}." if facts else ".")


def method_description(name: str) -> str:
    """The method registry's one-line description of ``name`` (``""`` if unknown)."""
    m = METHODS.get(name)
    return m.description if m is not None else ""
