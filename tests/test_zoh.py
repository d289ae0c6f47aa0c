"""The zero-order hold (``sample_time``, edsm_qp.modulation.hold): bad input, the obstacles it
refuses, the paths equal to the reference, the one-step theorem on random states, the issue's
50 Hz reproducer, the filter's row floors, and the closed loop on 1,024 seeded scenes."""

from __future__ import annotations

import math

import numpy as np
import pytest
from support.zoh_scenes import SEED, first_order, run, second_order

from edsm_qp import (
    EDSM,
    Ellipsoid,
    ExpandedObstacle,
    HalfSpace,
    InputError,
    Obstacle,
    SafetyFilter,
    Sphere,
    evaluate_obstacles,
)
from edsm_qp.modulation import safe as safe_mod

BAD = [0.0, -0.01, math.nan, math.inf, -math.inf, True, False, "0.02", [0.02], None]


@pytest.mark.parametrize("bad", BAD[:-1], ids=repr)
@pytest.mark.parametrize("make", ["EDSM", "SafetyFilter"])
def test_bad_sample_time_names_it(bad, make):
    obs = [Sphere([0.0, 0.0], 1.0)]
    with pytest.raises(InputError, match="sample_time"):
        if make == "EDSM":
            EDSM(obs, sample_time=bad)
        else:
            SafetyFilter(obs, sample_time=bad)


class _Blob(Obstacle):
    dim = 2

    def _evaluate(self, X, t):
        h = (X * X).sum(axis=1) - 1.0
        return h, 2.0 * X, np.zeros(X.shape[0])


@pytest.mark.parametrize("obs, upper, what", [
    ([_Blob()], (), "convex"),
    ([ExpandedObstacle([0.0, 0.0], 1.0)], (), "ExpandedObstacle"),
    ([Sphere([0.0, 0.0, 0.0, 0.0], 1.0)], (0, 1), "double integrator"),
    ([ExpandedObstacle([0.0, 0.0], 1.0)], (0,), "upper"),
])
def test_refuses_what_the_hold_does_not_cover(obs, upper, what):
    with pytest.raises(InputError, match=what):
        EDSM(obs, upper=upper, sample_time=0.05)
    with pytest.raises(InputError, match="sample_time"):
        EDSM(obs, upper=upper, sample_time=0.05, selection="nearest")


def test_default_is_continuous_time():
    obs = [Sphere([2.0, 0.0], 1.0)]
    e = EDSM(obs)
    assert e.sample_time is None and SafetyFilter(obs).sample_time is None
    assert EDSM(obs, sample_time=0.1).sample_time == 0.1


def _issue_scene():
    obs = [
        Ellipsoid((-1.86518, -0.805824), (0.548117, 0.407912),
                  rotation=[[0.958997, -0.283417], [0.283417, 0.958997]]),
        Ellipsoid((-0.47187, 0.689928), (0.308581, 0.153693), exponents=2),
        Sphere((0.692183, -1.455944), 0.773337),
        Sphere((-0.770262, -2.706306), 0.800718),
        Ellipsoid((-3.013758, 2.282676), (0.724559, 0.509343)),
    ]
    return obs, np.array([-1.985724, -3.397950]), 1.578473, np.array([0.358487, 1.895996])


def test_issue_reproducer_50hz():
    """Issue 23, item 3: the continuous rule held at 50 Hz enters the superquadric at step 7
    (h = -0.145); with sample_time=0.02 no sample is inside and the goal is reached."""
    obs, xs, A, x0 = _issue_scene()
    out = {}
    for T in (None, 0.02):
        e = EDSM(obs, sample_time=T)
        x, hmin = x0.copy(), np.inf
        for _ in range(400):
            x = x + 0.02 * e.modulate(x, -A * (x - xs))
            hmin = min(hmin, float(evaluate_obstacles(obs, x)[0].min()))
        out[T] = (hmin, float(np.linalg.norm(x - xs)))
    assert out[None][0] < -0.1
    assert out[0.02][0] > 0.0 and out[0.02][1] < 1e-3


def _states(rng, lay, K):
    """States near the layout's obstacles (some just outside a surface) and fields."""
    n = lay.x0.shape[1]
    X = lay.x0[rng.integers(0, len(lay.x0), K)] * rng.uniform(0.0, 1.0, (K, 1))
    X = X + rng.normal(size=(K, n)) * 0.7
    F = rng.normal(size=(K, n)) * rng.uniform(0.1, 30.0, (K, 1))
    return X, F


@pytest.mark.parametrize("order", [1, 2])
def test_paths_equal_reference_and_one_step_theorem(order):
    """Every path of the safe rule with sample_time equals the reference (1e-9 relative), and
    the held answer meets the theorem at the next sample wherever the diagnostics do not say
    ``infeasible``: first order ``h(x + T u, t + T) >= h/2``, second order (exact hold)
    ``h⁺ >= 0`` and ``|p⁺ - c| >= R + α`` for states outside.  Sample times, exponents,
    gains and margins drawn per layout / obstacle."""
    rng = np.random.default_rng(SEED + 7 + order)
    checked = 0
    for L in range(12):
        T = float(rng.choice([0.01, 0.02, 0.05, 0.1]))
        d = 2 + L % 2
        lay = (first_order if order == 1 else second_order)(SEED + 50 + L + 100 * order, d, 4,
                                                             T, 5.0)
        upper = tuple(range(d)) if order == 2 else ()
        e = EDSM(lay.obstacles, upper=upper, scaling=lay.scaling, sample_time=T)
        st = e._cfg
        X, F = _states(rng, lay, 30)
        if order == 2:
            F[:, :d] = X[:, d:]  # ṗ = v: the hold's model
        t = float(rng.uniform(0.0, 3.0))
        ref = np.array([e.reference(x, f, t) for x, f in zip(X, F)])
        for name in ("one", "one_general", "batch", "batch_general"):
            got = safe_mod.PATHS[name](st, X, F, t)
            scale = 1.0 + np.abs(ref).max(axis=1)
            assert np.all(np.abs(got - ref).max(axis=1) <= 1e-9 * scale), name
        H0 = evaluate_obstacles(e.obstacle_set, X, t)[0]
        for x, f, y, h0 in zip(X, F, ref, H0):
            if h0.min() <= 0.0 or e.diagnostics(x, f, t).infeasible:
                continue
            if order == 1:
                xn = x + T * y
            else:
                a = y[d:]
                xn = np.concatenate([x[:d] + T * x[d:] + 0.5 * T * T * a, x[d:] + T * a])
            h1 = evaluate_obstacles(e.obstacle_set, xn, t + T)[0]
            tol = 1e-9 * (1.0 + np.abs(h0))
            if order == 1:
                assert np.all(h1 >= 0.5 * h0 - tol)
            else:
                assert np.all(h1 >= -tol)
                for o in lay.obstacles:
                    if np.linalg.norm(x[:d] - o.center_at(t)) > o.radius + o.alpha:
                        assert np.linalg.norm(xn[:d] - o.center_at(t + T)) >= (
                            o.radius + o.alpha - 1e-9)
            checked += 1
    assert checked > 150


def test_too_large_sample_time_is_infeasible_not_an_error():
    """Two walls closing in faster than the gap allows over one period: the floors cannot be
    met together; the answer is finite and the diagnostics say infeasible."""
    obs = [Sphere([-1.2, 0.0], 1.0, velocity=[2.0, 0.0]),
           Sphere([1.2, 0.0], 1.0, velocity=[-2.0, 0.0])]
    e = EDSM(obs, sample_time=0.5)
    x, f = np.array([0.0, 0.0]), np.array([0.0, 0.0])
    y = e.modulate(x, f)
    assert np.all(np.isfinite(y)) and e.diagnostics(x, f).infeasible
    assert np.all(np.isfinite(e.modulate(np.array([x, x]), np.array([f, f]))))


def test_filter_rows_meet_the_floor():
    """SafetyFilter(sample_time=T): every row bound is at least the hold's floor (known
    answer ``-h/(2T) - ∂_t h`` on ``∇h·z`` for first order), and a CBF filter with a fast
    γ that enters a ball at 10 Hz stays out with sample_time=0.1 (one held step)."""
    obs = [Sphere([1.5, 0.0], 1.0), HalfSpace([0.0, 1.0], -2.0)]
    T = 0.1
    flt = SafetyFilter(obs, rows="cbf", gamma=30.0, sample_time=T)
    x, f = np.array([0.0, 0.0]), np.array([20.0, 0.0])
    d = flt.problem_data(x, f)
    h, G, _ = evaluate_obstacles(obs, x)
    norm = np.linalg.norm(G, axis=1)
    assert np.all(d.b >= (-0.5 * h / T) / norm - 1e-12)
    res = flt.filter(x, f)
    assert res.status == "solved"
    hn = evaluate_obstacles(obs, x + T * res.velocity)[0]
    assert np.all(hn >= 0.5 * h - 1e-9)
    plain = SafetyFilter(obs, rows="cbf", gamma=30.0).filter(x, f)
    assert evaluate_obstacles(obs, x + T * plain.velocity)[0].min() < 0.0
    B = flt.filter_batch(np.array([x, x + 0.1]), np.array([f, f]))
    Hn = evaluate_obstacles(obs, np.array([x, x + 0.1]) + T * B.value)[0]
    assert np.all(Hn >= 0.0)


RATES = (10, 20, 50, 100)


@pytest.mark.parametrize("order", [1, 2])
def test_closed_loop_zoh_scenes(order):
    """Issue 23, 5(c): 512 scenes per order — 4 layouts of 32 starts at each of 10, 20, 50
    and 100 Hz, 2-D and 3-D, every
    obstacle type (spheres, rotated ellipsoids, superquadrics with exponents 1-3 per axis,
    half-spaces, constant-velocity and circular callable centres / expanded balls with k, α
    per ball, some moving), half the first-order starts with a fast field (one step 0.4-1.2
    of the distance to the goal, longer than an obstacle).  0 samples inside (h < -1e-9; order
    2 also no sample inside a ball), >= 95 % reach the goal (0.05) within the horizon (the
    few still on their way get a second horizon), the rest certified spurious equilibria."""
    from edsm_qp import find_spurious_equilibria

    scenes = entered = converged = certified = first = 0
    for hz in RATES:
        T = 1.0 / hz
        tf = 8.0 if order == 1 else 12.0
        steps = int(round(tf / T))
        for L in range(4):
            d = 2 + L % 2
            gen = first_order if order == 1 else second_order
            lay = gen(SEED + 1000 * order + 100 * hz + L, d, 32, T, tf)
            r = run(lay, T, steps, T)
            scenes += 32
            bad = r["hmin"] < -1e-9
            if order == 2:
                bad |= r["ball"] < -1e-9
            ok = r["dist"] < 0.05
            first += int(ok.sum())
            slow = np.flatnonzero(~ok)
            if slow.size:  # still on its way: one more horizon for those starts only
                r2 = run(lay, T, steps, T, starts=slow, x0=r["x"][slow], t0=tf)
                bad[slow] |= (r2["hmin"] < -1e-9) | (r2["ball"] < -1e-9)
                ok[slow] = r2["dist"] < 0.05
                r["x"][slow] = r2["x"]
            entered += int(bad.sum())
            converged += int(ok.sum())
            for s in np.flatnonzero(~ok):
                x = r["x"][s]
                fx = (-lay.gains[s] * (x - lay.goal) if order == 1 else np.concatenate(
                    [x[d:], -lay.gains[s, 0] * (x[:d] - lay.goal) - lay.gains[s, 1] * x[d:]]))
                eq = find_spurious_equilibria(
                    lambda z, t, fx=fx: fx, list(lay.obstacles), t=tf, near=x,
                    upper=tuple(range(d)) if order == 2 else (), tol=1e-3, h_tol=0.05)
                certified += bool(eq)
    assert scenes == 512
    assert entered == 0
    assert first >= 0.95 * scenes
    assert converged + certified == scenes


def test_compare_passes_the_control_period():
    """The clutter-zoh scenarios hold the answer at 20 Hz; the sample-aware methods are
    flagged hold-safe and have no sample inside; the paper's rule is not flagged; a period
    that is not a multiple of dt is refused."""
    from dataclasses import replace

    from edsm_qp.compare.runner import Task, run_task
    from edsm_qp.compare.scenarios import builtin_ds_scenarios, ds_scenario_from_dict
    from edsm_qp.errors import ScenarioError

    scen = builtin_ds_scenarios()["clutter-zoh"]
    assert scen.control_period == 0.05
    assert builtin_ds_scenarios()["clutter-zoh-2nd-order"].control_period == 0.05
    short = replace(scen, t_final=2.0)
    rows = {m: run_task(Task(0, m, short, 0, (), False))[0] for m in ("edsm", "edsm-nearest")}
    assert rows["edsm"]["status"] == "ok" and rows["edsm"]["hold_certified"] == 1.0
    assert rows["edsm"]["hold_entries"] == 0
    assert rows["edsm-nearest"]["hold_certified"] == 0.0
    bad = {"name": "x", "kind": "ds", "dim": 2, "t_final": 1.0, "dt": 0.01,
           "control_period": 0.015, "x0": [[1.0, 0.0]], "system": {"type": "linear"}}
    with pytest.raises(ScenarioError, match="control_period"):
        ds_scenario_from_dict(bad)


def test_filter_second_order_hold_one_step():
    """SafetyFilter(sample_time=T) on the double integrator with expanded balls (k, α per
    ball, some moving): where the call is "solved" (rows met to slack_tol σ), the held
    acceleration keeps every expanded barrier >= 0 at the next sample (to that tolerance)."""
    rng = np.random.default_rng(SEED + 31)
    checked = 0
    for L in range(6):
        T = float(rng.choice([0.01, 0.05, 0.1]))
        lay = second_order(SEED + 300 + L, 2, 4, T, 5.0)
        e = EDSM(lay.obstacles, upper=(0, 1), scaling=lay.scaling, sample_time=T)
        flt = SafetyFilter(lay.obstacles, upper=(0, 1), reference=e, sample_time=T)
        X, F = _states(rng, lay, 25)
        F[:, :2] = X[:, 2:]
        for x, f in zip(X, F):
            h0 = evaluate_obstacles(lay.obstacles, x)[0]
            if h0.min() <= 0.0:
                continue
            res = flt.filter(x, f)
            if res.status != "solved":
                continue
            a = res.velocity[2:]
            xn = np.concatenate([x[:2] + T * x[2:] + 0.5 * T * T * a, x[2:] + T * a])
            h1 = evaluate_obstacles(lay.obstacles, xn, T)[0]
            assert h1.min() >= -1e-4 * (1.0 + res.scale) * T, (h1.min(), res.scale)
            checked += 1
    assert checked > 60
