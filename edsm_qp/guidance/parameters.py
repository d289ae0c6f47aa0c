"""Names, units and checks of the guidance laws' parameters, and the scale factor ``xi``.

The bottom of the guidance package: the laws (:mod:`edsm_qp.guidance.kernel`,
:mod:`edsm_qp.guidance.qp_guidance`) are built with these checks and
:mod:`edsm_qp.guidance.scenarios` validates a scenario's ``[guidance]`` and ``[sweep]`` tables
against the same names, so that scenarios need not import the laws.

The scale factor (``xi_form``; the forms and their choice are explained in the docstring of
:mod:`edsm_qp.guidance.kernel`) is evaluated here once, as the closure returned by
:func:`xi_weight`.  It is the guidance form of :mod:`edsm_qp.scaling`'s families, kept separate
for four exact reasons:

* the law needs the weight ``1 - xi`` of the correction, not ``xi``: ``scaling.power`` computes
  ``xi = -expm1(-log1p(h) / rho)``, whose complement ``1 - xi`` loses the low bits where
  ``xi`` is near 1 (far obstacles, weights ~1e-6 compared with ``influence_eps``); here
  ``1 - xi = (1 + Gamma)^(-tau)`` is computed directly;
* it runs on one float per obstacle per call (the 20 us hot path), where ``scaling``'s
  array functions cost a microsecond each;
* the ``"exp-speed"`` form depends on the UAV speed, which no ``scaling`` family takes;
* ``Gamma`` is in m/s and is read as a number in m/s (``"power"``, ``"exp"``) or divided by the
  speed (``"exp-speed"``); ``scaling``'s ``h`` is dimensionless.

With ``tau = 1 / rho`` the ``"power"`` weight equals ``1 - scaling.power(rho).xi(Gamma)`` and
the ``"exp"`` weight ``1 - scaling.exponential(tau).xi(Gamma)`` to round-off
(``tests/test_paths_guidance.py`` checks both).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

from .._validate import as_real_array, real_number
from ..errors import InputError

__all__ = [
    "G0",
    "LAW_NAMES",
    "SIDES",
    "XI_FORMS",
    "per_obstacle",
    "positive_parameter",
    "xi_weight",
]

#: standard gravity [m/s^2], the unit of overload ("g")
G0 = 9.80665

#: names accepted by :func:`~edsm_qp.guidance.make_law`
LAW_NAMES = ("pn", "tpn", "pn+edsm", "tpn+edsm", "pn+edsm-sum", "tpn+edsm-sum", "pn+edsm+qp",
             "pn+cbf-qp")

#: forms of the scale factor ``xi(Gamma)`` (``xi_form``): the default first
XI_FORMS = ("power", "exp-speed", "exp")

#: side rules for an obstacle almost straight ahead (``side``)
SIDES = ("auto", "left", "right")


def per_obstacle(value: float | Sequence[float], n: int, name: str, unit: str,
                 minimum: float, strict: bool) -> tuple[float, ...]:
    """A number or ``n`` numbers as ``n`` floats, each finite and ``> minimum`` (``strict``)
    or ``>= minimum``.

    Raises
    ------
    InputError
        Wrong count, non-real, non-finite or out of range (the message names ``name`` and
        ``unit``).
    """
    arr = np.atleast_1d(as_real_array(value, name, f"a number or {n} numbers{unit}"))
    if arr.ndim != 1 or arr.shape[0] not in (1, n):
        raise InputError(f"{name} must be a number or {n} numbers{unit}, got {value!r}")
    if arr.shape[0] == 1:
        arr = np.full(n, arr[0])
    bad = ~np.isfinite(arr) | ((arr <= minimum) if strict else (arr < minimum))
    if np.any(bad):
        rel = ">" if strict else ">="
        raise InputError(f"{name} must be finite and {rel} {minimum}{unit}, got {value!r}")
    return tuple(float(x) for x in arr)


def positive_parameter(value: float, name: str, unit: str, allow_inf: bool = False) -> float:
    """``value`` as a float ``> 0`` (finite unless ``allow_inf``).

    Raises
    ------
    InputError
        Non-real, NaN, ``<= 0``, or infinite without ``allow_inf``.
    """
    v = real_number(value, name, f" > 0{unit}")
    if math.isnan(v) or v <= 0.0 or (math.isinf(v) and not allow_inf):
        raise InputError(f"{name} must be a {'' if allow_inf else 'finite '}number > 0{unit}, "
                         f"got {value!r}")
    return v


def xi_weight(form: str, tau: float) -> Callable[[float, float], float]:
    """The weight ``1 - xi(Gamma)`` [-] of a form, as a function of ``(Gamma, speed)``.

    Parameters
    ----------
    form : {"power", "exp-speed", "exp"}
        ``"power"``: ``(1 + Gamma)^(-tau)``; ``"exp-speed"``: ``exp(-tau Gamma / v)``;
        ``"exp"``: ``exp(-tau Gamma)`` (``Gamma`` [m/s] clamped at 0, ``v`` [m/s]).
    tau : float
        Sensitivity [-] (``"exp"``: [s/m]), > 0 (checked by the caller).

    Returns
    -------
    callable
        ``w(gamma, speed) -> float`` in (0, 1]; ``w(0, v) = 1`` (``xi(0) = 0``).
    """
    mtau = -tau
    if form == "power":
        def power(gamma: float, speed: float) -> float:
            return float((1.0 + (gamma if gamma > 0.0 else 0.0)) ** mtau)
        return power
    if form == "exp-speed":
        def exp_speed(gamma: float, speed: float) -> float:
            return math.exp(mtau * (gamma if gamma > 0.0 else 0.0) / speed)
        return exp_speed
    if form == "exp":
        def exp(gamma: float, speed: float) -> float:
            return math.exp(mtau * (gamma if gamma > 0.0 else 0.0))
        return exp
    raise InputError(f"xi_form must be one of {XI_FORMS}, got {form!r}")
