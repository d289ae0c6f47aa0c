r"""Metrics of the comparison (MATH §7) and the tidy row schema.

One row per method × scenario × seed (× parameter point of a sweep).  A DS row aggregates the
scenario's bundle of initial states (worst case for safety, mean for effort / path length).

Columns (``None`` where a metric does not apply):

=====================  ==========================================================================
``collisions``         trajectories that entered an obstacle (any ``h_i < -1e-9``)  [count]
``min_clearance``      smallest distance to an obstacle surface: Euclidean for spheres/circles
                       [state units, m for UAV], the barrier value ``h`` for other shapes [-]
``clearance_measure``  what ``min_clearance`` is in that scenario: ``"distance"`` (every
                       obstacle a sphere / circle / ball), ``"h"`` (none), ``"mixed"``
``upper_violation``    :math:`\max |\dot x_U - f_U(x)|` over every call [state units/s]
``upper_violation_int`` :math:`\int |\dot x_U - f_U(x)|\,dt` (worst trajectory) [state units]
``limit_violation``    :math:`\max |u| / u_{max}` (>1 means the limit was exceeded) [-]
``converged``          fraction of trajectories ending within ``goal_tol`` of the goal [-]
``final_error``        largest final distance to the goal [state units]
``intercepted``        UAV reached the target [bool]
``intercept_time``     [s];  ``miss_distance`` [m];  ``peak_overload_g`` [g]
``effort``             :math:`\int |u|^2 dt` (mean over trajectories); ``u`` is the lower part of
                       :math:`\dot x` (first-order DS: :math:`\dot x`) [units^2/s^3 or
                       units^2/s]; UAV: :math:`\int a^2 dt` [m^2/s^3]
``path_length``        mean length of the path (position part for second-order systems)
``time_to_goal``       multirotor: time to enter ``goal_tol`` of the goal [s] (``converged``:
                       reached the goal, 1 or 0; ``min_clearance``: true vehicle ball to true
                       obstacle [m])
``tracking_error``     multirotor: largest gap between the reference position and the flown one
                       one control period later [m]
``accel_error``        multirotor: RMS of flown minus commanded acceleration (the lag) [m/s²]
``peak_thrust``        multirotor: largest collective rotor thrust [× weight]
``peak_tilt``          multirotor: largest tilt of the body z axis [deg]
``t_median_us`` ...    compute time of one step call (median, p95, p99, max) [µs]
``solver_failures``    QP calls not solved (status other than solved) or fallen back [count]
``max_slack``          largest QP slack [rate units]; ``violated_steps`` calls with slack > tol
=====================  ==========================================================================

Timing columns (``t_*_us``, ``wall_s``) are the only ones that differ between two runs with the
same seeds; :data:`TIMING_COLUMNS` names them.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = [
    "COLUMNS",
    "HIGHER_IS_BETTER",
    "LOWER_IS_BETTER",
    "TIMING_COLUMNS",
    "clearance_history",
    "timing_stats",
]

COLUMNS: tuple[str, ...] = (
    "kind",
    "scenario",
    "method",
    "seed",
    "params",
    "status",
    "n_traj",
    "collisions",
    "collision_free",
    "min_clearance",
    "clearance_measure",
    "upper_violation",
    "upper_violation_int",
    "limit_violation",
    "converged",
    "final_error",
    "intercepted",
    "intercept_time",
    "miss_distance",
    "peak_overload_g",
    "effort",
    "path_length",
    "time_to_goal",
    "tracking_error",
    "accel_error",
    "peak_thrust",
    "peak_tilt",
    "calls",
    "t_median_us",
    "t_p95_us",
    "t_p99_us",
    "t_max_us",
    "solver_failures",
    "max_slack",
    "violated_steps",
    "wall_s",
)
TIMING_COLUMNS: frozenset[str] = frozenset(
    {"t_median_us", "t_p95_us", "t_p99_us", "t_max_us", "wall_s"})
#: Metrics where a larger value is better (for highlighting the best method).
HIGHER_IS_BETTER: frozenset[str] = frozenset(
    {"min_clearance", "converged", "intercepted", "collision_free"})
#: Metrics where a smaller value is better.
LOWER_IS_BETTER: frozenset[str] = frozenset(
    {
        "collisions",
        "upper_violation",
        "limit_violation",
        "final_error",
        "intercept_time",
        "miss_distance",
        "peak_overload_g",
        "effort",
        "path_length",
        "time_to_goal",
        "tracking_error",
        "accel_error",
        "peak_thrust",
        "peak_tilt",
        "t_median_us",
        "t_p95_us",
        "t_p99_us",
        "t_max_us",
        "solver_failures",
        "max_slack",
        "violated_steps",
    }
)

#: A trajectory *collided* when its clearance (distance to a sphere or ball, ``h`` of other
#: shapes) falls below ``-COLLISION_TOL``: the fixed-step RK4 of the comparison undershoots a
#: surface it slides along by up to ~1e-3 at dt = 0.01 (worst seen for EDSM: -8.7e-4 in h, 1 run
#: in 500; it shrinks like dt², see tests/test_clutter_safety.py), which is integration error,
#: not an entry (a real entry goes to -1e-2 ... -1).
COLLISION_TOL = 1e-3


def timing_stats(seconds: np.ndarray) -> dict[str, float | None]:
    """Median, 95th and 99th percentile and maximum of per-call times, in microseconds.

    Parameters
    ----------
    seconds
        Per-call wall times [s], shape ``(K,)``.
    """
    s = np.asarray(seconds, dtype=float)
    if s.size == 0:
        return {"t_median_us": None, "t_p95_us": None, "t_p99_us": None, "t_max_us": None}
    us = s * 1e6
    return {
        "t_median_us": float(np.median(us)),
        "t_p95_us": float(np.percentile(us, 95)),
        "t_p99_us": float(np.percentile(us, 99)),
        "t_max_us": float(np.max(us)),
    }


def clearance_history(
    obstacles: tuple[Any, ...], t: np.ndarray, X: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Barrier values and clearances of every obstacle along a trajectory.

    Parameters
    ----------
    obstacles
        Obstacles with the ``evaluate`` contract.
    t
        Times [s], ``(T,)``.
    X
        States, ``(T, n)``.

    Returns
    -------
    h
        Barrier values ``(T, N)`` [-].
    clearance
        ``(T, N)``: Euclidean distance to the surface for spheres and for the balls of
        expanded obstacles (not their barrier) [state units], ``h`` for other obstacle types.
    """
    from ..obstacles import ExpandedObstacle, Sphere

    T = X.shape[0]
    N = len(obstacles)
    H = np.empty((T, N))
    C = np.empty((T, N))
    for j, obs in enumerate(obstacles):
        moving = bool(np.any(obs.velocity_at(0.0) != 0)) if hasattr(obs, "velocity_at") else True
        if moving:
            h = np.array([float(obs.evaluate(X[k], float(t[k]))[0]) for k in range(T)])
        else:
            h = np.asarray(obs.evaluate(X, 0.0)[0], dtype=float)
        H[:, j] = h
        if isinstance(obs, ExpandedObstacle):  # the ball itself, not its expanded barrier
            P = X[:, list(obs.position)]
            centres = obs.center[None, :] + np.asarray(t, dtype=float)[:, None] * obs.velocity
            C[:, j] = np.linalg.norm(P - centres, axis=1) - obs.radius
        elif isinstance(obs, Sphere):
            if moving:
                centres = np.array([obs.center_at(float(tk)) for tk in t])
            else:
                centres = np.broadcast_to(obs.center_at(0.0), X.shape)
            C[:, j] = np.linalg.norm(X - centres, axis=1) - obs.radius
        else:
            C[:, j] = h
    return H, C
