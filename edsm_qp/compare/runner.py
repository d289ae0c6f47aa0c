r"""Running the comparison: tasks, one run per task, incremental result files.

A :class:`Task` is one method on one scenario with one seed (and one parameter point of a
sweep).  :func:`run_task` runs it and returns a tidy row (see
:mod:`edsm_qp.compare.metrics`) and, on request, a small trace for the plots.  Tasks are plain
picklable data, so :func:`edsm_qp.distributed.run_tasks` can ship them to dask workers; a task
gives the same row wherever it runs (timing columns aside).

DS methods are integrated with :func:`edsm_qp.simulate.simulate_rk4` (fixed-step RK4, the
scenario's step) — the same integrator and step for every method.  The method's step function
is evaluated at every RK4 stage and each evaluation is timed with :func:`time.perf_counter`;
that is where the per-call compute times come from.  Upper-part and limit violations are taken
over every evaluation; effort over the first-stage values (the trajectory's ``xdot``).
"""

from __future__ import annotations

import csv
import dataclasses
import hashlib
import io
import json
import math
import os
import threading
import time
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError, ScenarioError
from ..obstacles import ExpandedObstacle, Sphere
from .kinds import KINDS, get_kind, resolve
from .methods import DS_METHOD_PARAMS, build_ds_step, get_method, methods_for
from .metrics import (
    COLLISION_TOL,
    COLUMNS,
    TIMING_COLUMNS,
    TRACE_POINTS,
    clearance_history,
    timing_stats,
    trace_indices,
)
from .scenarios import DSScenario, tomllib

__all__ = [
    "ROW_KEYS",
    "SIGNATURE_LABELS",
    "TEXT_COLUMNS",
    "TRACE_POINTS",
    "ResultWriter",
    "Task",
    "atomic_write_text",
    "compare_tasks",
    "is_finished",
    "read_json_file",
    "read_results",
    "resolve_scenario",
    "resume_rows",
    "row_key",
    "run_ds",
    "run_signature",
    "run_task",
    "scenario_digest",
    "scenario_kind",
    "sweep_tasks",
    "task_key",
]

#: Slack above this counts as a violated QP row [rate units] (FilterResult.violated is used
#: when present).
SLACK_TOL = 1e-6


@dataclass(frozen=True)
class Task:
    """One unit of work: ``method`` on ``scenario`` with ``seed`` and ``params``.

    Attributes
    ----------
    index
        Position in the task list (rows are returned and written in this order).
    method
        Registry name.
    scenario
        A :class:`DSScenario`, or for a UAV scenario its built-in name or TOML path.
    seed
        Seed of the scenario's randomness (random fields); deterministic scenarios ignore it.
    params
        Method parameters as sorted ``(name, value)`` pairs.
    trace
        Also return a trace (trajectories, clearance and input histories) for the report.
    """

    index: int
    method: str
    scenario: DSScenario | str | Any
    seed: int = 0
    params: tuple[tuple[str, Any], ...] = ()
    trace: bool = False

    @property
    def scenario_name(self) -> str:
        """Name of the scenario."""
        if isinstance(self.scenario, str):
            return _uav_name(self.scenario)
        return str(self.scenario.name)


# -- scenarios -----------------------------------------------------------------------------
def _uav_name(ref: str) -> str:
    return Path(ref).stem if ref.endswith(".toml") else ref


def scenario_kind(ref: DSScenario | str | Any) -> str:
    """``"ds"``, ``"uav"`` or ``"multirotor"`` for a resolved scenario reference."""
    if isinstance(ref, DSScenario):
        return "ds"
    return "uav" if isinstance(ref, str) else str(getattr(ref, "kind", "uav"))


def resolve_scenario(name_or_path: str) -> DSScenario | str | Any:
    """Resolve a built-in name or a TOML path to a scenario reference.

    Returns a :class:`DSScenario` for DS scenarios, the name / path string of a UAV scenario
    (loaded by :mod:`edsm_qp.guidance` where it runs), or a
    :class:`~edsm_qp.compare.multirotor.MultirotorScenario`: each kind's built-ins and loader
    are those of its record in :data:`~edsm_qp.compare.kinds.KINDS`.

    Raises
    ------
    ScenarioError
        Unknown name, missing file, or malformed TOML (the message says which).
    """
    known: list[str] = []
    for kind in KINDS.values():
        builtins = resolve(kind.builtins)()
        if name_or_path in builtins:
            return _ready(kind.name, builtins[name_or_path])
        known += list(builtins)
    if name_or_path.endswith(".toml") or os.sep in name_or_path:
        path = Path(name_or_path)
        if not path.is_file():
            raise ScenarioError(f"scenario file not found: {name_or_path!r}")
        try:
            data = tomllib.loads(path.read_text(encoding="utf-8"))
        except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
            raise ScenarioError(
                f"scenario file {name_or_path!r} is not valid TOML: {exc}"
            ) from None
        # a guidance scenario has [uav] and [target] tables (edsm_qp.guidance schema)
        kind_name = data.get("kind", "uav" if "uav" in data and "target" in data else "ds")
        if kind_name in KINDS:
            return _ready(kind_name, resolve(KINDS[kind_name].load)(path))
        names = [f"'{k}'" for k in KINDS]
        raise ScenarioError(
            f"scenario file {name_or_path!r}: kind must be {', '.join(names[:-1])} or "
            f"{names[-1]}, got {kind_name!r}"
        )
    raise ScenarioError(
        f"unknown scenario {name_or_path!r}; expected a TOML file or one of {', '.join(known)}"
    )


def _ready(kind: str, ref: Any) -> Any:
    """``ref`` once the kind's optional dependency is checked (see ``ScenarioKind.ready``)."""
    ready = KINDS[kind].ready
    return resolve(ready)(ref) if ready else ref


def default_scenarios() -> list[DSScenario | str | Any]:
    """Every built-in scenario: the DS ones, the UAV ones (paper cases first), the multirotor ones.

    The multirotor scenarios (rotorpy) are included when rotorpy is installed (the ``sim``
    extra); name them with ``--scenario`` to get the install hint otherwise.

    UAV scenarios with a ``[sweep]`` table (``tau-sweep``, ``alpha-sweep``) are left out: one
    row at their default parameters says nothing about the sweep they name; run them with
    ``edsm-qp sweep`` (or name them with ``--scenario`` to get that one row).
    """
    out: list[DSScenario | str | Any] = []
    for kind in KINDS.values():
        out.extend(resolve(kind.defaults)())
    return out


# -- task lists ----------------------------------------------------------------------------
def compare_tasks(
    scenarios: Sequence[DSScenario | str],
    methods: Sequence[str] | None = None,
    seeds: int = 1,
    trace: bool = True,
    multirotor_seeds: int | None = None,
) -> list[Task]:
    """Tasks of a comparison: every scenario × applicable method × seed.

    Deterministic scenarios run seed 0 only; random fields run seeds ``0 .. seeds-1``,
    multirotor scenarios (kinds with ``separate_seeds``) ``0 .. multirotor_seeds-1`` (default
    ``seeds``).
    A trace is kept for seed 0 when ``trace`` is true.
    """
    if seeds < 1:
        raise InputError(f"seeds must be >= 1, got {seeds}")
    if multirotor_seeds is not None and multirotor_seeds < 1:
        raise InputError(f"multirotor_seeds must be >= 1, got {multirotor_seeds}")
    for m in methods or ():
        get_method(m)
    tasks: list[Task] = []
    for scen in scenarios:
        kind = scenario_kind(scen)
        names = [m.name for m in methods_for(kind) if methods is None or m.name in methods]
        random = not isinstance(scen, str) and bool(scen.is_random)
        n_seeds = seeds
        if get_kind(kind).separate_seeds and multirotor_seeds is not None:
            n_seeds = multirotor_seeds
        for name in names:
            for seed in range(n_seeds if random else 1):
                tasks.append(Task(len(tasks), name, scen, seed, (), trace and seed == 0))
    return tasks


def sweep_tasks(
    scenario: DSScenario | str,
    method: str,
    grid: Mapping[str, Sequence[float]],
    seeds: int = 1,
) -> list[Task]:
    """Tasks of a parameter sweep: the Cartesian product of ``grid`` × seeds.

    Parameters
    ----------
    scenario
        Resolved scenario reference.
    method
        One method applicable to the scenario.
    grid
        Parameter name -> values (see :mod:`edsm_qp.compare.methods` for names and units).
    seeds
        Seeds per grid point (deterministic scenarios: 1).
    """
    m = get_method(method)
    if method not in {x.name for x in methods_for(scenario_kind(scenario))}:
        raise InputError(
            f"method {method!r} does not apply to {scenario_kind(scenario).upper()} scenarios; "
            f"expected one of {', '.join(x.name for x in methods_for(scenario_kind(scenario)))}"
        )
    if seeds < 1:
        raise InputError(f"seeds must be >= 1, got {seeds}")
    _check_params(method, m.kind, grid)
    _check_values(method, m.kind, scenario, grid)
    names = sorted(grid)
    random = not isinstance(scenario, str) and bool(scenario.is_random)
    points: list[tuple[tuple[str, Any], ...]] = [()]
    for name in names:
        points = [p + ((name, float(v)),) for p in points for v in grid[name]]
    tasks: list[Task] = []
    for p in points:
        for seed in range(seeds if random else 1):
            tasks.append(Task(len(tasks), method, scenario, seed, p, False))
    return tasks


def _check_params(method: str, kind: str, params: Iterable[str]) -> None:
    """Reject parameter names the method does not take (before anything runs)."""
    if kind == "ds":
        accepted: Sequence[str] = DS_METHOD_PARAMS.get(method, ())
    else:
        from ..guidance import law_parameters

        accepted = tuple(law_parameters(method))
    unknown = sorted(set(params) - set(accepted))
    if unknown:
        raise InputError(
            f"method {method!r} has no parameter(s) {unknown}; it accepts "
            f"{', '.join(accepted) or 'none'}"
        )


def _check_values(
    method: str, kind: str, scenario: Any, grid: Mapping[str, Sequence[Any]]
) -> None:
    """Build the method once per swept value, so a bad value fails before anything runs."""
    for name, values in grid.items():
        for v in values:
            try:
                if kind == "ds":
                    real = scenario.realize(0)
                    build_ds_step(method, scenario, real, {name: float(v)})
                else:
                    from ..guidance import load_scenario, make_law

                    make_law(method, load_scenario(scenario), **{name: float(v)})
            except (InputError, ValueError, TypeError) as exc:
                raise InputError(f"--param {name}={v!r} is not valid for {method!r}: {exc}") \
                    from None


# -- running one task ------------------------------------------------------------------------
def _empty_row(task: Task) -> dict[str, Any]:
    row: dict[str, Any] = dict.fromkeys(COLUMNS)
    row.update(
        kind=scenario_kind(task.scenario),
        scenario=task.scenario_name,
        method=task.method,
        seed=task.seed,
        params=dict(task.params),
        status="ok",
    )
    return row


def run_task(task: Task) -> tuple[dict[str, Any], dict[str, Any] | None]:
    """Run one task; return its row and (if ``task.trace``) its trace.

    A failure inside a method is reported in the row's ``status`` (``"error: ..."``), never
    raised, so one bad combination does not stop a comparison.
    """
    start = time.perf_counter()
    row = _empty_row(task)
    trace: dict[str, Any] | None = None
    try:
        trace = resolve(get_kind(str(row["kind"])).run)(task, row)
    except KeyboardInterrupt:
        raise
    except Exception as exc:  # reported as a status, see docstring
        row["status"] = f"error: {type(exc).__name__}: {exc}".replace("\n", " ")[:300]
        trace = None
    row["wall_s"] = time.perf_counter() - start
    return _clean(row), trace


def _clean(row: dict[str, Any]) -> dict[str, Any]:
    """Plain Python scalars; NaN/inf become None (no NaN leaks into the files)."""
    out: dict[str, Any] = {}
    for k, v in row.items():
        if isinstance(v, (np.bool_, bool)):
            v = bool(v)
        elif isinstance(v, (np.integer,)):
            v = int(v)
        elif isinstance(v, (np.floating, float)):
            v = float(v) if math.isfinite(float(v)) else None
        out[k] = v
    return out


class _Recorder:
    """Wraps a DS step: times each call and records what the metrics need."""

    def __init__(self, step: Any, f: Any) -> None:
        self.step = step
        self.f = f
        self.times: list[float] = []
        self.t: list[float] = []
        self.x: list[np.ndarray] = []
        self.z: list[np.ndarray] = []
        self.fx: list[np.ndarray] = []
        self.info: list[Any] = []

    def __call__(self, x: np.ndarray, t: float = 0.0) -> np.ndarray:
        t0 = time.perf_counter()
        z, info = self.step(x, t)
        self.times.append(time.perf_counter() - t0)
        x = np.array(x, dtype=float)
        self.t.append(float(t))
        self.x.append(x)
        self.z.append(np.array(z, dtype=float))
        self.fx.append(np.asarray(self.f(x, t), dtype=float))
        self.info.append(info)
        return z


def run_ds(task: Task, row: dict[str, Any]) -> dict[str, Any] | None:
    """Integrate ``task.method`` on the DS scenario ``task.scenario`` from every start of its
    seed (:func:`~edsm_qp.simulate.simulate_rk4`, the scenario's step); fill ``row``; return
    the trace (or ``None``).

    Raises
    ------
    InputError
        If the task's scenario is not a :class:`DSScenario`.
    """
    from ..simulate import simulate_rk4

    scen = task.scenario
    if not isinstance(scen, DSScenario):
        raise InputError(f"run_ds needs a DS scenario, got {type(scen).__name__}")
    real = scen.realize(task.seed)
    params = dict(task.params)
    upper = list(real.upper)
    n = scen.dim
    lower = [j for j in range(n) if j not in upper]
    dp = len(upper)
    limits = scen.filter.get("input_limits")
    rate = scen.filter.get("rate_limit")
    times: list[float] = []
    per: list[dict[str, Any]] = []
    traces: list[dict[str, Any]] = []
    failures = violated = 0
    max_slack = 0.0
    statuses: list[str] = []
    any_qp = False
    for x0 in real.x0:
        step = build_ds_step(task.method, scen, real, params)
        rec = _Recorder(step, real.system)
        traj = simulate_rk4(rec, x0, scen.t_final, scen.dt)
        t = np.asarray(traj.t, dtype=float)
        X = np.asarray(traj.x, dtype=float)
        Z = np.array(rec.z)
        F = np.array(rec.fx)
        V = np.asarray(traj.xdot, dtype=float)[:-1]
        times.extend(rec.times)
        if traj.status != "completed":
            statuses.append(traj.status)
        p: dict[str, Any] = {}
        if real.obstacles:
            H, C = clearance_history(real.obstacles, t, X)
            p["collided"] = bool(np.min(C) < -COLLISION_TOL)
            p["min_clearance"] = float(np.min(C))
            cmin = C.min(axis=1)
        else:
            p["collided"], p["min_clearance"], cmin = False, math.inf, np.full(t.shape, np.inf)
        if upper:
            v = np.max(np.abs(Z[:, upper] - F[:, upper]), axis=1)
            p["upper_violation"] = float(np.max(v))
            # integrated effect along the trajectory: int |xdot_U - f_U(x)| dt
            Ft = np.array([real.system(xk, tk) for xk, tk in zip(X[:-1], t[:-1], strict=True)])
            vk = np.max(np.abs(V[:, upper] - Ft[:, upper]), axis=1)
            p["upper_violation_int"] = float(np.sum(vk) * scen.dt)
        uk = V[:, lower] if upper else V
        p["effort"] = float(np.sum(uk * uk) * scen.dt)
        u = Z[:, lower] if upper else Z
        if limits is not None and upper:
            lo, hi = float(limits[0]), float(limits[1])
            ratio = np.where(u >= 0, u / hi if hi > 0 else np.inf, u / lo if lo < 0 else np.inf)
            p["limit_violation"] = float(np.max(ratio)) if ratio.size else 0.0
        elif rate is not None and len(Z) > 1:
            dz = np.max(np.abs(np.diff(Z, axis=0)), axis=1)
            p["limit_violation"] = float(np.max(dz) / (float(rate) * scen.dt))
        P = X[:, :dp] if dp else X
        p["path_length"] = float(np.sum(np.linalg.norm(np.diff(P, axis=0), axis=1)))
        if real.goal is not None:
            err = float(np.linalg.norm(X[-1] - real.goal))
            p["final_error"] = err
            p["converged"] = err <= scen.goal_tol
        for info in rec.info:
            if info is None:
                continue
            any_qp = True
            if (not bool(getattr(info, "solved", True))) or bool(getattr(info, "fallback", False)):
                failures += 1
            slack = np.asarray(getattr(info, "slack", np.zeros(0)), dtype=float)
            if slack.size:
                max_slack = max(max_slack, float(np.max(slack)))
            viol = getattr(info, "violated", None)
            if viol is not None and np.size(viol) and bool(np.any(viol)):
                violated += 1
        per.append(p)
        if task.trace:
            k = trace_indices(len(t))
            kc = trace_indices(len(uk))
            traces.append(
                {
                    "t": t[k],
                    "x": X[k],
                    "clearance": cmin[k],
                    "t_u": t[:-1][kc],
                    "u": np.linalg.norm(uk[kc], axis=1),
                }
            )
    row["n_traj"] = len(per)
    if statuses:
        row["status"] = f"stopped: {statuses[0]} in {len(statuses)} trajectories"
    row["collisions"] = sum(int(p["collided"]) for p in per)
    row["collision_free"] = 1.0 - row["collisions"] / max(len(per), 1)
    row["min_clearance"] = min(p["min_clearance"] for p in per)
    row["clearance_measure"] = _clearance_measure(real.obstacles)
    if upper:
        row["upper_violation"] = max(p["upper_violation"] for p in per)
        row["upper_violation_int"] = max(p["upper_violation_int"] for p in per)
    if any("limit_violation" in p for p in per):
        row["limit_violation"] = max(p.get("limit_violation", 0.0) for p in per)
    if real.goal is not None:
        row["converged"] = float(np.mean([p["converged"] for p in per]))
        row["final_error"] = max(p["final_error"] for p in per)
    row["effort"] = float(np.mean([p["effort"] for p in per]))
    row["path_length"] = float(np.mean([p["path_length"] for p in per]))
    row["calls"] = len(times)
    row.update(timing_stats(np.array(times)))
    if any_qp:
        row["solver_failures"] = failures
        row["max_slack"] = max_slack
        row["violated_steps"] = violated
    if not task.trace:
        return None
    return {
        "kind": "ds",
        "scenario": scen.name,
        "method": task.method,
        "dim": n if not (upper and scen.random and scen.random.get("kind") == "clutter")
        else len(upper),
        "upper": upper,
        "obstacles": [dict(s) for s in real.obstacle_specs],
        "goal": None if real.goal is None else real.goal,
        "limits": limits,
        "trajectories": traces,
    }


def _clearance_measure(obstacles: Sequence[Any]) -> str | None:
    """``"distance"``, ``"h"`` or ``"mixed"``: what :func:`clearance_history` reports."""
    if not obstacles:
        return None
    euclid = [isinstance(o, (Sphere, ExpandedObstacle)) for o in obstacles]
    return "distance" if all(euclid) else "h" if not any(euclid) else "mixed"


# -- files ----------------------------------------------------------------------------------
#: Keys every row of a results file holds, with the type each must have.
ROW_KEYS: dict[str, type] = {"kind": str, "scenario": str, "method": str, "seed": int,
                             "params": dict, "status": str}
#: Columns holding text or null; every other known column holds a number, a boolean or null.
TEXT_COLUMNS: frozenset[str] = frozenset({"kind", "scenario", "method", "status",
                                          "clearance_measure"})
_RESULTS = "the results of edsm-qp compare / sweep"


def atomic_write_text(path: str | Path, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` through a temporary file in the same directory and
    :func:`os.replace`: a reader, or a run killed mid-write, sees the old file or the new one,
    never a part of one."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{threading.get_ident()}.tmp")
    try:
        with tmp.open("w", encoding="utf-8", newline="") as fh:
            fh.write(text)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


class _NonFinite(ValueError):
    """A ``NaN`` / ``Infinity`` literal in a JSON file."""


def _no_constant(name: str) -> Any:
    raise _NonFinite(name)


def _json_type(value: Any) -> str:
    names = {dict: "an object", list: "a list", str: "a string", bool: "a boolean",
             type(None): "null", int: "a number", float: "a number"}
    return names.get(type(value), type(value).__name__)


def _bad(path: Path, what: str, expected: str) -> InputError:
    return InputError(f"{str(path)!r} {what}; expected {expected}")


def _brief(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _read_text(path: Path, expected: str) -> str:
    data = path.read_bytes()
    if not data.strip():
        raise _bad(path, "is empty", expected)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise _bad(path, f"is not UTF-8 text (byte {data[exc.start]:#04x} at offset "
                   f"{exc.start})", expected) from None


def _check_finite(path: Path, value: Any, where: str, expected: str) -> None:
    """Reject an infinite number anywhere in ``value`` (JSON reads ``1e999`` as inf)."""
    if isinstance(value, float) and not math.isfinite(value):
        raise _bad(path, f"holds {value} at {where}", expected)
    if isinstance(value, dict):
        for k, v in value.items():
            _check_finite(path, v, f"{where}.{k}", expected)
    elif isinstance(value, list):
        for i, v in enumerate(value):
            _check_finite(path, v, f"{where}[{i}]", expected)


def read_json_file(path: str | Path, expected: str) -> Any:
    """The JSON value of ``path``, every number finite.

    Raises
    ------
    InputError
        Naming the file and ``expected`` when it is empty, not UTF-8, not JSON, or holds
        ``NaN`` / ``Infinity`` (or a number too large for a float).
    """
    path = Path(path)
    text = _read_text(path, expected)
    try:
        value = json.loads(text, parse_constant=_no_constant)
    except _NonFinite as exc:
        raise _bad(path, f"holds {exc} where a finite number or null belongs", expected) \
            from None
    except json.JSONDecodeError as exc:
        raise _bad(path, f"is not valid JSON ({exc})", expected) from None
    except RecursionError:
        raise _bad(path, "is nested too deeply", expected) from None
    except ValueError as exc:  # e.g. an integer of more than 4300 digits
        raise _bad(path, f"is not valid JSON ({str(exc).split(';')[0]})", expected) from None
    _check_finite(path, value, "top level", expected)
    return value


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _is_float(v: Any) -> bool:
    """A number (or boolean) that is a finite float (an integer within the float range)."""
    try:
        return isinstance(v, (int, float)) and math.isfinite(float(v))
    except OverflowError:
        return False


def _check_row(path: Path, where: str, row: Any) -> dict[str, Any]:
    """``row`` when it is a row of a results file (the keys of :data:`ROW_KEYS`, text in the
    text columns, numbers / booleans / null in the metric columns)."""
    if not isinstance(row, dict):
        raise _bad(path, f"{where} is {_json_type(row)}", "every row an object (a mapping)")
    missing = [k for k in ROW_KEYS if k not in row]
    if missing:
        raise _bad(path, f"{where} has no {', '.join(map(repr, missing))}",
                   f"every row to hold {', '.join(ROW_KEYS)}")
    for key, typ in ROW_KEYS.items():
        v = row[key]
        if not isinstance(v, typ) or isinstance(v, bool):
            what = {str: "text", int: "a whole number", dict: "an object (a mapping)"}[typ]
            raise _bad(path, f"{where}: {key!r} is {_brief(v)}", f"{what} for {key!r}")
    if row["kind"] not in KINDS:
        raise _bad(path, f"{where}: 'kind' is {row['kind']!r}",
                   f"one of {', '.join(map(repr, KINDS))}")
    for name, v in row["params"].items():
        if not ((_is_number(v) and _is_float(v)) or isinstance(v, str)):
            raise _bad(path, f"{where}: parameter {name!r} is {_brief(v)}",
                       "a finite number or text for each parameter")
    for key, v in row.items():
        if key in ROW_KEYS or v is None:
            continue
        if key in TEXT_COLUMNS and not isinstance(v, str):
            raise _bad(path, f"{where}: {key!r} is {_brief(v)}", f"text or null for {key!r}")
        if (key in COLUMNS or key.startswith("param_")) and key not in TEXT_COLUMNS \
                and not _is_float(v):
            raise _bad(path, f"{where}: {key!r} is {_brief(v)}",
                       f"a finite number or null for {key!r}")
    return row


def _csv_cell(path: Path, where: str, column: str, text: str) -> Any:
    """One CSV cell as written by :class:`ResultWriter`, by its column."""
    if column in TEXT_COLUMNS and column not in ("clearance_measure",):
        return text
    if text == "":
        return {} if column == "params" else None
    if column in TEXT_COLUMNS:
        return text
    if column == "params":
        try:
            return json.loads(text, parse_constant=_no_constant)
        except ValueError:
            raise _bad(path, f"{where}: 'params' is {_brief(text)}", "a JSON object for 'params'") \
                from None
    if column == "seed":
        try:
            return int(text)
        except ValueError:
            raise _bad(path, f"{where}: 'seed' is {_brief(text)}", "a whole number for 'seed'") \
                from None
    if text in ("True", "False"):
        return text == "True"
    try:
        v: float = int(text)
    except ValueError:
        try:
            v = float(text)
        except ValueError:
            if column in COLUMNS or column.startswith("param_"):
                raise _bad(path, f"{where}: {column!r} is {_brief(text)}",
                           f"a number or nothing for {column!r}") from None
            return text
    if not math.isfinite(v):
        raise _bad(path, f"{where}: {column!r} is {_brief(text)}",
                   f"a finite number or nothing for {column!r}")
    return v


def _read_csv(path: Path) -> list[dict[str, Any]]:
    text = _read_text(path, f"{_RESULTS} (CSV)")
    try:
        lines = [r for r in csv.reader(io.StringIO(text, newline="")) if r]
    except csv.Error as exc:
        raise _bad(path, f"is not valid CSV ({exc})", f"{_RESULTS} (CSV)") from None
    header = lines[0]
    missing = [k for k in ROW_KEYS if k not in header]
    if missing or len(set(header)) != len(header):
        shown = ",".join(header)
        shown = shown if len(shown) <= 80 else shown[:77] + "..."
        what = f"has no column(s) {', '.join(missing)}" if missing else "repeats a column"
        raise _bad(path, f"{what} in its header ({shown!r})",
                   f"a header naming {', '.join(ROW_KEYS)} once each")
    rows = []
    for n, values in enumerate(lines[1:], start=2):
        where = f"line {n}"
        if len(values) != len(header):
            raise _bad(path, f"{where} has {len(values)} fields",
                       f"{len(header)}, one per header column")
        row = {c: _csv_cell(path, where, c, v) for c, v in zip(header, values, strict=True)}
        rows.append(_check_row(path, where, row))
    return rows


def read_results(directory: str | Path, stem: str = "results") -> tuple[dict[str, Any],
                                                                        list[dict[str, Any]]]:
    """``(meta, rows)`` of a run directory: ``<stem>.json``, else ``<stem>.csv`` (no meta),
    checked: ``meta`` a mapping, ``rows`` a list of rows (:func:`_check_row`), every number
    finite; a sweep's rows (``stem="sweep"``) name the same numeric parameters.

    Raises
    ------
    FileNotFoundError
        If neither file exists.
    InputError
        Naming the file and what was expected when it is not what :class:`ResultWriter`
        writes (empty, not UTF-8, not JSON / CSV, NaN, a list, missing keys, wrong types).
    """
    d = Path(directory)
    jp, cp = d / f"{stem}.json", d / f"{stem}.csv"
    if jp.is_file():
        expected = f"{_RESULTS}: an object with 'meta' and 'rows'"
        data = read_json_file(jp, expected)
        if not isinstance(data, dict):
            raise _bad(jp, f"holds {_json_type(data)}", expected)
        if "rows" not in data:
            raise _bad(jp, "has no 'rows'", expected)
        meta, rows = data.get("meta", {}), data["rows"]
        if not isinstance(meta, dict):
            raise _bad(jp, f"'meta' is {_json_type(meta)}", "an object (a mapping) for 'meta'")
        if not isinstance(rows, list):
            raise _bad(jp, f"'rows' is {_json_type(rows)}", "a list of rows for 'rows'")
        rows = [_check_row(jp, f"rows[{i}]", r) for i, r in enumerate(rows)]
        source = jp
    elif cp.is_file():
        meta, rows, source = {}, _read_csv(cp), cp
    else:
        raise FileNotFoundError(f"no {stem}.json or {stem}.csv in {str(d)!r}")
    if stem == "sweep" and rows:
        names = sorted(rows[0]["params"])
        for i, r in enumerate(rows):
            if sorted(r["params"]) != names or not all(map(_is_number, r["params"].values())):
                raise _bad(source, f"row {i} sweeps {r['params']!r}",
                           f"every row of a sweep to give a number for each of {names}")
    return meta, rows


def task_key(task: Task) -> tuple[str, str, int, str]:
    """What identifies a task's row in a results file: scenario, method, seed, parameters."""
    return (task.scenario_name, task.method, int(task.seed),
            json.dumps(dict(task.params), sort_keys=True))


def row_key(row: Mapping[str, Any]) -> tuple[str, str, int, str]:
    """:func:`task_key` of the task that produced ``row``."""
    return (str(row["scenario"]), str(row["method"]), int(row["seed"]),
            json.dumps(dict(row["params"]), sort_keys=True))


def scenario_digest(ref: DSScenario | str | Any) -> str:
    """A short hash of a scenario's definition (its data, or its TOML file), so a resumed run
    notices an edited scenario."""
    if dataclasses.is_dataclass(ref) and not isinstance(ref, type):
        data = {k: v for k, v in dataclasses.asdict(ref).items() if k != "source"}
        blob = json.dumps(data, sort_keys=True, default=repr).encode("utf-8")
    else:
        path: Path | None = Path(str(ref))
        if not Path(str(ref)).is_file():
            files: dict[str, Path] = {}
            for kind in KINDS.values():
                if kind.files:
                    files.update(resolve(kind.files)())
            path = files.get(str(ref))
        blob = path.read_bytes() if path is not None else str(ref).encode("utf-8")
    return hashlib.sha256(blob).hexdigest()[:16]


def run_signature(command: str, tasks: Sequence[Task], **settings: Any) -> dict[str, Any]:
    """What defines the rows of a run: the command, the scenarios and methods of ``tasks`` (in
    order), the run-defining ``settings`` (seeds, overrides, a sweep's grid) and a digest of
    each scenario (:func:`scenario_digest`); stored as ``meta["signature"]`` and compared by
    :func:`resume_rows`.  Plain JSON values, as read back from a file."""
    refs: dict[str, Any] = {}
    for t in tasks:
        refs.setdefault(t.scenario_name, t.scenario)
    sig = {"command": command, "scenarios": list(refs),
           "methods": list(dict.fromkeys(t.method for t in tasks)), **settings,
           "scenario_digests": {name: scenario_digest(ref) for name, ref in refs.items()}}
    out: dict[str, Any] = json.loads(json.dumps(sig))
    return out


#: How :func:`resume_rows` names each setting of a run signature.
SIGNATURE_LABELS: dict[str, str] = {
    "command": "the command was", "scenarios": "the scenarios were",
    "methods": "the methods were", "seeds": "--seeds was",
    "multirotor_seeds": "--seeds of the multirotor scenarios was", "t_final": "--t-final was",
    "dt": "--dt was", "grid": "the --param grid was",
}


def _shown(value: Any) -> str:
    if value is None:
        return "not given"
    text = value if isinstance(value, str) else json.dumps(value, sort_keys=True)
    return text if len(text) <= 120 else text[:117] + "..."


def _signature_diffs(old: Mapping[str, Any], new: Mapping[str, Any]) -> list[str]:
    keys = [k for k in new if k != "scenario_digests"]
    keys += [k for k in old if k not in new and k != "scenario_digests"]
    diffs = [f"{SIGNATURE_LABELS.get(k, repr(k) + ' was')} {_shown(old.get(k))}, now "
             f"{_shown(new.get(k))}"
             for k in keys if old.get(k) != new.get(k)]
    if diffs:
        return diffs
    was, now = old.get("scenario_digests"), new.get("scenario_digests") or {}
    if not isinstance(was, dict):
        return [f"the scenario digests were {_shown(was)}"]
    return [f"scenario {name!r} has changed since (its file or definition differs)"
            for name in now if was.get(name) != now[name]]


def is_finished(row: Mapping[str, Any]) -> bool:
    """A row that ``--resume`` keeps without running its task again (anything but an error;
    a row that ended in an error is run again)."""
    return not str(row.get("status", "")).startswith("error")


def resume_rows(directory: str | Path, stem: str, signature: Mapping[str, Any],
                tasks: Sequence[Task]) -> dict[int, dict[str, Any]]:
    """The rows of an earlier run in ``directory`` by the index of their task, to carry on
    that run (``--resume``): empty when the directory holds no ``<stem>.json``.

    Raises
    ------
    InputError
        Naming the file and the reason when the directory's results may not be resumed with
        ``signature`` / ``tasks``, so nothing is overwritten: the file is unreadable
        (:func:`read_results`), it records no run signature, the signature differs (the
        message names each differing setting, old and new value), a ``<stem>.csv`` has no
        ``<stem>.json`` beside it, or a row is not a task of this run or repeats one.
    """
    d = Path(directory)
    jp, cp = d / f"{stem}.json", d / f"{stem}.csv"
    fresh = "start a new --out, or run without --resume to overwrite it"
    if not jp.exists():
        if cp.exists():
            raise InputError(f"cannot --resume: {str(cp)!r} has no {jp.name} beside it (the "
                             f"file that records which run it is); {fresh}")
        return {}
    meta, rows = read_results(d, stem)
    old = meta.get("signature")
    if not isinstance(old, dict):
        raise InputError(f"cannot --resume: {str(jp)!r} records no run signature (written by "
                         f"an older edsm-qp, or edited); {fresh}")
    diffs = _signature_diffs(old, dict(signature))
    if diffs:
        raise InputError(f"cannot --resume: {str(jp)!r} is from another run: "
                         f"{'; '.join(diffs)}; resume with the original settings, or give "
                         "another --out")
    index = {task_key(t): t.index for t in tasks}
    out: dict[int, dict[str, Any]] = {}
    for i, row in enumerate(rows):
        key = row_key(row)
        if key not in index or index[key] in out:
            what = "is not a task of this run" if key not in index else "repeats a task"
            raise InputError(f"cannot --resume: {str(jp)!r}: rows[{i}] ({key[0]}, {key[1]}, "
                             f"seed {key[2]}) {what}; {fresh}")
        out[index[key]] = row
    return out


@dataclass
class ResultWriter:
    """Writes rows to ``results.csv`` and ``results.json`` as they arrive.

    Both files are rewritten in task order on every row, each atomically
    (:func:`atomic_write_text`), so an interrupted or killed run keeps every finished row and
    never leaves a file cut short.

    Parameters
    ----------
    out
        Output directory (created).
    extra_columns
        Columns after :data:`~edsm_qp.compare.metrics.COLUMNS` (a sweep's parameters).
    meta
        Run information stored in the JSON next to the rows.
    stem
        File names: ``<stem>.csv`` and ``<stem>.json``.
    rows
        Rows already finished (of a resumed run), by task index: written first, unchanged.
    """

    out: Path
    extra_columns: Sequence[str] = ()
    meta: dict[str, Any] = field(default_factory=dict)
    stem: str = "results"
    rows: dict[int, dict[str, Any]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.out = Path(self.out)
        self.out.mkdir(parents=True, exist_ok=True)
        self.columns = list(COLUMNS) + [c for c in self.extra_columns if c not in COLUMNS]
        self.csv_path = self.out / f"{self.stem}.csv"
        self.json_path = self.out / f"{self.stem}.json"
        self.rows = {i: self._filled(r) for i, r in self.rows.items()}
        #: Each row as written (its JSON and its CSV line), by task index: a file is these
        #: joined, so rewriting it per row costs no new encoding of the earlier rows.
        self._text = {i: self._encoded(r) for i, r in self.rows.items()}
        self._write()

    def _filled(self, row: Mapping[str, Any]) -> dict[str, Any]:
        """``row`` with its missing ``param_<name>`` columns filled from its ``params``."""
        row = dict(row)
        for c in self.columns:
            if c.startswith("param_") and c not in row:
                row[c] = dict(row.get("params") or {}).get(c[len("param_"):])
        return row

    def add(self, index: int, row: Mapping[str, Any]) -> None:
        """Record the row of task ``index`` and rewrite the files.

        Extra columns named ``param_<name>`` are filled from the row's ``params``.
        """
        self.rows[index] = self._filled(row)
        self._text[index] = self._encoded(self.rows[index])
        self._write()

    def _encoded(self, row: Mapping[str, Any]) -> tuple[str, str]:
        buf = io.StringIO()
        csv.writer(buf).writerow(self._csv_values(row))
        return json.dumps(row), buf.getvalue()

    def _csv_values(self, row: Mapping[str, Any]) -> list[str]:
        vals = []
        for c in self.columns:
            v = row.get(c)
            if v is None:
                vals.append("")
            elif isinstance(v, dict):
                vals.append(json.dumps(v, sort_keys=True))
            elif isinstance(v, float):
                vals.append(repr(v))
            else:
                vals.append(str(v))
        return vals

    def ordered(self) -> list[dict[str, Any]]:
        """Rows in task order."""
        return [self.rows[i] for i in sorted(self.rows)]

    def _write(self) -> None:
        """Both files, in task order: the CSV a header and a line per row; the JSON an object
        with ``meta``, ``columns`` and ``rows`` (one row a line)."""
        text = [self._text[i] for i in sorted(self._text)]
        head = io.StringIO()
        csv.writer(head).writerow(self.columns)
        atomic_write_text(self.csv_path, head.getvalue() + "".join(c for _, c in text))
        rows = "[]" if not text else "[\n  " + ",\n  ".join(j for j, _ in text) + "\n ]"
        meta = json.dumps(self.meta, indent=1).replace("\n", "\n ")
        atomic_write_text(self.json_path, f'{{\n "meta": {meta},\n "columns": '
                          f'{json.dumps(self.columns)},\n "rows": {rows}\n}}\n')

    def finalize(self) -> list[dict[str, Any]]:
        """Rewrite both files (with the current ``meta``) and return the rows in task order."""
        self._write()
        return self.ordered()


def task_rows_equal(a: Iterable[Mapping[str, Any]], b: Iterable[Mapping[str, Any]]) -> bool:
    """True when two row lists agree in every non-timing column."""
    la, lb = list(a), list(b)
    if len(la) != len(lb):
        return False
    for ra, rb in zip(la, lb, strict=True):
        for k in set(ra) | set(rb):
            if k not in TIMING_COLUMNS and ra.get(k) != rb.get(k):
                return False
    return True
