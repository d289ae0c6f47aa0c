"""Braking barriers (:class:`edsm_qp.BrakingBall`) and the limit-aware filter (issue 23, item 2).

* the barrier against an independent computation (the distance to a finely sampled
  segment), its gradient against finite differences, the single state's fast path against
  the vectorised reference;
* the theorem's step: under the brake ``a = −a_max v/|v|`` (integrated in closed form) every
  barrier is non-decreasing, and the brake meets every row of the filter at once;
* known answer: the limit-aware filter against the same QP in cvxpy (Clarabel) on random
  states of the set, where the theorem says no slack is needed;
* the ``viable`` flag, ``filter_batch``, bad input;
* the measured failure of the issue (``edsm+qp`` with ``input_limits`` on clutter scenes at
  ``a = 0.5`` and ``1``): from starts in the set, the filter with the EDSM reference enters no
  ball.
"""

from __future__ import annotations

import zlib

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from edsm_qp import (
    EDSM,
    BrakingBall,
    ExpandedObstacle,
    InputError,
    SafetyFilter,
    Sphere,
)
from edsm_qp.clutter import clutter_scene
from edsm_qp.obstacles import ObstacleSet, braking_barrier, viable_start

SEED = zlib.crc32(b"limits") % 1_000_000 * 1000 + 500_000

fin = st.floats(-3.0, 3.0, allow_nan=False)


def _brute(c: np.ndarray, margin: float, a: float, tau: float, x: np.ndarray) -> float:
    p, v = x[:2], x[2:]
    e = p + v * (np.linalg.norm(v) / (2 * a) + tau)
    s = np.linspace(0.0, 1.0, 20_001)
    return float(np.min(np.linalg.norm(p + s[:, None] * (e - p) - c, axis=1)) - margin)


@settings(max_examples=100, deadline=None, derandomize=True)
@given(st.lists(fin, min_size=6, max_size=6), st.floats(0.5, 3.0), st.floats(0.0, 0.5),
       st.floats(0.2, 1.0), st.floats(0.0, 0.3))
def test_barrier_is_the_distance_to_the_stopping_segment(vals, a, tau, R, alpha) -> None:
    c, x = np.array(vals[:2]), np.array([vals[2], vals[3], vals[4], vals[5]])
    h = BrakingBall(c, R, a, alpha, tau).h(x)
    # the sampled segment is within |e − p| / 4e4 of the segment
    seg = np.linalg.norm(x[2:]) * (np.linalg.norm(x[2:]) / (2 * a) + tau)
    assert abs(h - _brute(c, R + alpha, a, tau, x)) <= seg * 2.5e-5 + 1e-12
    assert h <= np.linalg.norm(x[:2] - c) - R - alpha + 1e-12  # p is on the segment


@settings(max_examples=300, deadline=None, derandomize=True)
@given(st.lists(fin, min_size=6, max_size=6), st.floats(0.5, 3.0), st.floats(0.0, 0.5))
def test_gradient_matches_finite_differences(vals, a, tau) -> None:
    c, x = np.array(vals[:2]), np.array(vals[2:])
    o = BrakingBall(c, 0.5, a, 0.1, tau)
    h, g, ht = o.evaluate(x)
    if np.linalg.norm(x[2:]) < 1e-3 or h < -0.55:  # the kink at rest; the centre on it
        return
    # a small step: the second derivative jumps where the closest point leaves p (C¹ only)
    eps = 1e-7
    fd = np.array([(o.h(x + eps * e) - o.h(x - eps * e)) / (2 * eps) for e in np.eye(4)])
    # C¹ away from rest: also where the closest point passes from the interior to an end
    assert np.allclose(g, fd, rtol=1e-5, atol=1e-5), (g, fd)
    assert ht == 0.0


def test_fast_single_path_equals_the_reference() -> None:
    rng = np.random.default_rng(SEED)
    for N, d in ((5, 2), (12, 3)):
        balls = [BrakingBall(rng.uniform(-3, 3, d), rng.uniform(0.3, 1.0), rng.uniform(0.5, 3),
                             rng.uniform(0, 0.3), rng.uniform(0, 0.3)) for _ in range(N)]
        oset = ObstacleSet(balls)
        for k in range(300):
            x = rng.normal(size=2 * d) * 2
            if k % 6 == 0:
                x[d:] = 0.0  # at rest: the end piece
            if k % 11 == 0:
                x[:d] = balls[0].center  # a centre on the segment
            fast = oset.evaluate_one(x, 0.0)
            one = [o.evaluate(x) for o in balls]
            ref = braking_barrier(x[None, :d] - np.array([o.center for o in balls]), x[d:],
                                  np.array([o.radius + o.alpha for o in balls]),
                                  np.array([o.a_max for o in balls]),
                                  np.array([o.lookahead for o in balls]))
            assert np.allclose(fast[0], ref[0], rtol=1e-12, atol=1e-12)
            assert np.allclose(fast[1][:, :d], ref[1], atol=1e-12)
            assert np.allclose(fast[1][:, d:], ref[2], atol=1e-12)
            assert np.allclose(fast[0], [h for h, _, _ in one], atol=1e-12)
            assert np.isfinite(fast[1]).all()


def _brake_path(x: np.ndarray, a: float, t: np.ndarray) -> np.ndarray:
    """States along the brake ``−a v/|v|`` from ``x`` (closed form: straight line, stop)."""
    d = x.shape[0] // 2
    p, v = x[:d], x[d:]
    sp = np.linalg.norm(v)
    if sp == 0.0:
        return np.tile(x, (t.size, 1))
    u = v / sp
    tt = np.minimum(t, sp / a)[:, None]
    return np.concatenate([p + u * (sp * tt - 0.5 * a * tt * tt), u * (sp - a * tt)], axis=1)


@settings(max_examples=200, deadline=None, derandomize=True)
@given(st.integers(0, 2**31 - 1))
def test_the_brake_keeps_every_barrier_and_meets_every_row(seed: int) -> None:
    rng = np.random.default_rng(seed)
    d = int(rng.integers(2, 4))
    N = int(rng.integers(1, 8))
    a = float(rng.uniform(0.5, 3.0))  # input limits |a_j| <= a, per scene
    balls = [BrakingBall(rng.uniform(-4, 4, d), rng.uniform(0.2, 1.2), a,
                         rng.uniform(0.0, 0.3), rng.uniform(0.0, 0.3))  # per ball
             for _ in range(N)]
    oset = ObstacleSet(balls)
    x = np.concatenate([rng.uniform(-4, 4, d), rng.normal(size=d) * rng.uniform(0, 3)])
    H, G, _ = oset.evaluate_one(x, 0.0)
    v = x[d:]
    brake = -a * v / max(np.linalg.norm(v), 1e-300)
    assert np.abs(brake).max() <= a * (1 + 1e-12)  # admissible
    rate = G @ np.concatenate([v, brake])
    ok = H > -np.array([o.radius + o.alpha for o in balls]) + 1e-6  # C¹ there
    assert (rate[ok] >= -1e-9 * (1 + np.abs(G[ok]).max())).all(), rate
    t = np.linspace(0.0, 3.0 * np.linalg.norm(v) / a + 0.1, 400)
    Ht = oset.evaluate_batch(_brake_path(x, a, t), 0.0)[0]
    assert (np.diff(Ht, axis=0) >= -1e-12).all()


def _scene_filter(seed: int, rows: str, solver: str = "osqp", d: int = 2):
    rng = np.random.default_rng(seed)
    N = int(rng.integers(2, 7)) if d == 2 else 12
    a = float(rng.uniform(0.5, 3.0))
    obs = [ExpandedObstacle(rng.uniform(-4, 4, d), rng.uniform(0.3, 1.0),
                            k=rng.uniform(0.5, 2), alpha=rng.uniform(0, 0.3), dim=2 * d)
           for _ in range(N)]
    flt = SafetyFilter(obs, upper=range(d), input_limits=(-a, a), rows=rows,
                       gamma=float(rng.uniform(0.5, 3.0)), limit_aware=True, solver=solver)
    return rng, obs, a, flt


def _viable_state(rng, obs, flt, a):
    """A state of the set near a ball, heading at it (so that rows bind)."""
    d = obs[0].center.shape[0]
    for _ in range(1000):
        o = obs[int(rng.integers(len(obs)))]
        w = rng.normal(size=d)
        w /= np.linalg.norm(w)
        p = o.center + w * (o.radius + o.alpha + rng.uniform(0.02, 1.0))
        x = np.concatenate([p, -w * rng.uniform(0.0, 2.0) + rng.normal(size=d) * 0.3])
        H = flt._oset.evaluate_one(x, 0.0)[0]
        if H.min() >= 0.0:
            return x, H, -w
    raise AssertionError("no viable state drawn")


def test_known_answer_against_cvxpy() -> None:
    cp = pytest.importorskip("cvxpy")
    checked = 0
    for j in range(40):
        rows = "edsm" if j % 2 else "cbf"
        d = 2 if j % 4 else 3  # 3-D: 12 balls
        rng, obs, a, flt = _scene_filter(SEED + 100 + j, rows, solver="exact" if j % 3 else
                                         "osqp", d=d)
        x, H, u = _viable_state(rng, obs, flt, a)
        f = np.concatenate([x[d:], (u * 2 + rng.normal(size=d)) * a])  # ṗ = v, pushing in
        res = flt.filter(x, f)
        assert res.viable is True and res.status == "solved", res
        # the same QP, written independently: min |z − f|² s.t. z_p = v, |a| <= a_max,
        # ∇h_i · z >= β_i (the rows of the module docstring)
        _, Gr, _ = flt._oset.evaluate_one(x, 0.0)
        beta = -flt.gamma * H
        if rows == "edsm":
            beta = np.minimum(flt.scaling.xi(np.maximum(H, 0.0)) * (Gr @ f), beta)
        z = cp.Variable(2 * d)
        prob = cp.Problem(cp.Minimize(cp.sum_squares(z - f)),
                          [z[:d] == x[d:], z[d:] <= a, z[d:] >= -a, Gr @ z >= beta])
        prob.solve(solver="CLARABEL")
        assert prob.status == "optimal"  # feasible, as the theorem says
        assert np.allclose(res.value, z.value, atol=2e-5 * max(1.0, a)), (res.value, z.value)
        checked += res.solver != "shortcut"
    assert checked >= 20


def test_viable_flag_and_batch() -> None:
    rng, obs, a, flt = _scene_filter(SEED + 7, "edsm")
    X = np.concatenate([rng.uniform(-5, 5, (400, 2)), rng.normal(size=(400, 2)) * 2], axis=1)
    F = np.concatenate([X[:, 2:], -X[:, :2] - X[:, 2:]], axis=1)
    out = flt.filter_batch(X, F)
    viable = viable_start(obs, X, a)
    assert out.viable is not None and (out.viable == viable).all()
    assert 20 < viable.sum() < 400
    for k in range(0, 400, 25):
        r = flt.filter(X[k], F[k])
        assert r.viable is bool(viable[k])
        assert np.allclose(r.value, out.value[k], atol=1e-6)
    # viable states need no slack
    assert not out.violated[viable].any()
    # ṗ ≠ v (a nominal whose upper part is not the physics) is outside the theorem
    Fb = F[0].copy()
    Fb[0] += 1.0
    assert flt.filter(X[0], Fb).viable is False
    plain = SafetyFilter(obs, upper=[0, 1], input_limits=(-a, a))
    assert plain.filter(X[0], F[0]).viable is None and plain.filter_batch(X, F).viable is None
    assert flt.braking_accel == a


def test_bad_input() -> None:
    ball = ExpandedObstacle([2.0, 0.0], 0.5, dim=4)
    box = (-1.0, 1.0)
    with pytest.raises(InputError, match="ExpandedObstacle or BrakingBall"):
        SafetyFilter([Sphere([2.0, 0.0, 0.0, 0.0], 0.5)], upper=[0, 1], input_limits=box,
                     limit_aware=True)
    with pytest.raises(InputError, match="static"):
        SafetyFilter([ExpandedObstacle([2.0, 0.0], 0.5, velocity=[0.1, 0.0], dim=4)],
                     upper=[0, 1], input_limits=box, limit_aware=True)
    with pytest.raises(InputError, match="upper"):
        SafetyFilter([ball], upper=[0], input_limits=box, limit_aware=True)
    with pytest.raises(InputError, match="finite input_limits"):
        SafetyFilter([ball], upper=[0, 1], limit_aware=True)
    with pytest.raises(InputError, match="finite input_limits"):
        SafetyFilter([ball], upper=[0, 1], input_limits=([0.1, -1], [1, 1]), limit_aware=True)
    with pytest.raises(InputError, match="more than input_limits"):
        SafetyFilter([BrakingBall([2.0, 0.0], 0.5, 2.0)], upper=[0, 1], input_limits=box,
                     limit_aware=True)
    with pytest.raises(InputError, match="lookahead"):
        BrakingBall([0.0, 0.0], 1.0, 1.0, lookahead=-0.1)
    with pytest.raises(InputError, match="a_max"):
        BrakingBall([0.0, 0.0], 1.0, float("nan"))
    with pytest.raises(InputError, match="a_max"):
        viable_start([ball], np.zeros(4), 0.0)
    # asymmetric box: the smaller bound of the velocity components
    flt = SafetyFilter([ball], upper=[0, 1], input_limits=([-2, -3], [0.5, 4]), limit_aware=True)
    assert flt.braking_accel == 0.5


def _toward(sc, rng, a):
    """A start of the clutter scene moving at 0.5-2 towards its nearest ball, cut to the
    braking set of the limit ``a``."""
    p0 = sc.x0[0, :2]
    c = np.array([o.center for o in sc.obstacles])
    u = c[np.argmin(np.linalg.norm(c - p0, axis=1))] - p0
    u /= np.linalg.norm(u)
    s = rng.uniform(0.5, 2.0)
    while not viable_start(sc.obstacles, np.concatenate([p0, s * u]), a):
        s *= 0.9
    return np.concatenate([p0, s * u])


@pytest.mark.parametrize("a", [0.5, 1.0])
def test_issue_reproducer_enters_no_ball(a: float) -> None:
    """``edsm+qp`` with ``input_limits = (−a, a)`` on ``clutter_scene(2, 2, seed)``: the plain
    filter entered balls (issue: 8 of 43 runs at a = 0.5); limit-aware, from starts in the
    set, none (the real filter with the EDSM reference, RK4 at dt = 0.02 s)."""
    dt, steps = 0.02, 300
    for seed in range(SEED + 200, SEED + 203):
        sc = clutter_scene(2, 2, seed)
        rng = np.random.default_rng(seed)
        x = _toward(sc, rng, a)
        flt = SafetyFilter(sc.obstacles, upper=sc.upper, input_limits=(-a, a),
                           reference=EDSM(sc.obstacles, upper=sc.upper), rows="edsm",
                           limit_aware=True)
        assert flt.filter(x, sc.system(x)).viable

        def F(y, flt=flt, sc=sc):
            return flt.filter(y, sc.system(y)).value

        c = np.array([o.center for o in sc.obstacles])
        R = np.array([o.radius for o in sc.obstacles])
        for _ in range(steps):
            k1 = F(x)
            k2 = F(x + 0.5 * dt * k1)
            k3 = F(x + 0.5 * dt * k2)
            k4 = F(x + dt * k3)
            x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            assert (np.linalg.norm(x[:2] - c, axis=1) >= R).all(), (seed, x)

