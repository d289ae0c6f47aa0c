r"""QP safety filter on the UAV's normal acceleration (MATH §5-§6).

.. math::

    \min_{a, s}\ \tfrac12 \|a - a_{ref}\|^2 + \tfrac12 \rho_s \|s\|^2 + \rho_1 \mathbf 1^\top s
    \quad\text{s.t.}\quad G a \ge \ell - s,\quad s \ge 0,\quad -a_{max} \le a_j \le a_{max}

``a`` is the normal acceleration [m/s^2] (``dims = 1`` for the planar model, two components for
a 3-D one).  The guidance law builds the rows: per obstacle ``g_i a >= lower_i`` with
``lower_i = min(ξ_i Γ̇_i⁰, -γ Γ_i) - c_i`` ("edsm") or ``-γ Γ_i - c_i`` ("cbf").  ``ρ_1 = 0`` by
default (MATH §6's objective).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from edsm_qp._validate import as_index, as_real_array, nonnegative, positive, real_number
from edsm_qp.errors import InputError, NonFiniteError, ShapeError
from edsm_qp.qp.backends import make_backend
from edsm_qp.qp.projection import ProjectionSpec, finish
from edsm_qp.qp.result import FilterResult

__all__ = ["UAVSafetyFilter"]


class UAVSafetyFilter:
    """Project a reference normal acceleration onto the overload box and obstacle rows.

    Parameters
    ----------
    n_obstacles : int
        Number of obstacle rows ``N >= 0`` (fixed: the sparsity pattern is built once).
    a_max : float
        [m/s^2] box ``|a_j| <= a_max`` on each component, ``> 0``.
    dims : int
        Number of acceleration components (1 planar, 2 for a 3-D model).
    slack_weight : float
        ``ρ_s > 0`` [(s^2/m)^2] quadratic slack weight, default 1e4.
    eps_abs, eps_rel : float
        OSQP tolerances, default 1e-6.
    slack_linear : float
        ``ρ_1 >= 0`` linear (exact-penalty) slack weight, default 0 **[our choice]**; with
        ``ρ_1`` above the rows' multipliers a reachable row is met exactly.
    slack_tol : float
        [m/s^2] a row whose shortfall exceeds this is reported ``violated``, default 1e-2.  With
        ``ρ_1 = 0`` a binding row is always missed by ``≈ correction / ρ_s``; this tolerance keeps
        that residual from being reported as a violation.
    solver : str
        ``"osqp"`` (default), ``"cvxpy"`` or a qpsolvers backend name.
    **osqp_settings
        Further settings for the backend (for OSQP see
        :data:`edsm_qp.qp.core.DEFAULT_OSQP_SETTINGS`).
    """

    def __init__(
        self,
        n_obstacles: int,
        a_max: float,
        dims: int = 1,
        slack_weight: float = 1e4,
        eps_abs: float = 1e-6,
        eps_rel: float = 1e-6,
        *,
        slack_linear: float = 0.0,
        slack_tol: float = 1e-2,
        solver: str = "osqp",
        **osqp_settings: Any,
    ) -> None:
        n_obs, nd = as_index(n_obstacles, "n_obstacles"), as_index(dims, "dims")
        if n_obs < 0:
            raise InputError(f"n_obstacles must be an integer >= 0, got {n_obstacles!r}")
        if nd < 1:
            raise InputError(f"dims must be an integer >= 1, got {dims!r}")
        a_max = positive(a_max, "a_max", " [m/s^2]")
        self.n_obstacles = n_obs
        self.dims = nd
        self.a_max = a_max
        self.slack_tol = positive(slack_tol, "slack_tol", " [-]")
        self.spec = ProjectionSpec(
            nz=self.dims,
            n_rows=self.n_obstacles,
            weights=(1.0,) * self.dims,
            slack_weight=positive(slack_weight, "slack_weight", " [-]"),
            slack_linear=nonnegative(slack_linear, "slack_linear", " [-]"),
        )
        settings = dict(osqp_settings)
        if solver == "osqp":
            settings.setdefault("eps_abs", eps_abs)
            settings.setdefault("eps_rel", eps_rel)
        self.backend = make_backend(self.spec, solver, **settings)
        self._zl = np.full(self.dims, -a_max)
        self._zu = np.full(self.dims, a_max)
        self._active_tol = max(10.0 * real_number(eps_abs, "eps_abs"), 1e-6)

    def filter(self, a_ref: float | np.ndarray, G: np.ndarray, lower: np.ndarray) -> FilterResult:
        """Filter one reference acceleration.

        Parameters
        ----------
        a_ref : float or numpy.ndarray
            [m/s^2] reference, scalar or ``(dims,)``.
        G : numpy.ndarray
            ``(N, dims)`` row coefficients (``g_i`` for the planar model; ``(N,)`` accepted
            when ``dims == 1``).
        lower : numpy.ndarray
            ``(N,)`` [m/s^2] lower bounds; ``-inf`` (or ``<= -1e20``) marks an inactive row.

        Returns
        -------
        FilterResult
            ``value`` is ``a`` ``(dims,)``; slack in [m/s^2] per row.

        Raises
        ------
        NonFiniteError
            NaN/inf in ``a_ref`` or ``G``, NaN in ``lower``.
        ShapeError
            Wrong shapes.
        """
        t0 = time.perf_counter()
        d, N = self.dims, self.n_obstacles
        r = np.array(as_real_array(a_ref, "a_ref")).reshape(-1)  # own copy: stored in the result
        if r.shape != (d,):
            raise ShapeError(f"a_ref must be a scalar or have shape ({d},), got {r.shape}")
        Gm = as_real_array(G, "G")
        if d == 1 and Gm.shape == (N,):
            Gm = Gm.reshape(N, 1)
        if Gm.shape != (N, d):
            raise ShapeError(f"G must have shape ({N}, {d}), got {Gm.shape}")
        lo = as_real_array(lower, "lower").reshape(-1)
        if lo.shape != (N,):
            raise ShapeError(f"lower must have shape ({N},), got {lo.shape}")
        if not np.all(np.isfinite(r)):
            raise NonFiniteError(f"a_ref must be finite, got {r.tolist()}")
        if not np.all(np.isfinite(Gm)):
            raise NonFiniteError("G must be finite, got NaN/inf entries")
        if np.isnan(lo).any() or np.isposinf(lo).any():
            raise NonFiniteError(f"lower must be finite or -inf, got {lo.tolist()}")
        raw = self.backend.solve(r, self._zl, self._zu, Gm, lo)
        return finish(
            raw,
            r,
            self._zl,
            self._zu,
            Gm,
            lo,
            slack_tol=self.slack_tol,
            active_tol=self._active_tol,
            t_qp=t0,
            t_call=t0,
        )

    def reset(self) -> None:
        """Forget the solver's warm start (OSQP only)."""
        reset = getattr(self.backend, "reset", None)
        if reset is not None:
            reset()
