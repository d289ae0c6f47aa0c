"""UAV guidance with obstacle avoidance: PN, the EDSM avoidance law, QP filters, scenarios.

Planar engagement of Zhang, Wang & Yu (Chinese Journal of Aeronautics 2022), Sections 4-5;
the maths is in MATH.md sections 4-5.  Quick use::

    from edsm_qp.guidance import load_scenario, simulate
    res = simulate(load_scenario("paper-case1"), "pn+edsm")
    res.metrics.intercepted, res.metrics.min_clearance, res.metrics.peak_overload_g
"""

from __future__ import annotations

from .engagement import (
    Engagement,
    RelativeKinematics,
    body_terms,
    engagement,
    relative_kinematics,
)
from .laws import (
    G0,
    LAW_NAMES,
    XI_FORMS,
    EDSMGuidance,
    GuidanceLaw,
    ProportionalNavigation,
    QPGuidance,
    Snapshot,
    law_parameters,
    make_law,
)
from .scenarios import (
    GuidanceScenario,
    LawParameters,
    ObstacleSpec,
    SimulationSpec,
    SweepSpec,
    TargetSpec,
    UAVSpec,
    list_scenarios,
    load_scenario,
    scenario_dir,
)
from .simulation import GuidanceMetrics, GuidanceResult, run_sweep, simulate

__all__ = [
    "EDSMGuidance",
    "Engagement",
    "G0",
    "GuidanceLaw",
    "GuidanceMetrics",
    "GuidanceResult",
    "GuidanceScenario",
    "LAW_NAMES",
    "LawParameters",
    "ObstacleSpec",
    "ProportionalNavigation",
    "QPGuidance",
    "RelativeKinematics",
    "SimulationSpec",
    "Snapshot",
    "SweepSpec",
    "TargetSpec",
    "UAVSpec",
    "XI_FORMS",
    "body_terms",
    "engagement",
    "law_parameters",
    "list_scenarios",
    "load_scenario",
    "make_law",
    "relative_kinematics",
    "run_sweep",
    "scenario_dir",
    "simulate",
]
