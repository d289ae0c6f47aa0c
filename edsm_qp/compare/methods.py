r"""The registry of methods the comparison runs.

Dynamical-system (DS) methods — each returns the commanded state derivative ``z`` for a state
``x`` at time ``t``; all are run with the same integrator and step:

* ``nominal`` — :math:`z = f(x)` (no avoidance);
* ``dsm`` — :math:`z = M(x) f(x)`, DSM (Khansari-Zadeh & Billard 2012);
* ``edsm`` — :math:`z = G(x) f(x)`, EDSM (Zhang, Wang & Yu 2022);
* ``dsm+qp`` / ``edsm+qp`` — the DSM / EDSM output as reference of the QP safety filter with
  the EDSM rows (MATH §6);
* ``cbf-qp`` — :math:`f(x)` as reference of the standard CBF-QP filter (rows ``"cbf"``).

UAV methods (``pn``, ``pn+edsm``, ``pn+edsm+qp``, ``pn+cbf-qp``) are guidance laws of
:mod:`edsm_qp.guidance` and run through its own simulator.

Method parameters (sweepable, all optional; they override the scenario's ``[modulation]`` /
``[filter]`` tables): ``rho`` [-] (power scale factor), ``tau`` [1/state units] (exponential
scale factor; implies ``scaling = "exponential"``), ``beta`` [-] (biased free vectors),
``m`` [-] (number of obstacle rows), ``gamma`` [1/s] (CBF rate of the QP rows),
``tail_effect`` (DSM).  UAV methods pass their parameters to ``make_law``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._validate import lookup
from ..dsm import DSM
from ..edsm import EDSM
from ..errors import InputError
from ..scaling import exponential, power
from .kinds import KINDS
from .scenarios import DSScenario, Realization

__all__ = [
    "DS_METHODS",
    "HOLD_METHODS",
    "METHODS",
    "Method",
    "UAV_METHODS",
    "build_ds_step",
    "DS_METHOD_PARAMS",
    "get_method",
    "methods_for",
]

#: A DS step: ``(x, t) -> (z, filter_result_or_None)``.
DSStep = Callable[[np.ndarray, float], tuple[np.ndarray, Any]]

DS_PARAMS = ("rho", "tau", "beta", "m", "gamma", "tail_effect", "scaling", "free")

_EDSM_PARAMS = ("rho", "tau", "beta", "scaling", "free")
#: The parameters each DS method actually uses (a sweep of any other one is refused); the
#: safe rule ("edsm", "edsm+qp") has no ``m``: it blends every obstacle in influence.
DS_METHOD_PARAMS: dict[str, tuple[str, ...]] = {
    "nominal": (),
    "dsm": ("rho", "tail_effect"),
    "edsm": _EDSM_PARAMS,
    "edsm-nearest": (*_EDSM_PARAMS, "m"),
    "dsm+qp": ("rho", "tail_effect", "gamma"),
    "edsm+qp": (*_EDSM_PARAMS, "gamma"),
    "cbf-qp": ("gamma",),
}


@dataclass(frozen=True)
class Method:
    """One entry of the registry.

    Attributes
    ----------
    name
        Registry name (``"edsm+qp"``).
    kind
        ``"ds"`` or ``"uav"``: the scenario kind it applies to.
    description
        One line for listings and reports.
    """

    name: str
    kind: str
    description: str


DS_METHODS: tuple[Method, ...] = (
    Method("nominal", "ds", "nominal system f(x), no avoidance"),
    Method("dsm", "ds", "DSM, M(x) f(x) (Khansari-Zadeh & Billard 2012)"),
    Method("edsm", "ds", "EDSM, default safe multi-obstacle rule (blend + completion)"),
    Method("edsm-nearest", "ds", "EDSM with the paper's rule: m nearest approaching in one H "
           "(Zhang, Wang & Yu 2022; not impenetrable)"),
    Method("dsm+qp", "ds", "DSM reference + QP safety filter (EDSM rows)"),
    Method("edsm+qp", "ds", "EDSM reference + QP safety filter (EDSM rows)"),
    Method("cbf-qp", "ds", "nominal reference + standard CBF-QP filter"),
)
UAV_METHODS: tuple[Method, ...] = (
    Method("pn", "uav", "proportional navigation, no avoidance"),
    Method("pn+edsm", "uav", "PN + EDSM avoidance law (paper Eq. (36))"),
    Method("pn+edsm+qp", "uav", "PN + EDSM reference + QP acceleration filter"),
    Method("pn+cbf-qp", "uav", "PN reference + standard CBF-QP acceleration filter"),
)
METHODS: dict[str, Method] = {m.name: m for m in DS_METHODS + UAV_METHODS}


def get_method(name: str) -> Method:
    """Look a method up by name.

    Raises
    ------
    InputError
        For an unknown name (the message lists the valid ones).
    """
    return lookup(METHODS, name, "method")


def methods_for(kind: str) -> tuple[Method, ...]:
    """All registered methods applicable to a scenario kind (``"ds"``, ``"uav"``, ``"multirotor"``).

    The kind's record (:data:`~edsm_qp.compare.kinds.KINDS`) names the method family and,
    optionally, the subset it runs: multirotor scenarios fly the DS methods of
    :data:`~edsm_qp.compare.multirotor.MULTIROTOR_METHODS` (a second-order DS view).  An
    unregistered kind gets the UAV methods, as before the registry.
    """
    spec = KINDS.get(kind, KINDS["uav"])
    return tuple(m for m in METHODS.values()
                 if m.kind == spec.family and (spec.only is None or m.name in spec.only))


def _settings(
    scenario: DSScenario, params: Mapping[str, Any]
) -> tuple[dict[str, Any], dict[str, Any]]:
    unknown = set(params) - set(DS_PARAMS)
    if unknown:
        raise InputError(
            f"unknown DS method parameter(s) {sorted(unknown)}; expected some of {DS_PARAMS}"
        )
    mod = dict(scenario.modulation)
    flt = dict(scenario.filter)
    for key, value in params.items():
        if key == "gamma":
            flt[key] = value
        else:
            mod[key] = value
    if "tau" in params:
        mod["scaling"] = "exponential"
    elif "rho" in params:
        mod["scaling"] = "power"
    for key, allowed in (("scaling", ("power", "exponential")), ("free", ("orthogonal", "biased"))):
        if key in mod and not (isinstance(mod[key], str) and mod[key] in allowed):
            raise InputError(f"{key} must be one of {allowed} (a name, not a number), got "
                             f"{mod[key]!r}")
    if "m" in mod:  # 1.5 is an error, never truncated to 1
        m = mod["m"]
        if isinstance(m, bool) or not isinstance(m, (int, float)) or not float(m).is_integer():
            raise InputError(f"m must be a whole number >= 1, got {m!r}")
        mod["m"] = int(m)
    if "tail_effect" in mod:  # true/false, or 1/0 from a sweep; 0.5 is an error
        te = mod["tail_effect"]
        if not (isinstance(te, bool) or (isinstance(te, (int, float)) and te in (0, 1))):
            raise InputError(f"tail_effect must be true or false (1 or 0), got {te!r}")
        mod["tail_effect"] = bool(te)
    if "beta" in params and mod.get("free", "orthogonal") != "biased":
        raise InputError(f"beta={params['beta']!r} has no effect: it sets the biased free "
                         "vectors, and this scenario has free = 'orthogonal' ([modulation] "
                         "free = \"biased\" to use it)")
    return mod, flt


def _scaling(mod: Mapping[str, Any]) -> Any:
    if mod.get("scaling", "power") == "exponential":
        return exponential(float(mod.get("tau", 1.0)))
    return power(float(mod.get("rho", 1.0)))


#: The DS methods whose output carries the zero-order hold's theorem when the scenario has a
#: ``control_period`` (built with ``sample_time``; the filters where they need no slack).
HOLD_METHODS: tuple[str, ...] = ("edsm", "dsm+qp", "edsm+qp", "cbf-qp")


def _modulator(
    kind: str, real: Realization, mod: Mapping[str, Any], sample_time: float | None = None
) -> Any:
    if kind == "dsm":
        return DSM(
            real.obstacles,
            rho=float(mod.get("rho", 1.0)),
            tail_effect=bool(mod.get("tail_effect", True)),
        )
    free: Any = "orthogonal"
    if mod.get("free", "orthogonal") == "biased":
        free = ("biased", float(mod.get("beta", 1.0)))
    m = mod.get("m")
    return EDSM(
        real.obstacles,
        upper=real.upper,
        m=None if m is None else int(m),
        free=free,
        scaling=_scaling(mod),
        selection="nearest" if kind == "edsm-nearest" else "safe",
        sample_time=sample_time if kind == "edsm" else None,
    )


def build_ds_step(
    name: str, scenario: DSScenario, real: Realization, params: Mapping[str, Any] | None = None
) -> DSStep:
    """Build the step function of DS method ``name`` on a realised scenario.

    Parameters
    ----------
    name
        A DS method of the registry.
    scenario, real
        The scenario and its realisation for one seed.
    params
        Method parameters (see the module docstring); override the scenario's tables.

    Returns
    -------
    step
        ``step(x, t) -> (z, info)``: ``z`` the commanded state derivative ``(n,)``
        [state units/s]; ``info`` the QP :class:`~edsm_qp.qp.FilterResult` or ``None``.
    """
    method = get_method(name)
    if method.kind != "ds":
        raise InputError(f"method {name!r} is a UAV method; DS scenarios take {_ds_names()}")
    mod, flt = _settings(scenario, params or {})
    if params and "m" in params and "m" not in DS_METHOD_PARAMS.get(name, ("m",)):
        raise InputError(f"m={params['m']!r} has no effect on {name!r}: its safe rule blends "
                         "every obstacle in influence (m acts on 'edsm-nearest')")
    f = real.system

    if name == "nominal":
        def step(x: np.ndarray, t: float) -> tuple[np.ndarray, Any]:
            return np.asarray(f(x, t), dtype=float), None

        return step

    hold = getattr(scenario, "control_period", None)  # DS scenarios only (multirotor: none)
    if name in ("dsm", "edsm", "edsm-nearest"):
        modulator = _modulator(name, real, mod, hold)

        def step_mod(x: np.ndarray, t: float) -> tuple[np.ndarray, Any]:
            return modulator.modulate(x, f(x, t), t), None

        return step_mod

    from ..qp import SafetyFilter

    reference = None if name == "cbf-qp" else _modulator(name.split("+")[0], real, mod, hold)
    limits = flt.get("input_limits")
    filt = SafetyFilter(
        real.obstacles,
        upper=list(real.upper),
        input_limits=None if limits is None else (float(limits[0]), float(limits[1])),
        rate_limit=None if flt.get("rate_limit") is None else float(flt["rate_limit"]),
        dt=scenario.dt,
        reference=reference,
        rows="cbf" if name == "cbf-qp" else "edsm",
        gamma=float(flt.get("gamma", 1.0)),
        sample_time=hold,
    )

    def step_qp(x: np.ndarray, t: float) -> tuple[np.ndarray, Any]:
        res = filt.filter(x, f(x, t), t)
        return np.asarray(res.velocity, dtype=float), res

    return step_qp


def _ds_names() -> str:
    return ", ".join(m.name for m in DS_METHODS)
