"""UAV guidance scenarios of the comparison (scenario kind ``"uav"``).

The scenarios are :mod:`edsm_qp.guidance`'s (built-in TOML files or a file with ``[uav]`` and
``[target]`` tables); a task carries the scenario's name or resolved path, and the guidance
module loads it where the task runs.  The functions here are the ``"uav"`` record's of
:mod:`edsm_qp.compare.kinds`.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from .metrics import trace_indices

__all__ = [
    "builtin_uav_scenarios",
    "default_uav_scenarios",
    "is_sweep_setup",
    "load_uav_scenario",
    "run_uav",
    "uav_files",
    "uav_listing",
    "uav_scenario_names",
]


def uav_scenario_names() -> list[str]:
    """Names of the built-in UAV guidance scenarios (empty when :mod:`edsm_qp.guidance` is
    unavailable)."""
    try:
        from ..guidance import list_scenarios
    except ImportError:
        return []
    names = list_scenarios()
    return [n if isinstance(n, str) else str(getattr(n, "name", n)) for n in names]


def builtin_uav_scenarios() -> dict[str, str]:
    """The built-in UAV scenarios: name -> name (the name is the task's scenario reference)."""
    return {n: n for n in uav_scenario_names()}


def is_sweep_setup(name: str) -> bool:
    """A built-in UAV scenario with a ``[sweep]`` table (a set-up for ``edsm-qp sweep``)."""
    from ..guidance import load_scenario

    return load_scenario(name).sweep is not None


def default_uav_scenarios() -> list[str]:
    """The built-in UAV scenarios, paper cases first, without the sweep set-ups
    (``tau-sweep``, ``alpha-sweep``: run them with ``edsm-qp sweep``)."""
    return sorted((n for n in uav_scenario_names() if not is_sweep_setup(n)),
                  key=lambda n: (not n.startswith("paper-"), n))


def load_uav_scenario(path: str | Path) -> str:
    """Validate a UAV scenario file now (in the caller's process); return its resolved path.

    Raises
    ------
    ScenarioError
        For a malformed file (from :func:`edsm_qp.guidance.load_scenario`).
    """
    from ..guidance import load_scenario

    load_scenario(str(path))
    return str(Path(path).resolve())


def uav_listing() -> list[tuple[str, str]]:
    """``(name, description)`` of each built-in UAV scenario (a broken one is listed)."""
    lines = []
    for name in uav_scenario_names():
        desc = ""
        try:
            from ..guidance import load_scenario

            sc = load_scenario(name)
            desc = str(getattr(sc, "description", "") or "")
        except Exception:  # a broken built-in is listed, not fatal
            desc = "(could not be loaded)"
        lines.append((name, desc))
    return lines


def uav_files() -> dict[str, Path]:
    """Built-in UAV scenario name -> its TOML file."""
    names = uav_scenario_names()
    if not names:
        return {}
    from ..guidance.scenarios import scenario_dir

    return {name: scenario_dir() / f"{name}.toml" for name in names}


def _metric(metrics: Any, *names: str) -> Any:
    for name in names:
        if isinstance(metrics, Mapping) and name in metrics:
            return metrics[name]
        if hasattr(metrics, name):
            return getattr(metrics, name)
    return None


def run_uav(task: Any, row: dict[str, Any]) -> dict[str, Any] | None:
    """Fly ``task.method`` (a guidance law) on the UAV scenario ``task.scenario`` (its name or
    TOML path) with :func:`edsm_qp.guidance.simulate`; fill ``row``; return the trace (or
    ``None``)."""
    from ..guidance import G0, load_scenario, make_law, simulate

    scen = load_scenario(str(task.scenario))
    law = make_law(task.method, scen, **dict(task.params))
    res = simulate(scen, law)
    m = res.metrics
    clear = np.atleast_1d(np.asarray(_metric(m, "min_clearance"), dtype=float))
    row["n_traj"] = 1
    row["min_clearance"] = float(np.min(clear)) if clear.size else None
    row["clearance_measure"] = "distance" if clear.size else None
    collided = _metric(m, "collided")
    if collided is None:
        collided = clear.size > 0 and float(np.min(clear)) < 0.0
    row["collisions"] = int(bool(collided))
    row["collision_free"] = 1.0 - row["collisions"]
    for key in ("intercepted", "intercept_time", "miss_distance", "peak_overload_g", "effort",
                "path_length"):
        row[key] = _metric(m, key)
    if "qp" in task.method:
        row["solver_failures"] = _metric(m, "solver_failures")
        row["max_slack"] = _metric(m, "max_slack")
    n_max = dict(getattr(scen, "guidance", {}) or {}).get("n_max")
    if n_max is not None and row["peak_overload_g"] is not None:
        row["limit_violation"] = float(row["peak_overload_g"]) / float(n_max)
    row["t_median_us"] = _us(_metric(m, "compute_time_median", "compute_median", "t_median"))
    row["t_p95_us"] = _us(_metric(m, "compute_time_p95", "compute_p95", "t_p95"))
    row["t_p99_us"] = _us(_metric(m, "compute_time_p99", "compute_p99", "t_p99"))
    row["t_max_us"] = _us(_metric(m, "compute_time_max", "compute_max", "t_max"))
    row["calls"] = int(np.asarray(res.t).shape[0])
    if row["intercepted"] is not None:
        row["intercepted"] = bool(row["intercepted"])
    if not task.trace:
        return None
    radii = _metric(scen, "obstacle_radii", "radii")
    if radii is None:
        obs = _metric(scen, "obstacles")
        radii = [float(_metric(o, "radius", "safety_radius") or 0.0) for o in (obs or [])]
    k = trace_indices(len(res.t))
    accel = np.asarray(res.accel, dtype=float).reshape(len(res.t), -1)
    dist = np.asarray(res.obstacle_distance, dtype=float)
    r = np.asarray(radii, dtype=float).reshape(1, -1) if len(radii) else np.zeros((1, 0))
    clearance = (dist - r).min(axis=1) if dist.size else np.full(len(res.t), np.inf)
    return {
        "kind": "uav",
        "scenario": task.scenario_name,
        "method": task.method,
        "radii": [float(a) for a in np.ravel(r)],
        "t": np.asarray(res.t)[k],
        "uav": np.asarray(res.uav)[k],
        "target": np.asarray(res.target)[k],
        "obstacles_xy": np.asarray(res.obstacles)[k],
        "clearance": clearance[k],
        # |a|: the planar |a|, the norm of the two normal components in 3-D
        "overload_g": np.sqrt(np.sum(accel * accel, axis=1))[k] / G0,
        "dim": int(np.asarray(res.uav).shape[-1]),
    }


def _us(seconds: Any) -> float | None:
    return None if seconds is None else float(seconds) * 1e6
