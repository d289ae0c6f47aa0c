"""Guidance laws: proportional navigation, the EDSM avoidance law and two QP safety filters.

Every law is a callable object ``law(snapshot) -> a`` returning the UAV normal acceleration
[m/s^2] (positive turns left) from a :class:`Snapshot` of the engagement; given a 3-D snapshot
(``(3,)`` positions) it returns the two components ``(a_1, a_2)`` along ``e_1`` (left) and
``e_2`` (up) of :func:`~edsm_qp.guidance.normal_basis` -- the same law, of which the planar one
is the d = 2 case (3-D PN: :meth:`ProportionalNavigation.nominal_3d`; 3-D EDSM and its
invariance: ``EDSMGuidance._avoid_3d``; 3-D QP: :class:`QPGuidance`).  Build them by name
with :func:`make_law` (``"pn"``, ``"tpn"``, ``"pn+edsm"``, ``"tpn+edsm"``, ``"pn+edsm+qp"``,
``"pn+cbf-qp"``) or directly from the classes.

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
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from .._validate import as_real_array, real_number
from ..errors import InputError, NonFiniteError, ShapeError
from .engagement import body_terms, body_terms_3d, frame_3d

if TYPE_CHECKING:
    from .scenarios import GuidanceScenario

__all__ = [
    "G0",
    "LAW_NAMES",
    "XI_FORMS",
    "EDSMGuidance",
    "GuidanceLaw",
    "ProportionalNavigation",
    "QPGuidance",
    "Snapshot",
    "law_parameters",
    "make_law",
]

#: standard gravity [m/s^2], the unit of overload ("g")
G0 = 9.80665

#: names accepted by :func:`make_law`
LAW_NAMES = ("pn", "tpn", "pn+edsm", "tpn+edsm", "pn+edsm+qp", "pn+cbf-qp")

#: forms of the scale factor ``xi(Gamma)`` (``xi_form``; module docstring): the default first
XI_FORMS = ("power", "exp-speed", "exp")

_SIDES = ("auto", "left", "right")


@dataclass(frozen=True)
class Snapshot:
    """What a guidance law sees at one control instant.

    Attributes
    ----------
    t : float
        Time [s].
    uav_pos : (2,) ndarray
        UAV position [m].
    heading : float
        UAV heading ``sigma`` [rad].
    speed : float
        UAV speed ``v`` [m/s].
    target_pos, target_vel : (2,) ndarray
        Target position [m] and velocity [m/s].
    obstacle_pos, obstacle_vel, obstacle_acc : (N, 2) ndarray
        Obstacle centre positions [m], velocities [m/s] and accelerations [m/s^2].
    flight_path : float
        UAV flight-path angle ``gamma`` [rad] (3-D only; default 0).

    Notes
    -----
    A 3-D snapshot has ``(3,)`` / ``(N, 3)`` arrays (the dimension is read from ``uav_pos``);
    every law then returns the two normal-acceleration components ``(a_1, a_2)`` [m/s^2] in the
    basis ``e_1`` (left, horizontal), ``e_2`` (up) of :func:`~edsm_qp.guidance.normal_basis`
    instead of the planar scalar.
    """

    t: float
    uav_pos: np.ndarray
    heading: float
    speed: float
    target_pos: np.ndarray
    target_vel: np.ndarray
    obstacle_pos: np.ndarray
    obstacle_vel: np.ndarray
    obstacle_acc: np.ndarray
    flight_path: float = 0.0


def _per_obstacle(value: float | Sequence[float], n: int, name: str, unit: str,
                  minimum: float, strict: bool) -> tuple[float, ...]:
    arr = np.atleast_1d(as_real_array(value, name, f"a number or {n} numbers{unit}"))
    if arr.ndim != 1 or arr.shape[0] not in (1, n):
        raise InputError(f"{name} must be a number or {n} numbers{unit}, got {value!r}")
    if arr.shape[0] == 1:
        arr = np.full(n, arr[0])
    bad = ~np.isfinite(arr) | ((arr <= minimum) if strict else (arr < minimum))
    if np.any(bad):
        rel = ">" if strict else ">="
        raise InputError(f"{name} must be finite and {rel} {minimum}{unit}, got {value!r}")
    return tuple(float(x) for x in arr)


def _positive(value: float, name: str, unit: str, allow_inf: bool = False) -> float:
    v = real_number(value, name, f" > 0{unit}")
    if math.isnan(v) or v <= 0.0 or (math.isinf(v) and not allow_inf):
        raise InputError(f"{name} must be a {'' if allow_inf else 'finite '}number > 0{unit}, "
                         f"got {value!r}")
    return v


def _gamma_then_index(row: tuple[float, float, float, float, int, float]) -> tuple[float, int]:
    return row[0], row[4]


def _gamma_then_index_3d(row: tuple[Any, ...]) -> tuple[float, int]:
    return row[0], row[7]


class GuidanceLaw:
    """Base class of the guidance laws.

    Attributes
    ----------
    name : str
        Short name (as in :data:`LAW_NAMES`).
    n_max : float
        Overload cap [g]; the command is clipped to ``|a| <= n_max * G0``.
    solver_failures : int
        QP calls that did not return a solved problem since :meth:`reset` (0 for closed forms).
    max_slack : float
        Largest QP slack since :meth:`reset` [m/s^2] (0 for closed forms).
    """

    name = "law"

    def __init__(self, n_max: float = 2.5) -> None:
        self.n_max = _positive(n_max, "n_max", " [g]", allow_inf=True)
        self._a_max = self.n_max * G0
        self.solver_failures = 0
        self.max_slack = 0.0

    def reset(self) -> None:
        """Forget the statistics of previous runs (called by the simulation at its start)."""
        self.solver_failures = 0
        self.max_slack = 0.0

    def __call__(self, s: Snapshot) -> float:
        """Return the commanded normal acceleration [m/s^2]."""
        raise NotImplementedError

    def _clip(self, a: float) -> float:
        if not math.isfinite(a):
            raise NonFiniteError(f"the {self.name} command is {a!r}: the snapshot must hold "
                                 "finite positions, velocities and accelerations")
        am = self._a_max
        return am if a > am else (-am if a < -am else a)

    def _clip_3d(self, a1: float, a2: float) -> np.ndarray:
        """The 3-D command scaled back radially to ``|a| <= n_max G0`` (the cap is on ``|a|``).

        In a plane (``a2 == 0``) this is :meth:`_clip` exactly (``a1 / |a1| = +-1``).
        """
        if not (math.isfinite(a1) and math.isfinite(a2)):
            raise NonFiniteError(f"the {self.name} command is {(a1, a2)!r}: the snapshot must "
                                 "hold finite positions, velocities and accelerations")
        am = self._a_max
        n = math.hypot(a1, a2)
        if n > am:
            a1 = a1 / n * am
            a2 = a2 / n * am
        return np.array((a1, a2))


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
        self.N = _positive(N, "N", " [-]")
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
        _, r_dot, ox, oy, oz, _, _, _ = body_terms_3d(p, f, v, tp, tv)
        gain = self.N * (v if self.variant == "pure" else -r_dot)
        return (gain * (ox * f[6] + oy * f[7] + oz * f[8]),
                -gain * (ox * f[3] + oy * f[4] + oz * f[5]))

    def __call__(self, s: Snapshot) -> Any:
        """Return the PN command clipped to the overload cap [m/s^2] (``(2,)`` in 3-D)."""
        if len(s.uav_pos) == 3:
            f = frame_3d(s.heading, s.flight_path)
            a1, a2 = self.nominal_3d(s.uav_pos.tolist(), f, s.speed, s.target_pos.tolist(),
                                     s.target_vel.tolist())
            return self._clip_3d(a1, a2)
        px, py = s.uav_pos.tolist()
        h = s.heading
        a0 = self.nominal(px, py, math.cos(h), math.sin(h), s.speed,
                          s.target_pos.tolist(), s.target_vel.tolist())
        return self._clip(a0)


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
        self.k = _per_obstacle(k, n, "k", " [1/s]", 0.0, True)
        self.alpha = _per_obstacle(alpha, n, "alpha", " [m]", 0.0, False)
        if xi_form not in XI_FORMS:
            raise InputError(f"xi_form must be one of {XI_FORMS}, got {xi_form!r}")
        self.xi_form = xi_form
        eps = real_number(influence_eps, "influence_eps", " [-]")
        if not (0.0 <= eps < 1.0):
            raise InputError(f"influence_eps must lie in [0, 1) [-], got {influence_eps!r}")
        self.influence_eps = eps
        self.tau = _positive(tau, "tau", " [s/m]" if xi_form == "exp" else " [-]")
        if m is not None:
            if isinstance(m, bool) or not isinstance(m, (int, np.integer)) or m < 1:
                raise InputError(f"m must be a positive integer or None, got {m!r}")
            m = int(m)
        self.m = m
        g_min = real_number(g_min, "g_min", " [-]")
        if not (0.0 < g_min <= 1.0):
            raise InputError(f"g_min must be in (0, 1] [-], got {g_min!r}")
        self.g_min = g_min
        if side not in _SIDES:
            raise InputError(f"side must be one of {_SIDES}, got {side!r}")
        self.side = side
        self.name = "pn+edsm" if variant == "pure" else "tpn+edsm"
        self._rk = tuple(ki * (ri + ai)
                         for ki, ri, ai in zip(self.k, self.radii, self.alpha, strict=True))

    def _rows(self, s: Snapshot) -> tuple[float, list[tuple[float, float, float, float, int]]]:
        """Nominal command and per-obstacle ``(Gamma, c, g, g_eff, index)`` rows."""
        px, py = s.uav_pos.tolist()
        h = s.heading
        cs = math.cos(h)
        sn = math.sin(h)
        v = s.speed
        tp = s.target_pos.tolist()
        a0 = self.nominal(px, py, cs, sn, v, tp, s.target_vel.tolist())
        rows = []
        g_min = self.g_min
        try:
            for i, ((ox, oy), (vx, vy), (ax, ay), ki, rki) in enumerate(zip(
                s.obstacle_pos.tolist(), s.obstacle_vel.tolist(), s.obstacle_acc.tolist(),
                self.k, self._rk, strict=True,
            )):
                d, dd, _, b, g = body_terms(px, py, cs, sn, v, ox, oy, vx, vy, ax, ay)
                gam = ki * d - rki + dd
                c = ki * dd + b
                if abs(g) >= g_min:
                    ge = g
                else:
                    ge = g_min * self._side_sign(g, px, py, cs, sn, tp, ox, oy)
                rows.append((gam, c, g, ge, i))
        except (ValueError, TypeError) as exc:
            raise ShapeError(
                f"snapshot obstacle arrays must have shape ({self.n_obstacles}, 2), got "
                f"{np.shape(s.obstacle_pos)}, {np.shape(s.obstacle_vel)}, "
                f"{np.shape(s.obstacle_acc)}") from exc
        return a0, rows

    def _side_sign(self, g: float, px: float, py: float, cs: float, sn: float,
                   tp: list[float], ox: float, oy: float) -> float:
        if self.side == "left":
            return 1.0
        if self.side == "right":
            return -1.0
        if g != 0.0:
            return 1.0 if g > 0.0 else -1.0
        # heading exactly at the centre: turn towards the target's side of the obstacle LOS
        cross = (ox - px) * (tp[1] - py) - (oy - py) * (tp[0] - px)
        return -1.0 if cross < 0.0 else 1.0

    def one_minus_xi(self, gamma: float, speed: float) -> float:
        """``1 - xi(Gamma)`` for ``Gamma`` [m/s] (clamped at 0) and UAV speed [m/s]."""
        gam = gamma if gamma > 0.0 else 0.0
        form = self.xi_form
        if form == "power":
            return float((1.0 + gam) ** -self.tau)
        if form == "exp-speed":
            return math.exp(-self.tau * gam / speed)
        return math.exp(-self.tau * gam)

    def xi(self, gamma: float, speed: float) -> float:
        """Scale factor ``xi(Gamma)`` [-] in [0, 1) (module docstring; ``Gamma`` [m/s])."""
        return 1.0 - self.one_minus_xi(gamma, speed)

    def _active(self, a0: float, rows: list[tuple[float, float, float, float, int]],
                speed: float) -> list[tuple[float, float, float, float, int, float]]:
        """Rows of the acting obstacles with ``1 - xi`` appended.

        Acting: approaching under the nominal command (``Gamma_dot0 < 0``) and within
        influence (``1 - xi > influence_eps``), then the ``m`` with the smallest ``Gamma``.
        """
        omx = self.one_minus_xi
        eps = self.influence_eps
        act = []
        for gam, c, g, ge, i in rows:
            if c + g * a0 < 0.0:
                w = omx(gam, speed)
                if w > eps:
                    act.append((gam, c, g, ge, i, w))
        m = self.m
        if m is not None and len(act) > m:
            act.sort(key=_gamma_then_index)
            del act[m:]
        return act

    def _avoid(self, a0: float, rows: list[tuple[float, float, float, float, int]],
               speed: float) -> float:
        """Unsaturated EDSM command [m/s^2]."""
        a = a0
        for _, c, g, ge, _, w in self._active(a0, rows, speed):
            a -= w * (c + g * a0) / ge
        return a

    def __call__(self, s: Snapshot) -> Any:
        """Return the EDSM avoidance command clipped to the overload cap [m/s^2] (``(2,)`` in
        3-D)."""
        if len(s.uav_pos) == 3:
            a03, rows3 = self._rows_3d(s)
            return self._clip_3d(*self._avoid_3d(a03, rows3, s.speed))
        a0, rows = self._rows(s)
        return self._clip(self._avoid(a0, rows, s.speed))

    # -- 3-D ---------------------------------------------------------------------------------
    def _rows_3d(self, s: Snapshot) -> tuple[tuple[float, float], list[tuple[Any, ...]]]:
        """3-D nominal command and per-obstacle ``(Gamma, c, g1, g2, u1, u2, g_eff, i)`` rows.

        ``g = (g1, g2)`` is the input gain of ``d_ddot = b + g . a`` (a vector in the plane
        normal to the velocity); the correction is applied along the unit vector ``u`` with
        gain ``g_eff`` [-]:

        * ``|g| >= g_min``: ``u = g / |g|``, ``g_eff = |g|`` -- the minimum-norm correction,
          exact: ``g . (a - a0) = (xi - 1) Gamma_dot0``;
        * ``|g| < g_min`` (flying almost straight at the centre): ``g_eff = g_min`` and ``u``
          by ``side`` **[our choice]**: ``"auto"`` keeps the direction of ``g`` (away from the
          obstacle) and, for ``g == 0`` exactly (head-on), turns towards the target: ``u`` is
          the target LOS projected on the normal plane (``e_1``, left, if that vanishes too);
          ``"left"`` / ``"right"`` always use ``+e_1`` / ``-e_1``.

        In a plane this is the planar rule with the same floating-point operations.
        """
        p = s.uav_pos.tolist()
        f = frame_3d(s.heading, s.flight_path)
        v = s.speed
        tp = s.target_pos.tolist()
        a0 = self.nominal_3d(p, f, v, tp, s.target_vel.tolist())
        rows: list[tuple[Any, ...]] = []
        g_min = self.g_min
        side = self.side
        try:
            for i, (op, ov, oa, ki, rki) in enumerate(zip(
                s.obstacle_pos.tolist(), s.obstacle_vel.tolist(), s.obstacle_acc.tolist(),
                self.k, self._rk, strict=True,
            )):
                d, dd, _, _, _, b, g1, g2 = body_terms_3d(p, f, v, op, ov, oa)
                gam = ki * d - rki + dd
                c = ki * dd + b
                gn = math.hypot(g1, g2)
                if gn >= g_min:
                    rows.append((gam, c, g1, g2, g1 / gn, g2 / gn, gn, i))
                    continue
                if side == "left":
                    u1, u2 = 1.0, 0.0
                elif side == "right":
                    u1, u2 = -1.0, 0.0
                elif gn > 0.0:
                    u1, u2 = g1 / gn, g2 / gn
                else:
                    rx, ry, rz = tp[0] - p[0], tp[1] - p[1], tp[2] - p[2]
                    t1 = rx * f[3] + ry * f[4] + rz * f[5]
                    t2 = rx * f[6] + ry * f[7] + rz * f[8]
                    tn = math.hypot(t1, t2)
                    u1, u2 = (t1 / tn, t2 / tn) if tn > 0.0 else (1.0, 0.0)
                rows.append((gam, c, g1, g2, u1, u2, g_min, i))
        except (ValueError, TypeError, IndexError) as exc:
            raise ShapeError(
                f"3-D snapshot obstacle arrays must have shape ({self.n_obstacles}, 3), got "
                f"{np.shape(s.obstacle_pos)}, {np.shape(s.obstacle_vel)}, "
                f"{np.shape(s.obstacle_acc)}") from exc
        return a0, rows

    def _active_3d(self, a0: tuple[float, float], rows: list[tuple[Any, ...]],
                   speed: float) -> list[tuple[Any, ...]]:
        """3-D rows of the acting obstacles with ``(Gamma_dot0, 1 - xi)`` appended (the
        planar :meth:`_active` rule)."""
        omx = self.one_minus_xi
        eps = self.influence_eps
        a01, a02 = a0
        act = []
        for row in rows:
            gd0 = row[1] + row[2] * a01 + row[3] * a02
            if gd0 < 0.0:
                w = omx(row[0], speed)
                if w > eps:
                    act.append((*row, gd0, w))
        m = self.m
        if m is not None and len(act) > m:
            act.sort(key=_gamma_then_index_3d)
            del act[m:]
        return act

    def _avoid_3d(self, a0: tuple[float, float], rows: list[tuple[Any, ...]],
                  speed: float) -> tuple[float, float]:
        """Unsaturated 3-D EDSM command ``a0 + sum (xi_i - 1) Gamma_dot0_i u_i / g_eff_i``.

        Invariance (one active obstacle, no saturation, ``|g| >= g_min``): with
        ``u = g / |g|``, ``g . (a - a0) = -(1 - xi) Gamma_dot0``, so ``Gamma_dot = c + g . a =
        xi(Gamma) Gamma_dot0`` exactly as in the plane, and the Gronwall argument of the module
        docstring keeps ``Gamma = k (d - R - alpha) + d_dot`` from crossing zero: while the
        obstacle is approached ``Gamma_dot >= -L Gamma |Gamma_dot0|`` (``xi(Gamma) <= L Gamma``,
        ``xi(0) = 0``), so ``Gamma`` can decay towards 0 but never reach it.  With ``|g| <
        g_min`` the correction is ``|g| / g_min`` times too weak along ``g`` and the argument
        does not hold (as in the plane).
        """
        a1, a2 = a0
        for row in self._active_3d(a0, rows, speed):
            corr = row[9] * row[8]
            ge = row[6]
            a1 -= corr * row[4] / ge
            a2 -= corr * row[5] / ge
        return a1, a2


class QPGuidance(EDSMGuidance):
    """PN plus a QP safety filter on the normal acceleration (MATH.md section 6).

    Solves, with :class:`edsm_qp.qp.UAVSafetyFilter` (OSQP, warm-started), ::

        min 1/2 (a - a_ref)^2 + 1/2 slack_weight |s|^2
        s.t. g_i a >= lower_i - s_i,  s_i >= 0,  |a| <= n_max G0

    * ``rows="edsm"`` ("pn+edsm+qp"): ``a_ref`` is the closed-form EDSM command and
      ``lower_i = min(xi_i Gamma_dot0_i, -gamma Gamma_i) - c_i`` for the active obstacles
      (the others inactive) **[our choice]**;
    * ``rows="cbf"`` ("pn+cbf-qp"): ``a_ref = a0`` (PN) and ``lower_i = -gamma Gamma_i - c_i``
      for every obstacle: the standard CBF-QP safety filter.

    Parameters
    ----------
    radii, N, variant, k, alpha, tau, m, g_min, side, n_max, xi_form, influence_eps
        As for :class:`EDSMGuidance` (``tau``, ``m``, ``g_min``, ``side``, ``xi_form``,
        ``influence_eps`` only matter for ``rows="edsm"``).
    rows : {"edsm", "cbf"}
        Constraint rows; default "edsm".
    gamma : float
        CBF rate ``gamma`` [1/s], > 0; default 1.
    slack_weight : float
        Weight of the squared slack [-], > 0; default 1e4.
    polygon : int
        3-D only: number of sides ``M >= 4`` of the regular polygon inscribed in the overload
        circle ``|a| <= n_max G0`` that bounds the two acceleration components (the QP needs
        linear constraints).  Inscribed, so the cap holds exactly; it gives away at most
        ``1 - cos(pi / M)`` of the cap between vertices (0.86 % for the default 24).

    Notes
    -----
    In 3-D the decision variable is ``a = (a_1, a_2)`` and the rows read ``g_i . a >=
    lower_i``, the same bounds as in the plane (:class:`~edsm_qp.qp.UAVPolygonFilter`).

    Solver trouble is counted in :attr:`solver_failures` (the filter then returns the reference
    clipped to the box); the largest slack is kept in :attr:`max_slack`.
    """

    def __init__(
        self,
        radii: Sequence[float],
        rows: str = "edsm",
        N: float = 4.0,
        variant: str = "pure",
        k: float | Sequence[float] = 1.0,
        alpha: float | Sequence[float] = 0.0,
        tau: float = 1.0,
        m: int | None = None,
        g_min: float = 0.05,
        side: str = "auto",
        n_max: float = 2.5,
        gamma: float = 1.0,
        slack_weight: float = 1e4,
        xi_form: str = "power",
        influence_eps: float = 1e-6,
        polygon: int = 24,
    ) -> None:
        super().__init__(radii, N=N, variant=variant, k=k, alpha=alpha, tau=tau, m=m,
                         g_min=g_min, side=side, n_max=n_max, xi_form=xi_form,
                         influence_eps=influence_eps)
        if rows not in ("edsm", "cbf"):
            raise InputError(f"rows must be 'edsm' or 'cbf', got {rows!r}")
        if math.isinf(self.n_max):
            raise InputError("n_max must be finite for a QP law (it is the box) [g], got inf")
        self.rows = rows
        self.gamma = _positive(gamma, "gamma", " [1/s]")
        self.slack_weight = _positive(slack_weight, "slack_weight", " [-]")
        self.name = ("pn" if variant == "pure" else "tpn") + (
            "+edsm+qp" if rows == "edsm" else "+cbf-qp")
        from ..qp import UAVSafetyFilter  # lazy: osqp only when a QP law is built

        self._filter = UAVSafetyFilter(self.n_obstacles, self._a_max, dims=1,
                                       slack_weight=self.slack_weight)
        self._G = np.zeros((self.n_obstacles, 1))
        self._G3 = np.zeros((self.n_obstacles, 2))
        if isinstance(polygon, bool) or not isinstance(polygon, (int, float, np.number)) \
                or not float(polygon).is_integer() or polygon < 4:
            raise InputError(f"polygon must be an integer >= 4 (sides of the polygon inscribed "
                             f"in the 3-D overload circle), got {polygon!r}")
        self.polygon = int(polygon)
        self._filter3: Any = None
        self._lower = np.full(self.n_obstacles, -np.inf)
        self.last_result: Any = None

    def reset(self) -> None:
        """Forget statistics and the last result (the filter keeps its warm start)."""
        super().reset()
        self.last_result = None

    def _filter_3d(self) -> Any:
        if self._filter3 is None:
            from ..qp import UAVPolygonFilter

            self._filter3 = UAVPolygonFilter(self.n_obstacles, self._a_max, sides=self.polygon,
                                             slack_weight=self.slack_weight)
        return self._filter3

    def _call_3d(self, s: Snapshot) -> np.ndarray:
        """The 3-D filter: decision variable ``(a_1, a_2)``, the cap by an inscribed polygon."""
        a0, rows = self._rows_3d(s)
        G = self._G3
        lower = self._lower
        gamma = self.gamma
        if self.rows == "cbf":
            a_ref = a0
            for row in rows:
                i = row[7]
                G[i, 0] = row[2]
                G[i, 1] = row[3]
                lower[i] = -gamma * row[0] - row[1]
        else:
            acting = self._active_3d(a0, rows, s.speed)
            a1, a2 = a0
            act = {}
            for row in acting:
                corr = row[9] * row[8]
                a1 -= corr * row[4] / row[6]
                a2 -= corr * row[5] / row[6]
                act[row[7]] = (row[8], 1.0 - row[9])
            a_ref = (a1, a2)
            for row in rows:
                i = row[7]
                G[i, 0] = row[2]
                G[i, 1] = row[3]
                if i in act:
                    gd0, xi = act[i]
                    lower[i] = min(xi * gd0, -gamma * row[0]) - row[1]
                else:
                    lower[i] = -np.inf
        res = self._filter_3d().filter(np.array(a_ref), G, lower)
        self.last_result = res
        if not res.solved or res.fallback:
            self.solver_failures += 1
        if res.slack.size:
            self.max_slack = max(self.max_slack, float(np.max(res.slack)))
        a = np.asarray(res.value, dtype=float).reshape(-1)
        if a.shape == (2,) and np.all(np.isfinite(a)):
            return self._clip_3d(float(a[0]), float(a[1]))
        return self._clip_3d(*a_ref)

    def __call__(self, s: Snapshot) -> Any:
        """Return the filtered command [m/s^2] (``(2,)`` in 3-D)."""
        if len(s.uav_pos) == 3:
            return self._call_3d(s)
        a0, rows = self._rows(s)
        G = self._G
        lower = self._lower
        gamma = self.gamma
        if self.rows == "cbf":
            a_ref = a0
            for gam, c, g, _, i in rows:
                G[i, 0] = g
                lower[i] = -gamma * gam - c
        else:
            acting = self._active(a0, rows, s.speed)
            a_ref = a0
            for _, c, g, ge, _, w in acting:
                a_ref -= w * (c + g * a0) / ge
            act = {r[4]: r[5] for r in acting}
            for gam, c, g, _, i in rows:
                G[i, 0] = g
                if i in act:
                    xi = 1.0 - act[i]
                    lower[i] = min(xi * (c + g * a0), -gamma * gam) - c
                else:
                    lower[i] = -np.inf
        res = self._filter.filter(a_ref, G, lower)
        self.last_result = res
        if not res.solved or res.fallback:
            self.solver_failures += 1
        if res.slack.size:
            self.max_slack = max(self.max_slack, float(np.max(res.slack)))
        a = float(np.asarray(res.value).reshape(-1)[0])
        return self._clip(a) if math.isfinite(a) else self._clip(a_ref)


_LAWS: dict[str, tuple[type[GuidanceLaw], dict[str, Any]]] = {
    "pn": (ProportionalNavigation, {"variant": "pure"}),
    "tpn": (ProportionalNavigation, {"variant": "true"}),
    "pn+edsm": (EDSMGuidance, {"variant": "pure"}),
    "tpn+edsm": (EDSMGuidance, {"variant": "true"}),
    "pn+edsm+qp": (QPGuidance, {"variant": "pure", "rows": "edsm"}),
    "pn+cbf-qp": (QPGuidance, {"variant": "pure", "rows": "cbf"}),
}


def law_parameters(name: str) -> tuple[str, ...]:
    """Names of the parameters a law accepts (besides ``radii``)."""
    if name not in _LAWS:
        raise InputError(f"unknown guidance law {name!r}; expected one of {LAW_NAMES}")
    cls, fixed = _LAWS[name]
    sig = inspect.signature(cls.__init__)
    return tuple(p for p in sig.parameters if p not in ("self", "radii") and p not in fixed)


def make_law(name: str, scenario: GuidanceScenario | None = None,
             **params: Any) -> GuidanceLaw:
    """Build a guidance law by name.

    Parameters
    ----------
    name : str
        One of :data:`LAW_NAMES`.
    scenario : GuidanceScenario, optional
        Gives the obstacle radii and default parameters (its ``[guidance]`` table); parameters
        it sets that the law does not use are ignored.
    **params
        Law parameters overriding the scenario's (see the law classes); an unknown name raises
        :class:`~edsm_qp.errors.InputError`.  ``radii`` [m] is needed if no scenario is given.

    Returns
    -------
    GuidanceLaw
    """
    accepted = law_parameters(name)
    cls, fixed = _LAWS[name]
    unknown = sorted(set(params) - set(accepted) - {"radii"})
    if unknown:
        raise InputError(f"law {name!r} has no parameter(s) {unknown}; it accepts {accepted}")
    kwargs: dict[str, Any] = {}
    radii = params.pop("radii", None)
    if scenario is not None:
        base: Mapping[str, Any] = scenario.guidance
        kwargs.update({k: v for k, v in base.items() if k in accepted})
        if radii is None:
            radii = [o.radius for o in scenario.obstacles]
    kwargs.update(params)
    kwargs.update(fixed)
    if cls is ProportionalNavigation:
        return cls(**kwargs)
    if radii is None:
        raise InputError(f"law {name!r} needs a scenario or radii=[...] [m]")
    return cls(radii, **kwargs)  # type: ignore[call-arg]
