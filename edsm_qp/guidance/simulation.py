"""Closed-loop simulation of the engagement, planar (d = 2) or 3-D (d = 3).

The guidance law is called at ``control_rate`` [Hz] (default 100 Hz, the paper's) and its
command is held (zero-order hold) while the kinematics of every body (UAV, target, obstacles:
``p_dot = s [cos h, sin h]``, ``h_dot`` = turn rate; the UAV's is ``a / v``) are integrated by
RK4 at ``substeps`` steps per control period.  In 3-D every body's state is
``(x, y, z, psi, gamma)`` with ``p_dot = s (cos g cos psi, cos g sin psi, sin g) + (0, 0, w_z)``
(``w_z`` an obstacle's vertical speed), the UAV turned by ``psi_dot = a_1 / (v cos g)``,
``gamma_dot = a_2 / v`` (:mod:`edsm_qp.guidance.engagement`); with ``z``, ``gamma`` and ``a_2``
zero these are the planar equations with the same floating-point operations, so one loop runs
both; what differs between the dimensions (state layout, right-hand side, snapshot, norms) is
one :class:`~edsm_qp.guidance.motion.Motion` chosen once per run.  The run stops

* at interception: the range, tracked on every RK4 step with the relative motion taken as
  linear within the step, falls to ``hit_radius`` (default 1 m);
* at closest approach past the target: the range grows while the target is behind the UAV
  (``(p_t - p) . v_uav < 0``) **[our choice of stop rule]**;
* at the time limit ``t_max``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import InputError
from .engagement import Engagement
from .laws import G0, GuidanceLaw, make_law
from .motion import Motion, motion_for
from .scenarios import GuidanceScenario

__all__ = ["GuidanceMetrics", "GuidanceResult", "run_sweep", "simulate"]


def _ro(a: np.ndarray) -> np.ndarray:
    a.flags.writeable = False
    return a


@dataclass(frozen=True)
class GuidanceMetrics:
    """Summary of one run.

    Attributes
    ----------
    intercepted : bool
        The range fell to the hit radius.
    intercept_time : float or None
        Time of interception [s] (``None`` if not intercepted).
    miss_distance : float
        Smallest range to the target over the run [m].
    min_clearance : (N,) ndarray
        Smallest ``d_i - R_i`` per obstacle [m] (negative: the safety circle was entered).
    collided : bool
        Some ``min_clearance`` is negative.
    peak_overload_g : float
        ``max |a| / G0`` over the commands applied [g].
    effort : float
        Control effort ``integral a^2 dt`` [m^2/s^3].
    path_length : float
        UAV path length [m].
    flight_time : float
        Duration of the run [s].
    stop_reason : str
        ``"intercepted"``, ``"passed"`` (closest approach past the target) or ``"time_limit"``.
    compute_time_median, compute_time_p95, compute_time_p99, compute_time_max : float
        Wall time of one law call [s].
    law_calls : int
        Number of law calls.
    solver_failures : int
        QP calls that did not solve (0 for closed-form laws).
    max_slack : float
        Largest QP slack [m/s^2] (0 for closed-form laws).
    """

    intercepted: bool
    intercept_time: float | None
    miss_distance: float
    min_clearance: np.ndarray
    collided: bool
    peak_overload_g: float
    effort: float
    path_length: float
    flight_time: float
    stop_reason: str
    compute_time_median: float
    compute_time_p95: float
    compute_time_max: float
    law_calls: int
    solver_failures: int
    max_slack: float
    compute_time_p99: float | None = None

    def as_dict(self) -> dict[str, Any]:
        """Plain-Python form (lists and floats), e.g. for JSON."""
        out: dict[str, Any] = {}
        for k, v in self.__dict__.items():
            out[k] = v.tolist() if isinstance(v, np.ndarray) else v
        return out


@dataclass(frozen=True)
class GuidanceResult:
    """Time histories of one run, sampled at the control instants (plus the stop instant).

    Attributes
    ----------
    t : (T,) ndarray
        Time [s].
    uav : (T, d) ndarray
        UAV position [m] (``d`` = 2 or 3, the scenario's dimension).
    heading : (T,) ndarray
        UAV heading [rad].
    target : (T, d) ndarray
        Target position [m].
    target_heading : (T,) ndarray
        Target heading [rad].
    obstacles : (T, N, d) ndarray
        Obstacle centres [m].
    obstacle_heading : (T, N) ndarray
        Obstacle headings [rad].
    accel : (T,) or (T, 2) ndarray
        Command held on ``[t_k, t_{k+1})`` [m/s^2] (the last one repeated at the end); in 3-D
        the components ``(a_1, a_2)`` along ``e_1`` (left) and ``e_2`` (up).
    range_ : (T,) ndarray
        Range to the target [m].
    obstacle_distance : (T, N) ndarray
        Distance to every obstacle centre [m].
    metrics : GuidanceMetrics
    law : str
        Name of the law.
    scenario : GuidanceScenario
    notes : tuple of str
        Flags raised on the way (target inside an obstacle, start inside an obstacle, ...).
    flight_path, target_flight_path : (T,) ndarray
        UAV and target flight-path angles [rad] (zeros in the plane).
    """

    t: np.ndarray
    uav: np.ndarray
    heading: np.ndarray
    target: np.ndarray
    target_heading: np.ndarray
    obstacles: np.ndarray
    obstacle_heading: np.ndarray
    accel: np.ndarray
    range_: np.ndarray
    obstacle_distance: np.ndarray
    metrics: GuidanceMetrics
    law: str
    scenario: GuidanceScenario = field(repr=False)
    notes: tuple[str, ...] = ()
    flight_path: np.ndarray | None = None
    target_flight_path: np.ndarray | None = None

    @property
    def dim(self) -> int:
        """Dimension of the engagement (2 or 3)."""
        return int(self.uav.shape[-1])

    @property
    def accel_norm(self) -> np.ndarray:
        """``|a|`` along the run [m/s^2], ``(T,)`` (the planar ``|accel|``)."""
        a = np.asarray(self.accel)
        return np.abs(a) if a.ndim == 1 else np.hypot(a[:, 0], a[:, 1])

    def engagement(self) -> Engagement:
        """Relative kinematics along the run (shapes ``(T,)`` / ``(T, N)``; 3-D as in
        :func:`~edsm_qp.guidance.engagement`)."""
        zeros = np.zeros(self.t.shape[0])
        fp = self.flight_path if self.flight_path is not None else zeros
        tfp = self.target_flight_path if self.target_flight_path is not None else zeros
        return motion_for(self.scenario).engagement(
            self.uav, self.heading, fp, self.target, self.target_heading, tfp,
            self.obstacles, self.obstacle_heading)

    def gamma(self, k: float | Sequence[float] | None = None,
              alpha: float | Sequence[float] | None = None) -> np.ndarray:
        """``Gamma_i = k (d_i - R_i - alpha) + d_dot_i`` along the run [m/s], ``(T, N)``.

        ``k`` [1/s] and ``alpha`` [m] default to the scenario's ``[guidance]`` values (1, 0).
        """
        g = self.scenario.guidance
        kk = np.asarray(g.get("k", 1.0) if k is None else k, dtype=float)
        aa = np.asarray(g.get("alpha", 0.0) if alpha is None else alpha, dtype=float)
        radii = np.array([o.radius for o in self.scenario.obstacles])
        return self.engagement().gamma(radii, kk, aa)


def _entry(p0: tuple[float, ...], p1: tuple[float, ...], radius: float) -> float:
    """First s in [0, 1] with |p0 + s (p1 - p0)| = radius (0 if already inside)."""
    dd = [b - a for a, b in zip(p0, p1, strict=True)]
    aa = sum(x * x for x in dd)
    bb = sum(a * x for a, x in zip(p0, dd, strict=True))
    cc = sum(a * a for a in p0) - radius * radius
    if cc <= 0.0 or aa == 0.0:
        return 0.0
    disc = max(bb * bb - aa * cc, 0.0)
    return min(1.0, max(0.0, (-bb - math.sqrt(disc)) / aa))


def _law(scenario: GuidanceScenario, law: str | GuidanceLaw,
         law_params: dict[str, Any]) -> GuidanceLaw:
    """The law object of a :func:`simulate` call (checked)."""
    if not isinstance(scenario, GuidanceScenario):
        raise InputError(f"scenario must be a GuidanceScenario, got {type(scenario).__name__}")
    if isinstance(law, str):
        law = make_law(law, scenario, **law_params)
    elif law_params:
        raise InputError(f"law parameters {sorted(law_params)} given with a law object; "
                         "pass them to make_law instead")
    if not callable(law):
        raise InputError(f"law must be a law name or a callable GuidanceLaw, got {law!r}")
    return law


def _start_notes(mo: Motion, S: np.ndarray, radii: np.ndarray,
                 notes: list[str]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Notes on the start (UAV or target inside an obstacle); returns the start's relative
    positions ``(nb - 1, d)``, obstacle distances and the target-inside flags."""
    dim = mo.dim
    rel0 = S[1:, :dim] - S[0, :dim]
    dist0 = mo.norms(rel0)
    for jj in np.flatnonzero(dist0[1:] < radii).tolist():
        notes.append(f"UAV starts inside obstacle {jj}'s safety {mo.shape} "
                     f"(distance {dist0[1 + jj]:.3g} m < R = {radii[jj]:.3g} m)")
    tgt_in = mo.norms(S[2:, :dim] - S[1, :dim]) < radii if mo.n_obs else np.zeros(0, bool)
    for jj in np.flatnonzero(tgt_in).tolist():
        notes.append(f"target starts inside obstacle {jj}'s safety {mo.shape}: interception "
                     "and avoidance conflict")
    return rel0, dist0[1:].copy(), tgt_in


def simulate(
    scenario: GuidanceScenario,
    law: str | GuidanceLaw = "pn+edsm",
    **law_params: Any,
) -> GuidanceResult:
    """Fly one engagement.

    Parameters
    ----------
    scenario : GuidanceScenario
        The engagement (its ``simulation`` table sets rate, substeps, time limit, hit radius).
    law : str or GuidanceLaw
        A law object, or a name for :func:`~edsm_qp.guidance.make_law`; default ``"pn+edsm"``.
    **law_params
        Parameters for :func:`~edsm_qp.guidance.make_law` (only with a law name).

    Returns
    -------
    GuidanceResult
    """
    law = _law(scenario, law, law_params)
    mo = motion_for(scenario)  # everything that depends on the dimension
    sim = scenario.simulation
    dim = mo.dim
    dt_c = 1.0 / sim.control_rate
    n_sub = sim.substeps
    h = dt_c / n_sub
    n_steps = max(1, int(math.ceil(sim.t_max / dt_c - 1e-9)))
    hit = sim.hit_radius
    radii = np.array([o.radius for o in scenario.obstacles], dtype=float)
    S = mo.initial_state()
    deriv = mo.deriv

    cap = n_steps + 2
    t_hist = np.empty(cap)
    s_hist = np.empty((cap, mo.nb, mo.columns))
    a_hist = np.zeros((cap,) + np.shape(mo.zero_command))
    times = np.empty(n_steps + 1)

    notes: list[str] = []
    t = 0.0
    rel0, dmin, tgt_in = _start_notes(mo, S, radii, notes)
    r_vec = tuple(rel0[0].tolist())  # Python floats, as float(x) for each x
    r_prev = math.hypot(*r_vec)
    miss = r_prev
    intercept_time: float | None = None
    stop = "time_limit"
    if r_prev <= hit:
        intercept_time = 0.0
        stop = "intercepted"
        notes.append(f"zero-range start: range {r_prev:.3g} m <= hit radius {hit:.3g} m at t = 0")

    if hasattr(law, "reset"):
        law.reset()
    k = 0
    a: Any = mo.zero_command
    n_calls = 0
    for i_ctrl in range(n_steps):
        t_hist[k] = t
        s_hist[k] = S
        snap = mo.snapshot(t, S)
        t0 = time.perf_counter()
        a_new = law(snap)
        times[n_calls] = time.perf_counter() - t0
        n_calls += 1
        a_new = mo.command(a_new)
        if not mo.finite(a_new):
            if not any(n.startswith("law returned") for n in notes):
                notes.append(f"law returned a non-finite command at t = {t:.3f} s; "
                             "the previous command was held")
            a_new = a
        a = a_new
        a_hist[k] = a
        k += 1
        if stop == "intercepted":
            break
        for i_sub in range(n_sub):
            k1 = deriv(S, t, a)
            k2 = deriv(S + (0.5 * h) * k1, t + 0.5 * h, a)
            k3 = deriv(S + (0.5 * h) * k2, t + 0.5 * h, a)
            k4 = deriv(S + h * k3, t + h, a)
            S = S + (h / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)
            rel = S[1:, :dim] - S[0, :dim]
            dist = mo.norms(rel)
            np.minimum(dmin, dist[1:], out=dmin)
            n_vec = tuple(rel[0].tolist())
            seg = mo.segment_min(r_vec, n_vec)
            miss = min(miss, seg)
            if seg <= hit:
                intercept_time = t + h * _entry(r_vec, n_vec, hit)
                stop = "intercepted"
            r_now = math.hypot(*n_vec)
            # the target is behind the UAV and the range grows: closest approach passed
            if stop != "intercepted" and r_now > r_prev and mo.ahead(n_vec, S) < 0.0:
                stop = "passed"
            t = (i_ctrl * n_sub + i_sub + 1) * h
            r_vec, r_prev = n_vec, r_now
            if stop != "time_limit":
                break
        if stop != "time_limit":
            break
    if t > t_hist[k - 1]:
        t_hist[k] = t
        s_hist[k] = S
        a_hist[k] = a
        k += 1
    return _result(scenario, law, mo, t_hist[:k].copy(), s_hist[:k], a_hist[:k].copy(),
                   times[:n_calls], radii, dmin, tgt_in, miss, intercept_time, stop, notes)


def _result(scenario: GuidanceScenario, law: GuidanceLaw, mo: Motion, tt: np.ndarray,
            sh_: np.ndarray, acc: np.ndarray, ct: np.ndarray, radii: np.ndarray,
            dmin: np.ndarray, tgt_in: np.ndarray, miss: float, intercept_time: float | None,
            stop: str, notes: list[str]) -> GuidanceResult:
    """The :class:`GuidanceResult` of a run from its histories (``T`` samples)."""
    dim = mo.dim
    ih = mo.heading_column
    T = tt.shape[0]
    uav = sh_[:, 0, :dim].copy()
    target = sh_[:, 1, :dim].copy()
    obst = sh_[:, 2:, :dim].copy()
    rng = mo.norms_along(target - uav)
    odist = mo.norms_along(obst - uav[:, None, :])
    if mo.n_obs:
        tin = mo.norms_along(obst - target[:, None, :]) < radii
        for jj in np.flatnonzero(tin.any(axis=0) & ~tgt_in).tolist():
            notes.append(f"target enters obstacle {jj}'s safety {mo.shape} during the run")

    amag = mo.accel_norm(acc)
    applied = amag[:-1] if T > 1 else amag
    effort = float(np.sum(amag[:-1] ** 2 * np.diff(tt))) if T > 1 else 0.0
    clearance = dmin - radii
    metrics = GuidanceMetrics(
        intercepted=intercept_time is not None,
        intercept_time=intercept_time,
        miss_distance=float(miss),
        min_clearance=_ro(clearance),
        collided=bool(np.any(clearance < 0.0)),
        peak_overload_g=float(np.max(applied) / G0),
        effort=effort,
        path_length=float(mo.v * tt[-1]),
        flight_time=float(tt[-1]),
        stop_reason=stop,
        compute_time_median=float(np.median(ct)),
        compute_time_p95=float(np.percentile(ct, 95)),
        compute_time_max=float(np.max(ct)),
        compute_time_p99=float(np.percentile(ct, 99)),
        law_calls=int(ct.shape[0]),
        solver_failures=int(getattr(law, "solver_failures", 0)),
        max_slack=float(getattr(law, "max_slack", 0.0)),
    )
    return GuidanceResult(
        t=_ro(tt), uav=_ro(uav), heading=_ro(sh_[:, 0, ih].copy()), target=_ro(target),
        target_heading=_ro(sh_[:, 1, ih].copy()), obstacles=_ro(obst),
        obstacle_heading=_ro(sh_[:, 2:, ih].copy()), accel=_ro(acc), range_=_ro(rng),
        obstacle_distance=_ro(odist), metrics=metrics,
        law=str(getattr(law, "name", type(law).__name__)), scenario=scenario,
        notes=tuple(notes),
        flight_path=_ro(mo.flight_path(sh_, 0)),
        target_flight_path=_ro(mo.flight_path(sh_, 1)),
    )


def run_sweep(scenario: GuidanceScenario, law: str | None = None,
              values: Sequence[float] | None = None,
              parameter: str | None = None) -> tuple[tuple[float, GuidanceResult], ...]:
    """Run a parameter sweep (the scenario's ``[sweep]`` table unless overridden).

    Parameters
    ----------
    scenario : GuidanceScenario
    law : str, optional
        Law name; default the sweep's (``"pn+edsm"``).
    values : sequence of float, optional
        Parameter values; default the sweep's.
    parameter : str, optional
        Law parameter swept (``"alpha"`` [m], ``"tau"`` [-], ...); default the sweep's.

    Returns
    -------
    tuple of (value, GuidanceResult)
    """
    sw = scenario.sweep
    if sw is None and (parameter is None or values is None):
        raise InputError(f"scenario {scenario.name!r} has no [sweep] table; give parameter "
                         "and values")
    par = parameter if parameter is not None else sw.parameter  # type: ignore[union-attr]
    vals = tuple(values) if values is not None else sw.values  # type: ignore[union-attr]
    name = law if law is not None else (sw.law if sw is not None else "pn+edsm")
    if par == "m" and not all(isinstance(x, (int, float)) and not isinstance(x, bool)
                              and float(x).is_integer() for x in vals):
        raise InputError(f"m is a whole number of obstacle rows, got values {list(vals)!r}")
    cast = int if par == "m" else float  # m = 1.7 is refused above, never truncated to 1
    return tuple((float(x), simulate(scenario, name, **{par: cast(x)})) for x in vals)
