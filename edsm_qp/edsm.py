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
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _safe
from ._common import GRAD_TINY, make_set, prepare, unit_normals
from ._safe import _side_sign
from ._validate import FloatArray, as_vector, in_open_interval, index_tuple, unit_vector
from .errors import InputError
from .obstacles import Obstacle, ObstacleSet
from .scaling import ScaleFactors, power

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
        fewest by the least (see :mod:`edsm_qp._safe`). Never for static obstacles without
        upper part or static expanded balls.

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

    @property
    def m(self) -> int:
        """Number of obstacle rows used."""
        return len(self.selected)

    @property
    def any_inside(self) -> bool:
        """True if the state is inside at least one obstacle."""
        return bool(np.any(self.inside))


@dataclass
class _Work:
    """Intermediate arrays of one batched evaluation (internal)."""

    H: FloatArray
    xi: FloatArray
    approaching: NDArray[np.bool_]
    influence: NDArray[np.bool_]
    sel: Any
    nsel: Any
    dependent: NDArray[np.bool_]
    unreachable: NDArray[np.bool_]
    zero_grad: NDArray[np.bool_]
    eta: FloatArray
    Y: FloatArray
    G: FloatArray | None
    Hm: FloatArray | None


class EDSM:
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
        if selection not in ("safe", "nearest"):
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
        self._EU = np.eye(n)[list(self.upper)] if l else np.zeros((0, n))
        lower = [i for i in range(n) if i not in self.upper]
        self.lower: tuple[int, ...] = tuple(lower)
        self._lowmask = np.ones(n)
        self._lowmask[list(self.upper)] = 0.0
        # side vector of biased free vectors when the free space has 2+ dimensions [our choice]
        if side is None:
            s_vec = np.zeros(n)
            s_vec[lower[-1]] = 1.0
        else:
            s_vec = as_vector(side, "side (free=('biased', beta, side))", n) * self._lowmask
            if not np.any(s_vec != 0.0):
                raise InputError(
                    f"side (free=('biased', beta, side)) needs a non-zero lower-part component, "
                    f"got {side!r}")
            s_vec = unit_vector(s_vec, "side (free=('biased', beta, side))")[0]
        self._side = s_vec
        # the lean single-state path of the safe rule applies (see edsm_qp._safe._lean_one)
        self._lean = bool(l == 0 and self.beta is None and scaling.eta_is_two_minus_xi)
        self._side_sign = _side_sign(self) if len(lower) == 2 else 1.0

    def __repr__(self) -> str:
        return (
            f"EDSM({len(self.obstacles)} obstacles, n={self.dim}, upper={list(self.upper)}, "
            f"m={self.m}, free={self.free!r}, scaling={self.scaling!r}, "
            f"selection={self.selection!r})"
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
            ``(n,)`` or ``(K, n)``; finite for every finite input.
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
                return _safe.fast_one(self, x, f_x, t)
            return self._one(x, f_x, t)
        X, F, tt, single = prepare(self._set, x, f_x, t)
        if self.selection == "safe":
            if single:
                return _safe.fast_one(self, X[0], F[0], tt)
            return _safe.fast_batch(self, X, F, tt)
        if single:
            return self._one(X[0], F[0], tt)
        return self._run(X, F, tt, matrix=False).Y

    def matrix(self, x: ArrayLike, f_x: ArrayLike, t: float = 0.0) -> FloatArray:
        """Extended modulation matrix ``G = H⁻¹ Λ H``, ``(n, n)`` or ``(K, n, n)``.

        The selection of obstacles depends on ``f_x`` (only approaching ones act). For moving
        obstacles :meth:`modulate` adds the affine term ``H⁻¹ c``, which ``G`` does not hold.
        Defined for ``selection="nearest"`` (one ``H``); the safe rule blends several and
        projects, so it has no single matrix (:class:`~edsm_qp.InputError`).
        """
        self._need_nearest("matrix")
        X, F, tt, single = prepare(self._set, x, f_x, t)
        w = self._run(X, F, tt, matrix=True)
        assert w.G is not None
        return w.G[0] if single else w.G

    def rows(self, x: ArrayLike, f_x: ArrayLike, t: float = 0.0) -> FloatArray:
        """The matrix ``H`` of :meth:`matrix` (normal, upper and free rows), ``(n, n)``.

        Identity when no obstacle is selected. Takes one state ``(n,)``. Defined for
        ``selection="nearest"``.
        """
        self._need_nearest("rows")
        X, F, tt, single = prepare(self._set, x, f_x, t)
        if not single:
            raise InputError("rows takes one state of shape (n,), got a batch")
        w = self._run(X, F, tt, matrix=False, explicit=True)
        assert w.Hm is not None
        return w.Hm[0]

    def diagnostics(self, x: ArrayLike, f_x: ArrayLike, t: float = 0.0) -> EDSMDiagnostics:
        """What the modulation did at one state ``x`` ``(n,)`` (see :class:`EDSMDiagnostics`)."""
        X, F, tt, single = prepare(self._set, x, f_x, t)
        if not single:
            raise InputError("diagnostics takes one state of shape (n,), got a batch")
        if self.selection == "safe":
            _, si = _safe.reference(self, X[0], F[0], tt)
            return EDSMDiagnostics(
                selected=si.terms, h=si.h, xi=si.xi, eta=si.eta,
                approaching=si.approaching, in_influence=si.influence, inside=si.h < 0.0,
                dependent=(), unreachable=si.unreachable, cond_H=si.cond_H,
                degenerate=bool(si.unreachable or np.any(si.zero_grad)),
                selection="safe", weights=si.weights, completed=si.completed,
                infeasible=si.infeasible,
            )
        w = self._run(X, F, tt, matrix=False, explicit=True)
        assert w.Hm is not None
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
            cond_H=float(np.linalg.cond(w.Hm[0])),
            degenerate=bool(dep or unr or np.any(w.zero_grad[0])),
        )

    def reference(self, x: ArrayLike, f_x: ArrayLike, t: float = 0.0) -> FloatArray:
        """The modulated velocity at one state by the slow, explicit reference implementation.

        ``selection="safe"``: :func:`edsm_qp._safe.reference` (one explicit ``H⁻¹ Λ H`` per
        obstacle, blend, completion); ``"nearest"``: one explicit ``H`` (SVD free basis).
        :meth:`modulate` gives the same answer faster (tested to 1e-12 relative).
        """
        X, F, tt, single = prepare(self._set, x, f_x, t)
        if not single:
            raise InputError("reference takes one state of shape (n,), got a batch")
        if self.selection == "safe":
            return _safe.reference(self, X[0], F[0], tt)[0]
        return self._run(X, F, tt, matrix=False, explicit=True).Y[0]

    def _need_nearest(self, what: str) -> None:
        if self.selection != "nearest":
            raise InputError(
                f"{what}() is defined for selection='nearest' (one matrix H); the default "
                f"selection='safe' blends single-obstacle terms and projects (use modulate)"
            )

    # -- one state: the hot path --------------------------------------------------------------
    def _one(self, x: FloatArray, f: FloatArray, t: float) -> FloatArray:
        """Lean single-state path; same mathematics as :meth:`_run` (tested equal)."""
        if self.beta is not None:
            return self._run(x[None, :], f[None, :], t, matrix=False).Y[0]
        oset = self._set
        h, G, ht = oset.evaluate_one(x, t)
        gn2 = (G * G).sum(axis=1)
        if not gn2.min() > GRAD_TINY * GRAD_TINY:  # vanishing gradient: the batch path's fallback
            return self._run(x[None, :], f[None, :], t, matrix=False).Y[0]
        raw = G @ f + ht if (oset._moving or not oset._all_fast) else G @ f
        xi = self.scaling.xi_fn(np.maximum(h, 0.0))
        idx = np.flatnonzero((raw < 0.0) & (xi < 1.0 - self.influence_eps))
        if idx.size == 0:
            return f.copy()
        gn = np.sqrt(gn2)
        two_minus = self.scaling.eta_is_two_minus_xi
        l = len(self.upper)
        n = self.dim
        if idx.size > 1 and not (l == 0 and self.m == 1):
            idx = idx[np.argsort(h[idx], kind="stable")]
        if l == 0 and self.m == 1:
            i = int(idx[np.argmin(h[idx])]) if idx.size > 1 else int(idx[0])
            gi = float(gn[i])
            v = G[i] / gi
            vf = float(v @ f)
            xi_i = float(xi[i])
            b = xi_i * vf - (1.0 - xi_i) * float(ht[i]) / gi
            eta = 2.0 - xi_i if two_minus else float(
                self.scaling.eta_fn(np.array([max(float(h[i]), 0.0)]))[0])
            y = eta * (f - vf * v) + b * v
            if oset._moving or not oset._all_fast:  # free rows: relative velocity scaled too
                co = oset.velocities(t, i, v, ht[i] / gn[i])
                y += (1.0 - eta) * (co - float(v @ co) * v)
            return y
        nh = G / gn[:, None]
        Q = np.zeros((n, n))
        A = np.zeros((n, n))
        bvec = np.zeros(n)
        if l:
            Q[:l] = self._EU
            A[:l] = self._EU
            bvec[:l] = f[list(self.upper)]
        q = l
        first = -1
        taken = 0
        for i in idx.tolist():
            v = nh[i]
            if q:
                Qq = Q[:q]
                r = v - (Qq @ v) @ Qq
                r = r - (Qq @ r) @ Qq
                rn = float(np.sqrt(r @ r))
            else:
                r, rn = v, 1.0
            if rn <= self.indep_tol:
                continue
            Q[q] = r / rn
            A[q] = v
            xi_i = float(xi[i])
            bvec[q] = xi_i * float(v @ f) - (1.0 - xi_i) * float(ht[i]) / float(gn[i])
            if first < 0:
                first = int(i)
            q += 1
            taken += 1
            if taken == self.m:
                break
        if first < 0:
            return f.copy()
        Qq = Q[:q]
        L = A[:q] @ Qq.T
        z = np.linalg.solve(L, bvec[:q]) if q > 1 else bvec[:1] / L[0, 0]
        eta = 2.0 - float(xi[first]) if two_minus else float(
            self.scaling.eta_fn(np.array([max(float(h[first]), 0.0)]))[0])
        y = eta * (f - (Qq @ f) @ Qq) + z @ Qq
        if oset._moving or not oset._all_fast:
            co = oset.velocities(t, first, nh[first], ht[first] / gn[first])
            y += (1.0 - eta) * (co - (Qq @ co) @ Qq)
        return y

    # -- batches ------------------------------------------------------------------------------
    def _run(
        self, X: FloatArray, F: FloatArray, t: float, *, matrix: bool, explicit: bool = False
    ) -> _Work:
        K, n = X.shape
        l = len(self.upper)
        Hh, Gr, Ht = self._set.evaluate_batch(X, t)
        gn2 = np.einsum("kij,kij->ki", Gr, Gr)
        zero_grad = ~(gn2 > GRAD_TINY * GRAD_TINY)
        nhat: FloatArray | None
        if zero_grad.any():
            nhat, gnorm, zero_grad = unit_normals(self._set, Gr)
            rate = np.einsum("kij,kj->ki", nhat, F) + Ht / gnorm
        else:  # same sign as the normalised rate; normals formed only where needed
            nhat, gnorm = None, np.sqrt(gn2)
            rate = np.einsum("kij,kj->ki", Gr, F) + Ht
        xi = self.scaling.xi(Hh)
        approaching = rate < 0.0
        influence = xi < 1.0 - self.influence_eps
        cand = approaching & influence

        w = _Work(
            H=Hh, xi=xi, approaching=approaching, influence=influence,
            sel=np.full((K, self.m), -1, dtype=int), nsel=np.zeros(K, dtype=int),
            dependent=np.zeros(Hh.shape, dtype=bool), unreachable=np.zeros(Hh.shape, dtype=bool),
            zero_grad=zero_grad, eta=np.ones(K), Y=F.copy(),
            G=np.broadcast_to(np.eye(n), (K, n, n)).copy() if matrix else None,
            Hm=np.broadcast_to(np.eye(n), (K, n, n)).copy() if explicit else None,
        )
        ncand = cand.sum(axis=1)
        if not np.any(ncand):
            return w

        if self.m == 1 and l == 0:
            # one row, nothing to be independent of: the nearest candidate (ties: lowest index)
            ks = np.flatnonzero(ncand > 0)
            i0 = np.argmin(np.where(cand[ks], Hh[ks], np.inf), axis=1)
            w.sel[ks, 0] = i0
            w.nsel[ks] = 1
            g0 = gnorm[ks, i0]
            v = nhat[ks, i0] if nhat is not None else Gr[ks, i0] / g0[:, None]
            if not (matrix or explicit or self.beta is not None):
                # H orthonormal: ẋ = η (f - (n̂·f) n̂) + (ξ n̂·f + c) n̂  (+ moving free term)
                x0 = xi[ks, i0]
                Fk = F[ks]
                vf = np.einsum("kn,kn->k", v, Fk)
                ht0 = Ht[ks, i0]
                b = x0 * vf - (1.0 - x0) * ht0 / g0
                eta = 2.0 - x0 if self.scaling.eta_is_two_minus_xi else self.scaling.eta(
                    Hh[ks, i0])
                Yk = eta[:, None] * Fk + (b - eta * vf)[:, None] * v
                if self._set._moving or not self._set._all_fast:
                    Co = self._set.velocities(t, i0, v, ht0 / g0)
                    Yk += (1.0 - eta)[:, None] * (
                        Co - np.einsum("kn,kn->k", v, Co)[:, None] * v)
                w.Y[ks] = Yk
                w.eta[ks] = eta
                return w
            Q = np.zeros((K, 1, n))
            Q[ks, 0] = v
            self._solve_group(w, ks, 1, Q, Q, gnorm, Ht, F, t, matrix, explicit)
            return w
        if nhat is None:
            nhat = Gr / gnorm[..., None]

        # --- greedy selection, nearest first, with independence (Gram-Schmidt) ------------
        key = np.where(cand, Hh, np.inf)
        order = np.argsort(key, axis=1, kind="stable")
        Q = np.zeros((K, n, n))  # orthonormal rows spanning the chosen rows
        A = np.zeros((K, n, n))  # the chosen rows themselves (upper vectors, unit normals)
        if l:
            Q[:, :l] = self._EU
            A[:, :l] = self._EU
        q = np.full(K, l)
        rows_k = np.arange(K)
        target = np.minimum(ncand, self.m)
        for j in range(int(ncand.max())):
            idx = order[:, j]
            valid = cand[rows_k, idx] & (w.nsel < self.m)
            if not np.any(valid):
                if np.all(w.nsel >= target):
                    break
                continue
            v = nhat[rows_k, idx]
            if j == 0 and l == 0:
                r, rn = v, np.ones(K)
            else:
                r = v - np.einsum("kq,kqn->kn", np.einsum("kqn,kn->kq", Q, v), Q)
                r = r - np.einsum("kq,kqn->kn", np.einsum("kqn,kn->kq", Q, r), Q)
                rn = np.sqrt(np.einsum("kn,kn->k", r, r))
            acc = valid & (rn > self.indep_tol)
            rej = valid & ~acc
            if np.any(rej):
                w.dependent[rows_k[rej], idx[rej]] = True
                if l:
                    vu = v[rej]
                    ru = vu - (vu @ self._EU.T) @ self._EU
                    in_upper = np.sqrt(np.einsum("kn,kn->k", ru, ru)) <= self.indep_tol
                    kr = rows_k[rej][in_upper]
                    w.unreachable[kr, idx[rej][in_upper]] = True
                    w.dependent[kr, idx[rej][in_upper]] = False
            if np.any(acc):
                ka = rows_k[acc]
                Q[ka, q[acc]] = r[acc] / rn[acc, None]
                A[ka, q[acc]] = v[acc]
                w.sel[ka, w.nsel[acc]] = idx[acc]
                w.nsel[acc] += 1
                q[acc] += 1

        # --- solve, grouped by number of selected rows --------------------------------------
        for s in range(1, self.m + 1):
            ks = np.flatnonzero(w.nsel == s)
            if ks.size:
                self._solve_group(w, ks, s, Q, A, gnorm, Ht, F, t, matrix, explicit)
        return w

    def _bias_dir(self, Qk: FloatArray, Nrows: FloatArray, idx: Any) -> FloatArray:
        """Direction ``d`` of the biased free vector (``(Kg, n)``), basis-free [our choice].

        One free direction: the unit vector orthogonal to the rows with ``det H > 0`` (normals
        in index order), i.e. the paper's 2-D ``e = t + β n``; more: ``d = P_T s``, the side
        vector ``s`` projected onto the free space.
        """
        n, l = self.dim, len(self.upper)
        qd = Qk.shape[1]
        if n - qd == 1:
            _, _, Vt = np.linalg.svd(Qk, full_matrices=True)
            T = Vt[:, qd, :].copy()
            perm = np.argsort(idx, axis=1)
            EU = np.broadcast_to(self._EU, (Qk.shape[0], l, n))
            Hdet = np.concatenate(
                [np.take_along_axis(Nrows, perm[..., None], axis=1), EU, T[:, None, :]], axis=1)
            T[np.linalg.det(Hdet) < 0.0] *= -1.0
            return T
        s = self._side
        return s - np.einsum("kq,kqn->kn", np.einsum("kqn,n->kq", Qk, s), Qk)

    def _solve_group(
        self, w: _Work, ks: Any, s: int, Q: FloatArray, A: FloatArray, gnorm: FloatArray,
        Ht: FloatArray, F: FloatArray, t: float, matrix: bool, explicit: bool,
    ) -> None:
        """Rows ``[ē; n̂_sel]`` of ``A`` with orthonormal span ``Q``; free space = complement."""
        n = self.dim
        l = len(self.upper)
        qd = l + s
        idx = w.sel[ks, :s]
        kk = ks[:, None]
        Qk = Q[ks, :qd]  # (Kg, qd, n)
        Ak = A[ks, :qd]
        Fk = F[ks]
        lam = np.ones((ks.size, qd))
        lam[:, l:] = w.xi[kk, idx]
        c = np.zeros((ks.size, qd))
        c[:, l:] = -(1.0 - lam[:, l:]) * Ht[kk, idx] / gnorm[kk, idx]
        eta = self.scaling.eta(w.H[ks, idx[:, 0]]) if qd < n else np.ones(ks.size)
        w.eta[ks] = eta
        i0 = idx[:, 0]
        rate0 = Ht[ks, i0] / gnorm[ks, i0]
        # free rows scale the velocity relative to the nearest selected obstacle (moving sets)
        moving = (self._set._moving or not self._set._all_fast) and qd < n
        Co = np.zeros_like(Fk)
        if moving:
            Co = self._set.velocities(t, i0, A[ks, l], rate0)
        if self.beta is None and not explicit and qd == 1 and not matrix:
            # l = 0, one obstacle: H is orthonormal, ẋ = η (f - (n̂·f) n̂) + (ξ n̂·f + c) n̂
            v = Qk[:, 0]
            vf = np.einsum("kn,kn->k", v, Fk)
            b = lam[:, 0] * vf + c[:, 0]
            Yk = eta[:, None] * Fk + (b - eta * vf)[:, None] * v
            if moving:
                Yk += (1.0 - eta)[:, None] * (Co - np.einsum("kn,kn->k", v, Co)[:, None] * v)
        elif not explicit:
            # H^{-1}(Λ H f + c) without forming the free basis: the free block is η·I, so
            # ẋ = η P_T f + Qᵀ z with (A Qᵀ) z = Λ A f + c  (A Qᵀ lower triangular).
            L = np.einsum("kab,kcb->kac", Ak, Qk)
            b = lam * np.einsum("kab,kb->ka", Ak, Fk) + c
            z = b / L[:, 0, :1] if qd == 1 else np.linalg.solve(L, b[..., None])[..., 0]
            Pf = Fk - np.einsum("kq,kqn->kn", np.einsum("kqn,kn->kq", Qk, Fk), Qk)
            Yk = eta[:, None] * Pf + np.einsum("kq,kqn->kn", z, Qk)
            if moving:
                Pc = Co - np.einsum("kq,kqn->kn", np.einsum("kqn,kn->kq", Qk, Co), Qk)
                Yk += (1.0 - eta)[:, None] * Pc
            if matrix:
                assert w.G is not None
                Linv_lam_A = np.linalg.solve(L, lam[..., None] * Ak)
                P = np.eye(n) - np.einsum("kqa,kqb->kab", Qk, Qk)
                w.G[ks] = eta[:, None, None] * P + np.einsum("kqa,kqb->kab", Qk, Linv_lam_A)
            if self.beta is not None and qd < n:
                # biased free vectors: y = y0 + B d, B = β(η n̄ᵀ(f - ċ) + n̄ᵀċ - n̄ᵀ y0)
                d = self._bias_dir(Qk, Ak[:, l:], idx)
                nb = Ak[:, l:].sum(axis=1)
                nb /= np.maximum(np.linalg.norm(nb, axis=1, keepdims=True), 1e-300)
                B = self.beta * (
                    eta * np.einsum("kn,kn->k", nb, Fk)
                    + (1.0 - eta) * np.einsum("kn,kn->k", nb, Co)
                    - np.einsum("kn,kn->k", nb, Yk)
                )
                if matrix:
                    assert w.G is not None
                    G0 = w.G[ks]
                    row = eta[:, None] * nb - np.einsum("kab,ka->kb", G0, nb)
                    w.G[ks] = G0 + self.beta * np.einsum("ka,kb->kab", d, row)
                Yk = Yk + B[:, None] * d
        else:
            r = n - qd
            Nrows = Ak[:, l:]
            parts = [Nrows, Ak[:, :l]]
            if r:
                _, _, Vt = np.linalg.svd(Qk, full_matrices=True)
                T = Vt[:, qd:, :].copy()
                # deterministic orientation [our choice]: det H > 0, normals in index order
                perm = np.argsort(idx, axis=1)
                Hdet = np.concatenate(
                    [np.take_along_axis(Nrows, perm[..., None], axis=1), Ak[:, :l], T], axis=1
                )
                T[np.linalg.det(Hdet) < 0.0, -1] *= -1.0
                if self.beta is not None:
                    nb = Nrows.sum(axis=1)
                    nb /= np.maximum(np.linalg.norm(nb, axis=1, keepdims=True), 1e-300)
                    if r == 1:
                        T = T + self.beta * nb[:, None, :]
                    else:  # first free row along d = P_T s, the others orthogonal to it
                        d = self._bias_dir(Qk, Nrows, idx)
                        dn = np.linalg.norm(d, axis=1)
                        use = dn > 1e-12
                        dh = d / np.where(use, dn, 1.0)[:, None]
                        T2 = T - np.einsum("kr,kn->krn", np.einsum("krn,kn->kr", T, dh), dh)
                        _, _, V2 = np.linalg.svd(T2, full_matrices=False)
                        Tb = np.concatenate(
                            [(dh + self.beta * dn[:, None] * nb)[:, None, :], V2[:, : r - 1]],
                            axis=1)
                        T = np.where(use[:, None, None], Tb, T)
                parts.append(T)
            Hm = np.concatenate(parts, axis=1)
            lam_full = np.concatenate([lam[:, l:], lam[:, :l], np.repeat(eta[:, None], r, 1)], 1)
            c_full = np.concatenate([c[:, l:], np.zeros((ks.size, n - s))], axis=1)
            rhs = lam_full * np.einsum("kij,kj->ki", Hm, Fk) + c_full
            if moving and r:
                rhs[:, qd:] += (1.0 - eta)[:, None] * np.einsum("kij,kj->ki", Hm[:, qd:], Co)
            Yk = np.linalg.solve(Hm, rhs[..., None])[..., 0]
            if matrix:
                assert w.G is not None
                w.G[ks] = np.linalg.solve(Hm, lam_full[..., None] * Hm)
            if explicit:
                assert w.Hm is not None
                w.Hm[ks] = Hm
        bad = ~np.all(np.isfinite(Yk), axis=1)
        if np.any(bad):  # cannot happen with indep_tol > 0; keep the nominal, never NaN
            Yk[bad] = Fk[bad]
        w.Y[ks] = Yk
