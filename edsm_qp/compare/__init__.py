"""Comparison of obstacle-avoidance methods on shared scenarios.

* :mod:`~edsm_qp.compare.kinds` — the scenario-kind registry (``"ds"``, ``"uav"``,
  ``"multirotor"``: methods, built-ins, loader, runner, summary columns, figure maker);
* :mod:`~edsm_qp.compare.scenarios` — DS scenarios (built-in TOML files and a loader);
* :mod:`~edsm_qp.compare.uav` — UAV guidance scenarios (built-ins, loader, one run);
* :mod:`~edsm_qp.compare.multirotor` — rotorpy multirotor scenarios (schema, one flight);
* :mod:`~edsm_qp.compare.methods` — the method registry (``nominal``, ``dsm``, ``edsm``,
  ``dsm+qp``, ``edsm+qp``, ``cbf-qp``; UAV: ``pn``, ``pn+edsm``, ``pn+edsm+qp``, ``pn+cbf-qp``);
* :mod:`~edsm_qp.compare.metrics` — the metric table (MATH §7) and the row schema;
* :mod:`~edsm_qp.compare.runner` — tasks, one run per task, incremental CSV/JSON files
  (written atomically), reading them back checked, and resuming a run (its signature).

:func:`run_comparison` ties them together (the ``edsm-qp compare`` command without the report).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from .methods import DS_METHODS, METHODS, UAV_METHODS, Method, build_ds_step, get_method
from .metrics import COLUMNS, TIMING_COLUMNS
from .runner import (
    ResultWriter,
    Task,
    compare_tasks,
    default_scenarios,
    resolve_scenario,
    run_signature,
    run_task,
    sweep_tasks,
    task_rows_equal,
)
from .scenarios import DSScenario, builtin_ds_scenarios, ds_scenario_from_dict, load_ds_scenario

__all__ = [
    "COLUMNS",
    "DSScenario",
    "DS_METHODS",
    "METHODS",
    "Method",
    "ResultWriter",
    "TIMING_COLUMNS",
    "Task",
    "UAV_METHODS",
    "build_ds_step",
    "builtin_ds_scenarios",
    "compare_tasks",
    "default_scenarios",
    "ds_scenario_from_dict",
    "get_method",
    "load_ds_scenario",
    "resolve_scenario",
    "run_comparison",
    "run_task",
    "sweep_tasks",
    "task_rows_equal",
]


def run_comparison(
    scenarios: Sequence[str | DSScenario] | None = None,
    methods: Sequence[str] | None = None,
    seeds: int = 1,
    out: str | Path | None = None,
    workers: int | None = 0,
    scheduler: str | None = None,
    trace: bool = False,
) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """Run a comparison and return ``(rows, traces)`` in task order.

    Parameters
    ----------
    scenarios
        Names, TOML paths or :class:`DSScenario` objects; default every built-in.
    methods
        Method names; default every applicable one.
    seeds
        Seeds per random-field scenario [count].
    out
        If given, ``results.csv`` / ``results.json`` are written there incrementally (with
        the run signature in the JSON's ``meta``, as ``edsm-qp compare`` writes it).
    workers, scheduler
        Execution (see :func:`edsm_qp.distributed.run_tasks`); default sequential.
    trace
        Also return traces (trajectories) of seed 0.
    """
    from ..distributed import run_tasks
    from .runner import task_cost

    if scenarios is None:
        scens: list[Any] = default_scenarios()
    else:
        scens = [s if isinstance(s, DSScenario) else resolve_scenario(s) for s in scenarios]
    tasks = compare_tasks(scens, methods, seeds=seeds, trace=trace)
    writer = None
    if out is not None:
        signature = run_signature("compare", tasks, seeds=seeds, multirotor_seeds=seeds,
                                  t_final=None, dt=None)
        writer = ResultWriter(Path(out), meta={"signature": signature})

    def on_result(i: int, result: Any) -> None:
        if writer is not None:
            writer.add(tasks[i].index, result[0])

    results, _ = run_tasks(run_task, tasks, workers=workers, scheduler=scheduler,
                           on_result=on_result, cost=task_cost)
    if writer is not None:
        writer.finalize()
    rows = [r for r, _ in results]
    traces = [tr for _, tr in results if tr is not None]
    return rows, traces
