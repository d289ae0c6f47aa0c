"""The closed loops' bookkeeping (issue 27): faster, and the same rows.

* :func:`edsm_qp.simulate.simulate_rk4` gives bit-equal trajectories to the textbook loop
  (with and without a zero-order hold, a goal and a field that blows up);
* the comparison's rows of a few cheap tasks equal the rows recorded on main before the loop
  changes (``tests/data/loops_main_rows.json``, every non-timing column exactly);
* the parallel runner starts the long tasks first (``task_cost``) and keeps the task order in
  its results.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from edsm_qp._validate import step_count
from edsm_qp.compare.runner import (
    compare_tasks,
    default_scenarios,
    resolve_scenario,
    run_task,
    task_cost,
    task_rows_equal,
)
from edsm_qp.distributed import _start_order, run_tasks
from edsm_qp.simulate import rk4_stages, simulate_rk4

DATA = Path(__file__).with_name("data") / "loops_main_rows.json"
SEED = 27_271  # this file's seed base (branch "loops")


def _textbook(field, x0, t_final, dt, hold=1, goal=None, tol=1e-3):
    """The loop of simulate_rk4 before issue 27 (held equal to it bit for bit)."""
    steps = step_count(t_final, dt)
    x = np.array(x0, dtype=float)
    ts, xs, vs = [0.0], [x], []
    u = np.zeros_like(x)
    status = "completed"
    with np.errstate(over="ignore", invalid="ignore"):
        for k in range(steps):
            t = k * dt
            if hold > 1:
                if k % hold == 0:
                    u = field(x, t)
                k1, stages = u, u + 2 * u + 2 * u + u
            else:
                k1, stages = rk4_stages(field, x, t, dt)
            inc = stages / 6.0
            if not np.all(np.isfinite(inc)):
                status = "non-finite"
                break
            vs.append(k1)
            x = x + dt * inc
            ts.append(t + dt)
            xs.append(x)
            if not np.all(np.isfinite(x)):
                status = "non-finite"
                break
            if goal is not None and np.linalg.norm(x - goal) < tol:
                status = "converged"
                break
    return np.array(ts), np.array(xs), np.array(vs), status


@pytest.mark.parametrize("case", range(12))
def test_simulate_rk4_is_bit_equal_to_the_textbook_loop(case):
    rng = np.random.default_rng(SEED + case)
    n = int(rng.integers(1, 5))
    M = rng.normal(size=(n, n))
    converge = case % 3 == 0  # a stable linear field without forcing: it reaches the goal
    A = -np.eye(n) - M @ M.T / n if converge else -np.eye(n) + 0.4 * M
    c = np.zeros(n) if converge else rng.normal(size=n)
    blow = case % 4 == 3 and not converge  # a field that overflows: the run stops "non-finite"

    def field(x, t):
        v = A @ x + np.sin(3.0 * t) * c
        return v * np.exp(40.0 * t) if blow else v

    dt = float(rng.choice([0.01, 0.02, 0.05]))
    hold = int(rng.choice([1, 1, 2, 5]))
    goal = np.zeros(n) if converge else None
    x0 = rng.normal(size=n)
    ref_t, ref_x, ref_v, ref_status = _textbook(field, x0, 25.0, dt, hold, goal)
    tr = simulate_rk4(field, x0, 25.0, dt, control_dt=None if hold == 1 else hold * dt,
                      goal=goal)
    assert tr.status == ref_status == ("converged" if converge else
                                       "non-finite" if blow else "completed")
    assert np.array_equal(tr.t, ref_t)
    assert np.array_equal(tr.x, ref_x, equal_nan=True)
    m = len(ref_v)
    assert np.array_equal(tr.xdot[:m], ref_v, equal_nan=True)


def test_rows_equal_the_rows_recorded_on_main():
    recorded = json.loads(DATA.read_text())["rows"]
    for r in recorded:  # recorded before 'converged' required no collision (a DS row's
        if r["kind"] == "ds":  # 'reached' is main's 'converged'; the two agree where
            r["reached"] = r["converged"]  # no trajectory collided)
            if r["collisions"]:
                r["converged"] = None
    want = {(r["scenario"], r["method"], r["seed"]): r for r in recorded}
    scen = {name: resolve_scenario(name) for name, _, _ in want}
    got = []
    for name, method, seed in want:
        task = next(t for t in compare_tasks([scen[name]], [method], seeds=2, trace=True)
                    if t.seed == seed)
        row = run_task(task)[0]
        if row["kind"] == "ds" and row["collisions"]:
            row["converged"] = None
        got.append(row)
    assert task_rows_equal(got, list(want.values())), [
        (g["scenario"], g["method"], k, g.get(k), w.get(k))
        for g, w in zip(got, want.values(), strict=True) for k in w
        if not task_rows_equal([{k: g.get(k)}], [{k: w.get(k)}])]


def test_long_tasks_start_first_and_results_keep_the_task_order():
    tasks = compare_tasks(default_scenarios(), seeds=2, trace=False, multirotor_seeds=1)
    order = _start_order(tasks, task_cost)
    assert sorted(order) == list(range(len(tasks)))
    cost = [task_cost(tasks[i]) for i in order]
    assert cost == sorted(cost, reverse=True)
    by = {(t.scenario_name, t.method): task_cost(t) for t in tasks}
    # a DS QP filter on the longest DS scenario costs more than the nominal field on it
    assert by[("fig6-double-integrator", "edsm+qp")] > by[("fig6-double-integrator", "nominal")]
    assert by[("clutter-zoh", "edsm")] < by[("clutter-2d", "edsm")]  # a hold: few calls
    # ties keep the task order; no cost: the task order
    assert _start_order([1, 2, 3], lambda _: 0.0) == [0, 1, 2]
    assert _start_order([1, 2, 3], None) == [0, 1, 2]
    out, mode = run_tasks(abs, [-3, 1, -2], workers=0, cost=float)
    assert (out, mode) == ([3, 1, 2], "sequential")
