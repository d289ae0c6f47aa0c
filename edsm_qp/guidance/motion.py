"""Motion of the engagement's bodies for the closed-loop simulation, planar or 3-D.

:func:`~edsm_qp.guidance.simulate` runs one stepping loop for both dimensions; what differs
between them lives here, in one :class:`Motion` object chosen once per run
(:func:`motion_for`): the state layout, the right-hand side integrated by RK4, the snapshot
handed to the law, the command the loop holds and the norms.

State: one row per body (UAV, target, obstacles), ``(x, y, sigma)`` in the plane and
``(x, y, z, psi, gamma)`` in 3-D (equations in :mod:`edsm_qp.guidance.simulation`).  With
``z``, ``gamma`` and ``a_2`` zero the 3-D equations are the planar ones with the same
floating-point operations.

The snapshot handed to the law each control step is built by :meth:`Motion.snapshot`, a fast
path of the readable :meth:`Motion.reference_snapshot` (the public, validating
:class:`~edsm_qp.guidance.Snapshot` constructor over ``np.stack``): the scenario was checked
when it was loaded, so the fast path skips the re-validation (:func:`trusted_snapshot`), copies
the positions out of the state in one copy and forms the obstacle velocities and
accelerations with one gather and one multiply from a scratch buffer of ``cos`` / ``sin``
(memoised on the obstacle headings' bytes: obstacles that do not turn keep them).  The same
NumPy / ``math`` operations compute every value, so the two are bit-identical; :data:`PATHS`
lists the fast paths and ``tests/test_guidance_step_paths.py`` holds each equal to its
reference.  The scratch buffer and the memo belong to one :class:`Motion` (one run, one
thread); the arrays of a snapshot are fresh each step (a law or a caller may keep them).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from ..errors import ShapeError
from .dimensions import Snapshot
from .engagement import Engagement, engagement
from .scenarios import GuidanceScenario

__all__ = ["PATHS", "Motion", "PlanarMotion", "SpatialMotion", "motion_for", "trusted_snapshot"]

_new = object.__new__
_set = object.__setattr__


def trusted_snapshot(t: float, uav_pos: np.ndarray, heading: float, speed: float,
                     target_pos: np.ndarray, target_vel: np.ndarray, obstacle_pos: np.ndarray,
                     obstacle_vel: np.ndarray, obstacle_acc: np.ndarray,
                     flight_path: float = 0.0) -> Snapshot:
    """A :class:`~edsm_qp.guidance.Snapshot` of values the library built itself, without the
    re-validation of ``Snapshot.__post_init__`` (internal: the caller guarantees float64
    ndarrays and finite ``heading``, ``speed > 0``, ``flight_path``, as the public constructor
    would check).  The result equals ``Snapshot(...)`` of the same arguments field by field,
    ``flight_path`` included."""
    s = _new(Snapshot)
    _set(s, "__dict__", {"t": t, "uav_pos": uav_pos, "heading": heading, "speed": speed,
                         "target_pos": target_pos, "target_vel": target_vel,
                         "obstacle_pos": obstacle_pos, "obstacle_vel": obstacle_vel,
                         "obstacle_acc": obstacle_acc, "flight_path": flight_path})
    return s


def _factor_tables(n: int, d: int, coef: tuple[np.ndarray, ...]) -> tuple[np.ndarray, np.ndarray,
                                                                         np.ndarray]:
    """Scratch buffer, gather index and coefficients of the snapshot fast paths.

    The buffer holds ``(cos h_1 .. cos h_n, sin h_1 .. sin h_n, 1, 0)``; gathering it with the
    ``(2 n + 1, d)`` index gives the factors ``(cos, sin[, 1])`` of the ``n`` velocity rows,
    ``(sin, cos[, 0])`` of the ``n`` acceleration rows and a last row left for the target's
    velocity (written after the multiply); one multiply by the ``(2 n + 1, d)`` coefficients
    (``coef``: the ``2 d`` columns ``(o_spd, o_spd[, w_z], -gain, gain[, 0])``) gives the same
    products as the reference's ``np.stack``.
    """
    one, zero = 2 * n, 2 * n + 1
    vel = [(i, n + i, one)[:d] for i in range(n)]
    acc = [(n + i, i, zero)[:d] for i in range(n)]
    take = np.array(vel + acc + [(zero,) * d], dtype=np.intp).reshape(2 * n + 1, d)
    buf = np.zeros(2 * n + 2)
    buf[one] = 1.0
    cols = np.stack(coef, axis=-1) if n else np.zeros((0, 2 * d))
    table = np.concatenate((cols[:, :d], cols[:, d:], np.zeros((1, d))))
    return buf, take, table


class Motion:
    """The per-dimension part of the simulation (base of :class:`PlanarMotion` and
    :class:`SpatialMotion`).

    Parameters
    ----------
    scenario : GuidanceScenario
        The engagement whose bodies move.

    Attributes
    ----------
    dim : int
        2 or 3.
    heading_column : int
        Column of the heading in a state row (``dim``); 3-D: the flight-path angle follows.
    shape : str
        ``"circle"`` or ``"sphere"`` (for the notes).
    zero_command : float or tuple of float
        The command held before the first law call.
    """

    dim = 0
    shape = ""
    zero_command: Any = 0.0

    def __init__(self, scenario: GuidanceScenario) -> None:
        self.scenario = scenario
        obs = scenario.obstacles
        self.n_obs = len(obs)
        self.nb = self.n_obs + 2
        self.v = scenario.uav.speed
        self.target = scenario.target
        self.spd = np.array([self.v, self.target.speed] + [o.speed for o in obs], dtype=float)
        self.rates = np.array([0.0, 0.0] + [o.turn_rate for o in obs], dtype=float)
        self.wz = np.array([0.0, 0.0] + [o.vertical_speed for o in obs], dtype=float)
        self.o_spd = self.spd[2:]
        self.o_wz = self.wz[2:]
        self.o_acc_gain = self.spd[2:] * self.rates[2:]
        self.heading_column = self.dim
        self.columns = 2 * self.dim - 1

    def _tables(self, d: int, coef: tuple[np.ndarray, ...]) -> None:
        """Set up :meth:`_products` (tables of :func:`_factor_tables`)."""
        n = self.n_obs
        self._factors, self._take, self._coef = _factor_tables(n, d, coef)
        # flat indices of the positions in a state (the loop's (nb, columns) array)
        self._pos = (np.arange(self.nb)[:, None] * self.columns + np.arange(d)).astype(np.intp)
        self._cos = self._factors[:n]
        self._sin = self._factors[n:2 * n]
        self._key = b""
        self._memo = np.zeros((2 * n + 1, d))  # the products of the headings ``_key``

    def _products(self, hd: np.ndarray) -> np.ndarray:
        """A fresh ``(2 n + 1, d)`` array: the ``n`` obstacle velocity rows, the ``n``
        acceleration rows and a free row (:func:`_factor_tables`) for the obstacle headings
        ``hd``.

        Memoised on the bytes of ``hd``: the same bytes give the same ``cos`` / ``sin`` and
        products, so the last ones are copied (obstacles that do not turn keep their heading
        from step to step); otherwise ``cos`` and ``sin`` are computed into the scratch buffer
        and gathered and multiplied once.
        """
        key = hd.tobytes()
        if key != self._key:
            np.cos(hd, out=self._cos)
            np.sin(hd, out=self._sin)
            memo = self._factors.take(self._take)
            np.multiply(memo, self._coef, out=memo)
            self._memo = memo
            self._key = key
        return self._memo.copy()

    def initial_state(self) -> np.ndarray:
        """The ``(nb, columns)`` state at ``t = 0``."""
        raise NotImplementedError

    def deriv(self, X: np.ndarray, tt: float, a: Any) -> np.ndarray:
        """Time derivative of the state ``X`` at time ``tt`` [s] under the held command ``a``."""
        raise NotImplementedError

    def snapshot(self, t: float, S: np.ndarray) -> Snapshot:
        """What the law sees in state ``S`` at time ``t`` [s] (the loop's fast path of
        :meth:`reference_snapshot`, bit-identical to it: module docstring)."""
        # obstacle velocities (o_spd cos h, o_spd sin h[, w_z 1]) and accelerations
        # (-gain sin h, gain cos h[, 0 * 0]): the products of reference_snapshot, in one
        # gather and multiply (_factor_tables); the last row is the target's velocity
        n = self.n_obs
        col = self.heading_column
        prod = self._products(S[2:, col])
        fp = self._target_velocity(S, prod[2 * n])
        P = S.take(self._pos)  # = S[:, :d].copy()
        s = _new(Snapshot)  # trusted_snapshot inlined
        _set(s, "__dict__", {"t": t, "uav_pos": P[0], "heading": S.item(0, col),
                             "speed": self.v, "target_pos": P[1], "target_vel": prod[2 * n],
                             "obstacle_pos": P[2:], "obstacle_vel": prod[:n],
                             "obstacle_acc": prod[n:2 * n], "flight_path": fp})
        return s

    def _target_velocity(self, S: np.ndarray, out: np.ndarray) -> float:
        """Write the target's velocity [m/s] in state ``S`` into ``out`` (the reference's
        operations); return the UAV's flight-path angle [rad]."""
        raise NotImplementedError

    def reference_snapshot(self, t: float, S: np.ndarray) -> Snapshot:
        """What the law sees in state ``S`` at time ``t`` [s]: the reference, through the
        public, validating :class:`~edsm_qp.guidance.Snapshot` constructor."""
        raise NotImplementedError

    def command(self, a: Any) -> Any:
        """A law's return value as the command the loop holds."""
        raise NotImplementedError

    def finite(self, a: Any) -> bool:
        """The held command is finite."""
        raise NotImplementedError

    def norms(self, rel: np.ndarray) -> np.ndarray:
        """Norms of the rows of ``rel`` ``(K, d)`` [m] (inside the loop)."""
        raise NotImplementedError

    def norms_along(self, rel: np.ndarray) -> np.ndarray:
        """Norms over the last axis of ``rel`` ``(..., d)`` [m] (the result's histories)."""
        raise NotImplementedError

    def segment_min(self, p0: tuple[float, ...], p1: tuple[float, ...]) -> float:
        """Smallest norm on the segment ``p0 -> p1``."""
        raise NotImplementedError

    def ahead(self, r: tuple[float, ...], S: np.ndarray) -> float:
        """``r . v_hat`` of the UAV in state ``S`` (negative: ``r`` points behind)."""
        raise NotImplementedError

    def accel_norm(self, acc: np.ndarray) -> np.ndarray:
        """``|a|`` of a command history [m/s^2]."""
        raise NotImplementedError

    def flight_path(self, states: np.ndarray, body: int) -> np.ndarray:
        """Flight-path angle history of one body [rad] (zeros in the plane)."""
        return np.zeros(states.shape[0])

    def engagement(self, uav: np.ndarray, heading: np.ndarray, flight_path: np.ndarray,
                   target: np.ndarray, target_heading: np.ndarray,
                   target_flight_path: np.ndarray, obstacles: np.ndarray,
                   obstacle_heading: np.ndarray) -> Engagement:
        """Relative kinematics along recorded histories (:func:`~edsm_qp.guidance.engagement`)."""
        raise NotImplementedError


class PlanarMotion(Motion):
    """Planar bodies: ``p_dot = s (cos h, sin h)``, ``h_dot`` = turn rate (UAV: ``a / v``)."""

    dim = 2
    shape = "circle"
    zero_command = 0.0

    def __init__(self, scenario: GuidanceScenario) -> None:
        super().__init__(scenario)
        self._ts = float(self.target.speed)
        self._tables(2, (self.o_spd, self.o_spd, -self.o_acc_gain, self.o_acc_gain))

    def initial_state(self) -> np.ndarray:
        sc = self.scenario
        S = np.empty((self.nb, self.columns))
        S[0] = (*sc.uav.position, sc.uav.heading)
        S[1] = (*sc.target.position, sc.target.heading)
        for j, o in enumerate(sc.obstacles):
            S[2 + j] = (*o.position, o.heading)
        return S

    def deriv(self, X: np.ndarray, tt: float, a: Any) -> np.ndarray:
        hd = X[:, 2]
        out = np.empty((self.nb, 3))
        spd = self.spd
        out[:, 0] = spd * np.cos(hd)
        out[:, 1] = spd * np.sin(hd)
        out[:, 2] = self.rates
        out[0, 2] = a / self.v
        out[1, 2] = self.target.heading_rate(tt)
        return out

    def _target_velocity(self, S: np.ndarray, out: np.ndarray) -> float:
        th = S.item(1, 2)
        ts = self._ts
        out[0] = ts * math.cos(th)
        out[1] = ts * math.sin(th)
        return 0.0

    def reference_snapshot(self, t: float, S: np.ndarray) -> Snapshot:
        hd = S[2:, 2]
        ch, sh = np.cos(hd), np.sin(hd)
        ts = self.target.speed
        o_spd, gain = self.o_spd, self.o_acc_gain
        return Snapshot(
            t=t, uav_pos=S[0, :2].copy(), heading=float(S[0, 2]), speed=self.v,
            target_pos=S[1, :2].copy(),
            target_vel=np.array([ts * math.cos(S[1, 2]), ts * math.sin(S[1, 2])]),
            obstacle_pos=S[2:, :2].copy(),
            obstacle_vel=np.stack((o_spd * ch, o_spd * sh), axis=-1),
            obstacle_acc=np.stack((-gain * sh, gain * ch), axis=-1),
        )

    def command(self, a: Any) -> float:
        return float(a)

    def finite(self, a: Any) -> bool:
        return math.isfinite(a)

    def norms(self, rel: np.ndarray) -> np.ndarray:
        return np.hypot(rel[:, 0], rel[:, 1])

    def norms_along(self, rel: np.ndarray) -> np.ndarray:
        return np.hypot(rel[..., 0], rel[..., 1])

    def segment_min(self, p0: tuple[float, ...], p1: tuple[float, ...]) -> float:
        p0x, p0y = p0
        dx = p1[0] - p0x
        dy = p1[1] - p0y
        aa = dx * dx + dy * dy
        s = 0.0 if aa == 0.0 else min(1.0, max(0.0, -(p0x * dx + p0y * dy) / aa))
        return math.hypot(p0x + s * dx, p0y + s * dy)

    def ahead(self, r: tuple[float, ...], S: np.ndarray) -> float:
        return r[0] * math.cos(S[0, 2]) + r[1] * math.sin(S[0, 2])

    def accel_norm(self, acc: np.ndarray) -> np.ndarray:
        return np.abs(acc)

    def engagement(self, uav: np.ndarray, heading: np.ndarray, flight_path: np.ndarray,
                   target: np.ndarray, target_heading: np.ndarray,
                   target_flight_path: np.ndarray, obstacles: np.ndarray,
                   obstacle_heading: np.ndarray) -> Engagement:
        sc = self.scenario
        th = target_heading
        spd, om = self.o_spd, self.rates[2:]
        ch, sh = np.cos(obstacle_heading), np.sin(obstacle_heading)
        tv = sc.target.speed * np.stack((np.cos(th), np.sin(th)), axis=-1)
        ov = np.stack((spd * ch, spd * sh), axis=-1)
        oa = np.stack((-spd * om * sh, spd * om * ch), axis=-1)
        return engagement(uav, heading, sc.uav.speed, target, tv, obstacles, ov, oa)


class SpatialMotion(Motion):
    """3-D bodies: ``p_dot = s (cos g cos psi, cos g sin psi, sin g) + (0, 0, w_z)``, the UAV
    turned by ``psi_dot = a_1 / (v cos g)``, ``gamma_dot = a_2 / v``."""

    dim = 3
    shape = "sphere"
    zero_command = (0.0, 0.0)

    def __init__(self, scenario: GuidanceScenario) -> None:
        super().__init__(scenario)
        self.base = np.zeros((self.nb, 5))
        self.base[:, 3] = self.rates
        n = self.n_obs
        self._tables(3, (self.o_spd, self.o_spd, self.o_wz, -self.o_acc_gain, self.o_acc_gain,
                         np.zeros(n)))
        self._ts = float(self.target.speed)

    def initial_state(self) -> np.ndarray:
        sc = self.scenario
        S = np.empty((self.nb, self.columns))
        S[0] = (*sc.uav.position, sc.uav.heading, sc.uav.flight_path)
        S[1] = (*sc.target.position, sc.target.heading, sc.target.flight_path)
        for j, o in enumerate(sc.obstacles):
            S[2 + j] = (*o.position, o.heading, 0.0)
        return S

    def deriv(self, X: np.ndarray, tt: float, a: Any) -> np.ndarray:
        ang = X[:, 3:]
        ca = np.cos(ang)
        sa = np.sin(ang)
        out = self.base.copy()
        spd = self.spd
        sc_ = spd * ca[:, 1]
        out[:, 0] = sc_ * ca[:, 0]
        out[:, 1] = sc_ * sa[:, 0]
        out[:, 2] = spd * sa[:, 1] + self.wz
        out[0, 3] = a[0] / (self.v * ca[0, 1])
        out[0, 4] = a[1] / self.v
        out[1, 3] = self.target.heading_rate(tt)
        out[1, 4] = self.target.climb_rate(tt)
        return out

    def _target_velocity(self, S: np.ndarray, out: np.ndarray) -> float:
        th, tg = S.item(1, 3), S.item(1, 4)
        cgt = math.cos(tg)
        ts = self._ts
        out[0] = ts * (cgt * math.cos(th))
        out[1] = ts * (cgt * math.sin(th))
        out[2] = ts * math.sin(tg)
        return S.item(0, 4)

    def reference_snapshot(self, t: float, S: np.ndarray) -> Snapshot:
        hd = S[2:, 3]
        ch, sh = np.cos(hd), np.sin(hd)
        th, tg = float(S[1, 3]), float(S[1, 4])
        cgt = math.cos(tg)
        o_spd, gain = self.o_spd, self.o_acc_gain
        return Snapshot(
            t=t, uav_pos=S[0, :3].copy(), heading=float(S[0, 3]), speed=self.v,
            target_pos=S[1, :3].copy(),
            target_vel=self.target.speed * np.array([cgt * math.cos(th), cgt * math.sin(th),
                                                     math.sin(tg)]),
            obstacle_pos=S[2:, :3].copy(),
            obstacle_vel=np.stack((o_spd * ch, o_spd * sh, self.o_wz), axis=-1),
            obstacle_acc=np.stack((-gain * sh, gain * ch, np.zeros(self.n_obs)), axis=-1),
            flight_path=float(S[0, 4]),
        )

    def command(self, a: Any) -> tuple[float, float]:
        if type(a) is np.ndarray and a.shape == (2,) and a.dtype == np.float64:
            a1, a2 = a.tolist()  # the library's laws (the same floats as below)
            return a1, a2
        arr = np.asarray(a, dtype=float).reshape(-1)
        if arr.shape != (2,):
            raise ShapeError(f"a 3-D guidance law must return the two normal-acceleration "
                             f"components (a_1, a_2) [m/s^2], got shape {np.shape(a)}")
        return float(arr[0]), float(arr[1])

    def finite(self, a: Any) -> bool:
        return math.isfinite(a[0]) and math.isfinite(a[1])

    def norms(self, rel: np.ndarray) -> np.ndarray:
        return np.sqrt(rel[:, 0] ** 2 + rel[:, 1] ** 2 + rel[:, 2] ** 2)

    def norms_along(self, rel: np.ndarray) -> np.ndarray:
        return np.sqrt(np.sum(rel ** 2, axis=-1))

    def segment_min(self, p0: tuple[float, ...], p1: tuple[float, ...]) -> float:
        p0x, p0y, p0z = p0
        dx = p1[0] - p0x
        dy = p1[1] - p0y
        dz = p1[2] - p0z
        aa = dx * dx + dy * dy + dz * dz
        s = 0.0 if aa == 0.0 else min(1.0, max(0.0, -(p0x * dx + p0y * dy + p0z * dz) / aa))
        return math.hypot(p0x + s * dx, p0y + s * dy, p0z + s * dz)

    def ahead(self, r: tuple[float, ...], S: np.ndarray) -> float:
        cgu = math.cos(S[0, 4])
        return (r[0] * cgu * math.cos(S[0, 3]) + r[1] * cgu * math.sin(S[0, 3])
                + r[2] * math.sin(S[0, 4]))

    def accel_norm(self, acc: np.ndarray) -> np.ndarray:
        return np.hypot(acc[:, 0], acc[:, 1])

    def flight_path(self, states: np.ndarray, body: int) -> np.ndarray:
        return states[:, body, 4].copy()

    def engagement(self, uav: np.ndarray, heading: np.ndarray, flight_path: np.ndarray,
                   target: np.ndarray, target_heading: np.ndarray,
                   target_flight_path: np.ndarray, obstacles: np.ndarray,
                   obstacle_heading: np.ndarray) -> Engagement:
        sc = self.scenario
        th, gt = target_heading, target_flight_path
        spd, om = self.o_spd, self.rates[2:]
        ch, sh = np.cos(obstacle_heading), np.sin(obstacle_heading)
        tv = sc.target.speed * np.stack((np.cos(gt) * np.cos(th), np.cos(gt) * np.sin(th),
                                         np.sin(gt)), axis=-1)
        wz = np.broadcast_to(self.o_wz, ch.shape)
        ov = np.stack((spd * ch, spd * sh, wz), axis=-1)
        oa = np.stack((-spd * om * sh, spd * om * ch, np.zeros_like(ch)), axis=-1)
        return engagement(uav, heading, sc.uav.speed, target, tv, obstacles, ov, oa,
                          flight_path=flight_path)


#: The fast paths of this module, ``(motion, t, S) -> Snapshot`` like their reference
#: :meth:`Motion.reference_snapshot`; ``tests/test_guidance_step_paths.py`` holds each
#: bit-identical to it.
PATHS: dict[str, Callable[[Any, float, np.ndarray], Snapshot]] = {
    "planar_snapshot": PlanarMotion.snapshot,  # Motion.snapshot with the planar tables
    "spatial_snapshot": SpatialMotion.snapshot,
}


def motion_for(scenario: GuidanceScenario) -> Motion:
    """The :class:`Motion` of a scenario's dimension."""
    return SpatialMotion(scenario) if scenario.dim == 3 else PlanarMotion(scenario)
