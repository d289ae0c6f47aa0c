r"""The QP safety filter for state-space systems (MATH §6).

.. math::

    \min_{z, s}\ \tfrac12 \|z - z_{ref}\|^2_W + \tfrac12 \rho_s \|s\|^2 + \rho_1 \mathbf 1^\top s

    \text{s.t.}\quad S_U z = f_U(x),\qquad lb \le S_L z \le ub,\qquad
    \dot h_i(z) \ge \beta_i - s_i,\ s_i \ge 0\quad (i = 1 \dots N)

with ``ḣ_i(z) = n_iᵀ z + ∂h_i/∂t`` and the row bound

* ``rows="edsm"`` **[our choice, MATH §6]**: ``β_i = min(ξ_i ḣ_i⁰, −γ h_i)``, ``ḣ_i⁰ = ḣ_i(f)``:
  approach no faster than EDSM's own modulated rate or the CBF rate, whichever is looser;
* ``rows="cbf"``: ``β_i = −γ h_i`` (the standard CBF-QP, Ames et al., "Control barrier
  function based quadratic programs for safety critical systems", IEEE TAC 2017).

``z = ẋ`` and ``z_ref`` is the reference's output (EDSM ``G f``, DSM ``M f``, or ``f`` itself when
``reference=None`` — "nominal + CBF-QP" with ``rows="cbf"``).  For a first-order (kinematic)
system a rate limit ``|z − z_prev| ≤ a_max Δt`` bounds the lower part instead of, or besides,
the box.  Each row is divided by ``|n_i|`` (conditioning; the constraint is unchanged).  The
linear slack weight ``ρ_1`` is **[our choice]**: it makes the penalty exact (see
:mod:`edsm_qp.qp.projection`).

This module orchestrates a call; the pieces are each in one place: the rows in
:mod:`edsm_qp.qp.rows`, the normalisation in :mod:`edsm_qp.qp.problem` (each a reference with
its fast paths and a ``PATHS`` table), the solver choice in the registry of
:mod:`edsm_qp.qp.backends`, the rescue in :mod:`edsm_qp.qp.rescue`, ``filter_batch``'s solve in
:mod:`edsm_qp.qp.batch_states`, the compiled call in :mod:`edsm_qp.qp.exact`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from typing import Any, Protocol

import numpy as np

from edsm_qp._validate import (
    as_real_array,
    as_time,
    index_tuple,
    nonnegative,
    positive,
    real_number,
)
from edsm_qp.constants import SOLVER_INF, TINY
from edsm_qp.errors import InputError, NonFiniteError, ShapeError
from edsm_qp.modulation import hold
from edsm_qp.qp import exact as _exact
from edsm_qp.qp.backends import make_backend, solver_choice
from edsm_qp.qp.batch_states import BATCH_MAX_ROWS, solve_states, solve_states_compiled
from edsm_qp.qp.core import DEFAULT_OSQP_SETTINGS, OSQPCore
from edsm_qp.qp.exact import DEFER, SHORTCUT, SLACK, SOLVE
from edsm_qp.qp.problem import (
    NormalisedProblem,
    ProjectionData,
    as_infinite,
    normalise,
    normalise_in_place,
)
from edsm_qp.qp.projection import (
    ProjectionSpec,
    RawSolution,
    check_vector,
    finish,
    input_box,
    rate_bounds,
)
from edsm_qp.qp.rescue import (
    RESCUE_MAX_ITER,
    RESCUES,
    SMALL_QP_ROWS,
    SMALL_RESCUE_MAX_ITER,
    best_effort,
    daqp_rescue,
)
from edsm_qp.qp.result import FilterBatchResult, FilterResult
from edsm_qp.qp.rows import (
    batch_rows,
    input_rows,
    input_rows_batch,
    load_native_obstacles,
    row_bounds,
    unit_rows,
)

# the QP's data and the rescue's limits are defined in edsm_qp.qp.problem and .rescue; their
# names stay importable from here
__all__ = ["BATCH_MAX_ROWS", "RESCUE_MAX_ITER", "SMALL_QP_ROWS", "SMALL_RESCUE_MAX_ITER",
           "NormalisedProblem", "ProjectionData", "SafetyFilter", "normalise"]

_ROWS = ("edsm", "cbf")
#: round-off allowance of the feasibility shortcut (normalised rows) [state units/s]: the EDSM
#: reference sits exactly on the "edsm" bound of the obstacles it selected
_SHORTCUT_TOL = 1e-9
_F8 = np.dtype(np.float64)


class _Reference(Protocol):
    def modulate(self, x: Any, f_x: Any, t: float = 0.0) -> np.ndarray: ...


class SafetyFilter:
    """Project a reference velocity onto the system's limits and the obstacles' safe rates.

    Parameters
    ----------
    obstacles : sequence of Obstacle
        The ``N >= 1`` obstacles (same state dimension ``n``); one slackened row each.
    upper : sequence of int
        Indices of the upper-part states (``ż_U = f_U(x)`` enforced exactly).  Default none.
    input_limits : (array_like, array_like) or None
        ``(lb, ub)`` bounds on the lower-part components of ``z``, each ``(n - l,)`` or a
        scalar [state units/s]; ``±inf`` allowed.  Default unbounded.
    rate_limit : float or array_like or None
        ``a_max`` [state units/s^2], scalar or ``(n - l,)``: ``|z_L − z_prev,L| ≤ a_max dt``
        for first-order systems (``z_prev`` = the last output, or ``z_prev=`` of
        :meth:`filter`; no rate bound before the first call or after :meth:`reset`).
    dt : float or None
        [s] control period, required with ``rate_limit``.
    reference : EDSM, DSM, object with ``modulate(x, f_x, t)``, or None
        Supplies ``z_ref``; None means the nominal ``f_x``.
    rows : {"edsm", "cbf"}
        Row type (see the module docstring).  Default ``"edsm"``.
    gamma : float
        ``γ > 0`` [1/s], CBF rate.  Default 1.0.
    weights : array_like or None
        ``(n,)`` diagonal of ``W``, each ``> 0``.  Default ones.
    slack_weight : float
        ``ρ_s > 0`` [dimensionless: it weighs the normalised slack, see Notes] quadratic slack
        weight.  Default 1e2.
    slack_linear : float
        ``ρ_1 >= 0`` [dimensionless, on the normalised problem] linear slack weight **[our
        choice]**.  Default 1e2: a row that the limits allow to be met is met exactly while its
        multiplier (about the size of the correction it asks, in ``W``-weighted units of the
        call scale ``σ``) stays below ``ρ_1``.
        Much larger weights slow OSQP down (large multipliers; see
        :data:`edsm_qp.qp.core.DEFAULT_OSQP_SETTINGS`).
    slack_tol : float
        Relative shortfall above which a row is ``violated`` [dimensionless]: row ``i`` is
        violated when ``b_i − n̂_iᵀ z > slack_tol · σ``, with ``n̂_i`` the unit normal, ``b_i``
        the row bound divided by ``|n_i|`` [state units/s] and ``σ`` the call's scale (see
        Notes).  ``status == "solved"`` only if no row is violated.  Default 1e-5.
    scaling : ScaleFactors or None
        ``ξ`` for the "edsm" rows.  Default: the reference's ``scaling``, else ``power(1.0)``.
    solver : str
        ``"osqp"`` (default; fixed sparsity, warm start); ``"exact"``, the fastest exact path:
        the whole call compiled (:mod:`edsm_qp.qp.exact`; rows, normalisation and an
        active-set solve that answers only at the QP's KKT point, ``FilterResult.solver ==
        "exact"``), with DAQP for the calls it leaves and where the extension was not built;
        ``"daqp"`` (DAQP called directly, the call in Python); ``"cvxpy"`` (the DPP
        reference); or a qpsolvers backend (``"clarabel"``, ``"quadprog"``, ``"highs"``, ...).
    feasible_shortcut : bool
        A call whose reference clipped to the box meets every obstacle row returns that point
        without calling the solver (iterations 0, ``solver == "shortcut"``) whatever this
        flag says (see Notes: the normalisation needs a positive shortfall); exact, because
        for a diagonal ``W`` the clipped reference minimises the cost over the box.  True
        also takes the shortcut where the rows are short by at most ``1e-9 |z₀|_∞`` (an EDSM
        reference sits on the "edsm" bound of the obstacles it selected, up to round-off).
        Default False.
    rescue : bool
        With ``solver="osqp"``: where OSQP does not return ``solved`` (iteration limit,
        ``solved_inaccurate``, ``non_convex``...), solve the same normalised QP exactly — by
        the compiled active-set solve (``FilterResult.solver == "exact"``) where the extension
        is built and no ``time_limit`` is set, else (or where that solve does not settle) by
        the dual active-set solver DAQP (:class:`~edsm_qp.qp.daqp_core.DAQPCore`,
        ``solver == "daqp"``) — and return its answer instead of the clipped reference.
        Default True.
    time_limit : float or None
        [s] budget of the solver part of one call (OSQP's ``time_limit``, then what is left
        for the DAQP rescue; with ``solver="daqp"`` DAQP's own ``time_limit``).  When it runs
        out the call returns with status ``"time_limit_reached"``: the value is the better
        (lower QP cost) of the solver's last iterate and the clipped reference, both inside
        the box and on the upper-part equality, with ``slack``/``violated`` computed from it
        (so unmet rows are reported).  With ``solver="exact"`` the compiled solve is bounded
        by its iteration limit (:func:`edsm_qp.qp.exact.max_iterations`) instead, and the
        limit applies to the DAQP solve of the calls it leaves.  With the OSQP default a time
        limit keeps the call in Python (no compiled rows).  Default None (no limit).  Not
        measured by an external clock: a call can exceed it by the row assembly and one
        solver iteration.
    limit_aware : bool
        Keep barriers the limited input can keep **[our choice: full-braking barriers]**:
        every obstacle must be a static :class:`~edsm_qp.ExpandedObstacle` (or a
        :class:`~edsm_qp.BrakingBall`) with its positions in ``upper`` and its velocities in
        the lower part, and ``input_limits`` finite there; each ball's row is then its
        braking barrier ``dist(c, [p, p + v (|v|/(2 a_max) + τ)]) − R − α`` with ``a_max``
        the smallest bound of the box over the velocity components and the look-ahead
        ``τ`` = 0.1 s (:data:`edsm_qp.qp.braking.DEFAULT_LOOKAHEAD`; the ball's ``k`` has no
        part in it; pass :class:`~edsm_qp.BrakingBall` obstacles for your own ``a_max`` and
        ``τ``).  Theorem (:class:`~edsm_qp.BrakingBall`, MATH §6b): at a state where every
        braking barrier is ``>= 0`` the rows are met together inside the box, so the
        continuous-time closed loop (``ṗ = v`` exact, static balls) never enters a ball;
        :attr:`FilterResult.viable` says per call whether the state is in that set.  The
        rows are written on the input (:func:`edsm_qp.qp.rows.input_rows`: the exact
        penalty in input units); a row with no input part (moving away from its ball: its
        rate ``n̂ᵀv >= 0`` needs no input) is then inactive.  Default False (the obstacles'
        own barriers, ``viable`` None).
    sample_time : float or None
        ``T`` [s] of a zero-order hold: each row's bound is raised to the floor of
        :mod:`edsm_qp.modulation.hold` (first order ``∇h·z + ∂_t h >= -h/(2T)``; the double
        integrator with expanded balls, the exact hold), so a solution met without slack,
        held for ``T``, keeps every barrier non-negative at the next sample; the call then
        runs in Python (no compiled rows).  ``<= 0``, NaN, inf or not a number raises
        :class:`~edsm_qp.errors.InputError`.  Default None (continuous time).
    **solver_settings
        For OSQP: overrides of :data:`edsm_qp.qp.core.DEFAULT_OSQP_SETTINGS` (``eps_abs``,
        ``eps_rel``, ``polishing``, ``adaptive_rho_interval``, ``max_iter``...); a bad name or
        value raises :class:`~edsm_qp.errors.InputError` naming it.

    Notes
    -----
    **Normalisation [our choice].**  Each call solves the QP in the correction
    ``δ = (z − z₀)/σ`` with ``z₀ = clip(z_ref, box)`` the clipped reference and
    ``σ = max_i (b_i − n̂_iᵀ z₀)`` the largest shortfall of the rows at ``z₀`` [state units/s]
    (how much the call has to correct).  If ``σ <= 0`` — or below the round-off floor
    ``1e-13 · (|z₀|_∞ + |b_i*|)``, ``i*`` the row of the largest shortfall — the clipped
    reference meets every row and is the optimum (diagonal ``W``): it is returned without a
    solve (``solver == "shortcut"``).  So a problem and its copy scaled by any ``c > 0``
    (states, rates, limits and rows) are the same normalised QP: the same status and
    ``violated``, and the solution scaled by ``c`` (``tests/test_qp_fuzz.py`` checks 1e-6 and
    1e6).  The slack weights apply to the
    normalised problem (``ρ_1`` [dimensionless], ``ρ_s`` [dimensionless]): a row is met
    exactly while its multiplier stays below ``ρ_1 σ`` in state units.  Tolerances are
    relative to ``σ``: ``violated`` (``slack_tol · σ``) and ``active``
    (``max(10 eps_abs, 1e-6) · σ``).

    **Two OSQP stages.**  OSQP first solves the QP with every row hard and keeps that answer
    only where it is provably the slackened QP's optimum (polished, KKT residuals at most
    1e-9, every row multiplier within the linear slack weight; the argument is in
    :mod:`edsm_qp.qp.core`); otherwise it solves the slackened QP.  On feasible calls this
    halves OSQP's iterations.

    **No fallback.**  With ``solver="osqp"`` and ``rescue=True`` (the default) a call that
    OSQP does not solve within ``max_iter`` (by default here 150 below 8 rows and 250 from
    8, :data:`SMALL_RESCUE_MAX_ITER`, :data:`RESCUE_MAX_ITER`; a hard stage that stalls goes
    to the rescue at once) is answered exactly on the same
    normalised QP (``FilterResult.solver == "exact"`` or ``"daqp"``); the clipped-reference
    fallback is left only for a DAQP failure, which the fuzz of ``tests/test_qp_fuzz.py``
    (20,000 calls) never produced.

    Examples
    --------
    >>> obs = [Sphere([-2.0, 1.0], 1.0)]
    >>> flt = SafetyFilter(obs, upper=[0], input_limits=([-1.5], [1.5]),
    ...                    reference=EDSM(obs, upper=[0]), rows="edsm", gamma=1.0)
    >>> res = flt.filter(x, f_x, t=0.0)   # res.velocity (n,), res.status, res.slack (N,)
    """

    def __init__(
        self,
        obstacles: Sequence[Any],
        upper: Sequence[int] = (),
        input_limits: tuple[Any, Any] | None = None,
        *,
        rate_limit: float | Sequence[float] | np.ndarray | None = None,
        dt: float | None = None,
        reference: _Reference | None = None,
        rows: str = "edsm",
        gamma: float = 1.0,
        weights: Sequence[float] | np.ndarray | None = None,
        slack_weight: float = 1e2,
        slack_linear: float = 1e2,
        slack_tol: float = 1e-5,
        scaling: Any = None,
        solver: str = "osqp",
        feasible_shortcut: bool = False,
        rescue: bool = True,
        time_limit: float | None = None,
        limit_aware: bool = False,
        sample_time: float | None = None,
        **solver_settings: Any,
    ) -> None:
        self.feasible_shortcut = bool(feasible_shortcut)
        self._set_obstacles(obstacles, reference)
        n, N = self.dim, self.n_obstacles
        self.upper = index_tuple(upper, "upper", n)
        # the zero-order hold's row floors (edsm_qp.modulation.hold): the Python rows only
        self.sample_time = hold.sample_time(sample_time)
        self._hold = hold.make_hold(self._oset, self.upper, self.sample_time)
        self.lower = tuple(j for j in range(n) if j not in set(self.upper))
        if not self.lower:
            raise InputError(f"upper lists all {n} states: at least one lower-part state needed")
        if rows not in _ROWS:
            raise InputError(f"rows must be one of {_ROWS}, got {rows!r}")
        self.rows = rows
        gamma = positive(gamma, "gamma", " [1/s]")
        self.gamma = gamma
        self._neg_gamma = -gamma
        self.slack_tol = positive(slack_tol, "slack_tol", " [-]")
        slack_weight = positive(slack_weight, "slack_weight", " [-]")
        slack_linear = nonnegative(slack_linear, "slack_linear", " [-]")
        lb, ub = self._set_limits(input_limits, rate_limit, dt)
        if limit_aware and self._hold is not None:
            raise InputError(
                "limit_aware=True and sample_time cannot be combined yet (the hold's floors "
                "are for the obstacles' own barriers, not the braking barriers); pass one")
        self._set_braking(limit_aware)
        w = np.ones(n) if weights is None else check_vector("weights", weights, n)
        self._set_reference(reference, scaling)
        self.spec = ProjectionSpec(
            nz=n,
            n_rows=N,
            weights=tuple(float(v) for v in w),
            slack_weight=float(slack_weight),
            slack_linear=float(slack_linear),
            fixed=self.upper,
        )
        self.solver = solver
        self._set_backend(solver, rescue, time_limit, solver_settings)
        self._set_buffers(lb, ub)
        self._native: Any = None
        self._fused = False
        if self._hold is None and (self._compiled == "call" or self._native_osqp):
            self._setup_native()

    def _set_obstacles(self, obstacles: Any, reference: Any) -> None:
        """The obstacle set (the reference's own where it holds the same obstacles: they are
        then evaluated once per call, the set keeps the last evaluation)."""
        from edsm_qp.obstacles import Obstacle, ObstacleSet

        if isinstance(obstacles, Obstacle):
            obstacles = [obstacles]
        self._oset = obstacles if isinstance(obstacles, ObstacleSet) else ObstacleSet(obstacles)
        ref_set = getattr(reference, "obstacle_set", None)
        if isinstance(ref_set, ObstacleSet) and ref_set.obstacles == self._oset.obstacles:
            self._oset = ref_set
        if len(self._oset) == 0:
            raise InputError("obstacles must hold at least one Obstacle, got an empty list")
        self.obstacles = self._oset.obstacles
        self.dim = int(self._oset.dim)
        self.n_obstacles = len(self._oset)

    def _set_limits(self, input_limits: Any, rate_limit: Any,
                    dt: float | None) -> tuple[np.ndarray, np.ndarray]:
        """Check and store the input box and the rate limit; returns the box ``(lb, ub)``."""
        lb, ub = input_box(input_limits, len(self.lower))
        self.input_limits = (lb, ub)
        self._rate: np.ndarray | None
        self._rate, self.dt = rate_bounds(rate_limit, dt, len(self.lower))
        self.rate_limit = None if self._rate is None else self._rate / self.dt  # type: ignore[operator]
        return lb, ub

    def _set_braking(self, limit_aware: bool) -> None:
        """``limit_aware``: the obstacles' braking barriers (:mod:`edsm_qp.qp.braking`)."""
        self.limit_aware = bool(limit_aware)
        self.braking_accel: float | None = None
        self._brake: Any = None
        if self.limit_aware:
            from edsm_qp.qp.braking import braking_set

            self._brake = braking_set(self._oset, self.upper, self.lower, self.input_limits)
            self._oset = self._brake.oset
            self.obstacles = self._oset.obstacles
            self.braking_accel = self._brake.a_max

    def _set_reference(self, reference: Any, scaling: Any) -> None:
        """Check and store the reference and the scale factors ``ξ`` of the "edsm" rows."""
        n = self.dim
        if reference is not None and not callable(getattr(reference, "modulate", None)):
            raise InputError(
                f"reference must be None or have modulate(x, f_x, t), got {type(reference)}"
            )
        ref_dim = getattr(reference, "dim", n)
        if ref_dim != n:
            raise ShapeError(f"reference has state dimension {ref_dim}, obstacles have {n}")
        self.reference = reference
        if scaling is None:
            scaling = getattr(reference, "scaling", None)
        if scaling is None:
            from edsm_qp.scaling import power

            scaling = power(1.0)
        if not callable(getattr(scaling, "xi", None)):
            raise InputError(f"scaling must have a vectorised xi(h), got {scaling!r}")
        self.scaling = scaling
        # the "edsm" rows' ξ (edsm_qp.qp.rows.row_bounds): a ScaleFactors' own function on the
        # clamped h where it has one (the wrapper's conversions cost more than the function)
        xi_fn = getattr(scaling, "xi_fn", None)
        edsm = self.rows == "edsm"
        self._xi_fn = xi_fn if callable(xi_fn) and edsm else None
        self._xi = scaling.xi if edsm else None

    def _set_backend(self, solver: str, rescue: bool, time_limit: float | None,
                     solver_settings: dict[str, Any]) -> None:
        """The backend, its rescue and the compiled path, as the registry
        (:data:`edsm_qp.qp.backends.SOLVERS`) says for ``solver``."""
        if time_limit is not None:
            self.time_limit: float | None = positive(time_limit, "time_limit", " [s]")
        else:
            self.time_limit = None
        settings = dict(solver_settings)
        if "time_limit" in settings:
            raise InputError("give time_limit [s] as SafetyFilter(time_limit=...), not as a "
                             f"solver setting (got time_limit={settings['time_limit']!r})")
        choice = solver_choice(solver)
        if choice.time_limit and self.time_limit is not None:
            settings["time_limit"] = self.time_limit
        self._rescue: Any = None
        if rescue and choice.rescue is not None:
            self._rescue = RESCUES[choice.rescue](self.spec, settings)
        self.backend = make_backend(self.spec, choice.backend, **settings)
        self._compiled = choice.compiled
        self._batch_exact: Any = None
        self._batch_ws: Any = None
        eps = real_number(solver_settings.get("eps_abs", DEFAULT_OSQP_SETTINGS["eps_abs"]),
                          "eps_abs")
        self._active_tol = max(10.0 * eps, 1e-6)
        # OSQP core: rows and box are written straight into its problem vectors (no copies);
        # unbounded limits are stored as ±OSQP_INFTY there
        self._direct = isinstance(self.backend, OSQPCore)
        # OSQP with the rows, normalisation and finish compiled (no time limit: its best
        # effort is the Python path's)
        self._native_osqp = (choice.compiled == "osqp" and isinstance(self.backend, OSQPCore)
                             and self.time_limit is None and self.backend.loads_vectors)

    def _set_buffers(self, lb: np.ndarray, ub: np.ndarray) -> None:
        """The per-call buffers of the Python path (OSQP's own vectors where it is the
        backend) and the box as stored in them."""
        n, N = self.dim, self.n_obstacles
        self._up = np.asarray(self.upper, dtype=int)
        self._lo = np.asarray(self.lower, dtype=int)
        self._z_prev: np.ndarray | None = None
        if isinstance(self.backend, OSQPCore):
            bufs = self.backend.buffers()
            big = self.backend.infinity
            self._zl, self._zu, self._b, self._G = bufs.l_box, bufs.u_box, bufs.l_rows, bufs.G
            self._inactive = -big
            self._big = big
        else:
            big = np.inf
            self._zl, self._zu = np.empty(n), np.empty(n)
            self._G, self._b = np.empty((N, n)), np.empty(N)
            self._inactive = -np.inf
            self._big = SOLVER_INF
        self._box = (np.maximum(lb, -big), np.minimum(ub, big))  # as stored in the buffers
        self._zl[self._lo], self._zu[self._lo] = self._box
        # the physical box, copied into the buffers every call (the solve normalises them)
        self._zl0, self._zu0 = self._zl.copy(), self._zu.copy()
        # unbounded components (without a rate limit; the upper part is always fixed)
        self._inf_l = np.zeros(n, dtype=bool)
        self._inf_u = np.zeros(n, dtype=bool)
        self._inf_l[self._lo] = ~np.isfinite(lb)
        self._inf_u[self._lo] = ~np.isfinite(ub)
        up = self.upper
        self._up_sl: Any = None
        if up:  # a slice when the indices are contiguous and increasing (cheaper than fancy)
            contiguous = list(up) == list(range(up[0], up[0] + len(up)))
            self._up_sl = slice(up[0], up[0] + len(up)) if contiguous else self._up

    def _setup_native(self) -> None:
        """The compiled workspace of ``solver="exact"`` and of the OSQP default
        (:mod:`edsm_qp.qp.exact`)."""
        ws = self._new_workspace()
        if ws is None:  # pragma: no cover - the extension is built where a compiler is
            return
        power_inv = float(getattr(self.scaling, "power_inv", 0.0) or 0.0)
        # the rows C evaluates itself (edsm_qp.qp.rows.load_native_obstacles)
        self._fused = load_native_obstacles(ws, self._oset, self.rows, self.gamma, power_inv)
        self._native = ws
        # the physical box (±inf for no bound); constant without rate limit and upper part
        big = self._big
        zl0 = np.where(self._zl0 <= -big, -np.inf, self._zl0)
        zu0 = np.where(self._zu0 >= big, np.inf, self._zu0)
        self._nbox = (zl0, zu0)
        if self._native_osqp:
            self._osqp_vec = (*self.backend.vectors(), big)  # type: ignore[attr-defined]

    # ------------------------------------------------------------------------------------------
    def _check(self, x: Any, f_x: Any, t: float) -> tuple[np.ndarray, np.ndarray, float]:
        # the rules of edsm_qp._validate; plain float64 arrays skip the conversion
        n = self.dim
        xa = x if type(x) is np.ndarray and x.dtype == _F8 else as_real_array(x, "x")
        fa = f_x if type(f_x) is np.ndarray and f_x.dtype == _F8 else as_real_array(f_x, "f_x")
        if xa.shape != (n,):
            raise ShapeError(f"x must have shape ({n},), got {xa.shape}")
        if fa.shape != (n,):
            raise ShapeError(f"f_x must have shape ({n},), got {fa.shape}")
        tf = as_time(t)
        xl, fl = xa.tolist(), fa.tolist()
        if not (all(map(math.isfinite, xl)) and all(map(math.isfinite, fl))):
            raise NonFiniteError(f"x and f_x must be finite, got x={xl}, f_x={fl}")
        return xa, fa, tf

    def _reference(self, x: np.ndarray, f: np.ndarray, t: float) -> np.ndarray:
        if self.reference is None:
            r = f.copy()
        else:
            r = np.array(as_real_array(self.reference.modulate(x, f, t), "reference output"))
            if r.shape != (self.dim,):  # own copy above
                raise ShapeError(f"reference returned shape {r.shape}, expected ({self.dim},)")
        # the solver's box holds ±big for "unbounded": a velocity beyond it would be clipped
        big = self._big
        if not (all(-big < v < big for v in r.tolist())  # False for NaN too
                and all(-big < v < big for v in f.tolist())):
            raise NonFiniteError(
                f"f_x {f.tolist()} and the reference {r.tolist()} must be finite and below "
                f"the solver's range |z| < {self._big:g} [state units/s]"
            )
        return r

    def _data(
        self, x: np.ndarray, f: np.ndarray, t: float, r: np.ndarray, z_prev: np.ndarray | None
    ) -> ProjectionData:
        """Rows and box of one call, written into preallocated buffers (valid until the next
        call; :meth:`problem_data` copies them)."""
        H, Gr, Ht = self._oset.evaluate_one(x, t)
        target = row_bounds(H, Gr, Ht, f, self._neg_gamma, self._xi_fn, self._xi)
        if self._hold is not None:
            target = np.maximum(target, hold.row_floor(
                self._hold, x[None], f[None], H[None], Gr[None], Ht[None], t)[0])
        if self._brake is not None:  # limit-aware rows: on the input (rows.input_rows)
            Gr, target = input_rows(Gr, target, f, self._up_sl)
        # far from an obstacle (|x|, |f| ~ 1e200) a product may overflow to ±inf; the row
        # bound is a minimum, so only a bound of +inf or NaN is an error (checked below)
        with np.errstate(over="ignore", invalid="ignore"):
            norm = np.sqrt((Gr * Gr).sum(axis=1))
        if not (all(v < math.inf for v in target.tolist())  # +inf or NaN; -inf: inactive
                and all(v < math.inf for v in norm.tolist())):
            raise NonFiniteError(
                f"the obstacle rows at x={x.tolist()}, f_x={f.tolist()}, t={t} overflow "
                f"float64 (row bounds {target.tolist()}, gradient norms {norm.tolist()})"
            )
        G = self._G
        b = self._b
        unit_rows(target, Gr, norm, G, b, self._inactive)
        zl, zu = self._zl, self._zu
        np.copyto(zl, self._zl0)
        np.copyto(zu, self._zu0)
        if self._up_sl is not None:
            zl[self._up_sl] = zu[self._up_sl] = f[self._up_sl]
        if self._rate is not None:
            lb, ub = self._box
            if z_prev is not None:
                zp = z_prev[self._lo]
                zl[self._lo] = np.minimum(np.maximum(zp - self._rate, lb), ub)
                zu[self._lo] = np.minimum(np.maximum(zp + self._rate, lb), ub)
            else:
                zl[self._lo] = lb
                zu[self._lo] = ub
        return ProjectionData(r, zl, zu, G, b, norm)

    def problem_data(
        self, x: Any, f_x: Any, t: float = 0.0, *, z_prev: Any = None
    ) -> ProjectionData:
        """The projection QP that :meth:`filter` would solve at ``(x, f_x, t)`` (no solve).

        Uses the stored ``z_prev`` unless one is given; does not change the filter's state.
        """
        xa, fa, tf = self._check(x, f_x, t)
        zp = self._prev(z_prev)
        d = self._data(xa, fa, tf, self._reference(xa, fa, tf), zp)
        zl, zu, b = (as_infinite(a) for a in d[1:3] + d[4:5])
        return ProjectionData(d.r.copy(), zl, zu, d.G.copy(), b, d.row_scale.copy())

    def _prev(self, z_prev: Any) -> np.ndarray | None:
        if z_prev is None:
            return self._z_prev
        zp = as_real_array(z_prev, "z_prev")
        if zp.shape != (self.dim,):
            raise ShapeError(f"z_prev must have shape ({self.dim},), got {zp.shape}")
        if not np.isfinite(zp).all():
            raise NonFiniteError(f"z_prev must be finite, got {zp.tolist()}")
        return zp

    def filter(self, x: Any, f_x: Any, t: float = 0.0, *, z_prev: Any = None) -> FilterResult:
        """Filter the reference at state ``x``.

        Parameters
        ----------
        x : array_like
            ``(n,)`` state.
        f_x : array_like
            ``(n,)`` nominal velocity ``f(x, t)`` [state units/s].
        t : float
            [s] time (moving obstacles).
        z_prev : array_like or None
            ``(n,)`` previous output for the rate limit; default the last returned value.

        Returns
        -------
        FilterResult
            ``velocity (n,)``, status, slack ``(N,)`` in ``ḣ`` units, timings.

        Raises
        ------
        NonFiniteError, ShapeError
            NaN/inf or wrong shapes in ``x``, ``f_x``, ``t`` or ``z_prev``.
        """
        t0 = time.perf_counter()
        xa, fa, tf = self._check(x, f_x, t)
        zp = self._prev(z_prev) if self._rate is not None else None
        t1 = time.perf_counter()
        r = self._reference(xa, fa, tf)
        t2 = time.perf_counter()
        failed: RawSolution | None = None
        if self._native is not None:
            out = self._filter_native(xa, fa, tf, r, zp, t0, t1, t2)
            if isinstance(out, FilterResult):
                if self._rate is not None:
                    self._z_prev = out.value
                if self._brake is not None:
                    self._brake.mark(out, self._oset.evaluate_one(xa, tf)[0], xa, fa)
                return out
            failed = out
        d = self._data(xa, fa, tf, r, zp)
        res = self._solve(d, t0, t1, t2, failed)
        if self._rate is not None:
            self._z_prev = res.value
        if self._brake is not None:
            self._brake.mark(res, self._oset.evaluate_one(xa, tf)[0], xa, fa)
        return res

    def _filter_native(
        self, x: np.ndarray, f: np.ndarray, t: float, r: np.ndarray, z_prev: np.ndarray | None,
        t0: float, t1: float, t2: float,
    ) -> FilterResult | RawSolution | None:
        """The call in compiled code (:mod:`edsm_qp.qp.exact`); where it defers, None (the
        Python path then solves the call, or raises the input error) or, when OSQP and the
        compiled exact solve have both failed on it, OSQP's failure (the Python path then
        goes straight to DAQP instead of running OSQP again)."""
        n, N = self.dim, self.n_obstacles
        if not (x.flags.c_contiguous and f.flags.c_contiguous):
            x, f = np.ascontiguousarray(x), np.ascontiguousarray(f)
        if self._rate is None and not self.upper:
            zl, zu = self._nbox
        else:
            zl, zu = self._nbox[0].copy(), self._nbox[1].copy()
            if self._up_sl is not None:
                zl[self._up_sl] = zu[self._up_sl] = f[self._up_sl]
            if self._rate is not None and z_prev is not None:
                lb, ub = self.input_limits
                zp = z_prev[self._lo]
                zl[self._lo] = np.minimum(np.maximum(zp - self._rate, lb), ub)
                zu[self._lo] = np.minimum(np.maximum(zp + self._rate, lb), ub)
        out = np.empty(n + N)
        outb = np.empty(2 * N, dtype=bool)
        ws = self._native
        if self._fused:
            rows: tuple[Any, ...] = (x, f, t)
        else:
            H, Gr, Ht = self._oset.evaluate_one(x, t)
            target = row_bounds(H, Gr, Ht, f, self._neg_gamma, self._xi_fn, self._xi)
            if self._brake is not None:  # limit-aware rows: on the input (rows.input_rows)
                Gr, target = input_rows(Gr, target, f, self._up_sl)
            rows = (np.ascontiguousarray(Gr), target)
        if not self._native_osqp:  # solver="exact": the whole call in C
            call = ws.call if self._fused else ws.call_rows
            code, iters, scale = call(*rows, r, zl, zu, out, outb)
            solver = "shortcut" if code == SHORTCUT else "exact"
        else:  # the OSQP default: C prepares and finishes, OSQP solves
            prep = ws.prepare_osqp if self._fused else ws.prepare_osqp_rows
            code, scale, reachable = prep(*rows, r, zl, zu, out, outb, *self._osqp_vec)
            iters, solver = 0, "shortcut"
            if code == SOLVE:
                raw = self.backend.solve_loaded(reachable)  # type: ignore[attr-defined]
                iters, solver = raw.iterations, "osqp"
                code = ws.finish(raw.z, out, outb) if raw.ok else DEFER
                if code >= DEFER and self._rescue is not None:
                    # OSQP did not solve it: the compiled exact solve of the same QP
                    code, more = ws.solve_stored(out, outb)
                    iters, solver = iters + more, "exact"
                    if code >= DEFER and not raw.ok:  # DAQP next, not OSQP once more
                        return raw._replace(iterations=iters)
        if code >= DEFER:
            return None
        value, slack, active, violated = out[:n], out[n:], outb[:N], outb[N:]
        for a in (value, r, slack, active, violated):
            a.setflags(write=False)
        now = time.perf_counter()
        return FilterResult(
            value, r, "solved_with_slack" if code == SLACK else "solved", True, iters,
            now - t2 + (t1 - t0), slack, active, violated, False, now - t0, solver, scale,
        )

    def _solve(
        self, d: ProjectionData, t0: float, t1: float, t2: float,
        failed: RawSolution | None = None,
    ) -> FilterResult:
        """Normalise the QP of one call, solve it (OSQP, then DAQP where OSQP fails), finish.
        ``failed``: the backend already failed on this call (the compiled path's OSQP
        solve, and its exact solve after it): DAQP at once."""
        r, zl, zu, G, b = d.r, d.zl, d.zu, d.G, d.b
        common: dict[str, Any] = {"row_scale": d.row_scale, "t_qp": t2, "pre_time": t1 - t0,
                                  "t_call": t0}
        # the normalised problem, written in place (OSQP buffers hold ±OSQP_INFTY for inf)
        big = self._big
        if self._rate is None:
            inf_l, inf_u = self._inf_l, self._inf_u
        else:
            inf_l, inf_u = ~(np.abs(zl) < big), ~(np.abs(zu) < big)
        z0, sigma, mag, rn, box = normalise_in_place(
            r, zl, zu, G, b, inf_l, inf_u, big, big if self._direct else np.inf,
            _SHORTCUT_TOL if self.feasible_shortcut else 0.0)
        if rn is None or box is None:
            # the clipped reference meets every row: it is the optimum (diagonal W)
            raw = RawSolution(z0, "solved", True, 0)
            scale = max(mag, TINY)
            return finish(raw, r, zl, zu, G, b, slack_tol=math.inf,
                          active_tol=self._active_tol * scale, solver="shortcut", **common)
        limit = self.time_limit
        raw = failed if failed is not None else self._backend_solve(rn, zl, zu, G, b)
        solver = self.backend.name
        if not raw.ok and self._rescue is not None:  # edsm_qp.qp.rescue
            raw, rescued = daqp_rescue(self._rescue, raw, rn, zl, zu, G, b, limit, t2)
            if rescued:
                solver = "daqp"
        if not raw.ok and (raw.status == "time_limit_reached" or (
                limit is not None and time.perf_counter() - t2 >= limit)):
            # out of time (OSQP stopped at its limit, or stopped otherwise with no time left
            # for DAQP): the best point found, never the plain fallback
            raw = best_effort(self.spec, raw, rn, zl, zu, G, b)
        return finish(raw, rn, zl, zu, G, b, slack_tol=self.slack_tol,
                      active_tol=self._active_tol, scale=sigma, offset=z0, reference=r,
                      box=box, solver=solver, **common)

    def _backend_solve(
        self, r: np.ndarray, zl: np.ndarray, zu: np.ndarray, G: np.ndarray, b: np.ndarray
    ) -> RawSolution:
        if self._direct:  # the data is already in the OSQP vectors
            return self.backend.solve_prepared(r)  # type: ignore[attr-defined]
        return self.backend.solve(r, zl, zu, G, b)

    def filter_batch(self, X: Any, F: Any, t: float = 0.0) -> FilterBatchResult:
        """Filter ``K`` states at once (Monte Carlo, swarms, field plots), exactly.

        The same QP as :meth:`filter` for every state (same normalisation, rows, tolerances),
        whatever ``solver`` says: the obstacles are evaluated for all states at once (numpy),
        then each state is solved by the compiled exact path (:mod:`edsm_qp.qp.exact`, one C
        loop over the states).  Without the extension, and for the states that path leaves,
        the numpy reference answers: :func:`edsm_qp.qp.batch.solve_batch_enum` (every working
        set at once, where at most two components are free and there are at most eight rows)
        and the vectorised active-set method of :func:`edsm_qp.qp.batch.solve_batch_rows` (up
        to :data:`BATCH_MAX_ROWS` obstacles); states it does not settle within its iteration
        limit, and every state of a filter with more obstacles, are solved one by one by
        DAQP.  Stateless: no warm start, no ``z_prev``.

        Parameters
        ----------
        X : array_like
            ``(K, n)`` states.
        F : array_like
            ``(K, n)`` nominal velocities ``f(x, t)`` [state units/s].
        t : float
            [s] time (one for the whole batch).

        Returns
        -------
        FilterBatchResult
            ``value (K, n)``, ``status (K,)``, ``slack / violated (K, N)``, ``solver (K,)``.

        Raises
        ------
        InputError
            The filter has a ``rate_limit`` (it needs each state's previous output).
        NonFiniteError, ShapeError
            NaN/inf or wrong shapes.
        """
        from edsm_qp._validate import as_states

        t0 = time.perf_counter()
        if self._rate is not None:
            raise InputError("filter_batch does not support rate_limit (it needs z_prev per "
                             "state); call filter() in a loop")
        n = self.dim
        Xa, _ = as_states(X, "X", n)
        Fa, _ = as_states(F, "F", n)
        if Xa.shape != Fa.shape:
            raise ShapeError(f"X and F must have the same shape, got {Xa.shape} and {Fa.shape}")
        tf = as_time(t)
        K = Xa.shape[0]
        if self.reference is None:
            R = Fa.copy()
        else:
            R = np.array(as_real_array(self.reference.modulate(Xa, Fa, tf), "reference output"))
            if R.shape != (K, n):
                raise ShapeError(f"reference returned shape {R.shape}, expected {(K, n)}")
            if not np.isfinite(R).all():
                raise NonFiniteError("reference returned non-finite values")
        Gr, target, norm = batch_rows(self._oset, Xa, Fa, tf, self._neg_gamma, self._xi_fn,
                                      self._xi)
        if self._hold is not None:
            Hh, _, Ht = self._oset.evaluate_batch(Xa, tf)
            target = np.maximum(target, hold.row_floor(self._hold, Xa, Fa, Hh, Gr, Ht, tf))
        if self._brake is not None:  # limit-aware rows: on the input (rows.input_rows)
            Gr, target, norm = input_rows_batch(Gr, target, Fa, self._up)
        lb, ub = self.input_limits
        zl = np.empty((K, n))
        zu = np.empty((K, n))
        zl[:, self._lo] = lb
        zu[:, self._lo] = ub
        if self.upper:
            zl[:, self._up] = zu[:, self._up] = Fa[:, self._up]
        ws = self._batch_workspace()
        if ws is None:
            out = self._batch_numpy(R, Fa, Gr, target, norm, zl, zu)
        else:
            out = solve_states_compiled(ws, R, Fa, Gr, target, norm, zl, zu,
                                        self._batch_numpy)
        value, status, slack, active, violated, solver, scale, iters = out
        viable = None
        if self._brake is not None:
            viable = self._brake.viable_batch(self._oset.evaluate_batch(Xa, tf)[0], Xa, Fa)
        return FilterBatchResult(value, R, status, slack, active, violated, solver, scale, iters,
                                 time.perf_counter() - t0, viable)

    def _new_workspace(self) -> Any:
        """A compiled workspace for this filter's QP, or None without the extension."""
        return _exact.workspace(
            self.dim, self.n_obstacles, self.spec.w, self.spec.slack_weight,
            self.spec.slack_linear, self.slack_tol, self._active_tol,
            _SHORTCUT_TOL if self.feasible_shortcut else 0.0)

    def _batch_workspace(self) -> Any:
        """The compiled workspace that :meth:`filter_batch` uses (whatever ``solver``; the
        single calls' one where there is one), or None without the extension."""
        if self._native is not None:
            return self._native
        if self._batch_ws is None:
            self._batch_ws = self._new_workspace()
        return self._batch_ws

    def _batch_numpy(
        self, R: np.ndarray, Fa: np.ndarray, Gr: np.ndarray, target: np.ndarray,
        norm: np.ndarray, zl: np.ndarray, zu: np.ndarray,
    ) -> tuple[Any, ...]:
        """:meth:`filter_batch` in numpy (:func:`edsm_qp.qp.batch_states.solve_states`)."""
        return solve_states(self.spec, R, Fa, Gr, target, norm, zl, zu,
                            self._up if self.upper else None, self.slack_tol,
                            self._active_tol, self._batch_daqp)

    def _batch_daqp(self) -> Any:
        """The DAQP core of the batch states solved one by one (built on first use)."""
        if self._batch_exact is None:
            from edsm_qp.qp.daqp_core import DAQPCore

            self._batch_exact = DAQPCore(self.spec)
        return self._batch_exact

    def __call__(self, x: Any, f_x: Any, t: float = 0.0) -> np.ndarray:
        """The filtered velocity only (``filter(x, f_x, t).velocity``), ``(n,)``."""
        return self.filter(x, f_x, t).value

    def reset(self) -> None:
        """Forget ``z_prev`` (rate limit) and the solver's warm start."""
        self._z_prev = None
        reset = getattr(self.backend, "reset", None)
        if reset is not None:
            reset()
