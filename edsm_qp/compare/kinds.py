"""The scenario-kind registry: one record per kind of scenario the comparison runs.

A kind (``"ds"``, ``"uav"``, ``"multirotor"``, ``"fixedwing"``) says which methods apply, where
its built-in scenarios come from and how a scenario file of that kind is loaded, which function
runs one task, which metrics its summary shows (from the metric table
:data:`~edsm_qp.compare.metrics.METRICS`), what its success rate is, how a sweep of it is
plotted, and which function draws its figures.  The runner, the CLI and the report only read
:data:`KINDS`; a new kind is one more record (:func:`register`).

Functions are named as ``"module:function"`` and imported when first used
(:func:`resolve`): the runners and loaders pull in optional dependencies (guidance, rotorpy),
and the figure makers live in :mod:`edsm_qp.report`, a layer above this one.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cache
from typing import Any

from .._validate import lookup
from ..errors import InputError
from .metrics import METRIC, summary_column

__all__ = ["KINDS", "ScenarioKind", "get_kind", "register", "resolve"]


@dataclass(frozen=True)
class ScenarioKind:
    """Everything the comparison knows about one kind of scenario.

    Attributes
    ----------
    name
        The kind (the rows' ``kind`` column, a scenario file's ``kind`` key).
    heading
        Section heading of its tables in the report.
    family
        The :attr:`~edsm_qp.compare.methods.Method.kind` of the methods it runs.
    only
        The subset of that family it runs (``None``: every one), in registry order.
    builtins
        ``"module:function"``: ``() -> {name: scenario reference}`` of the built-in scenarios.
    defaults
        ``"module:function"``: ``() -> [references]`` that ``edsm-qp compare`` runs by default.
    load
        ``"module:function"``: ``(path) -> scenario reference`` for a TOML file of this kind.
    ready
        ``"module:function"``: ``(reference) -> reference``, raising
        :class:`~edsm_qp.errors.ScenarioError` with the install hint when the kind needs an
        optional dependency that is missing; ``""`` when it needs none.
    run
        ``"module:function"``: ``(task, row) -> trace or None``; fills the tidy ``row``.
    figures
        ``"module:function"``: ``(traces, trajectories_png, histories_png) -> None``.
    listing
        ``"module:function"``: ``() -> [(name, description)]`` for ``edsm-qp scenarios``.
    files
        ``"module:function"``: ``() -> {name: TOML path}`` for ``edsm-qp scenarios --show``,
        or ``""`` when the kind's files are not shown.
    summary
        Summary columns: metric keys, or ``(key, header)`` where this kind's header (unit)
        differs from the metric table's.
    success
        ``(row key, label)`` of the success rate, or ``None``.
    clearance_unit
        Unit of ``min_clearance`` in the summary's header.
    names_measure
        The terminal table names what ``min_clearance`` measures (distance or ``h``).
    separate_seeds
        Its seed count is ``compare_tasks(..., multirotor_seeds=)`` (slow flights).
    sweep_method
        Method ``edsm-qp sweep`` runs without ``--method``.
    sweep_metrics
        Metrics plotted and tabled by a sweep.
    sweep_labels
        Axis labels (with units) of the swept metrics.
    param_units
        Units of the swept parameters.
    """

    name: str
    heading: str
    family: str
    builtins: str
    defaults: str
    load: str
    run: str
    figures: str
    listing: str
    summary: tuple[str | tuple[str, str], ...]
    success: tuple[str, str] | None
    only: tuple[str, ...] | None = None
    ready: str = ""
    files: str = ""
    clearance_unit: str = ""
    names_measure: bool = False
    separate_seeds: bool = False
    sweep_method: str = ""
    sweep_metrics: tuple[str, ...] = ()
    sweep_labels: dict[str, str] = field(default_factory=dict, hash=False)
    param_units: dict[str, str] = field(default_factory=dict, hash=False)

    def __post_init__(self) -> None:
        for col in self.summary:
            key = col if isinstance(col, str) else col[0]
            if key not in METRIC:
                raise InputError(f"scenario kind {self.name!r}: summary column {key!r} is not "
                                 "in the metric table (edsm_qp.compare.metrics.METRICS)")

    @property
    def summary_columns(self) -> tuple[tuple[str, str, str], ...]:
        """``(row key, header, aggregation)`` per summary column (the report's tables)."""
        return tuple(summary_column(c) if isinstance(c, str) else summary_column(*c)
                     for c in self.summary)


#: The registered scenario kinds, in report order.
KINDS: dict[str, ScenarioKind] = {}


def register(kind: ScenarioKind) -> None:
    """Add (or replace) a scenario kind."""
    KINDS[kind.name] = kind


def get_kind(name: str) -> ScenarioKind:
    """The record of scenario kind ``name``.

    Raises
    ------
    InputError
        For an unknown kind (the message lists the registered ones).
    """
    return lookup(KINDS, name, "scenario kind")


@cache
def resolve(ref: str) -> Callable[..., Any]:
    """The function named by ``"module:function"`` (imported on first use).

    Raises
    ------
    InputError
        If ``ref`` is not of that form.
    """
    module, sep, name = ref.partition(":")
    if not sep or not module or not name:
        raise InputError(f"expected 'module:function', got {ref!r}")
    fn: Callable[..., Any] = getattr(importlib.import_module(module), name)
    return fn


_DS_SWEEP = ("min_clearance", "effort", "path_length", "collisions")
_COMMON_TAIL = ("t_median_us", "t_p99_us", "solver_failures")

register(ScenarioKind(
    name="ds",
    heading="Dynamical-system scenarios",
    family="ds",
    builtins="edsm_qp.compare.scenarios:builtin_ds_scenarios",
    defaults="edsm_qp.compare.scenarios:default_ds_scenarios",
    load="edsm_qp.compare.scenarios:load_ds_scenario",
    run="edsm_qp.compare.runner:run_ds",
    figures="edsm_qp.report.figures_ds:ds_figures",
    listing="edsm_qp.compare.scenarios:ds_listing",
    files="edsm_qp.compare.scenarios:ds_files",
    summary=("collisions", "collision_free", "min_clearance", "upper_violation",
             "limit_violation", "hold_entries", "hold_certified", "converged", "effort",
             "path_length", *_COMMON_TAIL, "violated_steps", "max_slack"),
    success=("converged", "converged"),
    clearance_unit="distance or h",
    names_measure=True,
    sweep_method="edsm",
    sweep_metrics=_DS_SWEEP,
    sweep_labels={"min_clearance": "min clearance [state units, or h]",
                  "effort": "effort ∫|u|² dt [units²/s³ or /s]",
                  "path_length": "path length [state units]",
                  "collisions": "collisions [count]"},
    param_units={"rho": "-", "tau": "1/state units", "beta": "-", "m": "-", "gamma": "1/s"},
))
register(ScenarioKind(
    name="uav",
    heading="UAV guidance scenarios",
    family="uav",
    builtins="edsm_qp.compare.uav:builtin_uav_scenarios",
    defaults="edsm_qp.compare.uav:default_uav_scenarios",
    load="edsm_qp.compare.uav:load_uav_scenario",
    run="edsm_qp.compare.uav:run_uav",
    figures="edsm_qp.report.figures_uav:uav_figures",
    listing="edsm_qp.compare.uav:uav_listing",
    files="edsm_qp.compare.uav:uav_files",
    summary=("collisions", ("min_clearance", "min clearance [m]"), "intercepted",
             "intercept_time", "miss_distance", "peak_overload_g", "limit_violation",
             ("effort", "effort [m²/s³]"), *_COMMON_TAIL, "max_slack"),
    success=("intercepted", "intercepted"),
    clearance_unit="m",
    sweep_method="pn+edsm",
    sweep_metrics=("min_clearance", "effort", "intercept_time", "peak_overload_g"),
    sweep_labels={"min_clearance": "min clearance [m]", "effort": "effort ∫a² dt [m²/s³]",
                  "intercept_time": "intercept time [s]",
                  "peak_overload_g": "peak overload [g]"},
    param_units={"tau": "-", "alpha": "m", "k": "1/s", "N": "-"},
))
register(ScenarioKind(
    name="multirotor",
    heading="Multirotor scenarios (rotorpy)",
    family="ds",
    only=("nominal", "dsm", "edsm", "dsm+qp", "edsm+qp", "cbf-qp"),
    builtins="edsm_qp.compare.multirotor:builtin_multirotor_scenarios",
    defaults="edsm_qp.compare.multirotor:default_multirotor_scenarios",
    load="edsm_qp.compare.multirotor:load_multirotor_scenario",
    ready="edsm_qp.compare.multirotor:require_rotorpy",
    run="edsm_qp.compare.multirotor:run_multirotor",
    figures="edsm_qp.report.figures_multirotor:multirotor_figures",
    listing="edsm_qp.compare.multirotor:multirotor_listing",
    files="edsm_qp.compare.multirotor:multirotor_files",
    summary=("collisions", ("min_clearance", "min clearance [m]"),
             ("converged", "reached goal [-]"), "time_to_goal", "tracking_error",
             "accel_error", "peak_thrust", "peak_tilt", *_COMMON_TAIL),
    success=("converged", "reached goal"),
    clearance_unit="m",
    separate_seeds=True,
    sweep_method="edsm",
    sweep_metrics=_DS_SWEEP,
))
_FW = "edsm_qp.compare.fixedwing:"  # the fixed-wing kind's functions
register(ScenarioKind(
    name="fixedwing",
    heading="Fixed-wing scenarios (JSBSim)",
    family="uav",
    builtins=_FW + "builtin_fixedwing_scenarios", defaults=_FW + "default_fixedwing_scenarios",
    load=_FW + "load_fixedwing_scenario", ready=_FW + "require_jsbsim",
    run=_FW + "run_fixedwing", listing=_FW + "fixedwing_listing", files=_FW + "fixedwing_files",
    figures="edsm_qp.report.figures_fixedwing:fixedwing_figures",
    summary=("collisions", ("min_clearance", "min clearance [m]"), "intercepted",
             "intercept_time", "miss_distance", "peak_load_factor", "peak_bank",
             ("accel_error", "accel. tracking err. rms [m/s²]"), *_COMMON_TAIL, "max_slack"),
    success=("intercepted", "intercepted"), clearance_unit="m", separate_seeds=True,
    sweep_method="pn+edsm",
    sweep_metrics=("min_clearance", "effort", "intercept_time", "peak_load_factor"),
    sweep_labels={**KINDS["uav"].sweep_labels, "peak_load_factor": "peak load factor [g]"},
    param_units=dict(KINDS["uav"].param_units),
))
