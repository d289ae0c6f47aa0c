"""The two dimensions of the guidance-law kernel, and the snapshot a law sees.

:mod:`edsm_qp.guidance.kernel` runs one algorithm for d = 2 and d = 3 (its docstring); what
differs between the dimensions is one :class:`Dimension` record each, :data:`PLANAR` and
:data:`SPATIAL`, chosen once per law call from the snapshot: the frame, the body kinematics,
the head-on side rule, the nominal PN command, the obstacle rows and the capped output.  The
rows are computed by the n-D reference :func:`reference_rows` (the 3-D hot path) or, in the
plane, by its scalar fast path; :data:`PATHS` lists the fast paths, each tested equal to its
reference by name (``tests/test_paths_guidance.py``).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from ..errors import InputError, NonFiniteError, ShapeError
from .engagement import body_terms, body_terms_2d, body_terms_3d, frame_2d, frame_3d

if TYPE_CHECKING:
    from .kernel import EDSMGuidance, GuidanceLaw, ProportionalNavigation

__all__ = [
    "PATHS",
    "PLANAR",
    "SPATIAL",
    "Dimension",
    "Row",
    "Snapshot",
    "dimension_of",
    "nominal_nd",
    "reference_pn",
    "reference_rows",
]

#: |value| at or above which a row is treated as non-finite (inf, or NaN, fails ``-BIG < x < BIG``)
_BIG = math.inf

#: An obstacle row of the kernel: ``(Gamma, c, g_1, g_2, u_1, u_2, g_eff, index, Gamma_dot0)``
#: (:func:`reference_rows`); an acting row has ``1 - xi`` appended
#: (:meth:`~edsm_qp.guidance.EDSMGuidance.active`).
Row = tuple[Any, ...]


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

    def __post_init__(self) -> None:
        """Arrays as float ndarrays (lists accepted); ``heading``, ``speed``, ``flight_path``
        checked finite (``speed > 0``): :class:`~edsm_qp.errors.InputError` /
        :class:`~edsm_qp.errors.NonFiniteError` otherwise."""
        for name in ("uav_pos", "target_pos", "target_vel", "obstacle_pos", "obstacle_vel",
                     "obstacle_acc"):
            value = getattr(self, name)
            if type(value) is not np.ndarray or value.dtype != np.float64:
                try:
                    arr = np.asarray(value, dtype=float)
                except (TypeError, ValueError) as exc:
                    raise InputError(f"snapshot {name} must be real numbers [SI units], got "
                                     f"{value!r}") from exc
                object.__setattr__(self, name, arr)
        for name in ("heading", "speed", "flight_path"):
            x = getattr(self, name)
            if isinstance(x, bool) or not isinstance(x, (int, float, np.integer, np.floating)):
                raise InputError(f"snapshot {name} must be a real number, got {x!r}")
            if not math.isfinite(x):
                raise NonFiniteError(f"snapshot {name} must be finite, got {x!r}")
        if not self.speed > 0.0:
            raise InputError(f"snapshot speed must be > 0 [m/s], got {self.speed!r}")


def _head_on_2d(p: list[float], f: Sequence[float] | None, tp: list[float],
                op: list[float]) -> tuple[float, float]:
    """Planar head-on side (``g == 0``): towards the target's side of the obstacle LOS (left if
    that is exactly aligned too)."""
    cross = (op[0] - p[0]) * (tp[1] - p[1]) - (op[1] - p[1]) * (tp[0] - p[0])
    return (-1.0 if cross < 0.0 else 1.0), 0.0


def _head_on_3d(p: list[float], f: Sequence[float] | None, tp: list[float],
                op: list[float]) -> tuple[float, float]:
    """3-D head-on direction (``g == 0``): the target LOS projected on the normal plane
    (``e_1``, left, if that vanishes too)."""
    f = cast(Sequence[float], f)
    rx, ry, rz = tp[0] - p[0], tp[1] - p[1], tp[2] - p[2]
    t1 = rx * f[3] + ry * f[4] + rz * f[5]
    t2 = rx * f[6] + ry * f[7] + rz * f[8]
    tn = math.hypot(t1, t2)
    return (t1 / tn, t2 / tn) if tn > 0.0 else (1.0, 0.0)


def _out_2d(law: GuidanceLaw, a1: float, a2: float) -> float:
    """The planar command: ``a1`` clipped to ``|a| <= n_max G0`` (``a2`` is 0 in the plane)."""
    if not math.isfinite(a1):
        raise NonFiniteError(f"the {law.name} command is {a1!r}: the snapshot must hold "
                             "finite positions, velocities and accelerations")
    am = law.a_max
    return am if a1 > am else (-am if a1 < -am else a1)


def _out_3d(law: GuidanceLaw, a1: float, a2: float) -> np.ndarray:
    """The 3-D command scaled back radially to ``|a| <= n_max G0`` (the cap is on ``|a|``).

    In a plane (``a2 == 0``) this is the planar clip exactly (``a1 / |a1| = +-1``).
    """
    if not (math.isfinite(a1) and math.isfinite(a2)):
        raise NonFiniteError(f"the {law.name} command is {(a1, a2)!r}: the snapshot must "
                             "hold finite positions, velocities and accelerations")
    am = law.a_max
    n = math.hypot(a1, a2)
    if n > am:
        a1 = a1 / n * am
        a2 = a2 / n * am
    return np.array((a1, a2))


# -- the n-D kernel's rows (the reference) and the planar fast path --------------------------
def dimension_of(s: Snapshot) -> Dimension:
    """The :class:`Dimension` of a snapshot, read from ``uav_pos`` (2 or 3 components).

    Raises
    ------
    ShapeError
        ``uav_pos`` has neither 2 nor 3 components, or the target's position or velocity has
        a different count (the message names both).
    """
    n = len(s.uav_pos)
    if n != 2 and n != 3:
        raise ShapeError(f"snapshot uav_pos must have 2 or 3 components [m], got shape "
                         f"{np.shape(s.uav_pos)}")
    if len(s.target_pos) != n or len(s.target_vel) != n:
        raise ShapeError(f"snapshot target_pos / target_vel must have {n} components like "
                         f"uav_pos {np.shape(s.uav_pos)}, got {np.shape(s.target_pos)}, "
                         f"{np.shape(s.target_vel)}")
    return SPATIAL if n == 3 else PLANAR


def _non_finite(law: Any, dm: Dimension, s: Snapshot) -> NonFiniteError:
    """The error for obstacle data that are not all finite (names the first bad obstacle)."""
    for name in ("obstacle_pos", "obstacle_vel", "obstacle_acc"):
        arr = np.asarray(getattr(s, name), dtype=float)
        bad = ~np.isfinite(arr).all(axis=-1) if arr.ndim == 2 else np.zeros(0, bool)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            return NonFiniteError(f"the {law.name} law needs finite obstacle data: {dm.label}"
                                  f"snapshot {name}[{i}] is {arr[i].tolist()!r}")
    return NonFiniteError(f"the {law.name} law needs a finite snapshot: the obstacle terms "
                          "are not finite (UAV state or speed non-finite?)")


_dimension = dimension_of


def nominal_nd(law: ProportionalNavigation, dm: Dimension, p: list[float],
               f: Sequence[float], v: float, tp: Sequence[float],
               tv: Sequence[float]) -> tuple[float, float]:
    """The kernel's PN ``a = gain (Omega x v_hat)`` [m/s^2], in components ``(Omega . e_2,
    -Omega . e_1)`` (:meth:`~edsm_qp.guidance.ProportionalNavigation.nominal_3d`)."""
    _, r_dot, ox, oy, oz, _, _, _ = dm.terms(p, f, v, tp, tv)
    gain = law.N * (v if law.variant == "pure" else -r_dot)
    return (gain * (ox * f[6] + oy * f[7] + oz * f[8]),
            -gain * (ox * f[3] + oy * f[4] + oz * f[5]))


def reference_pn(law: ProportionalNavigation, s: Snapshot) -> tuple[tuple[float, float],
                                                                     list[Row]]:
    """The kernel's PN command ``(a0, [])`` for a snapshot of either dimension (the reference
    of :data:`PATHS` ``"planar_pn"``;
    :meth:`~edsm_qp.guidance.ProportionalNavigation.nominal_3d`)."""
    dm = _dimension(s)
    return nominal_nd(law, dm, s.uav_pos.tolist(), dm.frame(s.heading, s.flight_path),
                       s.speed, s.target_pos.tolist(), s.target_vel.tolist()), []


def reference_rows(law: EDSMGuidance, s: Snapshot) -> tuple[tuple[float, float], list[Row]]:
    """The kernel's nominal command and obstacle rows for a snapshot of either dimension.

    Each row is ``(Gamma, c, g_1, g_2, u_1, u_2, g_eff, i, Gamma_dot0)``: ``Gamma`` [m/s],
    ``c = k d_dot + b`` [m/s^2] and the gain ``g = (g_1, g_2)`` [-] of ``Gamma_dot = c + g . a``
    (``g_2 = 0`` in the plane), the unit vector ``u`` along which the correction is applied
    with gain ``g_eff`` [-], and ``Gamma_dot0 = c + g . a0``:

    * ``|g| >= g_min``: ``u = g / |g|``, ``g_eff = |g|`` -- the minimum-norm correction,
      exact: ``g . (a - a0) = (xi - 1) Gamma_dot0`` (in the plane ``u_1 = sign(g)`` and
      ``u_1 / g_eff = 1 / g``);
    * ``|g| < g_min`` (flying almost straight at the centre): ``g_eff = g_min`` and ``u`` by
      ``side`` (:meth:`~edsm_qp.guidance.EDSMGuidance.weak_gain_direction`).

    The reference of :data:`PATHS` ``"planar_rows"`` and the 3-D hot path.

    Raises
    ------
    ShapeError
        The obstacle arrays are not ``(n_obstacles, d)``.
    """
    dm = _dimension(s)
    terms = dm.terms
    p = s.uav_pos.tolist()
    f = dm.frame(s.heading, s.flight_path)
    v = s.speed
    tp = s.target_pos.tolist()
    a01, a02 = nominal_nd(law, dm, p, f, v, tp, s.target_vel.tolist())
    rows: list[Row] = []
    g_min = law.g_min
    hypot = math.hypot
    try:
        for i, (op, ov, oa, ki, rki) in enumerate(zip(
            s.obstacle_pos.tolist(), s.obstacle_vel.tolist(), s.obstacle_acc.tolist(),
            law.k, law._rk, strict=True,
        )):
            d, dd, _, _, _, b, g1, g2 = terms(p, f, v, op, ov, oa)
            gam = ki * d - rki + dd
            c = ki * dd + b
            gd0 = c + g1 * a01 + g2 * a02
            if not (-_BIG < gam < _BIG and -_BIG < gd0 < _BIG):
                raise _non_finite(law, dm, s)
            gn = hypot(g1, g2)
            if gn >= g_min:
                rows.append((gam, c, g1, g2, g1 / gn, g2 / gn, gn, i, gd0))
            else:
                u1, u2 = law.weak_gain_direction(g1, g2, gn, dm.head_on, p, f, tp, op)
                rows.append((gam, c, g1, g2, u1, u2, g_min, i, gd0))
    except (ValueError, TypeError, IndexError) as exc:
        if isinstance(exc, NonFiniteError):
            raise
        raise ShapeError(
            f"{dm.label}snapshot obstacle arrays must have shape ({law.n_obstacles}, "
            f"{dm.d}), got {np.shape(s.obstacle_pos)}, {np.shape(s.obstacle_vel)}, "
            f"{np.shape(s.obstacle_acc)}") from exc
    return (a01, a02), rows


def _pn_2d(law: ProportionalNavigation, s: Snapshot) -> tuple[float, float]:
    """Planar fast path of :func:`reference_pn`
    (:meth:`~edsm_qp.guidance.ProportionalNavigation.nominal` inlined: scalar
    :func:`~edsm_qp.guidance.body_terms`)."""
    px, py = s.uav_pos.tolist()
    h = s.heading
    v = s.speed
    tp = s.target_pos.tolist()
    tv = s.target_vel.tolist()
    _, r_dot, q_dot, _, _ = body_terms(px, py, math.cos(h), math.sin(h), v, tp[0], tp[1],
                                       tv[0], tv[1])
    return law.N * (v if law.variant == "pure" else -r_dot) * q_dot, 0.0


def _pn_3d(law: ProportionalNavigation, s: Snapshot) -> tuple[float, float]:
    """The 3-D PN command (:func:`reference_pn` without the dimension test)."""
    return nominal_nd(law, SPATIAL, s.uav_pos.tolist(), frame_3d(s.heading, s.flight_path),
                       s.speed, s.target_pos.tolist(), s.target_vel.tolist())


def _rows_2d(law: EDSMGuidance, s: Snapshot) -> tuple[tuple[float, float], list[Row]]:
    """Planar fast path of :func:`reference_rows`: the same rows (``g_2 = u_2 = 0``,
    ``u_1 = sign(g)``) from the scalar :func:`~edsm_qp.guidance.body_terms`."""
    px, py = s.uav_pos.tolist()
    h = s.heading
    cs = math.cos(h)
    sn = math.sin(h)
    v = s.speed
    tp = s.target_pos.tolist()
    a0 = law.nominal(px, py, cs, sn, v, tp, s.target_vel.tolist())
    rows: list[Row] = []
    g_min = law.g_min
    try:
        for i, ((ox, oy), (vx, vy), (ax, ay), ki, rki) in enumerate(zip(
            s.obstacle_pos.tolist(), s.obstacle_vel.tolist(), s.obstacle_acc.tolist(),
            law.k, law._rk, strict=True,
        )):
            d, dd, _, b, g = body_terms(px, py, cs, sn, v, ox, oy, vx, vy, ax, ay)
            gam = ki * d - rki + dd
            c = ki * dd + b
            if not (-_BIG < gam < _BIG and -_BIG < c < _BIG):
                raise _non_finite(law, PLANAR, s)
            if g >= g_min:
                rows.append((gam, c, g, 0.0, 1.0, 0.0, g, i, c + g * a0))
            elif g <= -g_min:
                rows.append((gam, c, g, 0.0, -1.0, 0.0, -g, i, c + g * a0))
            else:
                u1, u2 = law.weak_gain_direction(g, 0.0, abs(g), _head_on_2d, [px, py], None,
                                                 tp, [ox, oy])
                rows.append((gam, c, g, 0.0, u1, u2, g_min, i, c + g * a0))
    except (ValueError, TypeError) as exc:
        if isinstance(exc, NonFiniteError):
            raise
        raise ShapeError(
            f"snapshot obstacle arrays must have shape ({law.n_obstacles}, 2), got "
            f"{np.shape(s.obstacle_pos)}, {np.shape(s.obstacle_vel)}, "
            f"{np.shape(s.obstacle_acc)}") from exc
    return (a0, 0.0), rows


def _pn_2d_path(law: ProportionalNavigation, s: Snapshot) -> tuple[tuple[float, float],
                                                                    list[Row]]:
    return _pn_2d(law, s), []


@dataclass(frozen=True, slots=True)
class Dimension:
    """What the law kernel needs of a dimension ``d`` (chosen once per call).

    Attributes
    ----------
    d : int
        2 (planar) or 3.
    label : str
        Prefix of the messages (``""`` or ``"3-D "``).
    frame : callable
        ``(heading, flight_path) -> 9 floats``: :func:`~edsm_qp.guidance.frame_2d` /
        :func:`~edsm_qp.guidance.frame_3d`.
    terms : callable
        ``(p, f, v, bp, bv[, ba]) -> (d, d_dot, Omega_x, Omega_y, Omega_z, b, g_1, g_2)``:
        :func:`~edsm_qp.guidance.body_terms_2d` / :func:`~edsm_qp.guidance.body_terms_3d`.
    head_on : callable
        ``(p, f, target_pos, obstacle_pos) -> (u_1, u_2)``: the correction direction of the
        ``side = "auto"`` rule for ``g = 0`` exactly (:mod:`edsm_qp.guidance.kernel`).
    pn : callable
        ``(law, snapshot) -> a0``: the nominal PN command ``(a_1, a_2)`` [m/s^2].
    rows : callable
        ``(law, snapshot) -> (a0, rows)``: :func:`reference_rows` or its planar fast path.
    out : callable
        ``(law, a_1, a_2) -> command``: the capped command (a float in the plane, ``(2,)``
        in 3-D); raises :class:`~edsm_qp.errors.NonFiniteError` on a non-finite command.
    """

    d: int
    label: str
    frame: Callable[[float, float], tuple[float, ...]]
    terms: Callable[..., tuple[float, ...]]
    head_on: Callable[..., tuple[float, float]]
    pn: Callable[[Any, Snapshot], tuple[float, float]]
    rows: Callable[[Any, Snapshot], tuple[tuple[float, float], list[Row]]]
    out: Callable[[Any, float, float], Any]


#: the planar (d = 2) record of the kernel: scalar fast paths for PN and the rows
PLANAR = Dimension(2, "", frame_2d, body_terms_2d, _head_on_2d, _pn_2d, _rows_2d, _out_2d)
#: the 3-D record of the kernel: the n-D reference itself
SPATIAL = Dimension(3, "3-D ", frame_3d, body_terms_3d, _head_on_3d, _pn_3d, reference_rows,
                    _out_3d)

#: The planar fast paths of the kernel, ``(law, snapshot) -> (a0, rows)`` like their references
#: :func:`reference_pn` (``"planar_pn"``, rows ``[]``) and :func:`reference_rows`
#: (``"planar_rows"``); ``tests/test_paths_guidance.py`` holds each equal to its reference.
PATHS: dict[str, Callable[[Any, Snapshot], tuple[tuple[float, float], list[Row]]]] = {
    "planar_pn": _pn_2d_path,
    "planar_rows": _rows_2d,
}
