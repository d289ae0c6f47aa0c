"""Comparison module: scenarios, methods, metrics, rows, result files.

Known answers: a straight nominal path through the centre of a circle has clearance -R; the
nominal system collides where EDSM does not; DSM breaks the upper part of the double
integrator (ẋ₁ = x₂) while EDSM keeps it to round-off.
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from edsm_qp.compare import (
    COLUMNS,
    DS_METHODS,
    ResultWriter,
    Task,
    builtin_ds_scenarios,
    compare_tasks,
    ds_scenario_from_dict,
    get_method,
    load_ds_scenario,
    resolve_scenario,
    run_task,
    task_rows_equal,
)
from edsm_qp.compare.metrics import HIST_KEY, clearance_history, timing_stats
from edsm_qp.errors import InputError, ScenarioError


def circle_on_the_line(t_final: float = 8.0, y0: float = 0.2) -> dict:
    """2-D attractor ẋ = -x from (-5, y0): the straight path crosses a circle near its centre."""
    return {
        "name": "circle-on-the-line",
        "dim": 2,
        "t_final": t_final,
        "dt": 0.01,
        "x0": [[-5.0, y0]],
        "system": {"type": "linear", "A": [[-1.0, 0.0], [0.0, -1.0]], "x_star": [0.0, 0.0]},
        "obstacles": [{"type": "sphere", "center": [-2.5, 0.0], "radius": 0.5}],
        "modulation": {"scaling": "power", "rho": 1.0},
    }


@pytest.fixture(scope="module")
def line_rows() -> dict[str, dict]:
    scen = ds_scenario_from_dict(circle_on_the_line())
    out = {}
    for m in DS_METHODS:
        row, _ = run_task(Task(0, m.name, scen, 0, (), False))
        out[m.name] = row
    return out


def test_nominal_collides_with_known_clearance(line_rows: dict[str, dict]) -> None:
    row = line_rows["nominal"]
    assert row["status"] == "ok"
    assert row["collisions"] == 1
    # the straight path x(t) = (-5, 0.2) e^{-t} passes the centre (-2.5, 0) at distance
    # 0.5 / |(-5, 0.2)|; the closest sample is within one step of that point
    assert row["min_clearance"] == pytest.approx(0.5 / math.hypot(5.0, 0.2) - 0.5, abs=0.01)
    # it reaches the goal through the circle: reached, but not converged (the task is not done)
    assert row["reached"] == 1.0 and row["converged"] == 0.0


@pytest.mark.parametrize("method", ["dsm", "edsm", "dsm+qp", "edsm+qp", "cbf-qp"])
def test_avoiding_methods_do_not_collide(line_rows: dict[str, dict], method: str) -> None:
    row = line_rows[method]
    assert row["status"] == "ok", row["status"]
    assert row["collisions"] == 0
    assert row["min_clearance"] > 0.0
    assert row["converged"] == 1.0 == row["reached"]  # the circle does not block the attractor


def test_qp_rows_report_solver_columns(line_rows: dict[str, dict]) -> None:
    for m in ("dsm+qp", "edsm+qp", "cbf-qp"):
        assert line_rows[m]["solver_failures"] == 0
        assert line_rows[m]["max_slack"] is not None
    assert line_rows["edsm"]["solver_failures"] is None


def test_timing_columns_come_from_every_call(line_rows: dict[str, dict]) -> None:
    row = line_rows["edsm"]
    steps = int(round(8.0 / 0.01))
    assert row["calls"] == 4 * steps  # RK4: one timed call per stage
    assert 0 < row["t_median_us"] <= row["t_p95_us"] <= row["t_max_us"]


def test_effort_and_path_length_of_the_nominal_line(line_rows: dict[str, dict]) -> None:
    row = line_rows["nominal"]
    # x = x0 e^{-t}: path length |x0| (1 - e^{-8}); effort int |x0|^2 e^{-2t} dt
    r = math.hypot(5.0, 0.2)
    assert row["path_length"] == pytest.approx(r * (1 - math.exp(-8.0)), rel=1e-3)
    assert row["effort"] == pytest.approx(0.5 * r**2 * (1 - math.exp(-16.0)), rel=2e-2)


def test_head_on_approach_stops_at_the_spurious_equilibrium() -> None:
    # f parallel to the normal on the surface: G f = 0 there (MATH §3), at (-3, 0)
    scen = ds_scenario_from_dict(circle_on_the_line(y0=0.0))
    row, trace = run_task(Task(0, "edsm", scen, 0, (), True))
    assert row["collisions"] == 0 and row["converged"] == 0.0
    assert trace is not None
    np.testing.assert_allclose(trace["trajectories"][0]["x"][-1], [-3.0, 0.0], atol=1e-2)


def test_double_integrator_upper_part_dsm_breaks_edsm_keeps() -> None:
    scen = replace(builtin_ds_scenarios()["fig6-double-integrator"], t_final=6.0)
    rows = {m: run_task(Task(0, m, scen, 0, (), False))[0] for m in ("dsm", "edsm", "edsm+qp")}
    assert all(r["status"] == "ok" for r in rows.values())
    assert rows["dsm"]["upper_violation"] > 0.1
    assert rows["dsm"]["upper_violation_int"] > 0.0
    assert rows["edsm"]["upper_violation"] <= 1e-9
    assert rows["edsm+qp"]["upper_violation"] <= 1e-6
    assert rows["edsm"]["collisions"] == 0
    # the QP enforces the |u| <= 1.5 box, EDSM alone does not
    assert rows["edsm+qp"]["limit_violation"] <= 1.0 + 1e-3
    assert rows["edsm"]["limit_violation"] > 1.0


def test_builtin_scenarios_load_and_realize() -> None:
    scens = builtin_ds_scenarios()
    assert {"fig5-case1", "fig5-case2", "fig5-case3", "fig6-double-integrator", "random-2d",
            "random-3d"} <= set(scens)
    assert scens["fig5-case2"].modulation["free"] == "biased"
    assert scens["fig6-double-integrator"].upper == (0,)
    assert scens["fig5-case3"].dim == 3
    for s in scens.values():
        real = s.realize(0)
        assert real.x0.shape[1] == s.dim
        assert len(real.obstacles) >= 1


def test_random_field_is_seeded_and_starts_outside_obstacles() -> None:
    scen = builtin_ds_scenarios()["random-3d"]
    a, b, c = scen.realize(3), scen.realize(3), scen.realize(4)
    assert a.obstacle_specs == b.obstacle_specs
    np.testing.assert_array_equal(a.x0, b.x0)
    assert a.obstacle_specs != c.obstacle_specs
    for obs in a.obstacles:
        h = np.asarray(obs.evaluate(a.x0, 0.0)[0])
        assert np.all(h > 0)
        assert float(obs.evaluate(a.goal, 0.0)[0]) > 0


def test_compare_tasks_one_row_per_method_scenario_seed() -> None:
    scens = builtin_ds_scenarios()
    tasks = compare_tasks([scens["fig5-case1"], scens["random-2d"]], seeds=3)
    n_ds = len(DS_METHODS)
    assert len(tasks) == n_ds * 1 + n_ds * 3
    keys = {(t.scenario_name, t.method, t.seed) for t in tasks}
    assert len(keys) == len(tasks)
    assert [t.index for t in tasks] == list(range(len(tasks)))
    # every seed returns a trace: the CLI keeps seed 0's and the worst seed's (FigureKeeper)
    assert all(t.trace for t in tasks)
    assert not any(t.trace for t in compare_tasks([scens["random-2d"]], seeds=2, trace=False))
    sub = compare_tasks([scens["fig5-case1"], "paper-case1"], methods=["edsm", "pn"])
    assert [(t.scenario_name, t.method) for t in sub] == [("fig5-case1", "edsm"),
                                                         ("paper-case1", "pn")]


def test_uav_rows_pn_collides_edsm_law_does_not() -> None:
    rows = {m: run_task(Task(0, m, "paper-case1", 0, (), True)) for m in ("pn", "pn+edsm")}
    pn, edsm = rows["pn"][0], rows["pn+edsm"][0]
    assert pn["kind"] == edsm["kind"] == "uav"
    assert pn["collisions"] == 1 and pn["min_clearance"] < 0
    assert edsm["collisions"] == 0 and edsm["min_clearance"] > 0
    assert edsm["intercepted"] is True
    assert edsm["peak_overload_g"] <= 2.5 + 1e-9
    trace = rows["pn+edsm"][1]
    assert trace is not None and trace["uav"].shape[1] == 2
    assert float(np.min(trace["clearance"])) >= edsm["min_clearance"] - 1e-9


def test_sweep_setups_are_left_to_the_sweep_command() -> None:
    # issue 9: tau-sweep and alpha-sweep gave identical compare rows; they are now only run
    # by `edsm-qp sweep` (or when named), and named they differ
    from edsm_qp.compare import default_scenarios

    names = [s if isinstance(s, str) else s.name for s in default_scenarios()]
    assert "paper-case1" in names and "paper-case2" in names and "fig5-case1" in names
    assert "tau-sweep" not in names and "alpha-sweep" not in names
    rows = [run_task(Task(0, "pn+edsm", n, 0, (), False))[0] for n in ("tau-sweep", "alpha-sweep")]
    assert not task_rows_equal([{**rows[0], "scenario": ""}], [{**rows[1], "scenario": ""}])
    assert rows[0]["effort"] != pytest.approx(rows[1]["effort"], rel=0.05)


def test_rows_have_the_schema_and_no_nan(line_rows: dict[str, dict]) -> None:
    for row in line_rows.values():
        # the columns, then the per-call time histogram (results.json only, not a CSV column)
        assert list(row) == [*COLUMNS, HIST_KEY]
        for k, v in row.items():
            if isinstance(v, float):
                assert math.isfinite(v), k


def test_same_task_gives_the_same_row() -> None:
    scen = builtin_ds_scenarios()["random-2d"]
    short = replace(scen, t_final=2.0)
    a = run_task(Task(0, "edsm+qp", short, 1, (), False))[0]
    b = run_task(Task(0, "edsm+qp", short, 1, (), False))[0]
    c = run_task(Task(0, "edsm+qp", short, 2, (), False))[0]
    assert task_rows_equal([a], [b])
    assert not task_rows_equal([a], [c])


def test_method_errors_become_a_status() -> None:
    scen = ds_scenario_from_dict(circle_on_the_line(1.0))
    row, trace = run_task(Task(0, "edsm", scen, 0, (("rho", -1.0),), True))
    assert row["status"].startswith("error:")
    assert trace is None


def test_unknown_names_are_rejected() -> None:
    with pytest.raises(InputError, match="unknown method"):
        get_method("apf")
    with pytest.raises(ScenarioError, match="unknown scenario"):
        resolve_scenario("no-such-scenario")
    with pytest.raises(InputError, match="does not apply|UAV method"):
        _build_uav_method_on_ds()


def _build_uav_method_on_ds() -> None:
    from edsm_qp.compare.methods import build_ds_step

    scen = ds_scenario_from_dict(circle_on_the_line(1.0))
    build_ds_step("pn", scen, scen.realize(0))


@pytest.mark.parametrize(
    ("patch", "message"),
    [
        ({"system": {"type": "spline"}}, "system.type"),
        ({"dim": 0}, "dim"),
        ({"dt": 0.0}, "dt"),
        ({"x0": []}, "initial states"),
        ({"obstacles": [{"type": "cube"}]}, "obstacles"),
        ({"obstacles": [{"type": "sphere", "center": [0.0], "radius": 1.0}]}, "center"),
        ({"modulation": {"scaling": "linear"}}, "scaling"),
    ],
)
def test_bad_scenarios_name_the_problem(patch: dict, message: str) -> None:
    data = circle_on_the_line()
    data.update(patch)
    with pytest.raises(ScenarioError, match=message):
        ds_scenario_from_dict(data)


def test_user_toml_scenario(tmp_path) -> None:
    p = tmp_path / "mine.toml"
    p.write_text(
        'name = "mine"\ndim = 2\nt_final = 1.0\ndt = 0.05\nx0 = [[-3.0, 0.2]]\n'
        '[system]\ntype = "linear"\nx_star = [0.0, 0.0]\n'
        '[[obstacles]]\ntype = "ellipsoid"\ncenter = [-1.5, 0.0]\naxes = [0.3, 0.6]\n',
        encoding="utf-8",
    )
    scen = resolve_scenario(str(p))
    assert scen == load_ds_scenario(p)
    assert scen.name == "mine" and scen.source == str(p)
    bad = tmp_path / "bad.toml"
    bad.write_text("name = [", encoding="utf-8")
    with pytest.raises(ScenarioError, match="not valid TOML"):
        resolve_scenario(str(bad))
    with pytest.raises(ScenarioError, match="not found"):
        resolve_scenario(str(tmp_path / "missing.toml"))


def test_user_uav_toml_scenario(tmp_path) -> None:
    from edsm_qp.guidance import scenario_dir

    p = tmp_path / "my-uav.toml"
    p.write_text((scenario_dir() / "paper-case2.toml").read_text(encoding="utf-8"),
                 encoding="utf-8")
    ref = resolve_scenario(str(p))
    assert isinstance(ref, str)
    row = run_task(Task(0, "pn+edsm", ref, 0, (), False))[0]
    builtin = run_task(Task(0, "pn+edsm", "paper-case2", 0, (), False))[0]
    assert row["scenario"] == "my-uav" and row["status"] == "ok"
    assert task_rows_equal([dict(row, scenario="x")], [dict(builtin, scenario="x")])


def test_result_writer_is_incremental_and_ordered(tmp_path) -> None:
    w = ResultWriter(tmp_path, meta={"command": "test"})
    rows = [dict.fromkeys(COLUMNS) | {"scenario": "s", "method": m, "seed": 0, "params": {}}
            for m in ("a", "b")]
    w.add(1, rows[1])
    with (tmp_path / "results.csv").open(encoding="utf-8") as fh:
        assert len(list(csv.reader(fh))) == 2  # header + the finished row
    assert json.loads((tmp_path / "results.json").read_text())["rows"][0]["method"] == "b"
    w.add(0, rows[0])
    w.finalize()
    with (tmp_path / "results.csv").open(encoding="utf-8") as fh:
        got = list(csv.DictReader(fh))
    assert [r["method"] for r in got] == ["a", "b"]
    data = json.loads((tmp_path / "results.json").read_text())
    assert [r["method"] for r in data["rows"]] == ["a", "b"]
    assert data["meta"] == {"command": "test"}


def test_timing_stats_and_clearance_history() -> None:
    st = timing_stats(np.array([1e-6, 2e-6, 3e-6, 4e-6, 100e-6]))
    assert st["t_median_us"] == pytest.approx(3.0)
    assert st["t_max_us"] == pytest.approx(100.0)
    assert st["t_p95_us"] == pytest.approx(np.percentile([1, 2, 3, 4, 100], 95))
    assert timing_stats(np.zeros(0))["t_median_us"] is None
    from edsm_qp import Ellipsoid, Sphere

    obs = (Sphere([1.0, 0.0], 0.5), Ellipsoid([0.0, 2.0], [1.0, 0.5]))
    X = np.array([[0.0, 0.0], [1.0, 1.0], [3.0, 0.0]])
    H, C = clearance_history(obs, np.zeros(3), X)
    np.testing.assert_allclose(C[:, 0], np.linalg.norm(X - [1.0, 0.0], axis=1) - 0.5)
    np.testing.assert_allclose(H[:, 1], X[:, 0] ** 2 + ((X[:, 1] - 2.0) / 0.5) ** 2 - 1.0)
    np.testing.assert_allclose(C[:, 1], H[:, 1])  # non-spheres report h


def test_uniform_flow_scenario_has_no_goal_metrics() -> None:
    data = circle_on_the_line(2.0)
    data["system"] = {"type": "uniform", "velocity": [1.0, 0.0]}
    scen = ds_scenario_from_dict(data)
    row = run_task(Task(0, "edsm", scen, 0, (), False))[0]
    assert row["status"] == "ok"
    assert row["converged"] is None and row["final_error"] is None
    assert row["path_length"] > 1.0  # moved around the circle, ~2 m of flow


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 10_000), dim=st.sampled_from([2, 3]))
def test_random_fields_are_valid_for_any_seed(seed: int, dim: int) -> None:
    scen = builtin_ds_scenarios()[f"random-{dim}d"]
    real = scen.realize(seed)
    assert scen.random is not None and real.goal is not None
    centres = np.array([s["center"] for s in real.obstacle_specs])
    radii = np.array([s["radius"] for s in real.obstacle_specs])
    keep = float(scen.random["keep_out"])
    assert len(radii) == int(scen.random["n_obstacles"])
    gaps = np.linalg.norm(centres[:, None] - centres[None], axis=-1) - radii[:, None] - radii
    assert np.all(gaps[~np.eye(len(radii), dtype=bool)] >= keep - 1e-12)
    for x in np.vstack([real.x0, real.goal]):
        assert np.all(np.linalg.norm(centres - x, axis=1) - radii >= keep - 1e-12)
