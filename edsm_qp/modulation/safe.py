r"""The safe multi-obstacle rule of EDSM (``selection="safe"``, the default): this is the
reference for §3b (Many obstacles: the safe rule) of docs/mathematics.rst.

The mathematics reads once, in :func:`reference` (one state, explicit ``H⁻¹ Λ H`` per
obstacle, loops); :func:`fast_one` (one state) and :func:`fast_batch` (``K`` states) are the
vectorised forms, and :func:`lean_one` / :func:`lean_batch` their shortcuts for the common case
(static, no upper part, orthogonal free vectors, ``η = 2 - ξ``); ``native_one`` is the compiled
single-state kernel :func:`fast_one` answers through first where it covers the settings
(:func:`native_kernel`, ``edsm_qp/_native.c``; it hands every case it does not cover back).
:data:`PATHS` names every path; ``tests/test_paths_modulation.py`` holds each equal to
:func:`reference`.  The paths are
functions of the :class:`~edsm_qp.modulation.common.Settings` an EDSM builds at construction.
The rule, **[our choice]** (the paper's rule, the ``m`` nearest approaching obstacles in one
``H``, is ``selection="nearest"``, :mod:`edsm_qp.modulation.paper`):

1. **Terms.** For every obstacle ``k`` within influence (``ξ_k < 1 - ε``) a single-obstacle
   EDSM field: rows ``[n̂_k; ē; e]``, ``Λ = diag(ξ_k, 1, η_k)`` — the paper's EDSM with
   ``m = 1``, ``G_k f = f + N_k + F_k`` (normal row's correction ``N_k = (ξ_k - 1) r_k(f)
   H⁻¹e_1``, free rows' ``F_k``) — when the nominal field approaches ``k`` (``r_k(f) < 0``):
   ``y_k = f + N_k + σ_k F_k`` with the tail blend ``σ_k`` (:func:`tail_weight`, 0 at
   ``r_k(f) = 0``, 1 from ``r_k(f) <= -TAIL_BAND (|f| + |∂_t h_k|/|n_k|)``); ``y_k = f`` when
   it leaves (the tail effect, now without a jump: ``N_k`` vanishes at ``r_k(f) = 0``).
   ``r_i(y) = n̂_iᵀ y + ∂_t h_i / |n_i|`` is the normalised rate; ``r_k(y_k) = ξ_k r_k(f)``
   for any ``σ_k``.
2. **Blend.** ``y_b = Σ_k ω_k y_k`` with ``ω_k ∝ φ_k / h_k`` (inverse-distance weights), where
   ``φ_k = (1 - ε - ξ_k)/(1 - ε) ∈ (0, 1]`` is the obstacle's *activeness* (1 on the surface, 0
   at the influence boundary).  Every term keeps ``ẋ_U = f_U``, so the blend does; with one
   obstacle within influence ``y_b`` is exactly the paper's single-obstacle EDSM (P1–P6); an
   obstacle entering influence enters with weight ``φ → 0`` (no jump).
3. **Safety completion.** Each obstacle ``i`` within influence has the rate bound

   .. math::  r_i(\dot x) \ \ge\ \beta_i = \min(0,\ \xi_i\, r_i(f)) - \kappa_i, \qquad
              \kappa_i = \frac{1 - \varphi_i}{\varphi_i}\,(|f| + |\partial_t h_i|/|n_i|).

   For :class:`~edsm_qp.ExpandedObstacle` balls with unequal gains (upper = their
   positions, one centre velocity) ``β_i`` is relaxed to the braking fallback ``y_s = [f_U;
   -μ (f_U - ċ)]``, ``μ = max k`` (:func:`relax`, MATH §3b "Unequal gains").
   If ``y_b`` meets every bound it is the answer; otherwise the lower part is moved by the
   least distance that meets all of them (:func:`edsm_qp.modulation.ldp.ldp`, exact), the upper part
   untouched.  ``κ_i → ∞`` at the influence boundary (a far obstacle never triggers it, so the
   field stays continuous) and ``κ_i = O(h_i)`` at the surface.

**Theorem (impenetrability).** Let the obstacles be pairwise disjoint, and let ``ξ`` be
Lipschitz at 0 (``ξ(h) <= L h``: true for :func:`~edsm_qp.power` and
:func:`~edsm_qp.exponential`).  Wherever the bounds of step 3 can be met together (the
completion is *feasible*), the output has ``ḣ_i = |n_i| r_i >= |n_i| β_i >= -C h_i`` for every
obstacle ``i`` within influence, with ``C`` bounded on compact sets (``|ξ_i r_i(f)| <= L h_i
|r_i(f)|`` and ``(1 - φ_i)/φ_i = O(ξ_i) = O(h_i)``); obstacles out of influence have ``h_i >=
h_ε > 0``.  The barrier value ``h_i`` therefore cannot cross zero: by the comparison lemma
``h_i(t) >= h_i(0) e^{-C t} > 0``.  Feasibility always holds (i) for static obstacles with no
upper part (``δ = -y_b``, i.e. ``ẋ = 0``, meets every bound ``β_i <= 0``) and (ii) for
:class:`~edsm_qp.ExpandedObstacle` balls with ``upper`` = the positions (``f_U = v``), one
centre velocity ``ċ`` and *any* gains, wherever every ball within influence lies outside its
expanded radius (``b_i = d_i - R_i - α_i >= 0``; a start outside keeps it, ``b_i(t) >= b_i(0)
e^{-k_i t}`` while ``h_i > 0``): the fallback ``y_s`` meets every relaxed bound ``β_i'``, and
``β_i' >= min(β_i, -μ(1 + μ) h_i/|n_i|)`` keeps ``ḣ_i >= -C h_i`` (the proof: MATH §3b; the
old Farkas argument needed ``Σ λ_i k_i ḋ_i = 0``, true for equal gains only — with equal gains
nothing is relaxed).  (iii) With an upper part, first order: wherever ``[f_U; 0]`` meets every
bound (e.g. obstacles whose ``h`` does not depend on the upper states).
Moving obstacles that squeeze the state, and first-order obstacles whose normal lies in the
upper span (the paper's "unreachable" case, use an expanded obstacle), can make the bounds
incompatible: the completion then returns the least violation and the diagnostics say
``infeasible``.

**Scale invariance [our choice].** The rule is homogeneous of degree one in ``(f, ∂_t h, ċ)``
and, for obstacles whose ``h`` is dimensionless (ellipsoids, superquadrics), invariant under a
common scaling of positions; every path keeps both to round-off: the bound check is relative
(:data:`BOUND_RTOL` of ``|f| + |∂_t h|/|n|``), the completion is solved on rows divided by their
norms and bounds divided by the largest shortfall (:func:`complete`), and a state whose
``|f|_∞`` lies outside ``[SCALE_LO, SCALE_HI]`` is computed in units of a power of two
(:func:`exponent`, :func:`unscale`), so ``|f|`` up to the largest float gives a finite answer,
no NaN and no numpy warning; an answer past the float range is shrunk along its direction to
:data:`SATURATE` (the diagnostics then say ``infeasible`` if that breaks a bound).
"""

from __future__ import annotations

import importlib
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from .._validate import FloatArray
from ..constants import GRAD_EPS
from ..scaling import ScaleFactors
from . import hold
from .common import Brake, Settings, bias_direction_lower, unit_normals
from .ldp import ENUM_TOL, ldp_batch
from .ldp import PATHS as LDP_PATHS

try:  # the optional compiled extension (setup.py): the single-state path "native_one"
    _native: Any = importlib.import_module("edsm_qp._native")
except ImportError:  # pragma: no cover - built without a C compiler
    _native = None

__all__ = [
    "BOUND_RTOL",
    "PATHS",
    "ROW_EPS",
    "SATURATE",
    "SCALE_HI",
    "SCALE_LO",
    "SafeInfo",
    "TAIL_BAND",
    "activeness",
    "bound",
    "complete",
    "exponent",
    "fast_batch",
    "fast_one",
    "inverse_distance",
    "lean_batch",
    "lean_one",
    "kernel",
    "native_kernel",
    "reference",
    "relax",
    "tail_weight",
    "unscale",
    "xi_odd",
]

#: Relative tolerance of the bound check (round-off of an exact single-obstacle term), in
#: units of ``|f| + |∂_t h|/|n|`` (no absolute part: the rule is scale invariant).
BOUND_RTOL = 1e-10

#: ``|f|`` range in which a state is computed in the caller's units.  Outside it (and for
#: ``f != 0``) the state's ``f``, the obstacles' rates and velocities are first multiplied by
#: the power of two ``2^-e`` that brings ``|f|_∞`` into ``[1/2, 1)`` (exact), the rule runs,
#: and the answer is multiplied back by ``2^e``: the rule is homogeneous of degree one in
#: ``(f, ∂_t h, ċ)``, so this changes nothing but the overflow of ``|f|²`` and the underflow
#: of tiny velocities (**[our choice]**).
SCALE_LO, SCALE_HI = 2.0**-200, 2.0**200

#: A completion row (the lower part of a unit normal) with norm at or below this cannot move
#: the rate: a broken bound on it cannot be met (the completion reports ``infeasible``).
ROW_EPS = 1e-12

#: Width of the tail blend, in units of ``|f| + |∂_t h|/|n|`` of the obstacle (**[our
#: choice]**): an approaching obstacle's free-row correction (the ``η`` stretch, the relative
#: velocity of the free rows, the bias) enters with the weight ``σ = s(-r(f) / (TAIL_BAND
#: (|f| + |∂_t h|/|n|)))``, ``s(t) = t²(3 - 2t)`` on ``[0, 1]``: 0 where the field leaves or
#: grazes the obstacle, 1 once it approaches at a tenth of its speed.  The normal correction
#: ``(ξ - 1) r(f)`` is never blended (it vanishes at ``r(f) = 0`` by itself).
TAIL_BAND = 0.1

#: Largest magnitude an answer is given: an answer beyond the float range is shrunk along its
#: direction to this ``|·|_∞`` (the largest float but for round-off; **[our choice]**: it
#: still meets every bound ``β <= 0``, not ``ẋ_U = f_U``).
SATURATE = float(np.finfo(float).max) * (1.0 - 2.0**-50)


@dataclass
class SafeInfo:
    """What the safe rule did at one state (internal; exposed through EDSMDiagnostics)."""

    h: FloatArray
    xi: FloatArray
    influence: NDArray[np.bool_]
    approaching: NDArray[np.bool_]
    weights: FloatArray
    terms: tuple[int, ...]
    unreachable: tuple[int, ...]
    zero_grad: NDArray[np.bool_]
    eta: float
    completed: bool
    infeasible: bool
    cond_H: float
    relaxed: tuple[int, ...] = ()


def bound(xi: FloatArray, phi: FloatArray, rate_f: FloatArray, scale: FloatArray) -> FloatArray:
    """The rate bounds ``β_i`` of step 3 (normalised units).

    Outside (``ξ >= 0``): ``min(0, ξ r(f)) - (1 - φ)/φ · s``.  Inside (``h < 0``, reached only
    through the integrator's round-off, ``ξ < 0`` by the odd extension): ``|ξ| |r(f)| >= 0``,
    the outward rate of the single-obstacle term there.  Both vanish at ``h = 0``: the bound is
    continuous.
    """
    loose = (1.0 - phi) / phi * scale
    return np.where(xi >= 0.0, np.minimum(0.0, xi * rate_f) - loose, -xi * np.abs(rate_f))


def tail_weight(rate: FloatArray, scale: FloatArray) -> FloatArray:
    """The tail blend ``σ ∈ [0, 1]`` of step 1 for approach rates ``rate`` (normalised) and
    scales ``|f| + |∂_t h|/|n|`` (broadcast): ``s(clip(-rate / (TAIL_BAND scale), 0, 1))``
    with the smoothstep ``s(t) = t²(3 - 2t)`` — continuous (C¹) in the rate, 0 for
    ``rate >= 0``, degree 0 in ``(f, ∂_t h)`` (scale invariant)."""
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        tt = np.clip(-rate / (TAIL_BAND * np.where(scale > 0.0, scale, 1.0)), 0.0, 1.0)
    return tt * tt * (3.0 - 2.0 * tt)


def _tail_one(rate: FloatArray, scale: FloatArray | float) -> FloatArray:
    """:func:`tail_weight` for ``scale > 0`` (the single-state paths: no ``errstate``)."""
    tt = np.minimum(np.maximum(rate * (-1.0 / TAIL_BAND) / scale, 0.0), 1.0)
    return tt * tt * (3.0 - 2.0 * tt)


def relax(
    bk: Brake, beta: FloatArray, group: NDArray[np.bool_], hp: FloatArray, nh: FloatArray,
    gn: FloatArray, rt: FloatArray, x: FloatArray, f: FloatArray, inv: FloatArray | float,
) -> FloatArray:
    r"""The bounds of expanded balls with unequal gains, relaxed to the certified fallback
    (docs/mathematics.rst §3b, "Unequal gains"):

    .. math:: \beta_i' = \min\Bigl(\beta_i,\ r_i(y_s) + \frac{\max(0, \dot d_i - h_i)}{h_i}
              \,|f_U - \dot c|\Bigr), \qquad y_s = [f_U;\ -\mu (f_U - \dot c)]

    on the balls of the group (``group``, ``h_i > 0``); ``β`` elsewhere.  ``ḋ_i - h_i =
    -k_i b_i`` with ``b_i = d_i - R_i - α_i``: the extra term is 0 outside the expanded ball
    (``b_i >= 0``, where ``y_s`` meets ``β_i'``), and tends to ``+∞`` at its surface when
    ``b_i < 0`` (where the bound stays ``β_i``).  Shapes: one state (``beta (p,)``, ``nh
    (p, n)``, ``x``, ``f (n,)``) or ``K`` (``(K, p)``, ``(K, p, n)``, ``(K, n)``); ``f``,
    ``rt`` normalised by ``inv`` (a scalar or ``(K,)``), ``x`` in the caller's units.
    """
    pos, spd = list(bk.position), list(bk.speed)
    inv_a = np.asarray(inv, dtype=float)[..., None]
    fu = f[..., pos]
    cd = bk.cdot * inv_a
    ys = np.zeros_like(f)
    ys[..., pos] = fu
    ys[..., spd] = -bk.mu * (fu - cd)
    rs = np.einsum("...in,...n->...i", nh, ys) + rt
    # ḋ_i = u_i·(v - ċ): the speed block of an expanded ball's gradient is u_i (|n̂| |n| = n)
    w = x[..., spd] - bk.cdot
    ddot = np.einsum("...ij,...j->...i", nh[..., spd] * gn[..., None], w)
    negkb = np.maximum(ddot - hp, 0.0)
    sig = np.sqrt(np.einsum("...j,...j->...", fu - cd, fu - cd))[..., None]
    on = group & (hp > 0.0)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        extra = np.where(negkb > 0.0, negkb * sig / np.where(on, hp, 1.0), 0.0)
    return np.where(on, np.minimum(beta, rs + extra), beta)


def xi_odd(sc: ScaleFactors, h: FloatArray) -> FloatArray:
    """``ξ(h)`` for ``h >= 0`` and ``-ξ(-h)`` inside (**[our choice]**).

    The paper clamps ``ξ = 0`` inside; the odd extension makes a state that round-off put just
    inside move back out (the normal rate ``ξ r(f)`` is then outward), so a discretised
    trajectory does not drift along the inside of a surface.
    """
    xi = sc.xi(h)
    if np.any(h < 0.0):
        xi = xi - sc.xi(-h)
    return xi


class _HasInfluenceEps(Protocol):
    @property
    def influence_eps(self) -> float: ...


def activeness(st: _HasInfluenceEps, xi: FloatArray) -> FloatArray:
    """Activeness ``φ = (1 - ε - ξ)/(1 - ε)`` clipped to ``[0, 1]`` (1 on the surface, 0 at the
    influence boundary); ``st`` is anything with ``influence_eps`` (settings or an EDSM)."""
    eps = st.influence_eps
    return np.clip((1.0 - eps - xi) / (1.0 - eps), 0.0, 1.0)


def inverse_distance(hp: FloatArray, phi: FloatArray, infl: NDArray[np.bool_]) -> FloatArray:
    """Blend weights ``ω ∝ φ/h`` over the obstacles within influence (last axis), summing to 1.

    Scaled by the smallest ``h`` so nothing overflows; at ``h = 0`` the obstacles on their
    surface share the weight.
    """
    hpi = np.where(infl, hp, np.inf)
    hs = hpi.min(axis=-1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = np.where(hp > 0.0, hs / np.where(hp > 0.0, hp, 1.0), 1.0)
    w = np.where(infl, phi * ratio, 0.0)
    tot = w.sum(axis=-1, keepdims=True)
    return w / np.where(tot > 0.0, tot, 1.0)


def exponent(fm: float) -> int:
    """``frexp(fm)[1]`` for ``|f|_∞ = fm``: ``fm 2^-e ∈ [1/2, 1)`` (0 for ``fm = 0``)."""
    return math.frexp(fm)[1]


def exponents(F: FloatArray) -> NDArray[np.int_]:
    """The ``e`` of every row of ``F (K, n)``: 0 where ``|f|`` lies in
    ``[SCALE_LO, SCALE_HI]`` (or ``f = 0``), else :func:`exponent` of ``|f|_∞``."""
    fm = np.abs(F).max(axis=1)
    e = np.frexp(fm)[1]
    fn = np.ldexp(np.linalg.norm(np.ldexp(F, -e[:, None]), axis=1), np.minimum(e, 1000))
    keep = ((fn >= SCALE_LO) & (fn <= SCALE_HI)) | (fm == 0.0)
    return np.where(keep, 0, e)


def unscale(Y: FloatArray, e: NDArray[np.int_]) -> tuple[FloatArray, NDArray[np.bool_]]:
    """``Y 2^e`` row by row (``Y (K, n)``, ``e (K,)``) -> ``(Y, saturated)``: a row whose
    magnitude would pass :data:`SATURATE` is shrunk along its direction to it instead."""
    sat = np.zeros(Y.shape[0], dtype=bool)
    if not e.any():
        return Y, sat
    ym = np.abs(Y).max(axis=1)
    with np.errstate(over="ignore"):  # 2^e past the range for e = 1024: checked by ym below
        sat = (e > 0) & (ym > np.ldexp(SATURATE, -e))
    out = np.ldexp(Y, np.where(sat, 0, e)[:, None])
    if sat.any():
        out[sat] = Y[sat] * (SATURATE / ym[sat])[:, None]
    return out, sat


def complete(
    G: FloatArray, c: FloatArray, rank: int, exact: bool = False
) -> tuple[FloatArray, NDArray[np.bool_]]:
    """The safety completion, normalised: ``argmin |δ|  s.t.  G δ >= c`` for ``K`` problems
    (``G (K, p, n)`` the lower parts of unit normals, ``c (K, p)``, ``-inf`` absent) ->
    ``(δ (K, n), feasible (K,))``.

    Each row is divided by its norm, the right-hand sides by the largest of them ``σ`` (the
    largest shortfall), so the least-distance solve sees unit rows and bounds ``<= 1`` whatever
    the scale of the state, the obstacles or ``f``; ``δ = σ δ_1``.  A row of norm at most
    :data:`ROW_EPS` is dropped; if its bound is broken the problem is infeasible (no move of
    the lower part changes that rate).  ``exact`` solves with :func:`~.ldp.ldp` (the
    reference), otherwise with :func:`~.ldp.ldp_batch`.
    """
    gn = np.sqrt(np.einsum("kpn,kpn->kp", G, G))
    live = gn > ROW_EPS
    dead = (~live & (c > 0.0)).any(axis=1)
    gs = np.where(live, gn, 1.0)
    with np.errstate(over="ignore"):  # a bound far below zero may become -inf: absent, fine
        cn = np.where(live, c / gs, -np.inf)
        sigma = np.where(cn > 0.0, cn, 0.0).max(axis=1)
        sig = np.where(sigma > 0.0, sigma, 1.0)
        cn = cn / sig[:, None]
    solve = LDP_PATHS["reference"] if exact else ldp_batch
    delta, feasible = solve(G / gs[..., None], cn, rank)
    return delta * sig[:, None], feasible & ~dead


# -- the reference: one state, explicit matrices ---------------------------------------------
def reference(st: Settings, x: FloatArray, f: FloatArray, t: float) -> tuple[FloatArray, SafeInfo]:
    """The safe rule at one state, written as in the module docstring (slow, explicit), in
    the units of :data:`SCALE_LO` (the answer scaled back; ``infeasible`` also where a
    saturated answer breaks a bound)."""
    e = int(exponents(f[None, :])[0])
    y, info, rows = _reference(st, x, np.ldexp(f, -e), t, math.ldexp(1.0, -e))
    if not e:
        return y, info
    out, sat = unscale(y[None, :], np.array([e]))
    if sat[0] and rows is not None:  # the shrunk answer, in normalised units
        G, floor, rt = rows
        if np.any(G @ (y * math.ldexp(SATURATE / float(np.abs(y).max()), -e)) + rt < floor):
            info.infeasible = True
    return out[0], info


def _reference(
    st: Settings, x: FloatArray, f: FloatArray, t: float, inv: float
) -> tuple[FloatArray, SafeInfo, tuple[FloatArray, FloatArray, FloatArray] | None]:
    """:func:`reference` in normalised units (``f`` scaled by ``inv``, a power of two)."""
    n, l = st.dim, len(st.upper)
    oset = st.oset
    Hh, Gr, Ht = oset.evaluate_batch(x[None, :], t)
    nhat_all, gnorm_all, zero_grad_all = unit_normals(oset, Gr)
    h, nhat, gn, zero_grad = Hh[0], nhat_all[0], gnorm_all[0], zero_grad_all[0]
    rt = Ht[0] / gn * inv  # ∂h/∂t / |n| (normalised)
    hp = np.maximum(h, 0.0)
    xi = xi_odd(st.scaling, h)
    eta_all = st.scaling.eta(hp)
    N = h.shape[0]
    infl = xi < 1.0 - st.influence_eps
    if not infl.any() and st.hold is None:
        return f.copy(), SafeInfo(
            h=h.copy(), xi=xi, influence=infl, approaching=nhat @ f + rt < 0.0,
            weights=np.zeros(N), terms=(), unreachable=(), zero_grad=zero_grad, eta=1.0,
            completed=False, infeasible=False, cond_H=1.0), None
    rate_f = nhat @ f + rt
    approaching = rate_f < 0.0
    phi = activeness(st, xi)
    w = inverse_distance(hp, phi, infl) if infl.any() else np.zeros(N)
    EU = np.eye(n)[list(st.upper)]
    lowmask = np.ones(n)
    lowmask[list(st.upper)] = 0.0
    moving = st.rates
    scale = np.linalg.norm(f) + np.abs(rt)
    sigma = tail_weight(rate_f, scale)
    terms, unreachable, conds = [], [], [1.0]
    y_b = np.zeros(n) if infl.any() else f.copy()
    for k in range(N):
        if not infl[k]:
            continue
        y_k = f.copy()
        qL = nhat[k] * lowmask
        if approaching[k] and np.linalg.norm(qL) <= st.indep_tol:
            unreachable.append(k)
        elif approaching[k]:
            terms.append(k)
            # H = [n̂_k; ē; orthonormal basis T of the complement of span{n̂_k, ē}]
            span = np.vstack([EU, nhat[k][None, :]])
            _, sv, Vt = np.linalg.svd(span, full_matrices=True)
            T = Vt[l + 1:]
            H = np.vstack([nhat[k][None, :], EU, T])
            lam = np.concatenate([[xi[k]], np.ones(l), np.full(n - l - 1, eta_all[k])])
            c = np.zeros(n)
            c[0] = -(1.0 - xi[k]) * rt[k]  # relative normal rate scaled (moving obstacles)
            co = (oset.velocities(t, np.array([k]), nhat[k][None, :], rt[k:k + 1] / inv)[0]
                  * inv if moving else np.zeros(n))
            c[l + 1:] = (1.0 - eta_all[k]) * (T @ co)  # free rows: relative velocity scaled
            y_full = np.linalg.solve(H, lam * (H @ f) + c)
            conds.append(float(np.linalg.cond(H)))
            # the normal row's correction, H⁻¹ e_0 ((ξ - 1) n̂ᵀf + c_0) = (ξ - 1) r(f) H⁻¹ e_0,
            # and the rest (the free rows), which the tail blend σ fades out
            e0 = np.zeros(n)
            e0[0] = 1.0
            N_k = np.linalg.solve(H, e0) * ((xi[k] - 1.0) * float(nhat[k] @ f) + c[0])
            y_k = f + N_k + sigma[k] * (y_full - f - N_k)
            if st.beta is not None and n - l - 1 >= 1:
                q = qL / np.linalg.norm(qL)
                d = bias_direction_lower(st, q)
                a = float(nhat[k] @ f)
                B = st.beta * (eta_all[k] * a + (1.0 - eta_all[k]) * float(nhat[k] @ co)
                              - float(nhat[k] @ y_full))
                y_k = y_k + sigma[k] * B * d
        y_b += w[k] * y_k
    # safety completion
    beta = bound(xi, np.where(infl, phi, 1.0), rate_f, scale)
    relaxed: tuple[int, ...] = ()
    if st.brake is not None:  # expanded balls with unequal gains: the certified fallback
        beta0 = beta
        beta = relax(st.brake, beta, st.brake.group, hp, nhat, gn, rt, x, f, inv)
        relaxed = tuple(int(i) for i in np.flatnonzero(infl & (beta < beta0)))
    act, uncertified = infl, False
    if st.hold is not None:  # the zero-order hold's floors (edsm_qp.modulation.hold)
        fl, unc = hold.floor(st.hold, x[None], f[None], h[None], nhat[None], gn[None],
                             rt[None], t, np.array([inv]), BOUND_RTOL)
        beta = np.where(infl, np.maximum(beta, fl[0]), fl[0])
        act, uncertified = infl | (fl[0] > -np.inf), bool(unc.any())
    r_y = nhat @ y_b + rt
    tol = BOUND_RTOL * scale
    viol = act & (r_y < beta - tol)
    completed, infeasible = False, uncertified
    y = y_b
    if viol.any():
        G = (nhat * lowmask)[act]
        delta, feasible = complete(G[None], (beta - r_y)[act][None], n - l, exact=True)
        y = y_b + delta[0] * lowmask
        completed, infeasible = True, not feasible[0] or uncertified
    i0 = int(np.argmin(np.where(infl, h, np.inf))) if infl.any() else -1
    info = SafeInfo(
        h=h.copy(), xi=xi, influence=infl, approaching=approaching, weights=w,
        terms=tuple(terms), unreachable=tuple(unreachable), zero_grad=zero_grad,
        eta=float(eta_all[i0]) if i0 >= 0 and n - l - 1 >= 1 else 1.0,
        completed=completed, infeasible=infeasible, cond_H=max(conds), relaxed=relaxed,
    )
    return y, info, (nhat[act], beta[act] - tol[act], rt[act])


# -- fast paths ------------------------------------------------------------------------------
def fast_one(
    st: Settings, x: FloatArray, f: FloatArray, t: float, lean: bool = True, inv: float = 1.0
) -> FloatArray:
    """One state; same mathematics as :func:`reference` (tested equal), no explicit ``H``.

    The compiled kernel (:func:`native_kernel`) answers first where it covers the settings and
    the state; it defers (and this function's general path answers) otherwise.
    ``lean=False`` skips the kernel and :func:`lean_one` (the tests reach the general path with
    it); ``inv`` (internal) is the power of two ``f`` was already scaled by (:data:`SCALE_LO`).
    """
    nk = st.native
    if nk is None:
        nk = kernel(st)
    if nk and lean and inv == 1.0:
        if not (x.flags.c_contiguous and f.flags.c_contiguous):  # a strided view: the kernel
            x = np.ascontiguousarray(x, dtype=float)  # reads contiguous float64 only, and a
            f = np.ascontiguousarray(f, dtype=float)  # view must answer as its copy does
        out = np.empty(st.dim)
        if nk.one(x, f, t, out):
            return out
    if inv == 1.0:
        fn = math.hypot(*f.tolist())  # inf on overflow, no warning
        if not (SCALE_LO <= fn <= SCALE_HI or fn == 0.0):
            e = exponent(float(np.abs(f).max()))
            ys = fast_one(st, x, np.ldexp(f, -e), t, lean, math.ldexp(1.0, -e))
            return unscale(ys[None, :], np.array([e]))[0][0]
    oset = st.oset
    h, G, ht = oset.evaluate_one(x, t)
    gn2 = np.einsum("ij,ij->i", G, G)
    if not gn2.min() > GRAD_EPS * GRAD_EPS:  # vanishing gradient: fallback normals
        return fast_batch(st, x[None, :], f[None, :], t, inv=np.array([inv]))[0]
    sc = st.scaling
    if lean and st.lean and not st.rates:
        hmin = float(h.min())
        if hmin > 0.0:
            y = lean_one(st, f, h, G, gn2, hmin)
            if y is not None:
                return y
    hp = np.maximum(h, 0.0)
    xi = sc.xi_fn(hp)
    if h.min() < 0.0:
        xi = xi - sc.xi_fn(np.maximum(-h, 0.0))
    infl = xi < 1.0 - st.influence_eps
    hd = st.hold
    if hd is not None:  # the zero-order hold's floors on every obstacle (.hold)
        gn_a = np.sqrt(gn2)
        nh_a = G / gn_a[:, None]
        rt_a = ht / gn_a * inv if st.rates else np.zeros(h.size)
        tol_a = BOUND_RTOL * (math.sqrt(float(f @ f)) + np.abs(rt_a))
        fl_a = hold.floor(hd, x[None], f[None], h[None], nh_a[None], gn_a[None], rt_a[None],
                          t, np.array([inv]))[0][0] + tol_a  # padded (hold.floor's pad)
    if not infl.any():
        if hd is None:
            return f.copy()
        return _hold_finish(st, f.copy(), nh_a, rt_a, fl_a, tol_a)
    idx = np.flatnonzero(infl)
    if idx.size < h.size:
        hp, xi, G, gn2 = hp[idx], xi[idx], G[idx], gn2[idx]
        ht = ht[idx]
    if hd is not None and idx.size == h.size:
        gn, nh = gn_a, nh_a
    else:
        gn = np.sqrt(gn2)
        nh = G / gn[:, None]
    moving = st.rates
    rt = ht / gn * inv if moving else np.zeros(idx.size)
    a = nh @ f
    rate = a + rt
    eps = st.influence_eps
    phi = np.minimum((1.0 - eps - xi) / (1.0 - eps), 1.0)
    hs = hp.min()
    if hs > 0.0:
        w = phi * (hs / hp)
    else:
        w = np.where(hp > 0.0, 0.0, phi)
    w = w / w.sum()
    app = rate < 0.0
    y = f.copy()
    scale = math.sqrt(float(f @ f)) + np.abs(rt)
    if app.any():
        l = len(st.upper)
        j = np.flatnonzero(app)
        xs, ws, nj, aj, rj = xi[j], w[j], nh[j], a[j], rt[j]
        wt = ws * _tail_one(rate[j], scale[j])  # the free rows' weight: ω σ (scale > 0)
        eta = 2.0 - np.maximum(xs, 0.0) if sc.eta_is_two_minus_xi else sc.eta_fn(hp[j])
        cj = -(1.0 - xs) * rj
        if l:
            low = st.lowmask
            nL = nj * low
            gL = np.sqrt((nL * nL).sum(axis=1))
            ok = gL > st.indep_tol
            if not ok.all():
                j, xs, ws, wt, nj, aj, rj, eta, cj, nL, gL = (
                    v[ok] for v in (j, xs, ws, wt, nj, aj, rj, eta, cj, nL, gL))
            q = nL / gL[:, None]
            fL = f * low
            qf = q @ fL
            z = (xs * aj + cj - (aj - gL * qf)) / gL
            # Δ_k = y_k - f = (z - q·f_L) q + σ (η - 1) (f_L - (q·f_L) q): normal + free rows
            y += (wt * (eta - 1.0)).sum() * fL + (ws * (z - qf) - wt * (eta - 1.0) * qf) @ q
        else:
            q = nj
            y += (wt * (eta - 1.0)).sum() * f + (
                ws * (xs * aj + cj - aj) - wt * (eta - 1.0) * aj) @ nj
        nco: FloatArray | float = 0.0
        if moving and j.size:
            co_full = oset.velocities(t, idx[j], nj, rj / inv) * inv
            co = co_full * st.lowmask if l else co_full
            y += (wt * (1.0 - eta)) @ (co - (q * co).sum(axis=1)[:, None] * q)
            nco = (nj * co_full).sum(axis=1)
        if st.beta is not None and st.dim - l - 1 >= 1 and j.size:
            d = bias_direction_lower(st, q)
            B = st.beta * (eta * aj + (1.0 - eta) * nco - (xs * aj + cj))
            y += (wt * B) @ d
    beta = bound(xi, phi, rate, scale)
    bk = st.brake
    if bk is not None:  # expanded balls with unequal gains: the certified fallback
        # r_i(y_s) >= β_i on every ball leaves β unchanged (min(β, r(y_s) + extra), extra >= 0)
        ys = np.zeros(st.dim)
        fu = f[list(bk.position)]
        ys[list(bk.position)] = fu
        ys[list(bk.speed)] = -bk.mu * (fu - bk.cdot * inv)
        if np.any(bk.group[idx] & (nh @ ys + rt < beta)):
            beta = relax(bk, beta, bk.group[idx], hp, nh, gn, rt, x, f, inv)
    if hd is not None:
        if idx.size == h.size:
            fl_a = np.maximum(beta, fl_a)
        else:
            fl_a[idx] = np.maximum(beta, fl_a[idx])
        return _hold_finish(st, y, nh_a, rt_a, fl_a, tol_a)
    r_y = nh @ y + rt
    if np.any(r_y < beta - BOUND_RTOL * scale):
        y = _complete(st, y, nh, beta - r_y)
    return y


def _hold_finish(
    st: Settings, y: FloatArray, nh: FloatArray, rt: FloatArray, beta: FloatArray,
    tol: FloatArray,
) -> FloatArray:
    """:func:`fast_one`'s bound check and completion over every obstacle (``sample_time``:
    ``beta`` holds ``max(β_i, φ^T_i)`` within influence and the padded floor ``φ^T_i``
    elsewhere; ``tol`` the check's tolerance)."""
    r_y = nh @ y + rt
    if np.any(r_y < beta - tol):
        y = _complete(st, y, nh, beta - r_y)
    return y


def native_kernel(st: Settings) -> Any:
    """The compiled single-state safe rule (``SafeKernel`` of ``edsm_qp/_native.c``) for these
    settings, or ``None`` where it does not cover them.

    Covered: continuous time (no ``sample_time``), orthogonal free vectors, :func:`power
    <edsm_qp.power>` scaling (the default), state dimension at most 64, and obstacles the set
    packs (:meth:`~edsm_qp.obstacles.ObstacleSet.native_table`: axis-aligned quadrics in linear
    motion, expanded balls, half-spaces).  It computes :func:`fast_one`'s general path — each
    obstacle evaluated once, the terms, the blend, the bounds (relaxed, :func:`relax`), and the
    completion by :func:`~.ldp.ldp_batch`'s enumeration only where the blend breaks a bound —
    and defers (returns ``False``) on a state inside or on a vanishing gradient, ``|f|``
    outside ``[SCALE_LO, SCALE_HI]``, incompatible bounds, a dead completion row, more than
    4096 candidate active sets or any non-finite number, where the Python path answers.
    """
    sc = st.scaling
    if (_native is None or st.hold is not None or st.beta is not None or st.dim > 64
            or not sc.eta_is_two_minus_xi or not sc.power_inv > 0.0):
        return None
    table = st.oset.native_table()
    if table is None:
        return None
    kinds, ix, P = table
    bk = st.brake
    N = len(kinds)
    group = np.zeros(N, dtype=np.int32)
    bix = np.zeros(0, dtype=np.int32)
    cdot = np.zeros(0)
    if bk is not None:
        group = bk.group.astype(np.int32)
        bix = np.array(list(bk.position) + list(bk.speed), dtype=np.int32)
        cdot = np.array(bk.cdot, dtype=float)
    params = np.array([sc.power_inv, st.influence_eps, st.indep_tol, BOUND_RTOL, TAIL_BAND,
                       ROW_EPS, ENUM_TOL, SCALE_LO, SCALE_HI, bk.mu if bk is not None else 0.0,
                       float(st.rates), float(bk is not None), _influence_cut(st)])
    return _native.SafeKernel(st.dim, N, len(st.upper), kinds, ix, P,
                              np.ascontiguousarray(st.lowmask, dtype=float), params, group, bix,
                              cdot)


def _influence_cut(st: Settings) -> float:
    """A barrier value beyond which :func:`power <edsm_qp.power>`'s ``ξ`` is certainly at least
    ``1 - ε`` (out of influence; the kernel then skips ``ξ``): twice the exact boundary
    ``ε^{-ρ} - 1``, plus one (``inf`` where that overflows)."""
    with np.errstate(over="ignore"):
        cut = 2.0 * float(np.power(st.influence_eps, -1.0 / st.scaling.power_inv)) + 1.0
    return cut if math.isfinite(cut) else math.inf


def kernel(st: Settings) -> Any:
    """:attr:`Settings.native <edsm_qp.modulation.common.Settings.native>`, built on first use
    (:func:`native_kernel`; ``False`` where it does not cover the settings)."""
    nk = st.native
    if nk is None:
        nk = native_kernel(st)
        object.__setattr__(st, "native", nk if nk is not None else False)  # once per EDSM
    return st.native


def lean_one(
    st: Settings, f: FloatArray, h: FloatArray, G: FloatArray, gn2: FloatArray, hmin: float
) -> FloatArray | None:
    """:func:`fast_one` for the common case — static, no upper part, orthogonal free vectors,
    ``η = 2 - ξ``, every obstacle within influence, outside all — in unnormalised rows.

    With ``a_k = n_kᵀ f`` and ``|n_k|²``: ``y_k - f = (1 - ξ_k) f + (ξ_k - η_k) a_k n_k / |n_k|²``
    (``ξ - η = 2ξ - 2``). Returns ``None`` where it does not apply (the general path then runs).
    """
    xi = st.scaling.xi_fn(h)
    lim = 1.0 - st.influence_eps
    if not xi.max() < lim:
        return None
    a = G @ f
    phi = (lim - xi) * (1.0 / lim)
    w = phi * (hmin / h)
    wa = np.where(a < 0.0, w, 0.0)
    ws = 1.0 / w.sum()
    one_m = 1.0 - xi
    fn = math.sqrt(float(f @ f))
    if fn == 0.0:  # f = 0: the answer is 0 (every bound is 0)
        return f.copy()
    gn = np.sqrt(gn2)
    tt = a * (-1.0 / (TAIL_BAND * fn)) / gn  # -r(f) / (δ |f|): σ = s(clip(tt, 0, 1))
    wo = wa * one_m
    if ((tt > 0.0) & (tt < 1.0)).any():  # some obstacle in the tail band: blend its free rows
        tt = np.minimum(tt, 1.0)
        sg = tt * tt * (3.0 - 2.0 * tt)
        # y_k - f = σ (1 - ξ) f - (1 + σ)(1 - ξ) a n / |n|²  (free rows blended by σ)
        y = (1.0 + ws * float(wo @ sg)) * f - ((ws * (1.0 + sg)) * wo * a / gn2) @ G
    else:  # σ = 1 on every approaching obstacle: the paper's terms
        y = (1.0 + ws * float(wo.sum())) * f - ((2.0 * ws) * wo * a / gn2) @ G
    # bounds, multiplied by |n_k|: n_kᵀ y >= min(0, ξ a) - (1 - φ)/φ |f| |n_k|
    lhs = G @ y
    rhs = np.minimum(0.0, xi * a) - ((1.0 - phi) / phi * fn + BOUND_RTOL * fn) * gn
    if st.hold is not None:  # the first-order hold's floor, times |n_k| (.hold.lean_floor)
        rhs = np.maximum(rhs, st.hold.neg_rate * h)  # = hold.lean_floor(st.hold, h)
    if (lhs < rhs).any():
        return None
    return y


def lean_batch(
    st: Settings, F: FloatArray, Hh: FloatArray, G: FloatArray
) -> tuple[FloatArray, NDArray[np.bool_]]:
    """:func:`fast_batch` in the case of :func:`lean_one`, for ``K`` states (unnormalised
    rows); states it does not cover (inside, a vanishing gradient, an obstacle out of
    influence, a broken bound) are flagged ``ok = False`` for the general path.

    Same formulas as :func:`lean_one`, with ``φ ∝ 1 - ε - ξ`` (the factor ``1/(1 - ε)``
    cancels in the weights) and ``(1 - φ)/φ = ξ / (1 - ε - ξ)``.
    """
    eps = st.influence_eps
    gn2 = np.einsum("kin,kin->ki", G, G)
    hmin = _rowmin(Hh)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        xi = st.scaling.xi_fn(np.maximum(Hh, 0.0))
        om = 1.0 - xi
        d = om - eps  # = (1 - ε) φ > 0 within influence
        ok = (hmin > 0.0) & (_rowmin(gn2) > GRAD_EPS * GRAD_EPS) & (_rowmin(d) > 0.0)
        a = np.einsum("kin,kn->ki", G, F)
        w = d * (hmin[:, None] / Hh)
        wa = w * (a < 0.0)
        ws = 1.0 / np.einsum("ki->k", w)
        fn = np.sqrt(np.einsum("kn,kn->k", F, F))[:, None]
        gn = np.sqrt(gn2)
        sg = tail_weight(a / gn, fn)
        cf = 1.0 + ws * np.einsum("ki,ki->k", wa * sg, om)
        wa *= om
        wa *= a
        wa /= gn2
        wa *= 1.0 + sg
        wa *= ws[:, None]
        Y = cf[:, None] * F - np.einsum("ki,kin->kn", wa, G)
        slack = np.einsum("kin,kn->ki", G, Y)
        if st.hold is not None:  # the first-order hold's floor, times |n_k|
            hslack = slack - hold.lean_floor(st.hold, Hh)
        slack -= np.minimum(xi * a, 0.0)
        loose = xi / d
        loose *= fn
        loose += BOUND_RTOL * fn
        loose *= gn
        slack += loose  # n_kᵀ y - β_k |n_k| (>= 0: the bound holds)
        if st.hold is not None:
            np.minimum(slack, hslack, out=slack)
        ok &= _rowmin(slack) >= 0.0
    return Y, ok


def _rowmin(A: FloatArray) -> FloatArray:
    """``A.min(axis=1)`` for a ``(K, N)`` array; a loop over few columns is much faster."""
    if A.shape[1] > 16:
        return A.min(axis=1)
    out = A[:, 0].copy()
    for i in range(1, A.shape[1]):
        np.minimum(out, A[:, i], out=out)
    return out


def _complete(st: Settings, y: FloatArray, nh: FloatArray, c: FloatArray) -> FloatArray:
    """Least-distance move of the lower part onto ``n̂_L δ >= c`` (step 3)."""
    G = nh * st.lowmask if st.upper else nh
    delta, _ = complete(G[None], c[None], st.dim - len(st.upper))
    return y + delta[0] * st.lowmask if st.upper else y + delta[0]


def fast_batch(
    st: Settings, X: FloatArray, F: FloatArray, t: float, lean: bool = True,
    inv: FloatArray | None = None,
) -> FloatArray:
    """``K`` states at once; same mathematics as :func:`reference` (tested equal).

    ``inv`` (internal): the powers of two the rows of ``F`` were already scaled by
    (:data:`SCALE_LO`); ``None``: scale the rows here, as :func:`fast_one` does."""
    if inv is None:
        e = exponents(F)
        if e.any():
            Y = fast_batch(st, X, np.ldexp(F, -e[:, None]), t, lean, np.ldexp(1.0, -e))
            return unscale(Y, e)[0]
        inv = np.ones(X.shape[0])
    K, n = X.shape
    l = len(st.upper)
    oset = st.oset
    Hh, Gr, Ht = oset.evaluate_batch(X, t)
    if lean and st.lean and not st.rates:
        Y_lean, ok = lean_batch(st, F, Hh, Gr)
        if not ok.all():
            rest = np.flatnonzero(~ok)
            Y_lean[rest] = fast_batch(st, X[rest], F[rest], t, lean=False, inv=inv[rest])
        return Y_lean
    nh, gn, _ = unit_normals(oset, Gr)
    sc = st.scaling
    hp = np.maximum(Hh, 0.0)
    xi = xi_odd(sc, Hh)
    infl = xi < 1.0 - st.influence_eps
    Y = F.copy()
    # sample_time: every state keeps its floors (.hold), whether or not within influence
    rows = np.flatnonzero(infl.any(axis=1)) if st.hold is None else np.arange(K)
    if rows.size == 0:
        return Y
    if rows.size < K:
        X, F, hp, xi, nh, gn, Ht, inv = (v[rows] for v in (X, F, hp, xi, nh, gn, Ht, inv))
        infl = infl[rows]
    rt = Ht / gn * inv[:, None]
    a = np.einsum("kin,kn->ki", nh, F)
    rate = a + rt
    phi = np.where(infl, activeness(st, xi), 1.0)
    w = inverse_distance(hp, phi, infl)
    app = infl & (rate < 0.0)
    eta = sc.eta(hp)
    c = -(1.0 - xi) * rt
    if l:
        low = st.lowmask
        nL = nh * low
        gL = np.sqrt(np.einsum("kin,kin->ki", nL, nL))
        app &= gL > st.indep_tol
        gLs = np.where(app, gL, 1.0)
        q = nL / gLs[..., None]
        FL = F * low
        qf = np.einsum("kin,kn->ki", q, FL)
        z = (xi * a + c - (a - gLs * qf)) / gLs
    else:
        FL = F
        q = nh
        qf = a
        z = xi * a + c
    wa = np.where(app, w, 0.0)
    scale = np.linalg.norm(F, axis=1)[:, None] + np.abs(rt)
    wt = wa * tail_weight(rate, scale)  # the free rows' weight: ω σ
    Yb = F + np.einsum("k,kn->kn", (wt * (eta - 1.0)).sum(axis=1), FL) + np.einsum(
        "ki,kin->kn", wa * (z - qf) - wt * (eta - 1.0) * qf, q)
    moving = st.rates
    if moving:
        idx = np.broadcast_to(np.arange(hp.shape[1]), hp.shape)
        co_full = oset.velocities(t, idx, nh, rt / inv[:, None]) * inv[:, None, None]
        co = co_full * st.lowmask if l else co_full
        Pco = co - np.einsum("kin,kin->ki", q, co)[..., None] * q
        Yb += np.einsum("ki,kin->kn", wt * (1.0 - eta), Pco)
    if st.beta is not None and n - l - 1 >= 1:
        d = bias_direction_lower(st, q)
        nco = np.einsum("kin,kin->ki", nh, co_full) if moving else 0.0
        B = st.beta * (eta * a + (1.0 - eta) * nco - (xi * a + c))
        Yb += np.einsum("ki,kin->kn", wt * B, d)
    r_y = np.einsum("kin,kn->ki", nh, Yb) + rt
    beta = bound(xi, phi, rate, scale)
    if st.brake is not None:  # expanded balls with unequal gains: the certified fallback
        beta = relax(st.brake, beta, st.brake.group[None, :], hp, nh, gn, rt, X, F, inv)
    act = infl
    if st.hold is not None:  # the zero-order hold's floors (.hold); no row was dropped
        fl, _ = hold.floor(st.hold, X, F, Hh, nh, gn, rt, t, inv, BOUND_RTOL)
        beta = np.where(infl, np.maximum(beta, fl), fl)
        act = infl | (fl > -np.inf)
    viol = act & (r_y < beta - BOUND_RTOL * scale)
    ks = np.flatnonzero(viol.any(axis=1))
    if ks.size:
        Gk = nh[ks] * st.lowmask if l else nh[ks]
        ck = np.where(act[ks], beta[ks] - r_y[ks], -np.inf)
        delta, _ = complete(Gk, ck, n - l)
        Yb[ks] += delta * st.lowmask if l else delta
    Y[rows] = Yb
    return Y



# -- the paths, by name ------------------------------------------------------------------------
def _reference_path(st: Settings, X: FloatArray, F: FloatArray, t: float) -> FloatArray:
    """Adapter: :func:`reference` state by state, ``(K, n)``."""
    return np.array([reference(st, x, f, t)[0] for x, f in zip(X, F)]).reshape(X.shape)


def _one_path(st: Settings, X: FloatArray, F: FloatArray, t: float) -> FloatArray:
    """Adapter: :func:`fast_one` (as :meth:`EDSM.modulate <edsm_qp.EDSM.modulate>` calls it)."""
    return np.array([fast_one(st, x, f, t) for x, f in zip(X, F)]).reshape(X.shape)


def _one_general_path(st: Settings, X: FloatArray, F: FloatArray, t: float) -> FloatArray:
    """Adapter: :func:`fast_one` without its lean shortcut."""
    return np.array([fast_one(st, x, f, t, lean=False) for x, f in zip(X, F)]).reshape(X.shape)


def _native_one_path(st: Settings, X: FloatArray, F: FloatArray, t: float) -> FloatArray:
    """Adapter: the compiled kernel (:func:`native_kernel`) alone; NaN rows where it defers
    (or does not cover the settings)."""
    Y = np.full(X.shape, np.nan)
    nk = kernel(st)
    if not nk:
        return Y
    out = np.empty(X.shape[1])
    for k, (x, f) in enumerate(zip(X, F)):
        if nk.one(np.ascontiguousarray(x), np.ascontiguousarray(f), float(t), out):
            Y[k] = out
    return Y


def _lean_one_path(st: Settings, X: FloatArray, F: FloatArray, t: float) -> FloatArray:
    """Adapter: :func:`lean_one` alone; NaN rows where it does not apply (it declines, or the
    settings, a vanishing gradient, a state inside or ``|f|`` outside ``[SCALE_LO, SCALE_HI]``
    — :func:`fast_one` scales such a state first — exclude it)."""
    Y = np.full(X.shape, np.nan)
    if not st.lean or st.rates:
        return Y
    for k, (x, f) in enumerate(zip(X, F)):
        if exponents(f[None, :])[0]:
            continue
        h, G, _ = st.oset.evaluate_one(x, t)
        gn2 = np.einsum("ij,ij->i", G, G)
        hmin = float(h.min())
        if gn2.min() > GRAD_EPS * GRAD_EPS and hmin > 0.0:
            y = lean_one(st, f, h, G, gn2, hmin)
            if y is not None:
                Y[k] = y
    return Y


def _batch_general_path(st: Settings, X: FloatArray, F: FloatArray, t: float) -> FloatArray:
    """Adapter: :func:`fast_batch` without its lean shortcut."""
    return fast_batch(st, X, F, t, lean=False)


def _lean_batch_path(st: Settings, X: FloatArray, F: FloatArray, t: float) -> FloatArray:
    """Adapter: :func:`lean_batch` alone; NaN rows where it flags ``ok = False`` or ``|f|``
    lies outside ``[SCALE_LO, SCALE_HI]`` (:func:`fast_batch` scales such rows first)."""
    if not st.lean or st.rates:
        return np.full(X.shape, np.nan)
    Hh, Gr, _ = st.oset.evaluate_batch(X, t)
    with np.errstate(over="ignore", invalid="ignore"):  # the rows dropped below
        Y, ok = lean_batch(st, F, Hh, Gr)
    Y[~ok | (exponents(F) != 0)] = np.nan
    return Y


#: Every path of the safe rule, by name: ``(settings, X (K, n), F (K, n), t) -> (K, n)``
#: (the lean adapters give NaN rows where their shortcut does not apply).
PATHS: dict[str, Callable[[Settings, FloatArray, FloatArray, float], FloatArray]] = {
    "reference": _reference_path,
    "one": _one_path,
    "one_general": _one_general_path,
    "lean_one": _lean_one_path,
    "native_one": _native_one_path,
    "batch": fast_batch,
    "batch_general": _batch_general_path,
    "lean_batch": _lean_batch_path,
}
