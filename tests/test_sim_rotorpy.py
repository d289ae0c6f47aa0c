"""The rotorpy closed loop (edsm_qp.sim) and the multirotor scenarios of the comparison.

Flights need rotorpy (the ``sim`` extra) and are skipped without it; scenario loading, geometry
and input validation do not.  Each flight is seeded and stops at the goal (a few seconds).
"""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest

from edsm_qp.compare.multirotor import (
    builtin_multirotor_scenarios,
    multirotor_scenario_from_dict,
    true_clearance,
)
from edsm_qp.compare.runner import Task, compare_tasks, resolve_scenario, run_task
from edsm_qp.errors import InputError, ScenarioError, ShapeError
from edsm_qp.sim import rotorpy_available

needs_rotorpy = pytest.mark.skipif(
    not rotorpy_available(), reason='rotorpy is not installed (pip install "edsm_qp[sim]")'
)


def _base(**over):
    data = {
        "name": "t", "kind": "multirotor", "t_final": 5.0, "start": [-2.0, 0.0, 1.0],
        "goal": [2.0, 0.0, 1.0],
        "obstacles": [{"type": "sphere", "center": [0.0, 0.0, 1.0], "radius": 0.3}],
    }
    data.update(over)
    return data


# -- no rotorpy needed -------------------------------------------------------------------------
def test_core_import_does_not_pull_rotorpy():
    code = ("import sys, edsm_qp, edsm_qp.sim, edsm_qp.compare.multirotor; "
            "print(any(m.split('.')[0] == 'rotorpy' for m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_builtins_and_their_margin():
    from edsm_qp.sim import margin

    scens = builtin_multirotor_scenarios()
    assert set(scens) == {"quadrotor-forest", "quadrotor-moving", "quadrotor-forest-wind",
                          "quadrotor-moving-noisy"}
    for s in scens.values():
        assert s.kind == "multirotor" and s.is_random and s.dt == 0.01
    for name in ("quadrotor-forest", "quadrotor-moving"):  # no disturbance: the lag part only
        s = scens[name]
        assert s.margin == pytest.approx(margin(4.0, s.approach_speed, 0.15, 0.01).lag)
    assert replace(scens["quadrotor-forest"], barrier={"k": 2.0, "margin": 0.2}).margin == 0.2


def test_forest_scenes_are_seeded_and_block_the_straight_path():
    scen = builtin_multirotor_scenarios()["quadrotor-forest"]
    assert scen.scene(4)[2] == scen.scene(4)[2]
    assert scen.scene(4)[2] != scen.scene(5)[2]
    for seed in range(20):
        start, goal, specs = scen.scene(seed)
        assert len(specs) == 12
        assert {s["type"] for s in specs} == {"sphere", "column"}
        line = start + np.linspace(0.0, 1.0, 400)[:, None] * (goal - start)
        hit = min(float(np.min(true_clearance(specs, p, 0.0, scen.radius))) for p in line)
        assert hit < 0.0, f"seed {seed}: the straight path is free"
        real = scen.realize(seed)
        assert real.x0.shape == (1, 6) and real.upper == (0, 1, 2)
        # the methods see every obstacle inflated by the vehicle radius (plus the margin)
        assert [o.radius for o in real.obstacles] == pytest.approx(
            [s["radius"] + scen.radius for s in specs])


def test_moving_scene_has_crossing_spheres():
    scen = builtin_multirotor_scenarios()["quadrotor-moving"]
    specs = scen.scene(0)[2]
    speeds = [np.linalg.norm(s["velocity"]) for s in specs if "velocity" in s]
    assert len(speeds) == 4 and all(0.3 <= v <= 1.0 for v in speeds)


def test_true_clearance_geometry():
    specs = [
        {"type": "sphere", "center": [0.0, 0.0, 1.0], "radius": 0.5, "velocity": [1.0, 0, 0]},
        {"type": "column", "center": [5.0, 0.0], "radius": 0.2, "height": 2.0},
    ]
    c = true_clearance(specs, np.array([2.0, 0.0, 1.0]), 1.0, 0.1)  # sphere moved to x = 1
    assert c[0] == pytest.approx(1.0 - 0.5 - 0.1)
    assert c[1] == pytest.approx(3.0 - 0.2 - 0.1)
    above = true_clearance(specs, np.array([5.0, 0.0, 2.5]), 0.0, 0.1)[1]  # over the top
    assert above == pytest.approx(0.5 - 0.1)
    inside = true_clearance(specs, np.array([5.1, 0.0, 1.0]), 0.0, 0.1)[1]
    assert inside == pytest.approx(-0.1 - 0.1)


@pytest.mark.parametrize(
    ("over", "match"),
    [
        ({"kind": "ds"}, "kind must be 'multirotor'"),
        ({"t_final": -1.0}, "t_final"),
        ({"dt": 10.0}, "dt <= t_final"),
        ({"substeps": 0}, "substeps"),
        ({"vehicle": "x500"}, "vehicle"),
        ({"start": [0.0, 1.0]}, "start must be a list of 3"),
        ({"barrier": {"margin": -0.1}}, "margin"),
        ({"barrier": {"k": 0}}, "barrier.k"),
        ({"system": {"kp": "fast"}}, "system.kp"),
        ({"obstacles": [{"type": "cube", "center": [0, 0, 0], "radius": 1}]}, "type"),
        ({"obstacles": [{"type": "column", "center": [0, 0, 0], "radius": 1}]}, "center"),
        ({"start": [0.1, 0.0, 1.0]}, "inside obstacles"),
        ({"random": {"n_spheres": 1, "on_path": 2}}, "on_path"),
        ({"random": {"speed": [1.0, 0.5]}}, "speed"),
    ],
)
def test_bad_scenarios_raise_scenario_error(over, match):
    with pytest.raises(ScenarioError, match=match):
        multirotor_scenario_from_dict(_base(**over))


def test_without_rotorpy_naming_a_multirotor_scenario_says_what_to_install(monkeypatch):
    import edsm_qp.sim
    from edsm_qp.compare.runner import default_scenarios

    monkeypatch.setattr(edsm_qp.sim, "rotorpy_available", lambda: False)
    with pytest.raises(ScenarioError, match=r"edsm_qp\[sim\]"):
        resolve_scenario("quadrotor-forest")
    assert not any(getattr(s, "kind", "") == "multirotor" for s in default_scenarios())


def test_multirotor_tasks_run_the_ds_methods_with_their_own_seed_count():
    scen = builtin_multirotor_scenarios()["quadrotor-moving"]
    tasks = compare_tasks([scen], seeds=3, multirotor_seeds=2)
    assert sorted({t.method for t in tasks}) == sorted(
        ["nominal", "dsm", "edsm", "dsm+qp", "edsm+qp", "cbf-qp"])
    assert len(tasks) == 12 and {t.seed for t in tasks} == {0, 1}
    with pytest.raises(InputError):
        compare_tasks([scen], multirotor_seeds=0)


# -- flights -----------------------------------------------------------------------------------
@needs_rotorpy
def test_fly_rejects_bad_input():
    from edsm_qp.sim import fly

    def hover(x, t):
        return np.concatenate([x[3:], np.zeros(3)])

    with pytest.raises(ShapeError):
        fly(hover, [0.0, 0.0], 1.0)
    with pytest.raises(InputError, match="dt"):
        fly(hover, np.zeros(3), 0.01, dt=0.1)
    with pytest.raises(InputError, match="substeps"):
        fly(hover, np.zeros(3), 1.0, substeps=0)
    with pytest.raises(InputError, match="vehicle"):
        fly(hover, np.zeros(3), 1.0, vehicle="x500")
    with pytest.raises(InputError, match=r"\(6,\)"):
        fly(lambda x, t: np.zeros(3), np.zeros(3), 1.0)


@needs_rotorpy
def test_acceleration_lag_of_the_crazyflie_is_the_margin_lag():
    from edsm_qp.sim import acceleration_lag

    tau = acceleration_lag(3.0, 0.3)
    # the built-ins' margin uses lag = 0.15 s: the measured value, to 0.01 s
    assert tau == pytest.approx(0.15, abs=0.01)


@needs_rotorpy
def test_forest_flight_edsm_safe_nominal_collides():
    scen = builtin_multirotor_scenarios()["quadrotor-forest"]
    rows = {}
    for m in ("nominal", "edsm"):
        row, trace = run_task(Task(0, m, scen, seed=3, trace=True))
        assert row["status"] == "ok", row["status"]
        rows[m] = row
    assert rows["nominal"]["collisions"] == 1 and rows["nominal"]["min_clearance"] < 0
    assert rows["nominal"]["converged"] == 0.0 and rows["nominal"]["time_to_goal"] is None
    e = rows["edsm"]
    assert e["collisions"] == 0 and e["min_clearance"] > 0.0
    assert e["converged"] == 1.0 and 3.0 < e["time_to_goal"] < scen.t_final
    # ṗ = v holds: EDSM keeps the upper part; the reference is one period ahead of the state
    assert e["upper_violation"] < 1e-9
    assert 0.0 < e["tracking_error"] < 5e-3
    assert e["accel_error"] > 0.1  # the real vehicle lags the commanded acceleration
    assert 1.0 < e["peak_thrust"] < 2.0 and 5.0 < e["peak_tilt"] < 60.0
    assert e["t_median_us"] > 0 and e["calls"] == round(e["time_to_goal"] / scen.dt)
    assert trace["kind"] == "multirotor" and trace["status"] == "reached"
    assert np.min(trace["clearance"]) > 0.0


@needs_rotorpy
def test_moving_flight_through_the_cli(tmp_path):
    from edsm_qp.cli import main

    out = tmp_path / "rep"
    code = main(["compare", "--scenario", "quadrotor-moving", "--method", "nominal",
                 "--method", "edsm+qp", "--seeds", "1", "--out", str(out), "--workers", "0",
                 "--no-progress"])
    assert code == 0
    with (out / "results.csv").open(encoding="utf-8") as fh:
        rows = {r["method"]: r for r in csv.DictReader(fh)}
    assert set(rows) == {"nominal", "edsm+qp"}
    assert rows["edsm+qp"]["kind"] == "multirotor"
    assert int(rows["nominal"]["collisions"]) == 1
    assert int(rows["edsm+qp"]["collisions"]) == 0
    assert float(rows["edsm+qp"]["min_clearance"]) > 0.0
    assert float(rows["edsm+qp"]["converged"]) == 1.0
    assert int(rows["edsm+qp"]["solver_failures"]) == 0
    md = (out / "report.md").read_text(encoding="utf-8")
    assert "Multirotor scenarios (rotorpy)" in md and "time to goal [s]" in md
    meta = json.loads((out / "results.json").read_text(encoding="utf-8"))["meta"]
    assert "quadrotor-moving" in meta["scenarios"]
    if (out / "figures").exists():
        assert (out / "figures" / "quadrotor-moving_trajectories.png").stat().st_size > 0
        assert (out / "figures" / "quadrotor-moving_histories.png").stat().st_size > 0


@needs_rotorpy
def test_example_quadrotor_forest(tmp_path, monkeypatch, capsys):
    pytest.importorskip("matplotlib")
    import importlib.util
    import re
    from pathlib import Path

    examples = Path(__file__).resolve().parents[1] / "examples"
    monkeypatch.syspath_prepend(str(examples))
    import _plotting

    monkeypatch.setattr(_plotting, "OUTPUT", tmp_path)
    spec = importlib.util.spec_from_file_location("quadrotor_forest",
                                                  examples / "quadrotor_forest.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    monkeypatch.setitem(sys.modules, "quadrotor_forest", mod)
    spec.loader.exec_module(mod)
    mod.main()
    assert (tmp_path / "quadrotor_forest.png").read_bytes()[:4] == b"\x89PNG"
    out = capsys.readouterr().out
    rows = dict(re.findall(r"^(nominal|edsm\+qp|edsm)\s+(.*)$", out, re.M))
    assert rows["nominal"].startswith("stopped: collision")
    for m in ("edsm", "edsm+qp"):
        assert rows[m].startswith("reached")
        assert float(re.search(r"min clearance = ([+-][0-9.]+)", rows[m]).group(1)) > 0.0
