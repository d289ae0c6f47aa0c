"""OSQP core: the projection QP set up once with a fixed sparsity pattern.

Variables ``[z (nz); d (1); s (N)]``; constraint rows top to bottom::

    [ I_nz  0  0   ]  zl <= z        <= zu      (box; l = u on the fixed / upper part)
    [ G     0  I_N ]  b  <= G z + s  <= +inf    (obstacle rows)
    [ 0     1  0   ]  -inf <= d      <= 0       (anchor, see below)
    [ 0     0  I_N ]  0  <= s        <= +inf    (slack sign)

``G`` is stored dense in the CSC pattern (explicit zeros kept), so every call is one
``update(q=..., l=..., u=..., Ax=...)`` followed by a warm-started ``solve()`` (Stellato et al.,
"OSQP: an operator splitting solver for quadratic programs", Math. Prog. Comp. 2020).

The anchor ``d`` (cost ``½ d² − d``, so ``d = 0`` with multiplier 1) is decoupled from the
problem and changes nothing in ``z`` or ``s``; it keeps one constraint active at every solution,
because OSQP 1.x prints "Polishing not needed - no active set detected" to stdout, whatever
``verbose`` says, every time polishing finds no active constraint (the common case of a
reference that is already safe).

**Two stages [our choice].**  The leading block of this layout — variables ``[z; d]``, rows
``[box; G; anchor]``, the first ``nz (N + 1) + 1`` entries of ``Ax`` — is the same QP *without*
slack (every row hard), and a second OSQP solver holds it on views of the same vectors.  Each
call tries it first.  If OSQP solves it, polishing succeeds and every row multiplier
``λ_i = −y_i`` is at most the call's linear slack weight ``c`` (:func:`slack_linear_weight`),
and the polished point's KKT residuals are at most :data:`HARD_CERTIFICATE` (ADMM runs at the
loose :data:`HARD_EPS`: it only has to find the active set), then ``(z, s = 0)`` is the
optimum of the slackened QP: with the multipliers ``λ`` of the hard
QP and ``μ = c − λ >= 0`` for ``s >= 0``, every KKT condition of the slackened QP holds
(stationarity in ``z`` is the hard QP's, in ``s`` it reads ``ρ_s·0 + c − λ − μ = 0``;
``s = 0`` is feasible and complementary), and the slackened QP is strictly convex, so its
optimum is unique.  Otherwise (a multiplier above ``c``, no convergence, primal
infeasibility) the slackened QP is solved as before, with the iterations the hard stage left
(one ``max_iter`` per call).  The hard stage is skipped where it cannot answer: a row that no
point of the box meets (``max_{box} G_i z < b_i``, :meth:`OSQPCore.rows_reachable`, computed in
C on the compiled path), and the call after one whose optimum needed slack.  The hard QP has
no slack columns and no exact-penalty kink: on the 5- and 20-circle CBF-QP of
``benchmarks/bench_cbfpy.py`` OSQP needs 50 / 100 iterations median on it against 100 / 225
(often the 250 limit) on the slackened QP.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from edsm_qp.errors import InputError
from edsm_qp.qp.projection import ProjectionSpec, RawSolution, slack_linear_weight

__all__ = [
    "DEFAULT_OSQP_SETTINGS",
    "CoreBuffers",
    "OSQPCore",
    "OSQP_SETTING_RANGES",
    "check_osqp_settings",
    "osqp_problem",
    "osqp_status",
    "resolve_settings",
]

#: Default OSQP settings **[our choice]**, measured by ``benchmarks/bench_qp.py``
#: (``settings_sweep`` in ``benchmarks/results/qp.json``: closed-loop sequences of the 2-D/5 and
#: 6-D/10 scenes and random instances, against tight Clarabel solutions):
#:
#: * ``polishing=True`` — without it 5-98 % of calls miss 1e-5 agreement at eps 1e-4..1e-5
#:   and up to 9 % at 1e-6; with it none did at any eps in 1e-4..1e-6;
#: * ``eps_abs = eps_rel = 1e-5`` — with polishing as accurate as 1e-6 and 10-20 % faster;
#:   1e-4 was faster still, but leaves less margin for polishing's active-set guess;
#: * ``scaling`` (Ruiz equilibration iterations): ``"auto"`` = 10 (OSQP's default) when the
#:   quadratic slack weight is at most 1e3, else 0 — with the slack weight 1e4 of the UAV
#:   filter OSQP's scaling hit 4000 iterations on 60-85 % of random instances with
#:   unreachable rows, while unscaled it needed ~50 and never failed; with weights <= 1e3
#:   scaling 10 needs 20-40 % fewer iterations on the closed-loop sequences;
#: * ``adaptive_rho_interval=25`` — fixed, so iterations are deterministic (OSQP's 0 =
#:   automatic depends on the measured setup time); the two were within noise;
#: * ``polish_refine_iter=10`` — with 3 (OSQP's default) polishing failed on ~60 % of
#:   instances with slack weight 1e4; 10 costs nothing measurable;
#: * ``check_termination=25`` — OSQP's default; 5 cost more time per call than it saved.
DEFAULT_OSQP_SETTINGS: dict[str, Any] = {
    "eps_abs": 1e-5,
    "eps_rel": 1e-5,
    "polishing": True,
    "polish_refine_iter": 10,
    "scaling": "auto",
    "adaptive_rho": True,
    "adaptive_rho_interval": 25,
    "check_termination": 25,
    "max_iter": 4000,
    "warm_starting": True,
    "verbose": False,
}

#: Quadratic slack weight above which ``scaling="auto"`` switches Ruiz equilibration off.
AUTO_SCALING_SLACK_WEIGHT = 1e3

#: The OSQP settings checked before OSQP sees them: ``name: (kind, low, high, open_low,
#: open_high)`` with kind ``"bool"``, ``"int"`` or ``"float"``; ``None`` = no bound.  The ranges
#: are OSQP 1.x's own (``validate_settings`` in its C source); checking them here turns a bad
#: value into an :class:`~edsm_qp.errors.InputError` naming the setting instead of OSQP's
#: ``OSQPException`` and its message on the terminal.
OSQP_SETTING_RANGES: dict[str, tuple[str, float | None, float | None, bool, bool]] = {
    "eps_abs": ("float", 0.0, None, False, False),
    "eps_rel": ("float", 0.0, None, False, False),
    "eps_prim_inf": ("float", 0.0, None, True, False),
    "eps_dual_inf": ("float", 0.0, None, True, False),
    "rho": ("float", 0.0, None, True, False),
    "sigma": ("float", 0.0, None, True, False),
    "alpha": ("float", 0.0, 2.0, True, True),
    "delta": ("float", 0.0, None, True, False),
    "time_limit": ("float", 0.0, None, False, False),
    "adaptive_rho_tolerance": ("float", 1.0, None, False, False),
    "adaptive_rho_fraction": ("float", 0.0, None, True, False),
    "max_iter": ("int", 1, None, False, False),
    "scaling": ("int", 0, None, False, False),
    "polish_refine_iter": ("int", 0, None, False, False),
    "adaptive_rho_interval": ("int", 0, None, False, False),
    "check_termination": ("int", 0, None, False, False),
    "polishing": ("bool", None, None, False, False),
    "warm_starting": ("bool", None, None, False, False),
    "verbose": ("bool", None, None, False, False),
    "adaptive_rho": ("bool", None, None, False, False),
    "scaled_termination": ("bool", None, None, False, False),
    "check_dualgap": ("bool", None, None, False, False),
}


def check_osqp_settings(settings: dict[str, Any]) -> None:
    """Raise :class:`~edsm_qp.errors.InputError` naming the first bad OSQP setting.

    Known settings (:data:`OSQP_SETTING_RANGES`) are checked for type and range; any other
    name must be one OSQP knows (``linsys_solver``, ``cg_*``...), else it is rejected.
    """
    known = set(OSQP_SETTING_RANGES) | {"linsys_solver", "cg_max_iter", "cg_tol_reduction",
                                         "cg_tol_fraction", "cg_precond", "rho_is_vec",
                                         "device"}
    for key, value in settings.items():
        if key not in known:
            raise InputError(
                f"unknown OSQP setting {key!r}; OSQP settings are {sorted(known)}"
            )
        if key not in OSQP_SETTING_RANGES:
            continue
        kind, low, high, open_low, open_high = OSQP_SETTING_RANGES[key]
        if kind == "bool":
            if not isinstance(value, (bool, np.bool_, int, np.integer)) or value not in (0, 1):
                raise InputError(f"OSQP setting {key} must be True or False, got {value!r}")
            continue
        if isinstance(value, (bool, np.bool_)) or not isinstance(
            value, (int, float, np.integer, np.floating)
        ):
            raise InputError(f"OSQP setting {key} must be a number, got {value!r}")
        v = float(value)
        if kind == "int" and v != int(v):
            raise InputError(f"OSQP setting {key} must be an integer, got {value!r}")
        bad = not np.isfinite(v)
        if low is not None:
            bad |= v <= low if open_low else v < low
        if high is not None:
            bad |= v >= high if open_high else v > high
        if bad:
            lo = "" if low is None else f"{low:g} {'<' if open_low else '<='} "
            hi = "" if high is None else f" {'<' if open_high else '<='} {high:g}"
            raise InputError(f"OSQP setting {key} must be finite with {lo}{key}{hi}, got {value!r}")
    eps = (settings.get("eps_abs", DEFAULT_OSQP_SETTINGS["eps_abs"]),
           settings.get("eps_rel", DEFAULT_OSQP_SETTINGS["eps_rel"]))
    if float(eps[0]) == 0.0 and float(eps[1]) == 0.0:
        raise InputError("OSQP settings eps_abs and eps_rel must not both be 0")


def resolve_settings(spec: ProjectionSpec, settings: dict[str, Any]) -> dict[str, Any]:
    """:data:`DEFAULT_OSQP_SETTINGS` updated by ``settings``, with ``scaling="auto"`` resolved.

    Raises
    ------
    InputError
        A setting OSQP does not know or a value out of its range (the message names it).
    """
    user = dict(settings)
    if user.get("scaling") == "auto":
        user.pop("scaling")
    check_osqp_settings(user)
    out = {**DEFAULT_OSQP_SETTINGS, **user}
    if out.get("scaling") == "auto":
        out["scaling"] = 0 if spec.slack_weight > AUTO_SCALING_SLACK_WEIGHT else 10
    return out


_STATUS = {
    "solved": "solved",
    "solved inaccurate": "solved_inaccurate",
    "maximum iterations reached": "max_iter_reached",
    "primal infeasible": "primal_infeasible",
    "primal infeasible inaccurate": "primal_infeasible_inaccurate",
    "dual infeasible": "dual_infeasible",
    "dual infeasible inaccurate": "dual_infeasible_inaccurate",
    "run time limit reached": "time_limit_reached",
    "problem non convex": "non_convex",
    "interrupted": "interrupted",
    "unsolved": "unsolved",
}


#: OSQP's ``eps_abs`` / ``eps_rel`` in the hard stage **[our choice]**: ADMM only has to find
#: the active set that polishing then solves exactly.  Replaying the 5- / 20-circle CBF-QP calls
#: of ``benchmarks/bench_cbfpy.py``: median 25 / 75 iterations at 1e-3 against 50 / 100 at 1e-5,
#: answers kept on 99.8 / 98.3 % against 100 / 98.2 %
HARD_EPS = 1e-3
#: the hard stage's answer is kept only if the polished point's primal and dual residuals (OSQP's
#: ``prim_res``, ``dual_res``, normalised problem) are at most this: a polished guess of the
#: wrong active set can lower the residuals of a loose ADMM iterate and still be off (seen:
#: 1.3e-4 at eps 1e-3, 5.6e-6 at 1e-4); with the certificate none was
HARD_CERTIFICATE = 1e-9

#: a slack above this (normalised units) at the slackened optimum makes the next call skip the
#: hard stage
_SLACK_USED = 1e-6

#: OSQP statuses of a solve that ran out of iterations (or time) without converging
_STALLED = frozenset({"maximum iterations reached", "solved inaccurate", "run time limit reached"})


def osqp_status(text: str) -> str:
    """OSQP's status text as a snake_case status (``"maximum iterations reached"`` ->
    ``"max_iter_reached"``)."""
    return _STATUS.get(text, text.strip().lower().replace(" ", "_"))


def _update_and_solve(
    solver: Any, ext: Any, q: np.ndarray, l: np.ndarray, u: np.ndarray, Ax: np.ndarray
) -> tuple[Any, Any]:
    """``update(q, l, u, Ax)`` then ``solve()`` of one OSQP solver: ``(info, solution)``.  With
    its extension object ``ext`` (``OSQP._solver``) the calls that ``OSQP.update`` and
    ``OSQP.solve`` make, without their per-call copies, info namespace and derivative
    bookkeeping; without it the public API."""
    if ext is not None:
        ext.update_data_vec(q=q, l=l, u=u)
        ext.update_data_mat(P_x=None, P_i=None, A_x=Ax, A_i=None)
        ext.solve()
        return ext.info, ext.solution
    solver.update(q=q, l=l, u=u, Ax=Ax)
    res = solver.solve(raise_error=False)
    return res.info, res


def osqp_problem(spec: ProjectionSpec) -> tuple[Any, np.ndarray, Any, np.ndarray, np.ndarray]:
    """``P, q, A, l, u`` of the layout above, with ``G = 1`` placeholders and inactive rows.

    ``A.data`` holds, for each column ``j < nz``, the identity entry followed by ``G[:, j]``,
    then the anchor's entry; ``P, A`` restricted to the first ``nz + 1`` variables and
    ``nz + N + 1`` rows (and ``q, l, u`` to their first entries) are the hard QP.
    """
    import scipy.sparse as sp

    nz, N = spec.nz, spec.n_rows
    nv = nz + 1 + N
    m = nz + N + 1 + N
    diag = np.concatenate([spec.w, [1.0], np.full(N, spec.slack_weight)])
    P = sp.csc_matrix((diag, np.arange(nv), np.arange(nv + 1)), shape=(nv, nv))
    idx_z = [np.r_[j, nz + np.arange(N)] for j in range(nz)]
    idx_s = [np.r_[nz + i, nz + N + 1 + i] for i in range(N)]
    indices = np.concatenate([*idx_z, [nz + N], *idx_s]).astype(np.int64)
    indptr = np.concatenate(
        [np.arange(nz + 1) * (N + 1), nz * (N + 1) + 1 + 2 * np.arange(N + 1)]
    ).astype(np.int64)
    A = sp.csc_matrix((np.ones(indices.size), indices, indptr), shape=(m, nv))
    q = np.zeros(nv)
    q[nz] = -1.0
    q[nz + 1 :] = spec.slack_linear
    l = np.zeros(m)
    u = np.full(m, np.inf)
    l[: nz + N + 1] = -np.inf
    u[nz + N] = 0.0
    return P, q, A, l, u


class CoreBuffers(NamedTuple):
    """Writable views on an :class:`OSQPCore`'s problem data (see :meth:`OSQPCore.buffers`)."""

    l_box: np.ndarray
    u_box: np.ndarray
    l_rows: np.ndarray
    G: np.ndarray


class OSQPCore:
    """The projection QP of :mod:`edsm_qp.qp.projection` held by one OSQP solver.

    Parameters
    ----------
    spec : ProjectionSpec
        Sizes, weights and fixed components.
    refine : bool
        When polishing is on but fails (a degenerate active set), re-solve once, warm-started,
        with ``eps`` divided by 1000 **[our choice]**: the unpolished ADMM iterate can be off by
        ``~sqrt(eps)`` in ``z`` on flat problems.  Rare (counted in :attr:`refinements`).
    restart : bool
        When a warm-started solve does not succeed, solve once more from a cold start
        (zero iterate, initial ``rho``) **[our choice]** before reporting the failure: a warm
        start from a very different previous problem can stall ADMM (seen on random
        instances: 4000 iterations warm, 25 cold).  Counted in :attr:`restarts`.
    fast : bool
        Call OSQP's extension object (``OSQP._solver``: ``update_data_vec``,
        ``update_data_mat``, ``solve``) directly, as ``OSQP.update``/``OSQP.solve`` do, without
        their per-call copies, info namespace and derivative cache (about 15 µs per call with
        osqp 1.1).  Falls back to the public API if the extension object is not there.
    two_stage : bool
        Try the QP without slack first (module docstring) **[our choice]**; on only where it
        can answer: rows present, ``slack_linear > 0``, polishing on and no ``time_limit``.
        A call whose slackened optimum needed slack makes the next call skip it (in a control
        loop consecutive calls are alike), and so does a row beyond the box.  The two stages
        share one ``max_iter``.  Counted in :attr:`hard_solves`.
    stall_exit : bool
        When the hard stage runs out of iterations without converging, return that failure
        instead of solving the slackened QP, for a caller that has an exact solver to hand
        (:class:`~edsm_qp.qp.filter.SafetyFilter` with its rescue): the call then costs one
        OSQP limit, not two.  Default False.
    **settings
        OSQP settings overriding :data:`DEFAULT_OSQP_SETTINGS` (e.g. ``eps_abs=1e-5``,
        ``polishing=False``, ``time_limit=1e-3`` [s]).

    Notes
    -----
    Arrays ``q, l, u, Ax`` are allocated once; :meth:`solve` writes into them, calls
    ``update(q=q, l=l, u=u, Ax=Ax)`` and ``solve()``; OSQP warm-starts from the previous
    primal/dual iterate.  The matrix ``P`` never changes.  The hard stage's solver works on
    views of the same arrays and warm-starts from its own previous iterate.
    """

    name = "osqp"

    def __init__(
        self,
        spec: ProjectionSpec,
        *,
        refine: bool = True,
        restart: bool = True,
        fast: bool = True,
        two_stage: bool = True,
        stall_exit: bool = False,
        **settings: Any,
    ) -> None:
        import osqp

        self.spec = spec
        self.settings: dict[str, Any] = resolve_settings(spec, settings)
        nz, N = spec.nz, spec.n_rows
        self._nz, self._N = nz, N
        P, self._q, A, self._l, self._u = osqp_problem(spec)
        self._negw = -spec.w
        self._Ax = A.data.copy()
        # (nz, N) view on the G entries of Ax: column j holds G[:, j] after its identity entry
        self._GT = self._Ax[: nz * (N + 1)].reshape(nz, N + 1)[:, 1:]
        self._lb = self._l[nz : nz + N]
        self._qz = self._q[:nz]
        self._qs = self._q[nz + 1 :]
        self._eps = (float(self.settings["eps_abs"]), float(self.settings["eps_rel"]))
        self._eps_fine = (max(self._eps[0] * 1e-3, 1e-10), max(self._eps[1] * 1e-3, 1e-10))
        self._refine = bool(self.settings["polishing"]) and refine
        self._restart = bool(restart)
        self._rho0 = float(self.settings.get("rho", 0.1))
        #: number of calls that needed the cold restart
        self.restarts = 0
        #: number of calls that needed the refining solve (polishing failed)
        self.refinements = 0
        self._solver = osqp.OSQP()
        try:
            self._solver.setup(P, self._q, A, self._l, self._u, **self.settings)
        except Exception as exc:  # OSQPException, ValueError: bad settings either way
            raise InputError(f"bad OSQP settings {settings!r}: {exc}") from exc
        self._inf = float(self._solver.constant("OSQP_INFTY"))
        np.maximum(self._l, -self._inf, out=self._l)
        np.minimum(self._u, self._inf, out=self._u)
        self._lz = self._l[:nz]
        self._uz = self._u[:nz]
        self._last: Any = None
        ext = getattr(self._solver, "_solver", None)
        needed = ("update_data_vec", "update_data_mat", "solve", "info", "solution")
        self._ext = ext if fast and all(hasattr(ext, a) for a in needed) else None
        # the hard stage (module docstring): the leading block of the same vectors
        self._two_stage = bool(
            two_stage and N and spec.slack_linear > 0 and self.settings["polishing"]
            and "time_limit" not in self.settings
        )
        self._stall_exit = bool(stall_exit)
        #: number of calls the hard stage answered
        self.hard_solves = 0
        self._hard: Any = None
        self._hard_ext: Any = None
        self._skip_hard = False
        if self._two_stage:
            nh, mh = nz + 1, nz + N + 1
            self._hv = (self._q[:nh], self._l[:mh], self._u[:mh], self._Ax[: nz * (N + 1) + 1])
            # loose ADMM tolerance: only polishing's active-set guess is needed, and the answer
            # is kept only with polished KKT residuals at HARD_CERTIFICATE
            hard_settings = {**self.settings, "eps_abs": HARD_EPS, "eps_rel": HARD_EPS}
            if settings.get("scaling", "auto") == "auto":
                hard_settings["scaling"] = 10  # no slack weight here: OSQP's default
            self._hard = osqp.OSQP()
            qh, lh, uh, _ = self._hv
            self._hard.setup(P[:nh, :nh].tocsc(), qh, A[:mh, :nh].tocsc(), lh, uh,
                             **hard_settings)
            hext = getattr(self._hard, "_solver", None)
            self._hard_ext = hext if self._ext is not None else None

    def solve(
        self, r: np.ndarray, zl: np.ndarray, zu: np.ndarray, G: np.ndarray, b: np.ndarray
    ) -> RawSolution:
        """One update + warm-started solve.

        Parameters
        ----------
        r : numpy.ndarray
            ``(nz,)`` reference ``z_ref``.
        zl, zu : numpy.ndarray
            ``(nz,)`` box (``zl = zu`` on fixed components; ``±inf`` allowed).
        G : numpy.ndarray
            ``(N, nz)`` obstacle row coefficients.
        b : numpy.ndarray
            ``(N,)`` row lower bounds (``-inf`` or ``<= -1e20`` = inactive).
        """
        inf = self._inf
        # copy into the preallocated vectors, clamped to ±OSQP_INFTY as OSQP.update does
        np.maximum(zl, -inf, out=self._lz)
        np.minimum(zu, inf, out=self._uz)
        np.maximum(b, -inf, out=self._lb)  # b <= -1e20 is as inactive as -inf: it never binds
        self._GT[:] = G.T
        return self.solve_prepared(r)

    def buffers(self) -> CoreBuffers:
        """Views on the problem vectors for callers that write their data in place (then call
        :meth:`solve_prepared`): ``l_box, u_box (nz,)``, ``l_rows (N,)``, ``G (N, nz)`` (a view
        on ``Ax``).  Values must be finite or clamped to ``±OSQP_INFTY`` (:attr:`infinity`):
        OSQP does not terminate with ``inf`` in its bounds."""
        return CoreBuffers(self._lz, self._uz, self._lb, self._GT.T)

    @property
    def loads_vectors(self) -> bool:
        """True when OSQP's extension is reached directly (its vectors are updated in place):
        then :meth:`vectors` + :meth:`solve_loaded` is the fast route that the compiled path
        of :mod:`edsm_qp.qp.exact` takes."""
        return self._ext is not None

    @property
    def infinity(self) -> float:
        """OSQP's infinity (1e30): bounds at or beyond it are inactive."""
        return self._inf

    def solve_prepared(self, r: np.ndarray) -> RawSolution:
        """Set the reference ``r`` and solve with the data already in :meth:`buffers`."""
        np.multiply(self._negw, r, out=self._qz)
        if self._N and self.spec.slack_linear:
            self._qs[:] = slack_linear_weight(self.spec, r, self._lz, self._uz)
        return self.solve_loaded(self._two_stage and self.rows_reachable())

    def rows_reachable(self) -> bool:
        """False when some row cannot be met anywhere in the box of the loaded data,
        ``max_{zl <= z <= zu} G_i z < b_i`` (then the hard QP is infeasible and the hard stage
        is skipped); bounds as stored (clamped to ``±OSQP_INFTY``)."""
        G = self._GT  # (nz, N)
        sup = np.maximum(G * self._lz[:, None], G * self._uz[:, None]).sum(axis=0)
        return bool((sup >= self._lb).all())

    def vectors(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The whole problem vectors ``Ax, q, l, u`` (layout of :func:`osqp_problem`), for a
        caller that writes every entry that changes (the compiled path of
        :mod:`edsm_qp.qp.exact`), then calls :meth:`solve_loaded`."""
        return self._Ax, self._q, self._l, self._u

    def solve_loaded(self, hard: bool = True) -> RawSolution:
        """Solve with the data already in :meth:`vectors` (reference term included): the hard
        stage first where it is on (module docstring) and ``hard`` is True (the caller found
        every row reachable in the box, :meth:`rows_reachable`), then the slackened QP."""
        hard_iters = 0
        if hard and self._two_stage and not self._skip_hard:
            z, hard_iters, text = self._solve_hard()
            if z is not None:
                self.hard_solves += 1
                return RawSolution(z, "solved", True, hard_iters)
            if self._stall_exit and text in _STALLED:
                return RawSolution(None, osqp_status(text), False, hard_iters)
        if not hard_iters:
            return self._solve_slack()
        # one iteration limit per call: the slackened QP gets what the hard stage left (at
        # least one termination check's worth, 25, or the limit if that is smaller)
        limit = int(self.settings["max_iter"])
        self._solver.update_settings(max_iter=max(limit - hard_iters, min(limit, 25)))
        try:
            raw = self._solve_slack()
        finally:
            self._solver.update_settings(max_iter=limit)
        return raw._replace(iterations=raw.iterations + hard_iters)

    def _solve_hard(self) -> tuple[np.ndarray | None, int, str]:
        """The QP without slack on the leading block of the vectors: ``(z, iterations,
        OSQP's status text)``,
        ``z`` None unless OSQP solved it, polishing succeeded, the polished KKT residuals are
        at most :data:`HARD_CERTIFICATE` and every row multiplier is at most the linear slack
        weight (then ``(z, s = 0)`` is the slackened QP's optimum)."""
        info, sol = _update_and_solve(self._hard, self._hard_ext, *self._hv)
        iters, status = int(info.iter), info.status
        tol = HARD_CERTIFICATE
        if (status != "solved" or info.status_polish != 1
                or not (info.prim_res <= tol and info.dual_res <= tol)):
            return None, iters, status
        nz = self._nz
        lam = -sol.y[nz : nz + self._N]  # OSQP: y < 0 on an active lower bound
        if not float(lam.max()) <= float(self._qs[0]):
            return None, iters, status
        return np.array(sol.x[:nz]), iters, status

    def _solve_slack(self) -> RawSolution:
        """The slackened QP (the problem of :mod:`edsm_qp.qp.projection`)."""
        info, self._last = _update_and_solve(self._solver, self._ext, self._q, self._l, self._u,
                                             self._Ax)
        iters = int(info.iter)
        if info.status not in ("solved", "run time limit reached") and self._restart:
            # a warm start (iterate and adapted rho) from a very different previous problem can
            # stall ADMM; one cold restart from zero with the initial rho usually solves it
            self.reset()
            info = self._run()
            iters += int(info.iter)
            self.restarts += 1
        if self._refine and info.status_polish < 0 and info.status == "solved":
            # polishing failed (degenerate active set): the ADMM iterate is only eps-accurate,
            # which can leave z off by ~sqrt(eps); one warm-started solve at 1e-3 eps repairs it
            s = self._solver
            s.update_settings(eps_abs=self._eps_fine[0], eps_rel=self._eps_fine[1])
            info = self._run()
            s.update_settings(eps_abs=self._eps[0], eps_rel=self._eps[1])
            iters += int(info.iter)
            self.refinements += 1
        text = info.status
        status = "solved" if text == "solved" else osqp_status(text)
        x = self._x()
        if self._two_stage:  # the next call skips the hard stage if this one needed slack
            self._skip_hard = status == "solved" and float(x[self._nz + 1 :].max()) > _SLACK_USED
        return RawSolution(x[: self._nz], status, status == "solved", iters)

    # -- OSQP calls: the low-level extension object when present, the public API otherwise ----
    def _run(self) -> Any:
        ext = self._ext
        if ext is None:
            self._last = self._solver.solve(raise_error=False)
            return self._last.info
        ext.solve()
        return ext.info

    def _x(self) -> np.ndarray:
        """A fresh copy of the primal solution (each access of the extension's ``solution.x``
        returns a new array that owns its data)."""
        if self._ext is None:
            return np.array(self._last.x, dtype=float)
        return self._ext.solution.x

    def reset(self) -> None:
        """Forget the warm start: zero primal and dual iterate, initial ``rho``."""
        self._solver.update_settings(rho=self._rho0)
        self._solver.warm_start(
            x=np.zeros(self._nz + self._N + 1), y=np.zeros(self._nz + 2 * self._N + 1)
        )
