r"""Scale factors :math:`\xi` (normal) and :math:`\eta` (free vectors) of the modulation.

The paper's *scale-factor condition* (Zhang, Wang & Yu 2022, Section 3): with
:math:`\Gamma = 1 + h`,

* :math:`\xi_i \in [0, 1]`, :math:`\xi_i \to 0` as :math:`\Gamma_i \to 1` (:math:`h \to 0`),
  :math:`\xi_i \to 1` as :math:`\Gamma_i \to \infty`;
* :math:`\eta_i \ne 0` at the surface, :math:`\eta_i \to 1` as :math:`\Gamma_i \to \infty`.

Families shipped:

* :func:`power` — the paper's Eq. (10) (also DSM's eigenvalues):
  :math:`\xi = 1 - (1+h)^{-1/\rho}`, :math:`\eta = 1 + (1+h)^{-1/\rho}`.
* :func:`exponential` — **[our choice]**: :math:`\xi = 1 - e^{-\tau h}`,
  :math:`\eta = 1 + e^{-\tau h}`.
* :func:`scale_factors` — any user pair, checked against the condition on a grid.

All functions take ``h`` as a scalar or array; negative ``h`` (inside an obstacle) is clamped to
0, which gives :math:`\xi = 0`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ._validate import FloatArray, as_real_array, nonnegative, positive
from .errors import ScaleFactorError

__all__ = ["ScaleFactors", "exponential", "power", "scale_factors"]

ScaleFn = Callable[[FloatArray], FloatArray]

#: Grid of barrier values on which a user pair is checked (0 and 1e-12 ... 1e12).
CHECK_GRID = np.concatenate(([0.0], np.logspace(-12, 12, 97)))


@dataclass(frozen=True)
class ScaleFactors:
    r"""A pair of scale-factor functions :math:`(\xi(h), \eta(h))`.

    Parameters
    ----------
    name
        Human-readable name, e.g. ``"power(rho=1)"``.
    xi_fn, eta_fn
        Vectorised functions of the clamped barrier value ``h >= 0``.
    """

    name: str
    xi_fn: ScaleFn
    eta_fn: ScaleFn
    #: True when ``η = 2 - ξ`` identically (``power``, ``exponential``): lets hot paths skip
    #: one function evaluation.
    eta_is_two_minus_xi: bool = False
    #: ``1/ρ`` where the pair is :func:`power`'s (0 otherwise): lets the compiled exact path of
    #: :class:`~edsm_qp.qp.SafetyFilter` evaluate ``ξ`` itself.
    power_inv: float = 0.0

    def xi(self, h: ArrayLike) -> FloatArray:
        r"""Normal scale factor :math:`\xi(h)` for ``h`` of any shape (``h < 0`` clamped to 0)."""
        return as_real_array(self.xi_fn(np.maximum(as_real_array(h, "h"), 0.0)),
                             f"xi of {self.name}")

    def eta(self, h: ArrayLike) -> FloatArray:
        r"""Free-vector scale factor :math:`\eta(h)` (``h < 0`` clamped to 0)."""
        return as_real_array(self.eta_fn(np.maximum(as_real_array(h, "h"), 0.0)),
                             f"eta of {self.name}")

    def __repr__(self) -> str:
        return self.name


def power(rho: float = 1.0) -> ScaleFactors:
    r"""The paper's Eq. (10): :math:`\xi = 1 - \Gamma^{-1/\rho}`,
    :math:`\eta = 1 + \Gamma^{-1/\rho}`.

    Parameters
    ----------
    rho
        Reactivity :math:`\rho > 0` [-]; larger reacts earlier. Default 1.
    """
    r = positive(rho, "rho", " [-]")
    inv = 1.0 / r

    def xi(h: FloatArray) -> FloatArray:
        return -np.expm1(-inv * np.log1p(h))

    def eta(h: FloatArray) -> FloatArray:
        return 1.0 + np.exp(-inv * np.log1p(h))

    return ScaleFactors(f"power(rho={r:g})", xi, eta, True, inv)


def exponential(tau: float = 1.0) -> ScaleFactors:
    r"""**[our choice]** :math:`\xi = 1 - e^{-\tau h}`, :math:`\eta = 1 + e^{-\tau h}`.

    Parameters
    ----------
    tau
        Sensitivity :math:`\tau > 0` [1/unit of h]; smaller reacts earlier. Default 1.
    """
    tv = positive(tau, "tau", " [1/unit of h]")

    def xi(h: FloatArray) -> FloatArray:
        return -np.expm1(-tv * h)

    def eta(h: FloatArray) -> FloatArray:
        return 1.0 + np.exp(-tv * h)

    return ScaleFactors(f"exponential(tau={tv:g})", xi, eta, True)


def scale_factors(
    xi: ScaleFn, eta: ScaleFn, name: str = "custom", *, atol: float = 1e-6, far: float = 1e-3
) -> ScaleFactors:
    r"""Build a user pair :math:`(\xi, \eta)`, checked against the scale-factor condition.

    The check runs on a grid of ``h`` from 0 to 1e12 and raises
    :class:`~edsm_qp.errors.ScaleFactorError` naming the first failed condition.

    Parameters
    ----------
    xi, eta
        Vectorised callables of ``h >= 0`` (numpy arrays in, arrays out).
    name
        Name used in reports.
    atol
        Tolerance for :math:`\xi(0) = 0` and :math:`\xi \in [0, 1]` [-]. Default 1e-6.
    far
        Tolerance for :math:`\xi, \eta \to 1` at ``h = 1e12`` [-]. Default 1e-3.
    """
    if not callable(xi) or not callable(eta):
        raise ScaleFactorError(f"xi and eta must be callables of h, got {xi!r}, {eta!r}")
    atol = nonnegative(atol, "atol", " [-]")
    far = positive(far, "far", " [-]")
    grid = CHECK_GRID
    try:
        with np.errstate(all="ignore"):  # non-finite values are reported below, not warned
            xv = as_real_array(xi(grid.copy()), "xi(h)")  # complex output is an error
            ev = as_real_array(eta(grid.copy()), "eta(h)")
    except Exception as exc:  # noqa: BLE001 - report any failure of user code the same way
        raise ScaleFactorError(f"scale factors {name!r} failed on an array of h: {exc}") from exc
    if xv.shape != grid.shape or ev.shape != grid.shape:
        raise ScaleFactorError(
            f"scale factors {name!r} must return arrays shaped like h {grid.shape}, "
            f"got xi {xv.shape}, eta {ev.shape}"
        )
    if not (np.all(np.isfinite(xv)) and np.all(np.isfinite(ev))):
        i = int(np.argmax(~(np.isfinite(xv) & np.isfinite(ev))))
        raise ScaleFactorError(f"scale factors {name!r} are not finite at h={grid[i]:g}")
    if np.any(xv < -atol) or np.any(xv > 1 + atol):
        i = int(np.argmax((xv < -atol) | (xv > 1 + atol)))
        raise ScaleFactorError(
            f"xi must lie in [0, 1]; xi(h={grid[i]:g}) = {xv[i]:g} ({name!r})"
        )
    if abs(xv[0]) > atol:
        raise ScaleFactorError(
            f"xi must vanish on the surface: expected xi(0) = 0, got {xv[0]:g} ({name!r})"
        )
    if abs(xv[-1] - 1.0) > far:
        raise ScaleFactorError(
            f"xi must tend to 1 far away: expected xi(1e12) ~ 1, got {xv[-1]:g} ({name!r})"
        )
    if abs(ev[0]) <= atol:
        raise ScaleFactorError(
            f"eta must not vanish on the surface: expected eta(0) != 0, got {ev[0]:g} ({name!r})"
        )
    if abs(ev[-1] - 1.0) > far:
        raise ScaleFactorError(
            f"eta must tend to 1 far away: expected eta(1e12) ~ 1, got {ev[-1]:g} ({name!r})"
        )
    return ScaleFactors(name, xi, eta)
