"""Integrators returning trajectories as arrays.

* :func:`simulate_rk4` — fixed-step RK4; with ``control_dt`` the vector field is evaluated at
  the control rate and held (zero-order hold) in between, as a real control loop does.
* :func:`simulate_ivp` — :func:`scipy.integrate.solve_ivp` (adaptive) with one terminal event
  per obstacle surface (``h = 0``) and an optional convergence event.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ._validate import (
    MAX_STEPS,
    FloatArray,
    as_real_array,
    as_vector,
    field_output,
    positive,
    real_number,
    step_count,
)
from .errors import InputError, NonFiniteError, ShapeError
from .obstacles import Obstacle, ObstacleSet, evaluate_obstacles

__all__ = [
    "BatchTrajectory",
    "Trajectory",
    "rk4_stages",
    "simulate_ivp",
    "simulate_rk4",
    "simulate_rk4_batch",
]

Field = Callable[[FloatArray, float], FloatArray]
_F8 = np.dtype(np.float64)


def rk4_stages(field: Field, x: FloatArray, t: float, h: float) -> tuple[FloatArray, FloatArray]:
    """The four RK4 stages of ``ẋ = field(x, t)`` over one step ``h`` [s] from ``(x, t)``.

    Returns ``k1`` (the field at the step's start) and the weighted sum
    ``k1 + 2 k2 + 2 k3 + k4``; the step is ``x + h · sum / 6``.  ``x`` is one state ``(n,)`` or
    a batch ``(K, n)`` (then ``field`` takes and returns the batch).  Shared by
    :func:`simulate_rk4`, :func:`simulate_rk4_batch` and the clutter tests' batch integrator
    (``tests/support/clutter_harness.py``).
    """
    k1 = field(x, t)
    k2 = field(x + 0.5 * h * k1, t + 0.5 * h)
    k3 = field(x + 0.5 * h * k2, t + 0.5 * h)
    k4 = field(x + h * k3, t + h)
    return k1, k1 + 2 * k2 + 2 * k3 + k4


def _as_set(obstacles: Sequence[Obstacle] | ObstacleSet) -> ObstacleSet:
    return obstacles if isinstance(obstacles, ObstacleSet) else ObstacleSet(obstacles)


@dataclass(frozen=True)
class Trajectory:
    """A simulated trajectory.

    Attributes
    ----------
    t
        Times ``(T,)`` [s].
    x
        States ``(T, n)``.
    xdot
        The (held) vector field applied on each step ``(T, n)`` (last row repeats).
    status
        ``"completed"``, ``"converged"``, ``"surface"`` (an obstacle surface was reached),
        ``"non-finite"`` (the field returned NaN/inf; the run stopped there) or a solver message.
    min_h
        Smallest barrier value along the trajectory per obstacle ``(N,)`` (empty without
        obstacles).
    """

    t: FloatArray
    x: FloatArray
    xdot: FloatArray
    status: str
    min_h: FloatArray

    @property
    def final(self) -> FloatArray:
        """Last state ``(n,)``."""
        return self.x[-1]


def _min_h(obstacles: Sequence[Obstacle] | ObstacleSet, t: FloatArray, x: FloatArray) -> FloatArray:
    oset = _as_set(obstacles)
    if len(oset) == 0:
        return np.zeros(0)
    if oset.all_fast and not oset.moving:  # static quadrics: one batched evaluation
        H, _, _ = oset.evaluate_batch(x, 0.0)
        return H.min(axis=0)
    return np.array([evaluate_obstacles(oset, xi, ti)[0] for ti, xi in zip(t, x)]).min(axis=0)


def simulate_rk4(
    field: Field,
    x0: ArrayLike,
    t_final: float,
    dt: float,
    control_dt: float | None = None,
    obstacles: Sequence[Obstacle] | ObstacleSet = (),
    goal: ArrayLike | None = None,
    goal_tol: float = 1e-3,
) -> Trajectory:
    """Fixed-step RK4 of ``ẋ = field(x, t)``.

    Parameters
    ----------
    field
        ``field(x, t) -> ẋ`` for one state ``(n,)``.
    x0
        Initial state ``(n,)``.
    t_final
        Horizon [s].
    dt
        Integration step [s].
    control_dt
        If given, ``field`` is evaluated every ``control_dt`` [s] (a multiple of ``dt``) and held
        constant in between (zero-order hold). Default: evaluated at every RK4 stage.
    obstacles
        Obstacles for the ``min_h`` report.
    goal, goal_tol
        Stop when ``|x - goal| < goal_tol`` ("converged").
    """
    x = as_vector(x0, "x0").copy()
    T = positive(t_final, "t_final", " [s]")
    h = positive(dt, "dt", " [s]")
    steps = step_count(T, h)
    hold = 1
    if control_dt is not None:
        cdt = positive(control_dt, "control_dt", " [s]")
        hold = int(round(cdt / h))
        if hold < 1 or abs(hold * h - cdt) > 1e-9 * cdt:
            raise InputError(f"control_dt must be a multiple of dt={h:g} s, got {cdt:g} s")
    g = None if goal is None else as_vector(goal, "goal", x.shape[0])
    tol = positive(goal_tol, "goal_tol", " [state units]")
    shape = x.shape

    def fld(z: FloatArray, t: float) -> FloatArray:
        v = field(z, t)
        if type(v) is np.ndarray and v.dtype == _F8 and v.shape == shape:
            return v  # the common case: what field_output would return unchanged
        return field_output(v, field, shape, "the shape of x0")

    ts = np.empty(steps + 1)
    xs = np.empty((steps + 1, x.shape[0]))
    vs = np.zeros((steps + 1, x.shape[0]))
    ts[0], xs[0] = 0.0, x
    status = "completed"
    u = np.zeros_like(x)
    k = 0
    # a field that blows up ends the run with status "non-finite" (reported, not a warning)
    isfinite = np.isfinite
    sqrt = math.sqrt
    # per step: the same floating-point operations as the textbook loop (rows are bit-equal);
    # under a hold the held field's increment ``h (u + 2u + 2u + u) / 6`` is formed once per
    # sample, and the goal distance is ``sqrt(d . d)`` (what ``np.linalg.norm`` computes)
    with np.errstate(over="ignore", invalid="ignore"):
        dx = u
        for k in range(steps):
            t = k * h
            if hold > 1:
                if k % hold == 0:
                    u = fld(x, t)
                    inc = (u + 2 * u + 2 * u + u) / 6.0
                    if not isfinite(inc).all():
                        status = "non-finite"
                        break
                    dx = h * inc
                k1 = u
            else:
                k1, stages = rk4_stages(fld, x, t, h)
                inc = stages / 6.0
                if not isfinite(inc).all():
                    status = "non-finite"
                    break
                dx = h * inc
            vs[k] = k1
            x = x + dx
            ts[k + 1] = t + h
            xs[k + 1] = x
            if not isfinite(x).all():
                status = "non-finite"
                k += 1
                break
            if g is not None:
                d = x - g
                if sqrt(d.dot(d)) < tol:
                    status = "converged"
                    k += 1
                    break
        else:
            k = steps
    end = k + 1
    vs[end - 1] = vs[max(end - 2, 0)]
    tt, xx = ts[:end], xs[:end]
    return Trajectory(tt, xx, vs[:end], status, _min_h(obstacles, tt, xx))


@dataclass(frozen=True)
class BatchTrajectory:
    """``K`` trajectories integrated together by :func:`simulate_rk4_batch`.

    Attributes
    ----------
    t
        Times ``(T,)`` [s].
    x
        States ``(T, K, n)`` (a converged trajectory stays at its last state).
    converged
        ``(K,)`` flags: within ``goal_tol`` of the goal at the end.
    min_h
        Smallest barrier value per trajectory and obstacle ``(K, N)``.
    status
        ``(K,)`` per trajectory, as :attr:`Trajectory.status`: ``"converged"``,
        ``"completed"`` or ``"non-finite"`` (the field returned NaN/inf: that trajectory is
        stopped at its last finite state, which it keeps).
    """

    t: FloatArray
    x: FloatArray
    converged: np.ndarray
    min_h: FloatArray
    status: tuple[str, ...] = ()

    @property
    def finite(self) -> np.ndarray:
        """``(K,)`` flags: the trajectory never met a non-finite field value."""
        return np.array([s != "non-finite" for s in self.status], dtype=bool)

    @property
    def final(self) -> FloatArray:
        """Last states ``(K, n)``."""
        return self.x[-1]


def simulate_rk4_batch(
    field: Callable[[FloatArray, float], FloatArray],
    X0: ArrayLike,
    t_final: float,
    dt: float,
    obstacles: Sequence[Obstacle] | ObstacleSet = (),
    goal: ArrayLike | None = None,
    goal_tol: float = 1e-3,
) -> BatchTrajectory:
    """Fixed-step RK4 of ``K`` states at once; ``field(X, t) -> Ẋ`` takes ``(K, n)``.

    Made for the batch paths (``EDSM.modulate`` of a ``(K, n)`` array): one call per RK4 stage
    for all trajectories. Trajectories within ``goal_tol`` of ``goal`` are frozen; the run ends
    when all are (or at ``t_final``). ``min_h`` is tracked at every step.
    """
    X = np.array(as_real_array(X0, "X0"), ndmin=2)
    if X.ndim != 2 or X.shape[0] == 0 or X.shape[1] == 0:
        raise ShapeError(f"X0 must be a (K, n) array, got shape {np.shape(X0)}")
    if not np.isfinite(X).all():
        raise NonFiniteError(f"X0 must be finite, got shape {X.shape} with NaN/inf entries")
    T = positive(t_final, "t_final", " [s]")
    h = positive(dt, "dt", " [s]")
    tol = positive(goal_tol, "goal_tol", " [state units]")
    oset = _as_set(obstacles)
    g = None if goal is None else as_vector(goal, "goal", X.shape[1])
    steps = step_count(T, h)
    if steps * X.size > 50 * MAX_STEPS:
        raise InputError(f"{steps:,} steps of {X.shape[0]} states of dimension {X.shape[1]} is "
                         f"{steps * X.size:.3g} stored numbers: at most {50 * MAX_STEPS:.3g} fit "
                         "in memory (fewer steps or states)")
    K = X.shape[0]
    N = len(oset)
    min_h = oset.evaluate_batch(X, 0.0)[0] if N else np.zeros((K, 0))
    xs = [X.copy()]
    ts = [0.0]
    done = np.zeros(K, dtype=bool) if g is None else np.linalg.norm(X - g, axis=1) < tol

    def fld(Z: FloatArray, t: float) -> FloatArray:
        return field_output(field(Z, t), field, Z.shape, "the shape of its (K, n) input")

    broken = np.zeros(K, dtype=bool)  # a NaN/inf step: stopped there, status "non-finite"
    for k in range(steps):
        if done.all():
            break
        t = k * h
        act = ~done
        Z = X[act]
        with np.errstate(over="ignore", invalid="ignore"):  # reported as a status instead
            _, stages = rk4_stages(fld, Z, t, h)
            new = Z + h * stages / 6.0
        bad = ~np.isfinite(new).all(axis=1)
        X = X.copy()
        if bad.any():
            rows = np.flatnonzero(act)[bad]
            broken[rows] = done[rows] = True
            act[rows] = False
            new = new[~bad]
        X[act] = new
        if N and act.any():
            min_h[act] = np.minimum(min_h[act], oset.evaluate_batch(X[act], t + h)[0])
        if g is not None:
            done |= np.linalg.norm(X - g, axis=1) < tol
        xs.append(X)
        ts.append(t + h)
    conv = np.zeros(K, dtype=bool) if g is None else np.linalg.norm(X - g, axis=1) < tol
    conv &= ~broken
    status = tuple("non-finite" if b else "converged" if c else "completed"
                   for b, c in zip(broken.tolist(), conv.tolist()))
    return BatchTrajectory(np.array(ts), np.array(xs), conv, min_h, status)


def simulate_ivp(
    field: Field,
    x0: ArrayLike,
    t_final: float,
    obstacles: Sequence[Obstacle] | ObstacleSet = (),
    goal: ArrayLike | None = None,
    goal_tol: float = 1e-3,
    rtol: float = 1e-8,
    atol: float = 1e-10,
    max_step: float = np.inf,
    method: str = "RK45",
) -> Trajectory:
    """Adaptive integration with surface-crossing events (:func:`scipy.integrate.solve_ivp`).

    The run stops when a trajectory reaches any obstacle surface ``h = 0`` from outside
    (status ``"surface"``) or, with ``goal``, comes within ``goal_tol`` of it.

    Parameters
    ----------
    field
        ``field(x, t) -> ẋ``.
    x0
        Initial state ``(n,)``.
    t_final
        Horizon [s].
    obstacles
        Obstacles whose surfaces are terminal events.
    goal, goal_tol
        Convergence event.
    rtol, atol, max_step, method
        Passed to :func:`scipy.integrate.solve_ivp`.
    """
    from scipy.integrate import solve_ivp

    x = as_vector(x0, "x0")
    T = positive(t_final, "t_final", " [s]")
    tol = positive(goal_tol, "goal_tol", " [state units]")
    rtol = positive(rtol, "rtol")
    atol = positive(atol, "atol")
    ms = real_number(max_step, "max_step", " [s]")  # an array is an error, not a truth test
    max_step = np.inf if ms == np.inf else positive(ms, "max_step", " [s]")
    oset = _as_set(obstacles)
    events: list[Callable[..., float]] = []
    for i in range(len(oset)):
        def ev(t: float, y: FloatArray, i: int = i) -> float:
            return float(oset.evaluate_finite(i, y[None, :], t)[0][0])
        ev.terminal = True  # type: ignore[attr-defined]
        ev.direction = -1  # type: ignore[attr-defined]
        events.append(ev)
    if goal is not None:
        gv = as_vector(goal, "goal", x.shape[0])

        def goal_ev(t: float, y: FloatArray) -> float:
            return float(np.linalg.norm(y - gv) - tol)
        goal_ev.terminal = True  # type: ignore[attr-defined]
        goal_ev.direction = -1  # type: ignore[attr-defined]
        events.append(goal_ev)

    def rhs(t: float, y: FloatArray) -> FloatArray:
        return field_output(field(y, t), field, x.shape, "the shape of x0")

    sol = solve_ivp(rhs, (0.0, T), x, method=method, rtol=rtol, atol=atol,
                    max_step=max_step, events=events or None)
    status = "completed" if sol.status == 0 else (sol.message if sol.status < 0 else "")
    if sol.status == 1:
        hit_surface = any(len(e) for e in sol.t_events[: len(oset)])
        status = "surface" if hit_surface else "converged"
    xs = sol.y.T
    ts = sol.t
    vs = np.array([rhs(ti, xi) for ti, xi in zip(ts, xs)])
    return Trajectory(ts, xs, vs, status, _min_h(oset, ts, xs))
