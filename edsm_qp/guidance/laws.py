"""Guidance laws by name: proportional navigation, the EDSM avoidance law, two QP filters.

Every law is a callable object ``law(snapshot) -> a`` returning the UAV normal acceleration
[m/s^2] (positive turns left) from a :class:`Snapshot` of the engagement; given a 3-D snapshot
it returns the two components ``(a_1, a_2)`` along ``e_1`` (left) and ``e_2`` (up) of
:func:`~edsm_qp.guidance.normal_basis`.  Build them by name with :func:`make_law` (``"pn"``,
``"tpn"``, ``"pn+edsm"`` -- the safe multi-obstacle law, :mod:`edsm_qp.guidance.safe_law` --,
``"tpn+edsm"``, ``"pn+edsm-sum"`` / ``"tpn+edsm-sum"`` -- the paper's summed law, exact for one
acting obstacle only --, ``"pn+edsm+qp"``, ``"pn+cbf-qp"``) or directly from the classes.

Where things are: the laws' mathematics (the EDSM avoidance law, the scale factor ``xi``, the
invariance argument, the one kernel for d = 2 and 3) in :mod:`edsm_qp.guidance.kernel`, what
differs between the dimensions (and the planar fast paths) in
:mod:`edsm_qp.guidance.dimensions`, the QP laws in :mod:`edsm_qp.guidance.qp_guidance`,
parameter names and checks in :mod:`edsm_qp.guidance.parameters`.  This module maps the
names to the classes and re-exports them (their public import path).
"""

from __future__ import annotations

import inspect
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

from ..errors import InputError
from .kernel import (
    PLANAR,
    SPATIAL,
    Dimension,
    EDSMGuidance,
    GuidanceLaw,
    ProportionalNavigation,
    Row,
    Snapshot,
)
from .parameters import G0, LAW_NAMES, XI_FORMS
from .qp_guidance import QPGuidance
from .safe_law import GuidanceDiagnostics, SafeEDSMGuidance

if TYPE_CHECKING:
    from .scenarios import GuidanceScenario

__all__ = [
    "G0",
    "LAW_NAMES",
    "PLANAR",
    "SPATIAL",
    "XI_FORMS",
    "Dimension",
    "EDSMGuidance",
    "GuidanceDiagnostics",
    "GuidanceLaw",
    "ProportionalNavigation",
    "QPGuidance",
    "Row",
    "SafeEDSMGuidance",
    "Snapshot",
    "law_parameters",
    "make_law",
]

_LAWS: dict[str, tuple[type[GuidanceLaw], dict[str, Any]]] = {
    "pn": (ProportionalNavigation, {"variant": "pure"}),
    "tpn": (ProportionalNavigation, {"variant": "true"}),
    "pn+edsm": (SafeEDSMGuidance, {"variant": "pure"}),
    "tpn+edsm": (SafeEDSMGuidance, {"variant": "true"}),
    "pn+edsm-sum": (EDSMGuidance, {"variant": "pure"}),
    "tpn+edsm-sum": (EDSMGuidance, {"variant": "true"}),
    "pn+edsm+qp": (QPGuidance, {"variant": "pure", "rows": "edsm"}),
    "pn+cbf-qp": (QPGuidance, {"variant": "pure", "rows": "cbf"}),
}


def law_parameters(name: str) -> tuple[str, ...]:
    """Names of the parameters a law accepts (besides ``radii``)."""
    if name not in _LAWS:
        raise InputError(f"unknown guidance law {name!r}; expected one of {LAW_NAMES}")
    cls, fixed = _LAWS[name]
    sig = inspect.signature(cls.__init__)
    return tuple(p for p in sig.parameters if p not in ("self", "radii") and p not in fixed)


def make_law(name: str, scenario: GuidanceScenario | None = None,
             **params: Any) -> GuidanceLaw:
    """Build a guidance law by name.

    Parameters
    ----------
    name : str
        One of :data:`LAW_NAMES`.
    scenario : GuidanceScenario, optional
        Gives the obstacle radii and default parameters (its ``[guidance]`` table); parameters
        it sets that the law does not use are ignored.
    **params
        Law parameters overriding the scenario's (see the law classes); an unknown name raises
        :class:`~edsm_qp.errors.InputError`.  ``radii`` [m] is needed if no scenario is given.

    Returns
    -------
    GuidanceLaw
    """
    accepted = law_parameters(name)
    if scenario is not None and not (hasattr(scenario, "guidance")
                                     and hasattr(scenario, "obstacles")):
        raise InputError(f"scenario must be a GuidanceScenario (e.g. load_scenario(name)), got "
                         f"{scenario!r}")
    cls, fixed = _LAWS[name]
    unknown = sorted(set(params) - set(accepted) - {"radii"})
    if unknown:
        raise InputError(f"law {name!r} has no parameter(s) {unknown}; it accepts {accepted}")
    kwargs: dict[str, Any] = {}
    radii = params.pop("radii", None)
    if scenario is not None:
        base: Mapping[str, Any] = scenario.guidance
        kwargs.update({k: v for k, v in base.items() if k in accepted})
        if radii is None:
            radii = [o.radius for o in scenario.obstacles]
    kwargs.update(params)
    kwargs.update(fixed)
    if cls is ProportionalNavigation:
        return cls(**kwargs)
    if radii is None:
        raise InputError(f"law {name!r} needs a scenario or radii=[...] [m]")
    return cls(radii, **kwargs)  # type: ignore[call-arg]
