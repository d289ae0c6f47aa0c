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

import math
import os
import time
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError, ScenarioError
from ..obstacles import ExpandedObstacle, Sphere
from .kinds import KINDS, get_kind, resolve
from .methods import DS_METHOD_PARAMS, HOLD_METHODS, build_ds_step, get_method, methods_for
from .metrics import (
    COLLISION_TOL,
    COLUMNS,
    HOLD_TOL,
    TRACE_POINTS,
    clearance_history,
    timing_stats,
    trace_indices,
)
from .results import (
    ROW_KEYS,
    SIGNATURE_LABELS,
    TEXT_COLUMNS,
    ResultWriter,
    atomic_write_text,
    is_finished,
    read_json_file,
    read_results,
    resume_rows,
    row_key,
    run_signature,
    scenario_digest,
    task_key,
    task_rows_equal,
)
from .scenarios import DSScenario, read_toml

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
    "task_rows_equal",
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
        data = read_toml(path)  # missing, not TOML, bad UTF-8, over-long integers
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
    Every task returns a trace when ``trace`` is true: which of them are kept (seed 0 and the
    worst seed per scenario × method, never more) is decided as the rows arrive
    (:class:`~edsm_qp.compare.figure_data.FigureKeeper`).
    """
    if seeds < 1:
        raise InputError(f"seeds must be >= 1, got {seeds}")
    if multirotor_seeds is not None and multirotor_seeds < 1:
        raise InputError(f"multirotor_seeds must be >= 1, got {multirotor_seeds}")
    for m in methods or ():
        get_method(m)
    plan = []
    for scen in scenarios:
        kind = scenario_kind(scen)
        names = [m.name for m in methods_for(kind) if methods is None or m.name in methods]
        random = not isinstance(scen, str) and bool(scen.is_random)
        n_seeds = seeds
        if get_kind(kind).separate_seeds and multirotor_seeds is not None:
            n_seeds = multirotor_seeds
        plan.append((scen, names, n_seeds if random else 1))
    _check_runs(sum(len(names) * n for _, names, n in plan), f"seeds = {seeds}")
    tasks: list[Task] = []
    for scen, names, n in plan:
        for name in names:
            for seed in range(n):
                tasks.append(Task(len(tasks), name, scen, seed, (), trace))
    return tasks


#: Rough cost of one evaluation of a DS method's step, relative to the safe rule's (the QP
#: filters solve a QP after the reference; the nominal field is a matrix product) [-].
_DS_CALL_WEIGHT = {"nominal": 0.15, "cbf-qp": 0.8}
#: Rough cost of one control period [µs-scale, relative] of the closed loops on a vehicle: the
#: UAV's law and kinematics substeps, rotorpy's controller and vehicle, JSBSim's aircraft.
_PERIOD_COST = {"uav": 900.0, "multirotor": 6000.0, "fixedwing": 1200.0}


def task_cost(task: Task) -> float:
    """A rough estimate of ``task``'s run time [µs-scale, relative]: only its order matters.

    The parallel runners start the tasks in decreasing order of it, so the longest runs do not
    come last and leave one worker idle at the end (the rows keep the task order).  It reads
    the scenario's horizon and step (no run): DS evaluations (4 per RK4 step, one per sample
    under a hold) times the method's weight; the vehicle loops' control periods times the
    kind's period cost.  An unknown scenario type costs 1.
    """
    scen = task.scenario
    m = task.method
    try:
        if isinstance(scen, DSScenario):
            steps = scen.t_final / scen.dt
            evals = 4.0 * steps if scen.control_period is None else \
                steps * scen.dt / scen.control_period
            starts = (len(scen.x0) // max(scen.dim, 1) if scen.x0 else
                      int((scen.random or {}).get("n_starts", 4)))
            weight = _DS_CALL_WEIGHT.get(m, 1.6 if m.endswith("+qp") else 1.0)
            return 200.0 * max(starts, 1) * (evals * weight + 0.1 * steps)
        weight = 2.0 if m.endswith("qp") else 1.3 if "+" in m else 1.0
        if isinstance(scen, str):  # a UAV scenario: 25 s at 100 Hz, 3-D laws dearer
            return _PERIOD_COST["uav"] * 2500.0 * weight * (1.4 if "3d" in scen else 1.0)
        kind = str(getattr(scen, "kind", "uav"))
        periods = float(scen.t_final) / float(getattr(scen, "dt", 0.01))
        return _PERIOD_COST.get(kind, 1000.0) * periods * weight
    except (AttributeError, TypeError, ValueError, ZeroDivisionError):
        return 1.0


#: The most runs one comparison or sweep may hold [runs]: its task list and result rows must
#: fit in memory (a sweep above ``edsm-qp sweep``'s confirmation threshold needs ``--yes``).
MAX_RUNS = 1_000_000


def _check_runs(n: int, what: str) -> None:
    if n > MAX_RUNS:
        raise InputError(f"{what} makes {n:,} runs; at most {MAX_RUNS:,} fit in one run "
                         "directory (use fewer seeds or values)")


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
    random = not isinstance(scenario, str) and bool(scenario.is_random)
    _check_runs(math.prod(len(v) for v in grid.values()) * (seeds if random else 1),
                f"the grid ({' x '.join(str(len(v)) for v in grid.values())} values) x "
                f"{seeds if random else 1} seed(s)")
    _check_values(method, m.kind, scenario, grid)
    names = sorted(grid)
    points: list[tuple[tuple[str, Any], ...]] = [()]
    for name in names:
        points = [p + ((name, _value(name, v)),) for p in points for v in grid[name]]
    tasks: list[Task] = []
    for p in points:
        for seed in range(seeds if random else 1):
            tasks.append(Task(len(tasks), method, scenario, seed, p, False))
    return tasks


def _value(name: str, v: Any) -> float | int:
    """A swept value as the method takes it: ``m`` (a count of rows) as an int, never 1.5
    truncated to 1; everything else as a float."""
    if name == "m":
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not float(v).is_integer():
            raise InputError(f"--param m={v!r}: m is a whole number of obstacle rows (1, 2, ...)")
        return int(v)
    return float(v)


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
                    build_ds_step(method, scenario, real, {name: _value(name, v)})
                elif hasattr(scenario, "check_law"):  # a kind that builds its own laws
                    scenario.check_law(method, {name: _value(name, v)})
                else:
                    from ..guidance import load_scenario, make_law

                    make_law(method, load_scenario(scenario), **{name: _value(name, v)})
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
    """Wraps a DS step: times each call and records what the metrics need.

    ``f`` (the nominal field, for the upper-part violation) is evaluated at every call only
    when ``nominal`` is true: first-order scenarios without an upper part never read it.
    """

    def __init__(self, step: Any, f: Any, nominal: bool = True) -> None:
        self.step = step
        self.f = f if nominal else None
        self.times: list[float] = []
        self.z: list[np.ndarray] = []
        self.fx: list[np.ndarray] = []
        self.info: list[Any] = []

    def __call__(self, x: np.ndarray, t: float = 0.0) -> np.ndarray:
        clock = time.perf_counter
        t0 = clock()
        z, info = self.step(x, t)
        self.times.append(clock() - t0)
        self.z.append(np.array(z, dtype=float))
        if self.f is not None:
            self.fx.append(np.asarray(self.f(np.array(x, dtype=float), t), dtype=float))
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
        rec = _Recorder(step, real.system, nominal=bool(upper))
        traj = simulate_rk4(rec, x0, scen.t_final, scen.dt, control_dt=scen.control_period)
        t = np.asarray(traj.t, dtype=float)
        X = np.asarray(traj.x, dtype=float)
        Z = np.array(rec.z)
        V = np.asarray(traj.xdot, dtype=float)[:-1]
        times.extend(rec.times)
        if traj.status != "completed":
            statuses.append(traj.status)
        p: dict[str, Any] = {}
        if real.obstacles:
            H, C = clearance_history(real.obstacles, t, X)
            p["collided"] = bool(np.min(C) < -COLLISION_TOL)
            if scen.control_period is not None:  # the samples of the zero-order hold
                every = max(int(round(scen.control_period / scen.dt)), 1)
                p["hold_entered"] = bool(np.min(H[::every]) < -HOLD_TOL)
            p["min_clearance"] = float(np.min(C))
            cmin = C.min(axis=1)
        else:
            p["collided"], p["min_clearance"], cmin = False, math.inf, np.full(t.shape, np.inf)
        if upper:
            F = np.array(rec.fx)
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
            # reached the goal; converged: reached it without entering an obstacle (a run
            # through an obstacle has not done the task)
            p["reached"] = err <= scen.goal_tol
            p["converged"] = p["reached"] and not p["collided"]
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
    if scen.control_period is not None:
        row["hold_entries"] = sum(int(p.get("hold_entered", False)) for p in per)
        # the output carries the hold's theorem: built with sample_time (a filter: no slack)
        row["hold_certified"] = float(task.method in HOLD_METHODS and violated == 0)
    if upper:
        row["upper_violation"] = max(p["upper_violation"] for p in per)
        row["upper_violation_int"] = max(p["upper_violation_int"] for p in per)
    if any("limit_violation" in p for p in per):
        row["limit_violation"] = max(p.get("limit_violation", 0.0) for p in per)
    if real.goal is not None:
        row["converged"] = float(np.mean([p["converged"] for p in per]))
        row["reached"] = float(np.mean([p["reached"] for p in per]))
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
