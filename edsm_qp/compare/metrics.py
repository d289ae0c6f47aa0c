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
``hold_entries``       scenarios with a ``control_period`` (zero-order hold): trajectories with
                       a barrier ``h_i < -1e-9`` at a control sample [count]
``hold_certified``     the method's output carries the hold's theorem (built with
                       ``sample_time``; a QP filter: no call needed slack) [1 or 0]
``converged``          fraction of trajectories ending within ``goal_tol`` of the goal *without
                       entering an obstacle* (DS: a run through an obstacle is not converged) [-]
``reached``            DS: fraction ending within ``goal_tol`` of the goal, collided or not [-]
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
``peak_load_factor``   fixed-wing: largest load factor ``n_z`` of the aircraft [g]
                       (``accel_error``: RMS of achieved minus commanded normal acceleration)
``peak_bank``          fixed-wing: largest bank angle [deg]
``t_median_us`` ...    compute time of one step call (median, p95, p99, max) [µs]
``solver_failures``    QP calls not solved (status other than solved) or fallen back [count]
``max_slack``          largest QP slack [rate units]; ``violated_steps`` calls with slack > tol
=====================  ==========================================================================

Every row with per-call times also holds ``t_hist`` (in ``results.json`` only, not a CSV
column): the per-call times binned on the fixed log grid of :data:`HIST_EDGES_S`
(:func:`timing_histogram`), so the percentiles of the calls *pooled* over seeds, scenarios and
runs are known to one bin (:func:`pooled_percentile`), not only each run's own.

:data:`METRICS` is the metric table: one :class:`Metric` record per column (header, unit,
aggregation, which way is better, tie and violation tolerances, terminal header);
:data:`COLUMNS`, :data:`HIGHER_IS_BETTER`, :data:`LOWER_IS_BETTER`, :data:`TIMING_COLUMNS`, the
report's summary and terminal tables and the scenario kinds' summary columns are derived from it.

Timing columns (``t_*_us``, ``wall_s``) are the only ones that differ between two runs with the
same seeds; :data:`TIMING_COLUMNS` names them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..obstacles import ExpandedObstacle, Sphere

__all__ = [
    "COLUMNS",
    "HOLD_TOL",
    "HIGHER_IS_BETTER",
    "HIST_BINS",
    "HIST_EDGES_S",
    "HIST_KEY",
    "HIST_RATIO",
    "LOWER_IS_BETTER",
    "METRIC",
    "METRICS",
    "TIMING_COLUMNS",
    "TIMING_KEYS",
    "TRACE_POINTS",
    "Metric",
    "check_histogram",
    "clearance_history",
    "pooled_percentile",
    "summary_column",
    "timing_histogram",
    "timing_stats",
    "trace_indices",
]

@dataclass(frozen=True)
class Metric:
    """One column of the tidy rows: what it is, how it is summed up and which way is better.

    Attributes
    ----------
    key
        Row key (a column of ``results.csv``).
    header
        Header of its summary column (a scenario kind may use its own, with its units: see
        :class:`~edsm_qp.compare.kinds.ScenarioKind`); ``""`` for identity columns.
    unit
        Unit (``"-"`` dimensionless, ``"state units"`` / ``"m"`` by scenario kind, ``""``
        for identity and text columns).
    how
        Aggregation over seeds in a summary: ``"sum"``, ``"min"``, ``"max"``, ``"mean"``,
        ``"median"``; ``""`` for columns that are not summed up.
    better
        ``"higher"`` or ``"lower"`` (the report marks the best method by it), ``""`` when
        neither is better.
    tie
        Absolute tolerance under which two summary values are a tie.
    violation
        A value above it is a violation (drawn red; ``None``: never).
    short
        Header of the terminal table (``""``: the summary header); ``terminal=False`` leaves
        the column out of the terminal table (it stays in the reports and the files).
    timing
        The column differs between two runs with the same seeds (a compute or wall time).
    display
        How the report prints it: ``""`` a number (3 significant figures, exact zeros as 0),
        ``"percent"`` a rate in [0, 1] (or a bool) as a percentage.
    """

    key: str
    header: str = ""
    unit: str = ""
    how: str = ""
    better: str = ""
    tie: float = 0.0
    violation: float | None = None
    short: str = ""
    terminal: bool = True
    timing: bool = False
    display: str = ""


_US = "µs"
#: The metric table: every column of the tidy rows, in file order.
METRICS: tuple[Metric, ...] = (
    Metric("kind"),
    Metric("scenario"),
    Metric("method"),
    Metric("seed"),
    Metric("params"),
    Metric("status"),
    Metric("n_traj", unit="count"),
    Metric("collisions", "collisions", "count", "sum", "lower", short="coll."),
    Metric("collision_free", "collision-free [%]", "-", "mean", "higher", terminal=False,
           display="percent"),
    Metric("min_clearance", "min clearance", "state units, m or h", "min", "higher",
           short="clear."),
    Metric("clearance_measure"),
    Metric("upper_violation", "upper viol. [state units/s]", "state units/s", "max", "lower",
           tie=1e-9, violation=1e-6, short="ẋU err"),
    Metric("upper_violation_int", "upper viol. ∫", "state units", "max", terminal=False),
    Metric("limit_violation", "limit use [-]", "-", "max", "lower", tie=1e-9,
           violation=1.0 + 1e-6, short="limit use"),
    Metric("hold_entries", "hold entries", "count", "sum", "lower", violation=0.0,
           terminal=False),
    Metric("hold_certified", "hold-safe [-]", "-", "min", "higher", short="ZOH"),
    Metric("converged", "converged [%]", "-", "mean", "higher", short="conv.",
           display="percent"),
    Metric("reached", "reached (collided or not) [%]", "-", "mean", "", terminal=False,
           display="percent"),
    Metric("final_error", "final error", "state units", "max", "lower"),
    Metric("intercepted", "intercepted [%]", "bool", "mean", "higher", short="hit",
           display="percent"),
    Metric("intercept_time", "intercept time [s]", "s", "mean", "lower", terminal=False),
    Metric("miss_distance", "miss [m]", "m", "max", "lower", terminal=False),
    Metric("peak_overload_g", "peak overload [g]", "g", "max", "lower", short="peak [g]"),
    Metric("effort", "effort", "units²/s³ or units²/s", "mean", "lower", terminal=False),
    Metric("path_length", "path length", "state units", "mean", "lower", terminal=False),
    Metric("time_to_goal", "time to goal [s]", "s", "mean", "lower", short="t goal"),
    Metric("tracking_error", "tracking err. [m]", "m", "max", "lower", short="track"),
    Metric("accel_error", "accel. err. rms [m/s²]", "m/s²", "max", "lower", short="acc rms"),
    Metric("peak_thrust", "peak thrust [×weight]", "× weight", "max", "lower", short="thrust"),
    Metric("peak_tilt", "peak tilt [deg]", "deg", "max", "lower", short="tilt"),
    Metric("peak_load_factor", "peak load factor [g]", "g", "max", "lower", short="n [g]"),
    Metric("peak_bank", "peak bank [deg]", "deg", "max", "lower", short="bank"),
    Metric("calls", "calls", "count", "sum"),
    Metric("t_median_us", f"t median [{_US}]", _US, "median", "lower", short=f"med [{_US}]",
           timing=True),
    Metric("t_p95_us", f"t p95 [{_US}]", _US, "median", "lower", timing=True),
    # over seeds the largest per-run p99: an upper bound on the p99 of the pooled calls
    Metric("t_p99_us", f"t p99 [{_US}]", _US, "max", "lower", short=f"p99 [{_US}]",
           timing=True),
    Metric("t_max_us", f"t max [{_US}]", _US, "max", "lower", timing=True),
    Metric("solver_failures", "QP failures", "count", "sum", "lower", violation=0.0,
           terminal=False),
    Metric("max_slack", "max slack", "constraint units", "max", "lower", tie=1e-6, violation=1e-6,
           terminal=False),
    Metric("violated_steps", "QP violated calls", "count", "sum", "lower", violation=0.0,
           short="QP viol"),
    Metric("wall_s", "wall time [s]", "s", "sum", timing=True),
    # the disturbances a multirotor flight met (edsm_qp.compare.multirotor)
    Metric("wind_max", "max wind [m/s]", "m/s", "max", terminal=False),
    Metric("noise_p", "noise σ_p [m]", "m", "max", terminal=False),
    Metric("noise_v", "noise σ_v [m/s]", "m/s", "max", terminal=False),
    Metric("latency", "latency [periods]", "count", "max", terminal=False),
    Metric("margin", "margin α [m]", "m", "max", terminal=False),
)
#: The metric table by key.
METRIC: dict[str, Metric] = {m.key: m for m in METRICS}

COLUMNS: tuple[str, ...] = tuple(m.key for m in METRICS)
#: Columns that differ between two runs with the same seeds.
TIMING_COLUMNS: frozenset[str] = frozenset(m.key for m in METRICS if m.timing)
#: Row key of the per-call time histogram (:func:`timing_histogram`).
HIST_KEY = "t_hist"
#: Every row key that differs between two runs with the same seeds (the timing columns and
#: the time histogram).
TIMING_KEYS: frozenset[str] = TIMING_COLUMNS | {HIST_KEY}
#: Metrics where a larger value is better (for highlighting the best method).
HIGHER_IS_BETTER: frozenset[str] = frozenset(m.key for m in METRICS if m.better == "higher")
#: Metrics where a smaller value is better.
LOWER_IS_BETTER: frozenset[str] = frozenset(m.key for m in METRICS if m.better == "lower")


def summary_column(key: str, header: str = "") -> tuple[str, str, str]:
    """``(key, header, aggregation)`` of a summary table from the metric table (``header``
    overrides the metric's)."""
    m = METRIC[key]
    return key, header or m.header, m.how


#: A trajectory *collided* when its clearance (distance to a sphere or ball, ``h`` of other
#: shapes) falls below ``-COLLISION_TOL``: the fixed-step RK4 of the comparison undershoots a
#: surface it slides along by up to ~1e-3 at dt = 0.01 (worst seen for EDSM: -8.7e-4 in h, 1 run
#: in 500; it shrinks like dt², see tests/test_clutter_safety.py), which is integration error,
#: not an entry (a real entry goes to -1e-2 ... -1).
COLLISION_TOL = 1e-3

#: A trajectory entered under the zero-order hold when some barrier is below ``-HOLD_TOL`` at a
#: control sample (the samples are what the hold's theorem certifies; round-off only).
HOLD_TOL = 1e-9


#: Largest number of samples kept per trajectory in a trace (plots only).
TRACE_POINTS = 400


def trace_indices(n: int) -> np.ndarray:
    """At most :data:`TRACE_POINTS` evenly spread indices of ``n`` samples (first and last
    included), for a trace."""
    return np.unique(np.linspace(0, n - 1, min(n, TRACE_POINTS)).round().astype(int))


#: Bins of the per-call time histogram: log-spaced from 0.1 µs to 1 s [count].
HIST_BINS = 200
#: Bin edges of the per-call time histogram [s], ``(HIST_BINS + 1,)``; a time below the first
#: edge counts in the first bin, one above the last in the last bin.
HIST_EDGES_S: np.ndarray = np.logspace(-7.0, 0.0, HIST_BINS + 1)
HIST_EDGES_S.flags.writeable = False
#: Ratio of a bin's upper to its lower edge (10^(7/200) ≈ 1.084: a bin is 8.4 % wide) [-].
HIST_RATIO = float(10.0 ** (7.0 / HIST_BINS))


def timing_histogram(seconds: np.ndarray) -> dict[str, Any]:
    """The per-call times binned on :data:`HIST_EDGES_S`, stored compactly.

    Returns ``{"start": i, "counts": [c_i, c_{i+1}, ...]}``: the counts (ints) of bins ``i``
    up to the last non-empty one (bin ``k`` holds the times in
    ``[HIST_EDGES_S[k], HIST_EDGES_S[k+1])``; times outside the grid count in its end bins).

    Parameters
    ----------
    seconds
        Per-call wall times [s], shape ``(K,)``, ``K >= 1``.
    """
    s = np.asarray(seconds, dtype=float).ravel()
    k = np.clip(np.searchsorted(HIST_EDGES_S, s, side="right") - 1, 0, HIST_BINS - 1)
    counts = np.bincount(k, minlength=HIST_BINS)
    nz = np.flatnonzero(counts)
    lo, hi = (int(nz[0]), int(nz[-1]) + 1) if nz.size else (0, 0)
    return {"start": lo, "counts": [int(c) for c in counts[lo:hi]]}


def check_histogram(value: Any) -> str | None:
    """``None`` when ``value`` is a histogram as :func:`timing_histogram` writes it, else what
    is wrong with it (for the error message of a results file)."""
    if not isinstance(value, dict) or set(value) != {"start", "counts"}:
        return "an object with 'start' and 'counts'"
    start, counts = value["start"], value["counts"]
    if not isinstance(start, int) or isinstance(start, bool) or not 0 <= start < HIST_BINS:
        return f"'start' a whole number in 0 .. {HIST_BINS - 1}"
    if not isinstance(counts, list) or start + len(counts) > HIST_BINS or not all(
            isinstance(c, int) and not isinstance(c, bool) and c >= 0 for c in counts):
        return f"'counts' a list of whole numbers >= 0 ending by bin {HIST_BINS}"
    return None


def _dense(hist: Any) -> np.ndarray:
    out = np.zeros(HIST_BINS, dtype=np.int64)
    start = int(hist["start"])
    counts = np.asarray(hist["counts"], dtype=np.int64)
    out[start:start + counts.size] = counts
    return out


def pooled_percentile(hists: Any, q: float) -> float | None:
    r"""The ``q``-th percentile [µs] of the calls pooled over the histograms ``hists``.

    Of the sorted pooled times :math:`s_0 \le \dots \le s_{N-1}`, numpy's (linear)
    percentile lies in :math:`[s_{\lfloor r \rfloor}, s_{\lceil r \rceil}]` with
    :math:`r = q (N - 1) / 100`; the value returned is the upper edge of the bin holding
    :math:`s_{\lceil r \rceil}`: an upper bound on the pooled percentile, at most one bin
    (:data:`HIST_RATIO`, 8.4 %) above :math:`s_{\lceil r \rceil}` (for times inside the grid,
    0.1 µs .. 1 s).  ``None`` when the histograms hold no call.

    Parameters
    ----------
    hists
        Histograms of :func:`timing_histogram` (an iterable).
    q
        Percentile [%], in [0, 100].
    """
    total = np.zeros(HIST_BINS, dtype=np.int64)
    for h in hists:
        total += _dense(h)
    n = int(total.sum())
    if n == 0:
        return None
    rank = math.ceil(q / 100.0 * (n - 1) - 1e-9)  # 0-based rank of s_ceil(r)
    k = int(np.searchsorted(np.cumsum(total), rank + 1))
    return float(HIST_EDGES_S[k + 1] * 1e6)


def timing_stats(seconds: np.ndarray) -> dict[str, Any]:
    """Median, 95th and 99th percentile and maximum of per-call times, in microseconds, and
    their histogram (``t_hist``, :func:`timing_histogram`).

    Parameters
    ----------
    seconds
        Per-call wall times [s], shape ``(K,)``.
    """
    s = np.asarray(seconds, dtype=float)
    if s.size == 0:
        return {"t_median_us": None, "t_p95_us": None, "t_p99_us": None, "t_max_us": None,
                HIST_KEY: None}
    us = s * 1e6
    return {
        "t_median_us": float(np.median(us)),
        "t_p95_us": float(np.percentile(us, 95)),
        "t_p99_us": float(np.percentile(us, 99)),
        "t_max_us": float(np.max(us)),
        HIST_KEY: timing_histogram(s),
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
