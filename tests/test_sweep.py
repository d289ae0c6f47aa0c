"""Sweeps and scale-out: grids, parameter parsing, and distributed == sequential rows."""

from __future__ import annotations

import argparse
from dataclasses import replace

import pytest

from edsm_qp.cli import parse_param
from edsm_qp.compare import builtin_ds_scenarios, run_task, sweep_tasks, task_rows_equal
from edsm_qp.distributed import dask_available, run_tasks
from edsm_qp.errors import InputError


def tiny_random_field():
    """random-2d, shortened to 1.5 s: seeds change the field."""
    return replace(builtin_ds_scenarios()["random-2d"], t_final=1.5, dt=0.05)


def test_sweep_tasks_are_the_grid_times_seeds() -> None:
    scen = tiny_random_field()
    tasks = sweep_tasks(scen, "edsm+qp", {"rho": [0.5, 1.0, 2.0], "gamma": [1.0, 3.0]}, seeds=2)
    assert len(tasks) == 3 * 2 * 2
    points = {(dict(t.params)["rho"], dict(t.params)["gamma"], t.seed) for t in tasks}
    assert len(points) == len(tasks)
    assert [t.index for t in tasks] == list(range(len(tasks)))
    det = builtin_ds_scenarios()["fig5-case1"]
    assert len(sweep_tasks(det, "edsm", {"rho": [1.0, 2.0]}, seeds=5)) == 2  # not random


def test_sweep_rejects_a_method_of_the_other_kind() -> None:
    with pytest.raises(InputError, match="does not apply"):
        sweep_tasks(tiny_random_field(), "pn+edsm", {"tau": [1.0]})
    with pytest.raises(InputError, match="does not apply"):
        sweep_tasks("tau-sweep", "edsm", {"tau": [1.0]})


def test_swept_parameter_reaches_the_method() -> None:
    scen = tiny_random_field()
    rows = [run_task(t)[0] for t in sweep_tasks(scen, "edsm", {"rho": [0.3, 3.0]})]
    assert [r["params"] for r in rows] == [{"rho": 0.3}, {"rho": 3.0}]
    assert all(r["status"] == "ok" for r in rows)
    assert rows[0]["min_clearance"] != rows[1]["min_clearance"]


def test_uav_sweep_alpha_raises_clearance() -> None:
    tasks = sweep_tasks("alpha-sweep", "pn+edsm", {"alpha": [0.0, 10.0]})
    rows = [run_task(t)[0] for t in tasks]
    assert all(r["status"] == "ok" for r in rows)
    assert rows[1]["min_clearance"] > rows[0]["min_clearance"]  # the paper's alpha trend


@pytest.mark.parametrize(
    ("text", "name", "values"),
    [
        ("tau=0.1:3.0:15", "tau", None),
        ("alpha=0:10:6", "alpha", [0.0, 2.0, 4.0, 6.0, 8.0, 10.0]),
        ("rho=0.5,1,2", "rho", [0.5, 1.0, 2.0]),
        ("k=2", "k", [2.0]),
    ],
)
def test_parse_param(text: str, name: str, values: list[float] | None) -> None:
    got_name, got = parse_param(text)
    assert got_name == name
    if values is None:
        assert len(got) == 15 and got[0] == pytest.approx(0.1) and got[-1] == pytest.approx(3.0)
    else:
        assert got == pytest.approx(values)


@pytest.mark.parametrize("text", ["tau", "tau=", "=1", "tau=1:2", "tau=a:b:3", "tau=1:2:0",
                                  "tau=1,x", "tau=nan"])
def test_parse_param_rejects(text: str) -> None:
    with pytest.raises(argparse.ArgumentTypeError, match="--param|finite"):
        parse_param(text)


def test_sequential_run_delivers_results_in_order() -> None:
    seen: list[int] = []
    out, mode = run_tasks(abs, [-3, 1, -2], workers=0, on_result=lambda i, r: seen.append(i))
    assert (out, mode, seen) == ([3, 1, 2], "sequential", [0, 1, 2])
    with pytest.raises(InputError, match="workers"):
        run_tasks(abs, [1], workers=-1)


@pytest.mark.skipif(not dask_available(), reason="dask.distributed not installed")
def test_two_worker_local_cluster_gives_the_sequential_rows() -> None:
    scen = tiny_random_field()
    tasks = sweep_tasks(scen, "edsm+qp", {"gamma": [0.5, 2.0]}, seeds=2)
    tasks += sweep_tasks(scen, "dsm", {"rho": [1.0]}, seeds=2)
    tasks = [replace(t, index=i) for i, t in enumerate(tasks)]
    seq, mode_s = run_tasks(run_task, tasks, workers=0)
    finished: list[int] = []
    par, mode_p = run_tasks(run_task, tasks, workers=2, on_result=lambda i, r: finished.append(i))
    assert mode_s == "sequential" and mode_p == "local-cluster:2"
    assert sorted(finished) == list(range(len(tasks)))
    rows_s = [r for r, _ in seq]
    rows_p = [r for r, _ in par]
    assert all(r["status"] == "ok" for r in rows_s)
    assert task_rows_equal(rows_s, rows_p)
    assert [(r["method"], r["seed"], r["params"]) for r in rows_p] == [
        (t.method, t.seed, dict(t.params)) for t in tasks
    ]
