r"""Extended Dynamic System Modulation (EDSM) — Zhang, Wang & Yu (2022), Section 3.

For a system :math:`\dot x = f(x)` with state :math:`x = [x_U; x_L]`, where the *upper part*
:math:`x_U` (``l`` states) has no input, EDSM bends :math:`f` around convex obstacles with

.. math::

    H = [\hat n_1^\top; \dots; \hat n_m^\top;\ \bar e_1^\top; \dots; \bar e_l^\top;\
         e_1^\top; \dots; e_{n-m-l}^\top], \quad
    \Lambda = \mathrm{diag}(\xi_1 \dots \xi_m,\ 1 \dots 1,\ \eta \dots \eta), \quad
    \dot x = H^{-1} (\Lambda H f + c)

* :math:`\hat n_i` — unit normals of the ``m`` nearest obstacles that are approaching and
  within influence (**[our choice]**: only those may be selected; MATH §3);
* :math:`\bar e_j` — unit vectors of the upper-part states (**[our reading]** of the paper's
  "a vector is defined");
* :math:`e_k` — free vectors: an orthonormal basis of the complement (**[our choice]**,
  default ``free="orthogonal"``) or the paper's biased ``e = t + \beta \bar n``
  (``free=("biased", beta)``);
* :math:`\eta` — evaluated at the nearest selected obstacle (**[our choice]**);
* :math:`c_i = -(1 - \xi_i)\, \partial_t h_i / |n_i|` on the normal rows for moving obstacles, so
  that the relative normal rate is scaled (**[our choice]**).

Properties (tested): :math:`n_i^\top \dot x = \xi_i n_i^\top f` (P1), :math:`\dot x_U = f_U`
exactly (P2), :math:`e_k^\top \dot x = \eta\, e_k^\top f` (P3), :math:`G \to I` far away (P4),
equilibria kept (P5), and with ``l = 0``, ``m = 1`` and :func:`~edsm_qp.scaling.power` it is
DSM (P6).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, cast

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._validate import (
    FloatArray,
    as_vector,
    in_open_interval,
    index_tuple,
    readonly,
    unit_vector,
)
from ..errors import InputError
from ..obstacles import Obstacle, ObstacleSet
from ..scaling import ScaleFactors, power
from . import hold, paper
from .common import Modulator, Settings, make_brake, make_set, prepare, side_sign
from .safe import fast_batch, fast_one
from .safe import reference as safe_reference

__all__ = ["EDSM", "EDSMDiagnostics"]


@dataclass(frozen=True)
class EDSMDiagnostics:
    """What EDSM did at one state.

    Attributes
    ----------
    selected
        Indices of the obstacles whose normals are rows of ``H`` (nearest first).
    h
        Barrier values of all obstacles ``(N,)``.
    xi
        Normal scale factors ``ξ_i`` of all obstacles ``(N,)`` (applied to ``selected`` only).
    eta
        Scale factor ``η`` of the free vectors (1 when none is used).
    approaching, in_influence, inside
        ``(N,)`` flags: normal rate < 0; ``ξ_i < 1 - ε``; ``h_i < 0`` (state inside).
    dependent
        Candidates skipped because their normal was linearly dependent on the rows already
        chosen (the degenerate-geometry rule).
    unreachable
        Candidates whose normal lies in the span of the upper vectors: they cannot be avoided
        through the lower part at this state (use an :class:`~edsm_qp.ExpandedObstacle`).
    cond_H
        Condition number of ``H`` (1 when ``H = I``).
    degenerate
        Any vanishing gradient, skipped dependent or unreachable candidate.
    selection
        The rule that produced the output (``"safe"`` or ``"nearest"``).
    weights
        ``selection="safe"``: blend weights ``ω`` of the single-obstacle terms ``(N,)`` (0 out
        of influence; they sum to 1); ``None`` for ``"nearest"``.
    completed
        ``selection="safe"``: the safety completion moved the blend (some bound was broken).
    infeasible
        ``selection="safe"``: the rate bounds could not all be met; the output breaks the
        fewest by the least (see :mod:`edsm_qp.modulation.safe`). Never for static obstacles without
        upper part, nor for expanded balls that share one centre velocity (static, say) with
        ``upper`` = their positions and start outside their expanded radii ``R + α``, whatever
        their gains (but for an answer past the float range, shrunk into it, that then
        breaks a bound; MATH §3b).
    relaxed
        ``selection="safe"``: expanded balls (unequal gains) whose rate bound was relaxed to
        the certified braking fallback (:func:`edsm_qp.modulation.safe.relax`).

    With ``selection="safe"``, ``selected`` lists the obstacles whose single-obstacle term
    acted (within influence, approaching, reachable), ``cond_H`` the largest condition number
    of their matrices ``H``.
    """

    selected: tuple[int, ...]
    h: FloatArray
    xi: FloatArray
    eta: float
    approaching: NDArray[np.bool_]
    in_influence: NDArray[np.bool_]
    inside: NDArray[np.bool_]
    dependent: tuple[int, ...]
    unreachable: tuple[int, ...]
    cond_H: float
    degenerate: bool
    selection: str = "nearest"
    weights: FloatArray | None = None
    completed: bool = False
    infeasible: bool = False
    relaxed: tuple[int, ...] = ()

    @property
    def m(self) -> int:
        """Number of obstacle rows used."""
        return len(self.selected)

    @property
    def any_inside(self) -> bool:
        """True if the state is inside at least one obstacle."""
        return bool(np.any(self.inside))


class EDSM(Modulator):
    r"""Extended Dynamic System Modulation.

    Parameters
    ----------
    obstacles
        Convex obstacles (same state dimension ``n``).
    upper
        Indices of the upper-part states (``ẋ_U = f_U`` is kept exactly). Default: none.
    m
        Largest number of obstacle rows, ``1 <= m <= min(n - 1, n - l)``. Default ``None``:
        that maximum.
    free
        ``"orthogonal"`` (default, **[our choice]**), or ``("biased", beta)`` — the paper's
        Case 2 free vectors ``e = t + β n̄`` (``β`` [-] finite; ``"biased"`` alone means β = 1).
    scaling
        Scale factors (:func:`~edsm_qp.scaling.power`, :func:`~edsm_qp.scaling.exponential`,
        :func:`~edsm_qp.scaling.scale_factors`). Default ``power(1.0)``.
    influence_eps
        An obstacle is within influence when ``ξ_i < 1 - influence_eps`` [-]. Default 1e-6.
    indep_tol
        A candidate normal is accepted when its component orthogonal to the rows already
        chosen has norm > ``indep_tol`` [-] (bounds ``cond(H)``). Default 1e-6.
    sample_time
        ``T`` [s] of a zero-order hold: the answer, held for ``T`` (``x⁺ = x + T ẋ``; with an
        upper part the exact double-integrator hold of the lower part), keeps every barrier
        non-negative at the next sample (:mod:`edsm_qp.modulation.hold`; the obstacles it
        covers are checked here). Default ``None``: continuous time (``selection="safe"``
        only).
    """

    def __init__(
        self,
        obstacles: Sequence[Obstacle] | ObstacleSet | Obstacle,
        upper: Sequence[int] = (),
        m: int | None = None,
        free: str | tuple[Any, ...] = "orthogonal",
        scaling: ScaleFactors | None = None,
        *,
        selection: str = "safe",
        influence_eps: float = 1e-6,
        indep_tol: float = 1e-6,
        sample_time: float | None = None,
    ) -> None:
        self._set = make_set(obstacles)
        n = self._set.dim
        if n < 2:
            raise InputError(f"EDSM needs a state dimension n >= 2, got n = {n}")
        self.obstacles: tuple[Obstacle, ...] = self._set.obstacles
        self.upper: tuple[int, ...] = index_tuple(upper, "upper", n)
        l = len(self.upper)
        m_max = min(n - 1, n - l)
        if m_max < 1:
            raise InputError(
                f"upper lists {l} of the {n} states: EDSM needs at least one lower-part state"
            )
        if m is None:
            m = m_max
        if isinstance(m, bool) or not isinstance(m, (int, np.integer)) or not 1 <= m <= m_max:
            raise InputError(
                f"m must be an integer with 1 <= m <= min(n - 1, n - l) = {m_max} "
                f"(n = {n}, l = {l}), got {m!r}"
            )
        self.m = int(m)
        if not isinstance(selection, str) or selection not in ("safe", "nearest"):
            raise InputError(
                f"selection must be 'safe' (impenetrable, the default) or 'nearest' (the "
                f"paper's rule), got {selection!r}"
            )
        self.selection = selection
        self.beta: float | None
        side: Any = None
        if isinstance(free, str) and free == "orthogonal":
            self.beta = None
        elif isinstance(free, str) and free == "biased":
            self.beta = 1.0
        elif (
            isinstance(free, tuple) and len(free) in (2, 3) and free[0] == "biased"
            and isinstance(free[1], (int, float, np.integer, np.floating))
            and not isinstance(free[1], bool) and np.isfinite(free[1])
            and abs(float(free[1])) <= 1e6
        ):
            self.beta = float(free[1])
            side = free[2] if len(free) == 3 else None
        else:
            raise InputError(
                f"free must be 'orthogonal', 'biased', ('biased', beta) or ('biased', beta, "
                f"side) with finite |beta| <= 1e6, got {free!r}"
            )
        self.free = free
        if scaling is None:
            scaling = power(1.0)
        if not isinstance(scaling, ScaleFactors):
            raise InputError(
                f"scaling must be a ScaleFactors (power(rho), exponential(tau), "
                f"scale_factors(xi, eta)), got {scaling!r}"
            )
        self.scaling = scaling
        self.influence_eps = in_open_interval(influence_eps, "influence_eps", 0.0, 1.0, " [-]")
        self.indep_tol = in_open_interval(indep_tol, "indep_tol", 0.0, 1.0, " [-]")
        self.dim = n
        EU = np.eye(n)[list(self.upper)] if l else np.zeros((0, n))
        lower = [i for i in range(n) if i not in self.upper]
        self.lower: tuple[int, ...] = tuple(lower)
        lowmask = np.ones(n)
        lowmask[list(self.upper)] = 0.0
        # side vector of biased free vectors when the free space has 2+ dimensions [our choice]
        if side is None:
            s_vec = np.zeros(n)
            s_vec[lower[-1]] = 1.0
        else:
            s_vec = as_vector(side, "side (free=('biased', beta, side))", n) * lowmask
            if not np.any(s_vec != 0.0):
                raise InputError(
                    f"side (free=('biased', beta, side)) needs a non-zero lower-part component, "
                    f"got {side!r}")
            s_vec = unit_vector(s_vec, "side (free=('biased', beta, side))")[0]
        oset = self._set
        self.sample_time = hold.sample_time(sample_time)
        if self.sample_time is not None and selection != "safe":
            raise InputError(f"sample_time needs selection='safe', got selection={selection!r}")
        hd = hold.make_hold(oset, self.upper, self.sample_time)
        # what the paths of both rules read (edsm_qp.modulation.paper, .safe), fixed here
        self._cfg = Settings(
            oset=oset, dim=n, upper=self.upper, lower=self.lower, m=self.m, beta=self.beta,
            scaling=scaling, influence_eps=self.influence_eps, indep_tol=self.indep_tol,
            EU=readonly(EU), lowmask=readonly(lowmask), side=readonly(s_vec),
            side_sign=side_sign(n, self.upper, self.lower) if len(lower) == 2 else 1.0,
            # the lean paths of the safe rule apply (edsm_qp.modulation.safe.lean_one)
            lean=bool(l == 0 and self.beta is None and scaling.eta_is_two_minus_xi),
            free_term=bool(oset.moving or not oset.all_fast),
            rates=bool(oset.has_rates),
            brake=make_brake(oset, self.upper),
            hold=hd,
        )

    def __repr__(self) -> str:
        return (
            f"EDSM({len(self.obstacles)} obstacles, n={self.dim}, upper={list(self.upper)}, "
            f"m={self.m}, free={self.free!r}, scaling={self.scaling!r}, "
            f"selection={self.selection!r}"
            + (f", sample_time={self.sample_time:g})" if self.sample_time is not None else ")")
        )

    # -- public API ---------------------------------------------------------------------------
    def modulate(self, x: ArrayLike, f_x: ArrayLike, t: float = 0.0) -> FloatArray:
        """Modulated velocity ``ẋ = H⁻¹ (Λ H f + c)``.

        Parameters
        ----------
        x
            State ``(n,)`` or batch ``(K, n)``.
        f_x
            Nominal velocity ``f(x, t)``, same shape as ``x``.
        t
            Time [s] (moving obstacles).

        Returns
        -------
        numpy.ndarray
            ``(n,)`` or ``(K, n)``; finite for every finite input (``selection="safe"``: an
            answer past the float range is shrunk along its direction to
            :data:`~edsm_qp.modulation.safe.SATURATE`; the rule is scale invariant, see
            :mod:`edsm_qp.modulation.safe`).
        """
        n = self.dim
        if (
            type(x) is np.ndarray and type(f_x) is np.ndarray and x.shape == (n,)
            and f_x.shape == (n,) and x.dtype == np.float64 and f_x.dtype == np.float64
            and type(t) is float and math.isfinite(t)
            and all(map(math.isfinite, x.tolist())) and all(map(math.isfinite, f_x.tolist()))
        ):  # fast validation of the common single-state call; anything else is checked fully
            # (edsm_qp._validate: the same rules, no numpy warning on inf or huge entries)
            if self.selection == "safe":
                return fast_one(self._cfg, x, f_x, t)
            return paper.one(self._cfg, x, f_x, t)
        X, F, tt, single = prepare(self._set, x, f_x, t)
        if self.selection == "safe":
            if single:
                return fast_one(self._cfg, X[0], F[0], tt)
            return fast_batch(self._cfg, X, F, tt)
        if single:
            return paper.one(self._cfg, X[0], F[0], tt)
        return paper.run(self._cfg, X, F, tt, matrix=False).Y

    def matrix(self, x: ArrayLike, f_x: ArrayLike, t: float = 0.0) -> FloatArray:
        """Extended modulation matrix ``G = H⁻¹ Λ H``, ``(n, n)`` or ``(K, n, n)``.

        The selection of obstacles depends on ``f_x`` (only approaching ones act). For moving
        obstacles :meth:`modulate` adds the affine term ``H⁻¹ c``, which ``G`` does not hold.
        Defined for ``selection="nearest"`` (one ``H``); the safe rule blends several and
        projects, so it has no single matrix (:class:`~edsm_qp.InputError`).
        """
        self._need_nearest("matrix")
        X, F, tt, single = prepare(self._set, x, f_x, t)
        G = cast(FloatArray, self._run(X, F, tt, matrix=True).G)  # formed with matrix=True
        return G[0] if single else G

    def rows(self, x: ArrayLike, f_x: ArrayLike, t: float = 0.0) -> FloatArray:
        """The matrix ``H`` of :meth:`matrix` (normal, upper and free rows), ``(n, n)``.

        Identity when no obstacle is selected. Takes one state ``(n,)``. Defined for
        ``selection="nearest"``.
        """
        self._need_nearest("rows")
        X, F, tt, single = prepare(self._set, x, f_x, t)
        if not single:
            raise InputError("rows takes one state of shape (n,), got a batch")
        Hm = cast(FloatArray, self._run(X, F, tt, matrix=False, explicit=True).Hm)  # explicit
        return Hm[0]

    def diagnostics(self, x: ArrayLike, f_x: ArrayLike, t: float = 0.0) -> EDSMDiagnostics:
        """What the modulation did at one state ``x`` ``(n,)`` (see :class:`EDSMDiagnostics`)."""
        X, F, tt, single = prepare(self._set, x, f_x, t)
        if not single:
            raise InputError("diagnostics takes one state of shape (n,), got a batch")
        if self.selection == "safe":
            _, si = safe_reference(self._cfg, X[0], F[0], tt)
            return EDSMDiagnostics(
                selected=si.terms, h=si.h, xi=si.xi, eta=si.eta,
                approaching=si.approaching, in_influence=si.influence, inside=si.h < 0.0,
                dependent=(), unreachable=si.unreachable, cond_H=si.cond_H,
                degenerate=bool(si.unreachable or np.any(si.zero_grad)),
                selection="safe", weights=si.weights, completed=si.completed,
                infeasible=si.infeasible, relaxed=si.relaxed,
            )
        w = self._run(X, F, tt, matrix=False, explicit=True)
        Hm = cast(FloatArray, w.Hm)  # formed with explicit=True
        k = int(w.nsel[0])
        sel = tuple(int(i) for i in w.sel[0, :k])
        dep = tuple(int(i) for i in np.flatnonzero(w.dependent[0]))
        unr = tuple(int(i) for i in np.flatnonzero(w.unreachable[0]))
        return EDSMDiagnostics(
            selected=sel,
            h=w.H[0].copy(),
            xi=w.xi[0].copy(),
            eta=float(w.eta[0]),
            approaching=w.approaching[0].copy(),
            in_influence=w.influence[0].copy(),
            inside=w.H[0] < 0.0,
            dependent=dep,
            unreachable=unr,
            cond_H=float(np.linalg.cond(Hm[0])),
            degenerate=bool(dep or unr or np.any(w.zero_grad[0])),
        )

    def reference(self, x: ArrayLike, f_x: ArrayLike, t: float = 0.0) -> FloatArray:
        """The modulated velocity at one state by the slow, explicit reference implementation.

        ``selection="safe"``: :func:`edsm_qp.modulation.safe.reference` (one explicit
        ``H⁻¹ Λ H`` per obstacle, blend, completion); ``"nearest"``:
        :func:`edsm_qp.modulation.paper.reference` (one explicit ``H``, SVD free basis).
        :meth:`modulate` gives the same answer faster (tested to 1e-12 relative).
        """
        X, F, tt, single = prepare(self._set, x, f_x, t)
        if not single:
            raise InputError("reference takes one state of shape (n,), got a batch")
        if self.selection == "safe":
            return safe_reference(self._cfg, X[0], F[0], tt)[0]
        return paper.reference(self._cfg, X, F, tt)[0]

    def _need_nearest(self, what: str) -> None:
        if self.selection != "nearest":
            raise InputError(
                f"{what}() is defined for selection='nearest' (one matrix H); the default "
                f"selection='safe' blends single-obstacle terms and projects (use modulate)"
            )

    def _run(
        self, X: FloatArray, F: FloatArray, t: float, *, matrix: bool, explicit: bool = False
    ) -> paper.Work:
        """The paper's rule on a validated batch (:func:`edsm_qp.modulation.paper.run`)."""
        return paper.run(self._cfg, X, F, t, matrix=matrix, explicit=explicit)
