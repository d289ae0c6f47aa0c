"""QP safety filters: project an EDSM/DSM (or nominal) reference onto what the system can do.

* :class:`SafetyFilter` — state-space systems (MATH §6): upper-part equality, input box or rate
  limit, one slackened obstacle row per obstacle ("edsm" or "cbf" rows).
* :class:`UAVSafetyFilter` — the UAV's normal acceleration with the overload cap.
* :class:`UAVPolygonFilter` — the 3-D UAV's two normal-acceleration components, the overload
  circle as an inscribed polygon.
* :class:`CvxpyFilter` — the same projection QP in cvxpy (DPP), the test reference.
* :class:`OSQPCore` — the OSQP problem with fixed sparsity that both filters use.
* :class:`DAQPCore` — the same QP solved exactly by DAQP's dual active-set method
  (``solver="daqp"``, and the rescue where the compiled solve is absent or does not settle).
* :mod:`edsm_qp.qp.exact` — the whole call compiled (``solver="exact"``), also used by the OSQP
  default (rows, normalisation, finish, rescue) and by ``filter_batch``.

The modules, one concept each: :mod:`~edsm_qp.qp.projection` (the projection QP, its result),
:mod:`~edsm_qp.qp.problem` (the normalisation: reference + fast paths, ``PATHS``),
:mod:`~edsm_qp.qp.rows` (the obstacle rows: reference + fast paths, ``PATHS``),
:mod:`~edsm_qp.qp.backends` (the solver registry), :mod:`~edsm_qp.qp.rescue` (which solver
after which failure), :mod:`~edsm_qp.qp.filter` (the orchestration of one call),
:mod:`~edsm_qp.qp.batch_states` and :mod:`~edsm_qp.qp.batch` (``filter_batch``), the solver
adapters (:mod:`~edsm_qp.qp.core`, :mod:`~edsm_qp.qp.daqp_core`, :mod:`~edsm_qp.qp.cvxpy_ref`),
:mod:`~edsm_qp.qp.exact` (the compiled call) and :mod:`~edsm_qp.qp.uav` (the UAV filters).
"""

from __future__ import annotations

from edsm_qp.qp.backends import QpsolversBackend, available_solvers, make_backend
from edsm_qp.qp.core import DEFAULT_OSQP_SETTINGS, OSQPCore
from edsm_qp.qp.cvxpy_ref import CvxpyFilter
from edsm_qp.qp.daqp_core import DAQPCore
from edsm_qp.qp.filter import SafetyFilter
from edsm_qp.qp.problem import NormalisedProblem, ProjectionData, normalise
from edsm_qp.qp.projection import ProjectionSpec, RawSolution
from edsm_qp.qp.result import FilterResult
from edsm_qp.qp.uav import UAVPolygonFilter, UAVSafetyFilter

__all__ = [
    "DEFAULT_OSQP_SETTINGS",
    "CvxpyFilter",
    "DAQPCore",
    "FilterResult",
    "NormalisedProblem",
    "OSQPCore",
    "ProjectionData",
    "ProjectionSpec",
    "QpsolversBackend",
    "RawSolution",
    "SafetyFilter",
    "UAVPolygonFilter",
    "UAVSafetyFilter",
    "available_solvers",
    "make_backend",
    "normalise",
]
