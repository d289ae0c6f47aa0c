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
* :func:`scale_factors` — any user pair, checked against the condition on a grid, and
  against the two hypotheses of the impenetrability theorem (MATH §3, §3b): :math:`\xi(0) = 0`
  to round-off and :math:`\xi` Lipschitz at 0 (:math:`\xi(h) \le L h`).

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

#: ``|ξ(0)|`` allowed: round-off of a formula that vanishes at 0 (4 ulp of 1), no more — the
#: theorem needs ``ξ(0) = 0`` (a positive ``ξ(0)`` lets the surface be crossed at the rate
#: ``ξ(0) r(f)``).
XI0_TOL = 4.0 * float(np.finfo(float).eps)

#: Quarter decades from 1e-12 to 1 on which the Lipschitz check reads ``ξ`` near 0.
LIPSCHITZ_GRID = np.logspace(-12, 0, 49)

#: The Lipschitz check: on the points of :data:`LIPSCHITZ_GRID` where ``0 < ξ(h) <= 0.1``
#: (from the smallest up), the least-squares slope ``p`` of ``log ξ`` against ``log h`` must
#: be at least this (``ξ ~ h^p``; a Lipschitz ``ξ`` has ``p >= 1``, ``1 - e^{-√h}`` has
#: ``p = 1/2``).  **[our choice]**: a finite grid cannot tell ``h^{0.95}`` from a steep
#: Lipschitz function; 0.9 refuses every power below it.
LIPSCHITZ_SLOPE = 0.9


def _lipschitz_slope(xi: ScaleFn, name: str) -> float | None:
    """The slope ``p`` of the Lipschitz check (``None``: ``ξ = 0`` near 0, nothing to fit).

    Raises :class:`~edsm_qp.errors.ScaleFactorError` when ``ξ`` already exceeds 0.1 at the
    grid's first two points (too steep at 0 to resolve a Lipschitz constant)."""
    grid = LIPSCHITZ_GRID
    with np.errstate(all="ignore"):
        xv = as_real_array(xi(grid.copy()), "xi(h)")
    if xv.shape != grid.shape or not np.all(np.isfinite(xv)):
        raise ScaleFactorError(f"scale factors {name!r} are not finite near h = 0")
    low = np.cumprod(xv <= 0.1).astype(bool)  # from the smallest h up, while ξ <= 0.1
    use = low & (xv > 0.0)
    if int(low.sum()) < 2:
        raise ScaleFactorError(
            f"xi must be Lipschitz at 0 (xi(h) <= L h): xi({grid[1]:.3g}) = {xv[1]:g} is "
            f"already above 0.1 ({name!r})")
    if int(use.sum()) < 2:
        return None
    lh, lx = np.log(grid[use]), np.log(xv[use])
    return float(np.polyfit(lh, lx, 1)[0])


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
    :class:`~edsm_qp.errors.ScaleFactorError` naming the first failed condition.  Besides the
    paper's condition it checks the hypotheses of the impenetrability theorem: ``ξ(0) = 0``
    to round-off (:data:`XI0_TOL`, whatever ``atol``) and ``ξ`` Lipschitz at 0, read as
    ``ξ ~ h^p`` with ``p >= LIPSCHITZ_SLOPE`` on ``[1e-12, h(ξ = 0.1)]``
    (:data:`LIPSCHITZ_SLOPE`): ``1 - e^{-√h}`` (the surface reached in finite time) is
    refused.

    Parameters
    ----------
    xi, eta
        Vectorised callables of ``h >= 0`` (numpy arrays in, arrays out).
    name
        Name used in reports.
    atol
        Tolerance for :math:`\xi \in [0, 1]` [-]. Default 1e-6. (:math:`\xi(0) = 0` is held
        to round-off, :data:`XI0_TOL`.)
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
    if abs(xv[0]) > XI0_TOL:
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
    try:
        p = _lipschitz_slope(xi, name)
    except ScaleFactorError:
        raise
    except Exception as exc:  # noqa: BLE001 - report any failure of user code the same way
        raise ScaleFactorError(f"scale factors {name!r} failed on an array of h: {exc}") from exc
    if p is not None and p < LIPSCHITZ_SLOPE:
        raise ScaleFactorError(
            f"xi must be Lipschitz at 0 (xi(h) <= L h, the impenetrability theorem): near "
            f"h = 0 it grows like h^{p:.2f}, expected h^p with p >= {LIPSCHITZ_SLOPE} "
            f"({name!r})")
    return ScaleFactors(name, xi, eta)
