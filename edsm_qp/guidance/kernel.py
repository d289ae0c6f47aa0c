"""The guidance-law kernel: proportional navigation and the EDSM avoidance law, d = 2 and 3.

Every law is a callable object ``law(snapshot) -> a`` returning the UAV normal acceleration
[m/s^2] (positive turns left) from a :class:`Snapshot` of the engagement; given a 3-D snapshot
(``(3,)`` positions) it returns the two components ``(a_1, a_2)`` along ``e_1`` (left) and
``e_2`` (up) of :func:`~edsm_qp.guidance.normal_basis` -- the same law, of which the planar one
is the d = 2 case (3-D PN: :meth:`ProportionalNavigation.nominal_3d`; 3-D EDSM and its
invariance: :meth:`EDSMGuidance.avoid`; 3-D QP: :class:`~edsm_qp.guidance.QPGuidance`).
Build them by name with :func:`~edsm_qp.guidance.make_law` (``"pn"``, ``"tpn"``,
``"pn+edsm"``, ``"tpn+edsm"``, ``"pn+edsm+qp"``, ``"pn+cbf-qp"``) or directly from the classes.

The EDSM avoidance law (MATH.md section 5, **our derivation** of the paper's Eq. (36), whose
displayed form is lost) treats each obstacle ``i`` as an expanded obstacle in the state
``(d_i, d_dot_i)``::

    Gamma_i     = k_i (d_i - R_i - alpha) + d_dot_i                 [m/s]
    Gamma_dot_i = k_i d_dot_i + b_i + g_i a = c_i + g_i a
    xi_i        = 1 - (1 + max(Gamma_i, 0) / (1 m/s))^(-tau)        (our choice of Eq. (33))
    a           = a0 + sum_{i active} (xi_i - 1) Gamma_dot0_i / g_i,  Gamma_dot0_i = c_i + g_i a0

so that, with one active obstacle and no saturation, ``Gamma_dot_i = xi_i Gamma_dot0_i``: the
EDSM modulation ``d_ddot* = xi (k d_dot + d_ddot0) - k d_dot`` of MATH.md section 4.

Scale factor (``xi_form``, **our choice**; the paper's Eq. (33) is lost, only the names of its
parameters, "safety" alpha and "sensitivity" tau, survive):

* ``"power"`` (default): ``xi = 1 - (1 + Gamma)^(-tau)``, ``Gamma`` taken as a number in m/s
  (made dimensionless by 1 m/s), ``tau`` [-].  This is the paper's own Eq. (10) family
  ``xi = 1 - Gamma_DSM^(-1/rho)`` with ``Gamma_DSM = 1 + h``, ``h = Gamma`` and ``tau = 1/rho``.
  Chosen because on the Fig. 9 set-up (``tau-sweep``) it is the form under which tau in the
  paper's range 0.1-3 behaves as the paper reports: an interior minimum of the effort with the
  shortest interception at the same tau (near 1), both ends of the range much worse, and a
  smaller tau reacting earlier (README, ``examples/fig9_tau_sweep.py``).
* ``"exp-speed"``: ``xi = 1 - exp(-tau max(Gamma, 0) / v)`` (``Gamma`` made dimensionless by the
  UAV speed ``v``), ``tau`` [-]: an interior effort minimum too (tau = 1.4 there, 0.8-3 over
  the ten variants of ``examples/xi_form_study.py``), but the shortest interception at tau = 3,
  the end of the range, in all ten.
* ``"exp"`` (the law before this choice): ``xi = 1 - exp(-tau max(Gamma, 0))``, ``tau`` [s/m];
  its least effort is at tau = 0.1 s/m, the range's lower end, in all ten variants.

Invariance (every form): ``xi(0) = 0`` and ``xi(Gamma) <= L Gamma`` for ``Gamma >= 0`` with
``L = tau`` [s/m] (power: ``xi`` is concave with ``xi'(0) = tau`` per m/s; exp: the same bound;
exp-speed: ``L = tau / v``).  Along a run with one active obstacle and no saturation,
``Gamma_dot = xi(Gamma) Gamma_dot0 >= -L Gamma |Gamma_dot0|`` while the obstacle is approached
(``Gamma_dot0 < 0``) and ``Gamma_dot = Gamma_dot0 >= 0`` otherwise, so by Gronwall
``Gamma(t) >= Gamma(t0) exp(-L int |Gamma_dot0| dt) > 0`` for bounded ``Gamma_dot0``: ``Gamma >= 0``
is invariant, hence ``d_i - R_i - alpha >= (d_i(0) - R_i - alpha) e^(-k t)``.

Several active obstacles: the corrections are summed (the paper's "sum of m parts, one per
obstacle"; **our derivation**).  Each part is exact for its own obstacle only while the others'
parts vanish; with two or more acting the realised rate is ::

    Gamma_dot_i = xi_i Gamma_dot0_i - g_i sum_{j != i} (1 - xi_j) Gamma_dot0_j / g_j

so ``Gamma_dot_i = xi_i Gamma_dot0_i`` is **not** exact and ``Gamma_i >= 0`` is **not**
guaranteed.  Obstacles on opposite sides of the heading (``g`` of opposite signs) pull the
command in opposite directions: the sum steers the UAV to the middle of the gap between them,
where the parts cancel.  That is right for a wide gap and wrong for a closed one.  Worst case
we built (``tests/test_guidance_simulation.py``): two overlapping circles (R = 10 m, centres
16 m apart) mirrored about the line of sight cancel exactly, the law flies PN's own path through
both (clearance -2 m) though each one alone is avoided; shifted 4 m off symmetry, PN alone would
clear one of them, the summed law still enters both.  ``m = 1`` (only the most critical
obstacle) gets round the shifted pair but not the mirrored one; the QP law ``"pn+edsm+qp"``
imposes every acting row at once and, where they conflict, reports the slack it needed.

**One kernel for d = 2 and d = 3.**  Every law computes in the 3-D layout: the normal
acceleration is the pair ``(a_1, a_2)`` along ``(e_1, e_2)``, each obstacle a row with the
gain pair ``g = (g_1, g_2)`` (:func:`~edsm_qp.guidance.dimensions.reference_rows`);
activeness, the EDSM sum, the QP rows and the cap are one code for both dimensions.  A planar
snapshot is the plane ``z = 0`` of the 3-D one (:func:`~edsm_qp.guidance.body_terms_2d`,
:func:`~edsm_qp.guidance.frame_2d`: ``g_2 = 0``, ``Omega = (0, 0, q_dot)``), so ``a_2`` stays
0.  What differs between the dimensions is chosen once per call from the snapshot, as a
:class:`~edsm_qp.guidance.dimensions.Dimension` record: the frame, the body kinematics, the
head-on side rule, the output (a float clipped to ``|a| <= n_max G0`` in the plane, the
``(2,)`` array scaled back radially in 3-D) and, for speed, the planar fast paths of PN and
the rows (:data:`~edsm_qp.guidance.dimensions.PATHS`: scalar
:func:`~edsm_qp.guidance.body_terms`, equal to the n-D reference).  The head-on rule (``g = 0``
exactly, ``side = "auto"``) is the one place where the planar law is not the 3-D law
restricted to the plane: the planar rule turns to the target's side of the obstacle LOS, the
3-D rule along the target LOS projected on the normal plane; they agree for an obstacle dead
ahead and differ for one exactly behind (or coincident).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from .._validate import as_real_array, real_number
from ..errors import InputError
from .dimensions import PLANAR, SPATIAL, Dimension, Row, Snapshot, dimension_of, nominal_nd
from .engagement import body_terms
from .parameters import (
    G0,
    SIDES,
    XI_FORMS,
    per_obstacle,
    positive_parameter,
    xi_weight,
)

__all__ = [
    "PLANAR",
    "SPATIAL",
    "Dimension",
    "EDSMGuidance",
    "GuidanceLaw",
    "ProportionalNavigation",
    "Row",
    "Snapshot",
]


def _gamma_then_index(row: Row) -> tuple[float, int]:
    return row[0], row[7]


class GuidanceLaw:
    """Base class of the guidance laws.

    Attributes
    ----------
    name : str
        Short name (as in :data:`~edsm_qp.guidance.LAW_NAMES`).
    n_max : float
        Overload cap [g]; the command is clipped to ``|a| <= n_max * G0``.
    a_max : float
        The cap ``n_max * G0`` [m/s^2].
    solver_failures : int
        QP calls that did not return a solved problem since :meth:`reset` (0 for closed forms).
    max_slack : float
        Largest QP slack since :meth:`reset` [m/s^2] (0 for closed forms).
    """

    name = "law"

    def __init__(self, n_max: float = 2.5) -> None:
        self.n_max = positive_parameter(n_max, "n_max", " [g]", allow_inf=True)
        self.a_max = self.n_max * G0
        self.solver_failures = 0
        self.max_slack = 0.0

    def reset(self) -> None:
        """Forget the statistics of previous runs (called by the simulation at its start)."""
        self.solver_failures = 0
        self.max_slack = 0.0

    def __call__(self, s: Snapshot) -> Any:
        """Return the commanded normal acceleration [m/s^2] (``(2,)`` in 3-D)."""
        raise NotImplementedError


class ProportionalNavigation(GuidanceLaw):
    """Proportional navigation ``a0 = N v q_dot`` (pure) or ``a0 = N V_c q_dot`` (true).

    Parameters
    ----------
    N : float
        Navigation constant [-], > 0 (3-5 is usual); default 4.
    variant : {"pure", "true"}
        Pure PN uses the UAV speed ``v``; true PN the closing speed ``V_c = -r_dot`` [m/s].
    n_max : float
        Overload cap [g]; default 2.5 (``inf`` for none).
    """

    def __init__(self, N: float = 4.0, variant: str = "pure", n_max: float = 2.5) -> None:
        super().__init__(n_max)
        self.N = positive_parameter(N, "N", " [-]")
        if variant not in ("pure", "true"):
            raise InputError(f"variant must be 'pure' or 'true', got {variant!r}")
        self.variant = variant
        self.name = "pn" if variant == "pure" else "tpn"

    def nominal(self, px: float, py: float, cs: float, sn: float, v: float,
                tp: list[float], tv: list[float]) -> float:
        """Unsaturated PN command [m/s^2] from scalar UAV state and target position/velocity."""
        r, r_dot, q_dot, _, _ = body_terms(px, py, cs, sn, v, tp[0], tp[1], tv[0], tv[1])
        if self.variant == "pure":
            return self.N * v * q_dot
        return self.N * (-r_dot) * q_dot

    def nominal_3d(self, p: list[float], f: tuple[float, ...], v: float,
                   tp: list[float], tv: list[float]) -> tuple[float, float]:
        """Unsaturated 3-D PN command ``(a_1, a_2)`` [m/s^2] (basis ``f`` of ``frame_3d``).

        Pure PN ``a = N v (Omega x v_hat)``, true PN ``a = N V_c (Omega x v_hat)`` with the LOS
        rate vector ``Omega = (r x r_dot) / |r|^2`` and ``V_c = -r_dot``; ``Omega x v_hat`` is
        normal to the velocity, with components ``(Omega . e_2, -Omega . e_1)`` (``v_hat, e_1,
        e_2`` right-handed).  In a plane ``Omega = (0, 0, q_dot)`` and this is ``(N v q_dot,
        0)``: the planar law.
        """
        return nominal_nd(self, SPATIAL, p, f, v, tp, tv)

    def __call__(self, s: Snapshot) -> Any:
        """Return the PN command clipped to the overload cap [m/s^2] (``(2,)`` in 3-D)."""
        dm = dimension_of(s)
        a1, a2 = dm.pn(self, s)
        return dm.out(self, a1, a2)


class EDSMGuidance(ProportionalNavigation):
    """PN with the EDSM obstacle-avoidance term (MATH.md section 5).

    Parameters
    ----------
    radii : sequence of float
        Safety radius ``R_i`` of every obstacle [m], > 0; fixes the obstacle count N.
    N : float
        Navigation constant of the nominal PN [-]; default 4.
    variant : {"pure", "true"}
        Nominal PN variant; default pure.
    k : float or sequence of float
        Slope ``k_i`` of the expanded surface ``Gamma_i = k_i (d - R - alpha) + d_dot`` [1/s],
        > 0; default 1.
    alpha : float or sequence of float
        Expansion (safety) parameter ``alpha`` [m], >= 0; larger gives a larger minimum
        distance.  Default 0.
    tau : float
        Sensitivity ``tau`` of the scale factor ``xi`` [-] (``xi_form="exp"``: [s/m]), > 0;
        smaller reacts earlier.  Default 1 (near the effort optimum of the ``tau-sweep``
        scenario).
    xi_form : {"power", "exp-speed", "exp"}
        Form of ``xi(Gamma)`` **[our choice]** (module docstring): ``"power"`` (default)
        ``1 - (1 + Gamma)^(-tau)`` with ``Gamma`` in m/s; ``"exp-speed"``
        ``1 - exp(-tau Gamma / v)``; ``"exp"`` ``1 - exp(-tau Gamma)``, ``tau`` in s/m (the
        form used before; its effort optimum lies below tau = 0.1 s/m).
    influence_eps : float
        An obstacle acts only while ``1 - xi > influence_eps`` [-], in [0, 1); default 1e-6
        (the core EDSM's "within influence" rule).  It matters for the power form, whose
        ``1 - xi`` decays only like ``Gamma^(-tau)``: without it an obstacle 10^6 m away would
        still bend the command.
    m : int or None
        Number of obstacles used: the ``m`` approaching obstacles with the smallest ``Gamma_i``
        (ties by index) **[our choice of "nearest"]**; ``None`` (default) uses every
        approaching obstacle.
    g_min : float
        Smallest ``|g_i|`` used in the division [-], in (0, 1]; default 0.05.  Where
        ``|g_i| < g_min`` (flying almost straight at the centre) ``g_min`` is used with the
        sign given by ``side`` **[our choice]**.
    side : {"auto", "left", "right"}
        Side rule for ``|g_i| < g_min``: ``"auto"`` (default) keeps the sign of ``g_i``
        (obstacle right of the heading: turn left) and, for ``g_i == 0`` exactly, turns to the
        side of the target LOS (left if that is also exactly aligned); ``"left"``/``"right"``
        always turn that way.  In 3-D (``g_i`` a vector): ``"auto"`` keeps the direction of
        ``g_i`` and, for ``g_i = 0`` exactly, turns towards the target LOS projected on the
        plane normal to the velocity; ``"left"`` / ``"right"`` use ``+-e_1``.
    n_max : float
        Overload cap [g]; default 2.5 (``inf`` for none).  In 3-D it caps ``|a|`` (radial
        saturation of the two components).

    Notes
    -----
    Tail effect: only obstacles with ``Gamma_dot0_i < 0`` (approaching under the nominal
    command) and within influence act.  An obstacle already entered (``Gamma_i < 0``) gets
    ``xi_i = 0``: the law then holds ``Gamma_i`` instead of driving it back.
    """


    def __init__(
        self,
        radii: Sequence[float],
        N: float = 4.0,
        variant: str = "pure",
        k: float | Sequence[float] = 1.0,
        alpha: float | Sequence[float] = 0.0,
        tau: float = 1.0,
        m: int | None = None,
        g_min: float = 0.05,
        side: str = "auto",
        n_max: float = 2.5,
        xi_form: str = "power",
        influence_eps: float = 1e-6,
    ) -> None:
        super().__init__(N=N, variant=variant, n_max=n_max)
        r = np.atleast_1d(as_real_array(radii, "radii", "numbers > 0 [m]"))
        if r.ndim != 1 or not np.all(np.isfinite(r)) or np.any(r <= 0):
            raise InputError(f"radii must be finite numbers > 0 [m], got {radii!r}")
        n = r.shape[0]
        self.n_obstacles = n
        self.radii = tuple(float(x) for x in r)
        self.k = per_obstacle(k, n, "k", " [1/s]", 0.0, True)
        self.alpha = per_obstacle(alpha, n, "alpha", " [m]", 0.0, False)
        if xi_form not in XI_FORMS:
            raise InputError(f"xi_form must be one of {XI_FORMS}, got {xi_form!r}")
        self.xi_form = xi_form
        eps = real_number(influence_eps, "influence_eps", " [-]")
        if not (0.0 <= eps < 1.0):
            raise InputError(f"influence_eps must lie in [0, 1) [-], got {influence_eps!r}")
        self.influence_eps = eps
        self.tau = positive_parameter(tau, "tau", " [s/m]" if xi_form == "exp" else " [-]")
        self._omx = xi_weight(xi_form, self.tau)
        if m is not None:
            if isinstance(m, bool) or not isinstance(m, (int, np.integer)) or m < 1:
                raise InputError(f"m must be a positive integer or None, got {m!r}")
            m = int(m)
        self.m = m
        g_min = real_number(g_min, "g_min", " [-]")
        if not (0.0 < g_min <= 1.0):
            raise InputError(f"g_min must be in (0, 1] [-], got {g_min!r}")
        self.g_min = g_min
        if side not in SIDES:
            raise InputError(f"side must be one of {SIDES}, got {side!r}")
        self.side = side
        self.name = "pn+edsm-sum" if variant == "pure" else "tpn+edsm-sum"
        self._rk = tuple(ki * (ri + ai)
                         for ki, ri, ai in zip(self.k, self.radii, self.alpha, strict=True))

    def one_minus_xi(self, gamma: float, speed: float) -> float:
        """``1 - xi(Gamma)`` for ``Gamma`` [m/s] (clamped at 0) and UAV speed [m/s]
        (:func:`~edsm_qp.guidance.parameters.xi_weight`)."""
        return self._omx(gamma, speed)

    def xi(self, gamma: float, speed: float) -> float:
        """Scale factor ``xi(Gamma)`` [-] in [0, 1) (module docstring; ``Gamma`` [m/s])."""
        return 1.0 - self._omx(gamma, speed)


    def weak_gain_direction(self, g1: float, g2: float, gn: float,
                            head_on: Callable[..., tuple[float, float]], p: list[float],
                            f: Sequence[float] | None, tp: list[float],
                            op: list[float]) -> tuple[float, float]:
        """Correction direction ``u`` for an obstacle with ``|g| = gn < g_min`` **[our
        choice]**: ``side="left"`` / ``"right"`` use ``+e_1`` / ``-e_1``; ``"auto"`` keeps the
        direction of ``g`` (away from the obstacle) and, for ``g == 0`` exactly (head-on), the
        dimension's ``head_on`` rule (module docstring)."""
        side = self.side
        if side == "left":
            return 1.0, 0.0
        if side == "right":
            return -1.0, 0.0
        if gn > 0.0:
            return g1 / gn, g2 / gn
        return head_on(p, f, tp, op)

    def obstacle_rows(self, s: Snapshot) -> tuple[Dimension, tuple[float, float], list[Row]]:
        """The snapshot's :class:`Dimension`, nominal command ``a0 = (a_1, a_2)`` and obstacle
        rows (layout: :func:`~edsm_qp.guidance.dimensions.reference_rows`) as the law computes
        them.

        Raises
        ------
        ShapeError
            The obstacle arrays are not ``(n_obstacles, d)``.
        """
        dm = dimension_of(s)
        a0, rows = dm.rows(self, s)
        return dm, a0, rows

    def active(self, rows: list[Row], speed: float) -> list[Row]:
        """Rows of the acting obstacles with ``1 - xi`` appended.

        Acting: approaching under the nominal command (``Gamma_dot0 = c + g . a0 < 0``) and
        within influence (``1 - xi > influence_eps``), then the ``m`` with the smallest
        ``Gamma`` (ties by index).
        """
        omx = self._omx
        eps = self.influence_eps
        act = []
        for row in rows:
            if row[8] < 0.0:
                w = omx(row[0], speed)
                if w > eps:
                    act.append(row + (w,))
        m = self.m
        if m is not None and len(act) > m:
            act.sort(key=_gamma_then_index)
            del act[m:]
        return act

    def avoid(self, a0: tuple[float, float], acting: list[Row]) -> tuple[float, float]:
        """Unsaturated EDSM command ``a0 + sum (xi_i - 1) Gamma_dot0_i u_i / g_eff_i``.

        Invariance (one active obstacle, no saturation, ``|g| >= g_min``): with
        ``u = g / |g|``, ``g . (a - a0) = -(1 - xi) Gamma_dot0``, so ``Gamma_dot = c + g . a =
        xi(Gamma) Gamma_dot0`` exactly, in the plane as in 3-D, and the Gronwall argument of
        the module docstring keeps ``Gamma = k (d - R - alpha) + d_dot`` from crossing zero:
        while the obstacle is approached ``Gamma_dot >= -L Gamma |Gamma_dot0|`` (``xi(Gamma) <=
        L Gamma``, ``xi(0) = 0``), so ``Gamma`` can decay towards 0 but never reach it.  With
        ``|g| < g_min`` the correction is ``|g| / g_min`` times too weak along ``g`` and the
        argument does not hold.
        """
        a1, a2 = a0
        for _, _, _, _, u1, u2, ge, _, gd0, w in acting:
            corr = w * gd0
            a1 -= corr * u1 / ge
            a2 -= corr * u2 / ge
        return a1, a2

    def __call__(self, s: Snapshot) -> Any:
        """Return the EDSM avoidance command clipped to the overload cap [m/s^2] (``(2,)`` in
        3-D)."""
        dm = dimension_of(s)
        a0, rows = dm.rows(self, s)
        a1, a2 = self.avoid(a0, self.active(rows, s.speed))
        return dm.out(self, a1, a2)
