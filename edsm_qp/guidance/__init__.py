"""UAV guidance with obstacle avoidance: PN, the EDSM avoidance law, QP filters, scenarios.

Engagement of Zhang, Wang & Yu (Chinese Journal of Aeronautics 2022), Sections 4-5, planar
as in the paper or in three dimensions (moving spheres; a scenario with ``[x, y, z]``
positions, e.g. ``paper-case1-3d``); the maths is in MATH.md sections 4-5 and the docstrings
of :mod:`edsm_qp.guidance.engagement` and :mod:`edsm_qp.guidance.laws`.  Quick use::

    from edsm_qp.guidance import load_scenario, simulate
    res = simulate(load_scenario("paper-case1"), "pn+edsm")
    res.metrics.intercepted, res.metrics.min_clearance, res.metrics.peak_overload_g
"""

from __future__ import annotations

from .engagement import (
    COINCIDENT_DISTANCE,
    Engagement,
    RelativeKinematics,
    body_terms,
    body_terms_2d,
    body_terms_3d,
    engagement,
    frame_2d,
    frame_3d,
    normal_basis,
    relative_kinematics,
)
from .laws import (
    G0,
    LAW_NAMES,
    XI_FORMS,
    EDSMGuidance,
    GuidanceDiagnostics,
    GuidanceLaw,
    ProportionalNavigation,
    QPGuidance,
    SafeEDSMGuidance,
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
    "COINCIDENT_DISTANCE",
    "EDSMGuidance",
    "Engagement",
    "G0",
    "GuidanceDiagnostics",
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
    "SafeEDSMGuidance",
    "SimulationSpec",
    "Snapshot",
    "SweepSpec",
    "TargetSpec",
    "UAVSpec",
    "XI_FORMS",
    "body_terms",
    "body_terms_2d",
    "body_terms_3d",
    "engagement",
    "frame_2d",
    "frame_3d",
    "law_parameters",
    "list_scenarios",
    "load_scenario",
    "make_law",
    "normal_basis",
    "relative_kinematics",
    "run_sweep",
    "scenario_dir",
    "simulate",
]
