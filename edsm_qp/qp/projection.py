r"""The projection QP that every safety filter in :mod:`edsm_qp.qp` reduces to.

With the decision variable ``z`` (``nz`` components) and one slack ``s_i`` per obstacle row:

.. math::

    \min_{z, s}\ \tfrac12 (z - r)^\top W (z - r) + \tfrac12 \rho_s \|s\|^2 + \rho_1 \mathbf 1^\top s
    \quad\text{s.t.}\quad z_l \le z \le z_u,\quad G z + s \ge b,\quad s \ge 0,

``W = diag(w)``.  Components listed in ``fixed`` have ``z_l = z_u`` (the upper-part equality
``S_U z = f_U(x)`` of MATH §6); a row with ``b_i = -inf`` (or ``<= -1e20``) is inactive.  The
linear slack term ``ρ_1`` is **[our choice]** beside MATH §6's quadratic one: it makes the penalty
exact, so a row that the limits allow to be met is met exactly (slack 0) and slack appears only
where a row is unreachable; ``ρ_1 = 0`` gives MATH §6's objective.  The penalty is exact only
while ``ρ_1`` exceeds the rows' multipliers, which grow with how far the reference lies outside
the box (the quadratic term pulls ``z`` to the bound with force ``w_j |r_j - clip(r)_j|``), so each
call uses ``ρ_1 · max(1, w_max · max_j dist(r_j, [z_l, z_u]_j))`` (:func:`slack_linear_weight`,
every backend the same).

Every backend (OSQP core, qpsolvers, cvxpy) solves this and returns a :class:`RawSolution`;
:func:`finish` turns it into a :class:`~edsm_qp.qp.result.FilterResult`, using the fallback
(``r`` clipped to the box) whenever the solver did not report success.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any, NamedTuple, Protocol

import numpy as np

from edsm_qp._validate import as_real_array, positive
from edsm_qp.constants import INACTIVE
from edsm_qp.errors import InputError, ShapeError
from edsm_qp.qp.result import FilterResult

__all__ = [
    "INACTIVE",
    "ProjectionBackend",
    "ProjectionSpec",
    "RawSolution",
    "finish",
    "input_box",
    "rate_bounds",
    "slack_linear_weight",
]



class RawSolution(NamedTuple):
    """What a backend returns: ``z`` (nz,) or None, snake_case status, success flag, iterations.

    ``z`` is a fresh array owned by the receiver.
    """

    z: np.ndarray | None
    status: str
    ok: bool
    iterations: int


@dataclass(frozen=True)
class ProjectionSpec:
    """Static structure of the projection QP.

    Parameters
    ----------
    nz : int
        Number of decision variables ``z``.
    n_rows : int
        Number of obstacle rows ``N`` (one slack each), ``>= 0``.
    weights : tuple of float
        ``(nz,)`` diagonal of ``W``, each ``> 0``.
    slack_weight : float
        ``ρ_s > 0``, quadratic slack weight.
    slack_linear : float
        ``ρ_1 >= 0``, linear (exact-penalty) slack weight.
    fixed : tuple of int
        Components with ``z_l = z_u`` enforced as equalities (the upper part).
    """

    nz: int
    n_rows: int
    weights: tuple[float, ...]
    slack_weight: float
    slack_linear: float = 0.0
    fixed: tuple[int, ...] = ()

    def __post_init__(self) -> None:
        if int(self.nz) != self.nz or self.nz < 1:
            raise InputError(f"nz must be an integer >= 1, got {self.nz!r}")
        if int(self.n_rows) != self.n_rows or self.n_rows < 0:
            raise InputError(f"n_rows must be an integer >= 0, got {self.n_rows!r}")
        w = np.asarray(self.weights, dtype=float)
        if w.shape != (self.nz,):
            raise ShapeError(f"weights must have shape ({self.nz},), got {w.shape}")
        if not np.all(np.isfinite(w)) or np.any(w <= 0):
            raise InputError(f"weights must be finite and > 0, got {w.tolist()}")
        if not np.isfinite(self.slack_weight) or self.slack_weight <= 0:
            raise InputError(f"slack_weight must be finite and > 0, got {self.slack_weight!r}")
        if not np.isfinite(self.slack_linear) or self.slack_linear < 0:
            raise InputError(f"slack_linear must be finite and >= 0, got {self.slack_linear!r}")
        for j in self.fixed:
            if not 0 <= j < self.nz:
                raise InputError(f"fixed index {j} out of range 0..{self.nz - 1}")
        if len(set(self.fixed)) != len(self.fixed):
            raise InputError(f"fixed indices must be distinct, got {self.fixed}")

    @property
    def w_max(self) -> float:
        """The largest weight."""
        return float(max(self.weights))

    @property
    def w(self) -> np.ndarray:
        """``(nz,)`` the weights as an array."""
        return np.asarray(self.weights, dtype=float)

    @property
    def free(self) -> tuple[int, ...]:
        """Components that are not fixed."""
        fx = set(self.fixed)
        return tuple(j for j in range(self.nz) if j not in fx)


class ProjectionBackend(Protocol):
    """A solver of the projection QP."""

    spec: ProjectionSpec
    name: str

    def solve(
        self, r: np.ndarray, zl: np.ndarray, zu: np.ndarray, G: np.ndarray, b: np.ndarray
    ) -> RawSolution:
        """Solve for ``z``; see :mod:`edsm_qp.qp.projection`."""
        ...


def slack_linear_weight(
    spec: ProjectionSpec, r: np.ndarray, zl: np.ndarray, zu: np.ndarray
) -> float:
    """The linear slack weight of one call: ``ρ_1 · max(1, w_max · max_j dist(r_j, [zl_j, zu_j]))``.

    Keeps the penalty exact when the reference lies far outside the box (a nominal field much
    larger than the input limits); ``0`` when ``spec.slack_linear`` is 0.
    """
    if not spec.slack_linear:
        return 0.0
    out = spec.w_max * max(float((r - zu).max()), float((zl - r).max()))
    return spec.slack_linear * (out if out > 1.0 else 1.0)


def finish(
    raw: RawSolution,
    r: np.ndarray,
    zl: np.ndarray,
    zu: np.ndarray,
    G: np.ndarray,
    b: np.ndarray,
    *,
    slack_tol: float,
    active_tol: float,
    row_scale: np.ndarray | None = None,
    t_qp: float | None = None,
    pre_time: float = 0.0,
    t_call: float | None = None,
    scale: float = 1.0,
    offset: np.ndarray | None = None,
    reference: np.ndarray | None = None,
    box: tuple[np.ndarray, np.ndarray] | None = None,
    solver: str = "",
) -> FilterResult:
    """Build the :class:`FilterResult` of one call.

    ``r, zl, zu, G, b`` is the problem the backend solved: the call's data divided by
    ``scale`` (``σ``; 1 = not normalised) after subtracting ``offset`` (``z₀``; default 0).
    The returned value is ``z₀ + σ z`` (clipped to the physical ``box`` if given).  The
    reported slack is the shortfall of the returned value (after that rounding),
    ``max(0, σ b - G (value - z₀))`` per row (exactly what "row ``i`` holds up to its slack"
    means), times ``row_scale`` (to undo a row normalisation) if given.
    ``violated`` compares the shortfall with ``slack_tol · σ`` (the tolerance is relative to
    ``σ``); ``active`` flags rows with ``G z - b <= active_tol`` (at or beyond their
    bound).  ``raw.z`` must be an array the backend does not keep (it is clipped in place) and
    ``r`` (or ``reference``, the physical reference, when given) one the caller does not reuse
    (it is stored, read-only, in the result).  A backend that did not succeed, or returned
    non-finite numbers, is replaced by the fallback ``clip(r, zl, zu)`` — except for
    ``"time_limit_reached"`` with a finite iterate, which is returned (clipped to the box) with
    ``solved=False`` and ``fallback=False``: the best point found within the time limit.

    Timing: ``solve_time = now - t_qp + pre_time`` and ``total_time = now - t_call`` with
    ``now`` taken just before the result is built (``perf_counter`` clock; 0 if not given).
    """
    z = raw.z
    status = raw.status
    ok = raw.ok
    finite = z is not None and math.isfinite(z @ z)
    if ok and not finite:
        ok = False
        status = "non_finite_solution"
    partial = not ok and finite and status == "time_limit_reached"
    if (ok or partial) and z is not None:
        value = z  # the backend's own fresh array: clipped in place (solver round-off)
        fallback = False
    else:
        value = np.array(r, dtype=float)
        fallback = True
    np.maximum(value, zl, out=value)
    np.minimum(value, zu, out=value)
    if scale == 1.0 and offset is None and box is None:
        gap = b - G @ value  # > 0: row missed by that much; b = -inf gives -inf
        short = np.maximum(gap, 0.0)
        violated = short > slack_tol
    else:
        value *= scale
        if offset is not None:
            value += offset
        if box is not None:
            np.maximum(value, box[0], out=value)
            np.minimum(value, box[1], out=value)
        # the rows of the value returned (after its rounding), in call units:
        # b_phys - G z = σ b - G (z - z0)
        dz = value - offset if offset is not None else value
        gap = b * scale - G @ dz
        short = np.maximum(gap, 0.0)
        violated = short > slack_tol * scale
        gap /= scale
    active = gap >= -active_tol
    slack = short * row_scale if row_scale is not None else short
    if ok:
        status = "solved_with_slack" if violated.any() else "solved"
    ref = r if reference is None else reference
    for a in (value, ref, slack, active, violated):
        a.setflags(write=False)
    now = time.perf_counter()
    solve_time = (now - t_qp + pre_time) if t_qp is not None else pre_time
    total_time = (now - t_call) if t_call is not None else solve_time
    return FilterResult(
        value, ref, status, ok, int(raw.iterations), solve_time, slack, active,
        violated, fallback, total_time, solver if not fallback else "none", float(scale),
    )


def finite_box(
    spec: ProjectionSpec, r: np.ndarray, zl: np.ndarray, zu: np.ndarray, G: np.ndarray,
    b: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Replace infinite box bounds by finite ones that cannot be active at the optimum.

    For backends that dislike ``inf`` (or huge stand-ins, which hurt interior-point scaling).
    The point ``z0 = clip(r, zl, zu)`` with its least slacks is feasible with cost ``C0``; the
    optimum has ``½ w_min |z - r|^2 <= C0``, so ``|z_j - r_j| < sqrt(2 C0 / w_min) + 1`` and the
    bounds ``r ± (sqrt(2 C0 / w_min) + 1)`` change nothing.
    """
    w = spec.w
    z0 = np.minimum(np.maximum(r, zl), zu)
    act = b > INACTIVE
    s0 = np.maximum(b[act] - G[act] @ z0, 0.0)
    c0 = 0.5 * float(w @ (z0 - r) ** 2) + 0.5 * spec.slack_weight * float(s0 @ s0)
    c0 += spec.slack_linear * float(s0.sum())
    radius = np.sqrt(2.0 * c0 / float(w.min())) + 1.0
    return np.maximum(zl, r - radius), np.minimum(zu, r + radius)


def check_vector(name: str, v: Any, size: int) -> np.ndarray:
    """``v`` as a float array of shape ``(size,)`` (a scalar broadcasts); raises on bad shape.

    Real numbers only (:func:`edsm_qp._validate.as_real_array`); ``±inf`` and NaN pass (the
    caller checks what it allows).
    """
    a = as_real_array(v, name, f"a real number or ({size},) real numbers")
    if a.ndim == 0:
        return np.full(size, float(a))
    if a.shape != (size,):
        raise ShapeError(f"{name} must have shape ({size},) or be a scalar, got {a.shape}")
    return a


def input_box(input_limits: Any, size: int) -> tuple[np.ndarray, np.ndarray]:
    """The checked box ``(lb, ub)`` (``(size,)`` each) of ``input_limits`` (a pair of scalars
    or ``(size,)`` arrays [state units/s], ``±inf`` allowed; None: unbounded).  Raises
    :class:`~edsm_qp.errors.InputError` for NaN, ``lb > ub`` or not a pair."""
    if input_limits is None:
        return np.full(size, -np.inf), np.full(size, np.inf)
    try:
        lo, hi = input_limits
    except (TypeError, ValueError) as exc:
        raise InputError(f"input_limits must be a pair (lb, ub), got {input_limits!r}") from exc
    lb = check_vector("input_limits[0]", lo, size)
    ub = check_vector("input_limits[1]", hi, size)
    if np.isnan(lb).any() or np.isnan(ub).any() or np.any(lb > ub):
        raise InputError(
            f"input_limits need lb <= ub without NaN, got lb={lb.tolist()}, ub={ub.tolist()}"
        )
    return lb, ub


def rate_bounds(rate_limit: Any, dt: Any, size: int) -> tuple[np.ndarray | None, float | None]:
    """``(a_max dt (size,) or None, dt [s] or None)`` of a rate limit ``a_max`` [state
    units/s^2] (scalar or ``(size,)``, finite and ``> 0``), which needs ``dt > 0`` [s]."""
    if rate_limit is None:
        return None, (None if dt is None else positive(dt, "dt", " [s]"))
    a = check_vector("rate_limit", rate_limit, size)
    if not np.all(np.isfinite(a)) or np.any(a <= 0):
        raise InputError(f"rate_limit must be finite and > 0, got {a.tolist()}")
    if dt is None:
        raise InputError(f"rate_limit needs dt > 0 [s], got dt={dt!r}")
    step = positive(dt, "dt (needed by rate_limit)", " [s]")
    return a * step, step
