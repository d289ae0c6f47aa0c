r"""The safe multi-obstacle EDSM guidance law (``"pn+edsm"``, the default): docs/mathematics.rst
§5b (Many obstacles: the safe guidance law).

The summed law (``"pn+edsm-sum"``, :class:`~edsm_qp.guidance.EDSMGuidance`) is exact for one
acting obstacle only.  This law carries over the structure of the DS field's safe rule
(:mod:`edsm_qp.modulation.safe`) to the guidance law, **[our design]**, in four steps, the
same code for d = 2 and d = 3 (the normal acceleration ``a`` has ``d - 1`` components):

0. **Bundles.** Two obstacles whose safety circles (spheres) come closer than ``bundle_gap``
   [m] (default ``2 max(alpha) + v / min(k)``: a gap the barrier below cannot be flown
   through, see *feasibility*) while both are *candidates* (``Gamma_i / k_i < v
   bundle_horizon``) are linked; a link is kept for the rest of the engagement (until
   :meth:`reset`) **[our choice]**, so a group never splits and re-forms.  Every connected
   group of linked obstacles is replaced by one *bundle*: the circle (sphere) about the
   radius-weighted mean ``C`` of the members' centres with radius ``R_B = max_j (|c_j - C| +
   R_j)`` -- it contains every member, so keeping the bundle's barrier keeps every member's --
   moving with the weighted mean velocity and acceleration, its radius rate ``R_B_dot``
   taken into ``d_dot`` (``R_B_ddot`` neglected: zero for static and rigidly moving groups).
   The law then goes round the group on one side instead of into the gap.
1. **Terms.** For every row ``i`` (obstacle or bundle) within influence (``1 - xi_i >
   influence_eps``) the single-obstacle EDSM command ``a_i = a0 - (1 - xi_i) Gamma_dot0_i u_i /
   g_eff_i`` when approached (``Gamma_dot0_i < 0``), ``a_i = a0`` otherwise (the tail effect).
   Where ``|g_i| < g_min`` the correction direction ``u_i`` chosen on entering that zone is
   kept while the row stays in it **[our choice]**: the side never flips back and forth.
   *Urgency* **[our choice]**: ``xi_i`` and the activeness are evaluated at ``Gamma_hat_i =
   Gamma_i / (1 + max(0, -c_i) / (max(|g_i|, 0.5) a_max))``, where ``-c_i / |g_i|`` is the
   acceleration that holds ``Gamma_i`` constant: a row that needs a large share of the cap
   acts earlier (``0 <= Gamma_hat <= Gamma``, so the theorem below is unchanged).  With
   ``urgency=False``, one obstacle and the cap not binding, the law is the summed law.
2. **Blend.** ``a_b = sum_i omega_i a_i`` with ``omega_i`` proportional to ``phi_i /
   Gamma_i``, ``phi_i = (1 - xi_i - eps) / (1 - eps)`` the activeness (0 at the influence
   boundary, 1 on ``Gamma_i = 0``).  One row within influence: ``a_b`` is the single-obstacle
   law exactly.
3. **Completion.** Every row within influence has the rate bound

   .. math:: \dot\Gamma_i = c_i + g_i^\top a \ \ge\ \beta_i
             = \min(0,\ \xi_i \dot\Gamma_i^0) - \kappa_i, \qquad
             \kappa_i = \frac{1 - \varphi_i}{\varphi_i}\,(|c_i| + |g_i|\,|a^0|),

   and the command is the point nearest ``a_b`` that meets every bound and the cap ``|a| <=
   n_max G0`` (a least-distance problem in ``d - 1 <= 2`` unknowns, solved exactly: an
   interval in the plane, a disc cut by half-planes in 3-D).  ``kappa_i -> inf`` at the
   influence boundary, so a row enters without a jump.

**Theorem (no entry).**  Wherever the completion is feasible (``diagnostics.feasible``), every
row within influence has ``Gamma_dot_i >= beta_i >= -C Gamma_i`` near ``Gamma_i = 0`` with ``C``
bounded on compact sets (``xi(Gamma) <= L Gamma`` and ``(1 - phi)/phi = xi / (1 - eps - xi) =
O(Gamma)``), and rows out of influence have ``Gamma_i >= Gamma_eps > 0``; so no ``Gamma_i``
crosses zero (comparison lemma: ``Gamma_i(t) >= Gamma_i(0) e^{-C t}``), and ``Gamma_i >= 0``
gives ``d_i - R_i >= min(alpha_i, d_i(0) - R_i) > 0``.  A bundle's barrier bounds its
members'.  This holds exactly in continuous time with the command applied continuously; the
zero-order hold at the control rate and the neglected ``R_B_ddot`` of a deforming bundle are
not covered (measured: ``tests/test_guidance_safe.py``).

**Feasibility (a constant-speed vehicle cannot stop).**  The bounds are jointly feasible at a
state iff the interval (disc) of step 3 is not empty.  Sufficient: (i) one row binding, with
``|g_i| a_max >= beta_i - c_i`` -- the cap condition of the single-obstacle law, which holds
along the approach if the row is entered with ``Gamma_i`` large enough to turn (a head-on row,
``g_i = 0``, cannot be served at all, whence the ``g_min`` term that turns early); (ii) rows
whose gains lie in one open half-plane of the normal plane (all obstacles on one side:
``a = t u`` with ``g_i^T u > 0`` meets every bound for ``t`` large, the cap allowing).  Two rows
on opposite sides (``g_i^T g_j < 0``) conflict when both bind: between two obstacles whose gap
``w`` is narrower than ``2 alpha + v / k`` the UAV, flying through the middle, has ``Gamma < 0``
on both sides before it reaches the gap (``d - R - alpha < |d_dot| / k``) -- such gaps are
closed for this barrier, and bundling makes them one obstacle.  Where no command meets every
bound (the interval is empty, or the cap cuts it off) the law returns the command of least
worst violation (the middle of the conflicting bounds, clipped to the cap) and sets
``diagnostics.feasible = False``; :attr:`SafeEDSMGuidance.infeasible_calls` counts such calls.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._validate import real_number
from ..errors import InputError
from .dimensions import Dimension, Row, Snapshot
from .kernel import EDSMGuidance
from .qp_guidance import _forwarding_signature

__all__ = ["GuidanceDiagnostics", "SafeEDSMGuidance"]

#: relative tolerance of the bound check, in units of the row's scale ``|c| + |g| |a0|``
BOUND_RTOL = 1e-9
#: smallest gain |g| used in the urgency factor of ``Gamma`` (module docstring, step 1) [-]
URGENCY_FLOOR = 0.5
#: links are looked for at most once per this much engagement time [s] (the snapshot's ``t``;
#: every call if time goes backwards: a new engagement should call :meth:`reset`)
LINK_PERIOD = 0.1
#: time over which a new bundle's row replaces its members' rows [s]
FADE_TIME = 1.0
#: floor of ``Gamma`` in the blend weights ``phi / Gamma`` [m/s] (a row on or inside its
#: barrier gets the largest weight)
GAMMA_FLOOR = 1e-9


@dataclass(frozen=True)
class GuidanceDiagnostics:
    """What the safe law did on its last call.

    Attributes
    ----------
    feasible : bool
        The command meets every row's rate bound and the cap (the theorem's condition).
    completed : bool
        The blend broke a bound and the completion moved it.
    bundles : tuple of tuple of int
        Obstacle indices of every bundle (groups of linked obstacles flown round as one).
    worst_violation : float
        Largest shortfall ``beta_i - Gamma_dot_i`` of the command [m/s^2] (0 when feasible).
    """

    feasible: bool = True
    completed: bool = False
    bundles: tuple[tuple[int, ...], ...] = ()
    worst_violation: float = 0.0


_NONE = GuidanceDiagnostics()


def _interval(ab: float, bounds: list[tuple[float, float, float, float]],
              am: float) -> tuple[float, bool]:
    """Planar completion: the point of ``{g a >= l} ∩ [-am, am]`` nearest ``ab``; else the middle
    of the conflicting bounds clipped to the cap, with ``False``."""
    lo = -math.inf
    hi = math.inf
    slack = 0.0  # the check's tolerance on lo <= hi, in acceleration units
    ok = True
    for g1, _, low, tol in bounds:
        if g1 > 0.0:
            x = low / g1
            if x > lo:
                lo = x
            slack = max(slack, tol / g1)
        elif g1 < 0.0:
            x = low / g1
            if x < hi:
                hi = x
            slack = max(slack, -tol / g1)
        elif low > tol:
            ok = False
    if ok and lo <= hi + 2.0 * slack and lo <= am and hi >= -am:
        if lo > hi:  # equal to round-off
            lo = hi = 0.5 * (lo + hi)
        lo = max(lo, -am)
        hi = min(hi, am)
        return (lo if ab < lo else (hi if ab > hi else ab)), True
    if lo > hi:  # the bounds conflict: the middle (least worst violation in the gains' units)
        a = 0.5 * (lo + hi)
    else:
        a = lo if ab < lo else (hi if ab > hi else ab)
    return (am if a > am else (-am if a < -am else a)), False


def _meets(x1: float, x2: float, bounds: list[tuple[float, float, float, float]],
           am2: float) -> bool:
    if x1 * x1 + x2 * x2 > am2:
        return False
    for g1, g2, low, tol in bounds:
        if g1 * x1 + g2 * x2 < low - 2.0 * tol:
            return False
    return True


def _disc(b1: float, b2: float, bounds: list[tuple[float, float, float, float]],
          am: float) -> tuple[float, float, bool]:
    """3-D completion: the point of ``{g . a >= l} ∩ {|a| <= am}`` nearest ``b`` (exact: the
    optimum has at most two active constraints, every candidate is tried); else the least
    worst violation clipped to the cap, with ``False``."""
    am2 = am * am * (1.0 + 1e-12) if math.isfinite(am) else math.inf
    cands: list[tuple[float, float]] = [(b1, b2)]
    lines = []
    for g1, g2, low, _tol in bounds:
        gg = g1 * g1 + g2 * g2
        if gg > 0.0:
            lines.append((g1, g2, low, gg))
            t = (low - g1 * b1 - g2 * b2) / gg
            if t > 0.0:
                cands.append((b1 + t * g1, b2 + t * g2))
    nl = len(lines)
    for i in range(nl):
        g1, g2, l1, _ = lines[i]
        for j in range(i + 1, nl):
            h1, h2, l2, _ = lines[j]
            det = g1 * h2 - g2 * h1
            if det != 0.0:
                cands.append(((l1 * h2 - g2 * l2) / det, (g1 * l2 - l1 * h1) / det))
    if math.isfinite(am):
        nb = math.hypot(b1, b2)
        if nb > am:
            cands.append((b1 / nb * am, b2 / nb * am))
        for g1, g2, low, gg in lines:  # line ∩ circle
            gn = math.sqrt(gg)
            off = low / gn
            if abs(off) <= am:
                n1, n2 = g1 / gn, g2 / gn
                s = math.sqrt(max(am * am - off * off, 0.0))
                cands.append((off * n1 - s * n2, off * n2 + s * n1))
                cands.append((off * n1 + s * n2, off * n2 - s * n1))
    best = None
    bd = math.inf
    for x1, x2 in cands:
        dd = (x1 - b1) ** 2 + (x2 - b2) ** 2
        if dd < bd and _meets(x1, x2, bounds, am2):
            best, bd = (x1, x2), dd
    if best is not None:
        return best[0], best[1], True
    # no command meets every bound: the candidate of least worst violation, capped
    worst_best = math.inf
    pick = (b1, b2)
    for x1, x2 in cands:
        w = max((low - g1 * x1 - g2 * x2) / math.sqrt(g1 * g1 + g2 * g2 or 1.0)
                for g1, g2, low, _ in bounds)
        if w < worst_best:
            worst_best, pick = w, (x1, x2)
    x1, x2 = pick
    n = math.hypot(x1, x2)
    if n > am:
        x1, x2 = x1 / n * am, x2 / n * am
    return x1, x2, False


class SafeEDSMGuidance(EDSMGuidance):
    """The safe multi-obstacle EDSM guidance law (module docstring; ``"pn+edsm"``).

    Parameters
    ----------
    radii, N, variant, k, alpha, tau, g_min, side, n_max, xi_form, influence_eps
        As for :class:`~edsm_qp.guidance.EDSMGuidance` (there is no ``m``: every obstacle
        within influence has its own term and rate bound).
    bundle_gap : float or None
        Gap [m] between two safety circles (spheres) below which the two obstacles are bundled
        (flown round as one); ``None`` (default) uses ``2 max(alpha_i, alpha_j) + v /
        min(k_i, k_j)`` with the UAV speed ``v`` (the gap the barrier cannot fly through:
        module docstring).  ``0`` bundles only overlapping or touching obstacles.
    urgency : bool
        Evaluate ``xi`` and the activeness at ``Gamma_hat = Gamma / (1 + max(0, -c) / (max(|g|,
        0.5) a_max))`` instead of ``Gamma`` (default True; module docstring, step 1): a row
        that needs much of the cap to hold ``Gamma`` acts earlier.  False: with one obstacle
        and the cap not binding, the law is the summed law exactly.
    bundle_horizon : float
        Obstacles are linked only while both are candidates, ``Gamma_i / k_i < v
        bundle_horizon`` [s] (default 5 s: far enough ahead that a bundle forms, and fades in,
        before it acts).

    Attributes
    ----------
    diagnostics : GuidanceDiagnostics
        What the last call did (``feasible``, ``completed``, ``bundles``).
    infeasible_calls : int
        Calls since :meth:`reset` at which no command met every bound.
    completed_calls : int
        Calls since :meth:`reset` at which the completion moved the blend.
    """

    def __init__(
        self,
        radii: Sequence[float],
        *,
        bundle_gap: float | None = None,
        bundle_horizon: float = 5.0,
        urgency: bool = True,
        blend: str = "sum",
        **params: Any,
    ) -> None:
        if "m" in params:
            raise InputError(f"the safe law has no m (every obstacle within influence has its "
                             f"own term and bound), got m={params['m']!r}; use 'pn+edsm-sum'")
        super().__init__(radii, **params)
        if bundle_gap is not None:
            bundle_gap = real_number(bundle_gap, "bundle_gap", " [m]")
            if not (math.isfinite(bundle_gap) and bundle_gap >= 0.0):
                raise InputError(f"bundle_gap must be a finite number >= 0 [m] or None, got "
                                 f"{bundle_gap!r}")
        self.bundle_gap = bundle_gap
        bh = real_number(bundle_horizon, "bundle_horizon", " [s]")
        if not (math.isfinite(bh) and bh > 0.0):
            raise InputError(f"bundle_horizon must be a finite number > 0 [s], got "
                             f"{bundle_horizon!r}")
        self.bundle_horizon = bh
        if not isinstance(urgency, (bool, np.bool_)):
            raise InputError(f"urgency must be True or False, got {urgency!r}")
        self.urgency = bool(urgency)
        if blend not in ("sum", "mean"):
            raise InputError(f"blend must be 'sum' or 'mean', got {blend!r}")
        self.blend = blend
        self.name = "pn+edsm" if self.variant == "pure" else "tpn+edsm"
        self._links: set[tuple[int, int]] = set()
        self._refused: set[tuple[int, int]] = set()
        self._sides: dict[int, tuple[float, float]] = {}
        self._born: dict[tuple[int, ...], float] = {}
        self._group_cache: list[list[int]] | None = None
        self._next_link = -math.inf
        self._P: list[list[float]] = []
        self._P_t: Snapshot | None = None
        self.diagnostics = _NONE
        self.infeasible_calls = 0
        self.completed_calls = 0

    def reset(self) -> None:
        """Forget links, kept sides and statistics (called by the simulation at its start)."""
        super().reset()
        self._links = set()
        self._refused = set()
        self._sides = {}
        self._born = {}
        self._group_cache = None
        self._next_link = -math.inf
        self.diagnostics = _NONE
        self.infeasible_calls = 0
        self.completed_calls = 0

    # -- step 0: bundles ----------------------------------------------------------------------
    def _link(self, dm: Dimension, s: Snapshot, a0: tuple[float, float],
              rows: list[Row]) -> None:
        """Add the links of this call: candidates closer than the bundle gap, where the merged
        bundle would still lie ahead (``Gamma_B >= 2 k_B v * 1 s``) and leave the target out; a
        pair refused for either reason is not tried again (it only gets closer)."""
        if s.t < self._next_link:
            return
        self._next_link = s.t + LINK_PERIOD
        v = s.speed
        L = v * self.bundle_horizon
        ks = self.k
        cand = [r[7] for r in rows if r[0] < ks[r[7]] * L]
        if len(cand) < 2:
            return
        self._P_t = s
        P = self._P = s.obstacle_pos.tolist()
        R = self.radii
        al = self.alpha
        bg = self.bundle_gap
        links = self._links
        refused = self._refused
        tp = s.target_pos.tolist()
        for x, i in enumerate(cand):
            pi = P[i]
            for j in cand[x + 1:]:
                if (i, j) in links or (i, j) in refused:
                    continue
                lim = (bg if bg is not None else
                       2.0 * max(al[i], al[j]) + v / min(ks[i], ks[j])) + R[i] + R[j]
                pj = P[j]
                dx = pi[0] - pj[0]
                dy = pi[1] - pj[1]
                d2 = dx * dx + dy * dy
                if len(pi) == 3:
                    dz = pi[2] - pj[2]
                    d2 += dz * dz
                if d2 >= lim * lim:
                    continue
                links.add((i, j))
                self._group_cache = None
                members = next(g for g in self._groups() if i in g)
                row, C, rb = self._bundle_geometry(dm, s, a0, members, 0)
                kb = min(ks[q] for q in members)
                if row[0] < 2.0 * kb * v or math.dist(C, tp) <= rb + max(al[q] for q in members):
                    links.discard((i, j))
                    refused.add((i, j))
                    self._group_cache = None

    def _groups(self) -> list[list[int]]:
        """Connected groups (of two or more) of the linked obstacles, sorted (cached until a
        link is added)."""
        if self._group_cache is not None:
            return self._group_cache
        parent: dict[int, int] = {}

        def find(x: int) -> int:
            while parent.get(x, x) != x:
                x = parent[x]
            return x

        for i, j in self._links:
            ri, rj = find(i), find(j)
            if ri != rj:
                parent[max(ri, rj)] = min(ri, rj)
        groups: dict[int, list[int]] = {}
        for x in {i for pair in self._links for i in pair}:
            groups.setdefault(find(x), []).append(x)
        self._group_cache = sorted(sorted(g) for g in groups.values())
        return self._group_cache

    def _bundle_geometry(self, dm: Dimension, s: Snapshot, a0: tuple[float, float],
                         members: list[int], key: int) -> tuple[Row, list[float], float]:
        """The row of a bundle (module docstring, step 0), its centre and radius [m]."""
        P = self._P if self._P_t is s else s.obstacle_pos.tolist()
        V = s.obstacle_vel.tolist()
        A = s.obstacle_acc.tolist()
        d = dm.d
        R = self.radii
        wsum = 0.0
        C = [0.0] * d
        VC = [0.0] * d
        AC = [0.0] * d
        for j in members:
            r = R[j]
            wsum += r
            pj, vj, aj = P[j], V[j], A[j]
            for q in range(d):
                C[q] += r * pj[q]
                VC[q] += r * vj[q]
                AC[q] += r * aj[q]
        inv = 1.0 / wsum
        for q in range(d):
            C[q] *= inv
            VC[q] *= inv
            AC[q] *= inv
        rb = -math.inf
        rb_dot = 0.0
        for j in members:
            off = [P[j][q] - C[q] for q in range(d)]
            dist = math.sqrt(sum(o * o for o in off))
            if dist + R[j] > rb:
                rb = dist + R[j]
                rb_dot = (sum(o * (V[j][q] - VC[q]) for q, o in enumerate(off)) / dist
                          if dist > 0.0 else 0.0)
        kb = min(self.k[j] for j in members)
        ab = max(self.alpha[j] for j in members)
        p = s.uav_pos.tolist()
        f = dm.frame(s.heading, s.flight_path)
        dist, dd, _, _, _, b, g1, g2 = dm.terms(p, f, s.speed, C, VC, AC)
        dd -= rb_dot
        gam = kb * (dist - rb - ab) + dd
        c = kb * dd + b
        gd0 = c + g1 * a0[0] + g2 * a0[1]
        gn = math.hypot(g1, g2)
        if gn >= self.g_min:
            return (gam, c, g1, g2, g1 / gn, g2 / gn, gn, key, gd0), C, rb
        u1, u2 = self.weak_gain_direction(g1, g2, gn, dm.head_on, p, f,
                                          s.target_pos.tolist(), C)
        return (gam, c, g1, g2, u1, u2, self.g_min, key, gd0), C, rb

    def bundled_rows(self, s: Snapshot) -> tuple[Dimension, tuple[float, float], list[Row],
                                                 tuple[tuple[int, ...], ...]]:
        """The snapshot's dimension, nominal command, rows after bundling (a bundle's row has
        index ``-1 - min(members)``) with a fade weight appended, and the bundles (updates the
        kept links).

        A bundle fades in over :data:`FADE_TIME` from its formation: its row has fade
        ``lambda`` rising from 0 to 1, its members' rows ``1 - lambda`` (module docstring,
        step 0), so the command does not jump when a bundle forms.
        """
        dm, a0, rows = self.obstacle_rows(s)
        if self.n_obstacles < 2:
            return dm, a0, [r + (1.0,) for r in rows], ()
        self._link(dm, s, a0, rows)
        if not self._links:
            return dm, a0, [r + (1.0,) for r in rows], ()
        groups = self._groups()
        born = self._born
        t = s.t
        fade: dict[int, float] = {}
        out: list[Row] = []
        for g in groups:
            key = tuple(g)
            t0 = born.setdefault(key, t)
            lam = min(max((t - t0) / FADE_TIME, 0.0), 1.0)
            for j in g:
                fade[j] = 1.0 - lam
            if lam > 0.0:
                out.append(self._bundle_geometry(dm, s, a0, g, -1 - g[0])[0] + (lam,))
        for r in rows:
            fr = fade.get(r[7], 1.0)
            if fr > 0.0:
                out.append(r + (fr,))
        return dm, a0, out, tuple(tuple(g) for g in groups)

    # -- steps 1-3 ----------------------------------------------------------------------------
    def command(self, s: Snapshot) -> tuple[Dimension, float, float]:
        """The unclipped safe command ``(a_1, a_2)`` [m/s^2] (sets :attr:`diagnostics`)."""
        dm, a0, rows, bundles = self.bundled_rows(s)
        a01, a02 = a0
        v = s.speed
        omx = self._omx
        eps = self.influence_eps
        g_min = self.g_min
        sides = self._sides
        n0 = math.hypot(a01, a02)
        am = self.a_max
        urgent = self.urgency
        mean = self.blend == "mean"
        wsum = 0.0
        d1 = d2 = 0.0
        bounds: list[tuple[float, float, float, float]] = []
        for gam, c, g1, g2, u1, u2, _ge, key, gd0, fade in rows:
            gn = math.hypot(g1, g2)
            if urgent and c < 0.0 and gam > 0.0:  # urgency: the cap share needed to hold Gamma
                gam_hat = gam / (1.0 - c / ((gn if gn > URGENCY_FLOOR else URGENCY_FLOOR) * am))
            else:
                gam_hat = gam
            w = omx(gam_hat, v)
            kept = sides.get(key)
            if gd0 >= 0.0:  # not approached: the term is zero, the side is free again
                if kept is not None:
                    del sides[key]
                m1 = m2 = 0.0
            elif gn < g_min:  # weak gain: the side chosen on entry is kept
                if kept is None:
                    kept = sides[key] = (u1, u2)
                m1 = kept[0] / g_min
                m2 = kept[1] / g_min
            else:
                if kept is not None:
                    del sides[key]
                m1 = g1 / (gn * gn)
                m2 = g2 / (gn * gn)
            if w <= eps:
                continue
            phi = (w - eps) / (1.0 - eps)
            scale = abs(c) + gn * n0
            beta = ((1.0 - w) * gd0 if gd0 < 0.0 else 0.0) - (1.0 - phi) / (phi * fade) * scale
            low = beta - c
            if low > -gn * am:  # else implied by the cap: |g . a| <= |g| a_max
                bounds.append((g1, g2, low, BOUND_RTOL * scale))
            om = (fade * phi / (gam_hat if gam_hat > GAMMA_FLOOR else GAMMA_FLOOR)
                  if mean else fade)
            wsum += om
            if gd0 < 0.0:
                corr = om * w * gd0
                d1 -= corr * m1
                d2 -= corr * m2
        if self.blend == "mean" and wsum > 0.0:
            b1 = a01 + d1 / wsum
            b2 = a02 + d2 / wsum
        else:
            b1, b2 = a01 + d1, a02 + d2
        ok = b1 * b1 + b2 * b2 <= am * am * (1.0 + 1e-12)
        if ok:
            for g1, g2, low, tol in bounds:
                if g1 * b1 + g2 * b2 < low - tol:
                    ok = False
                    break
        if ok:
            self.diagnostics = (GuidanceDiagnostics(bundles=bundles) if bundles else _NONE)
            return dm, b1, b2
        self.completed_calls += 1
        if dm.d == 2:
            x1, feasible = _interval(b1, bounds, am)
            x2 = 0.0
        else:
            x1, x2, feasible = _disc(b1, b2, bounds, am)
        worst = 0.0
        if not feasible:
            self.infeasible_calls += 1
            worst = max([low - g1 * x1 - g2 * x2 for g1, g2, low, _ in bounds] + [0.0])
        self.diagnostics = GuidanceDiagnostics(feasible=feasible, completed=True,
                                               bundles=bundles, worst_violation=worst)
        return dm, x1, x2

    def __call__(self, s: Snapshot) -> Any:
        """Return the safe command clipped to the overload cap [m/s^2] (``(2,)`` in 3-D)."""
        dm, a1, a2 = self.command(s)
        return dm.out(self, a1, a2)


SafeEDSMGuidance.__init__.__signature__ = _forwarding_signature(  # type: ignore[attr-defined]
    SafeEDSMGuidance.__init__, EDSMGuidance.__init__, drop=("m",))
