"""edsm_qp — Extended Dynamic System Modulation and QP safety filters.

Real-time, provably safe obstacle avoidance of dynamical systems:

* :class:`EDSM` — Extended Dynamic System Modulation (Zhang, Wang & Yu, Chinese Journal of
  Aeronautics, 2022): a closed-form modulation ``G = H⁻¹ Λ H`` that keeps the upper part of the
  system and its equilibria;
* :class:`DSM` — Dynamic System Modulation (Khansari-Zadeh & Billard, Autonomous Robots, 2012),
  the baseline;
* :class:`SafetyFilter` — an OSQP projection of the modulated reference onto input limits and
  the upper-part dynamics;
* :mod:`edsm_qp.guidance` — the paper's UAV guidance law (PN + EDSM avoidance).
"""

from __future__ import annotations

from typing import Any

from .clutter import ClutterScene, clutter_scene
from .equilibria import SpuriousEquilibrium, find_spurious_equilibria
from .errors import (
    EDSMError,
    InputError,
    NonFiniteError,
    ScaleFactorError,
    ScenarioError,
    ShapeError,
    SolverNotFoundError,
)
from .modulation import DSM, EDSM, EDSMDiagnostics
from .obstacles import (
    BrakingBall,
    Ellipsoid,
    ExpandedObstacle,
    HalfSpace,
    Obstacle,
    ObstacleSet,
    Sphere,
    evaluate_obstacles,
)
from .scaling import ScaleFactors, exponential, power, scale_factors
from .simulate import BatchTrajectory, Trajectory, simulate_ivp, simulate_rk4, simulate_rk4_batch
from .systems import LinearAttractor, SecondOrderSystem

__version__ = "0.1.0"

__all__ = [
    "BatchTrajectory",
    "BrakingBall",
    "ClutterScene",
    "DSM",
    "EDSM",
    "EDSMDiagnostics",
    "EDSMError",
    "Ellipsoid",
    "ExpandedObstacle",
    "HalfSpace",
    "InputError",
    "LinearAttractor",
    "NonFiniteError",
    "Obstacle",
    "ObstacleSet",
    "SafetyFilter",
    "ScaleFactorError",
    "ScaleFactors",
    "ScenarioError",
    "SecondOrderSystem",
    "ShapeError",
    "SolverNotFoundError",
    "Sphere",
    "SpuriousEquilibrium",
    "Trajectory",
    "__version__",
    "clutter_scene",
    "evaluate_obstacles",
    "exponential",
    "find_spurious_equilibria",
    "power",
    "scale_factors",
    "simulate_ivp",
    "simulate_rk4",
    "simulate_rk4_batch",
]


def __getattr__(name: str) -> Any:
    # The QP filter imports osqp; load it on first use so `import edsm_qp` stays light.
    if name == "SafetyFilter":
        from .qp import SafetyFilter

        return SafetyFilter
    raise AttributeError(f"module 'edsm_qp' has no attribute {name!r}")
