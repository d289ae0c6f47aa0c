"""The scenario-kind registry and the metric table: every record complete and used."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

from edsm_qp.compare.kinds import KINDS, ScenarioKind, get_kind, resolve
from edsm_qp.compare.methods import METHODS, methods_for
from edsm_qp.compare.metrics import (
    COLUMNS,
    HIGHER_IS_BETTER,
    LOWER_IS_BETTER,
    METRIC,
    METRICS,
    TIMING_COLUMNS,
)
from edsm_qp.compare.runner import Task, compare_tasks, resolve_scenario, run_task
from edsm_qp.errors import InputError

FUNCTION_FIELDS = ("builtins", "defaults", "load", "run", "figures", "listing")


def test_the_three_kinds_are_registered_in_report_order():
    assert list(KINDS)[:3] == ["ds", "uav", "multirotor"]


@pytest.mark.parametrize("name", sorted(KINDS))
def test_every_function_of_a_record_resolves(name):
    kind = KINDS[name]
    refs = [getattr(kind, f) for f in FUNCTION_FIELDS]
    refs += [r for r in (kind.files, kind.ready) if r]
    for ref in refs:
        assert callable(resolve(ref)), ref


@pytest.mark.parametrize("name", sorted(KINDS))
def test_methods_of_a_record_are_registered_methods(name):
    kind = KINDS[name]
    methods = methods_for(name)
    assert methods, name
    assert all(m.name in METHODS and m.kind == kind.family for m in methods)
    if kind.only is not None:
        assert [m.name for m in methods] == [m for m in METHODS if m in kind.only]
    if kind.sweep_method:
        assert kind.sweep_method in {m.name for m in methods}


@pytest.mark.parametrize("name", sorted(KINDS))
def test_metric_keys_of_a_record_are_in_the_metric_table(name):
    kind = KINDS[name]
    keys = [c if isinstance(c, str) else c[0] for c in kind.summary]
    keys += list(kind.sweep_metrics) + list(kind.sweep_labels)
    if kind.success is not None:
        keys.append(kind.success[0])
    assert keys and all(k in METRIC for k in keys), [k for k in keys if k not in METRIC]
    cols = kind.summary_columns
    assert [c[0] for c in cols] == [c if isinstance(c, str) else c[0] for c in kind.summary]
    assert all(how in ("sum", "min", "max", "mean", "median") for _, _, how in cols)
    assert all(header for _, header, _ in cols)


@pytest.mark.parametrize("name", sorted(KINDS))
def test_the_report_reads_every_record(name):
    from edsm_qp.report import KINDS as REPORT_KINDS
    from edsm_qp.report.figures import FIGURE_MAKERS, figure_maker

    assert REPORT_KINDS[name].columns == KINDS[name].summary_columns
    assert REPORT_KINDS[name].success == KINDS[name].success
    assert FIGURE_MAKERS[name] == KINDS[name].figures
    assert callable(figure_maker(name))


def _tiny_task(name: str) -> Task:
    """One short task of a built-in scenario of kind ``name``."""
    kind = KINDS[name]
    if kind.ready:
        pytest.importorskip("rotorpy")
    scenarios = resolve(kind.builtins)()
    assert scenarios, name
    scen = resolve_scenario(sorted(scenarios)[0])
    if hasattr(scen, "t_final"):
        scen = replace(scen, t_final=min(float(scen.t_final), 0.3))
    tasks = compare_tasks([scen], [m.name for m in methods_for(name)][:1], trace=True)
    assert tasks
    return tasks[0]


@pytest.mark.parametrize("name", sorted(KINDS))
def test_the_runner_of_every_kind_runs_a_tiny_task(name):
    row, trace = run_task(_tiny_task(name))
    assert row["status"] == "ok" or row["status"].startswith("stopped"), row["status"]
    assert row["kind"] == name
    assert set(row) >= set(COLUMNS) - {"wall_s"}
    assert trace is not None and trace["kind"] == name


def test_get_kind_names_the_registered_kinds():
    with pytest.raises(InputError, match="ds, uav, multirotor"):
        get_kind("nope")


def test_resolve_needs_module_and_function():
    with pytest.raises(InputError, match="module:function"):
        resolve("edsm_qp.compare.runner")


def test_a_record_with_an_unknown_metric_is_refused():
    with pytest.raises(InputError, match="not in the metric table"):
        replace(KINDS["ds"], summary=("collisions", "no_such_metric"))


def test_metric_table_derives_the_old_sets():
    assert COLUMNS == tuple(m.key for m in METRICS)
    assert len(set(COLUMNS)) == len(COLUMNS)
    assert not HIGHER_IS_BETTER & LOWER_IS_BETTER
    assert TIMING_COLUMNS == {"t_median_us", "t_p95_us", "t_p99_us", "t_max_us", "wall_s"}
    assert HIGHER_IS_BETTER == {"min_clearance", "converged", "intercepted", "collision_free",
                                "hold_certified"}
    for m in METRICS:
        assert m.better in ("", "higher", "lower")
        assert m.how in ("", "sum", "min", "max", "mean", "median")
        assert m.tie >= 0 and (m.violation is None or math.isfinite(m.violation))
        assert not m.better or m.how, m.key  # a ranked metric is summed up somehow


def test_a_new_kind_is_one_record():
    ds = KINDS["ds"]
    new = ScenarioKind(**{**{f: getattr(ds, f) for f in ds.__dataclass_fields__},
                          "name": "ds-copy", "heading": "copy"})
    assert new.summary_columns == ds.summary_columns
