"""Unequal gains (issue 23, item 1): the safe rule's braking fallback for expanded balls.

The issue's counterexamples — the 2-D three-ball pocket, the two-ball LP, the corridor, the
3-D tetrahedral pocket — enter a ball on the rule without the fallback; here none does, the
completion is never infeasible, and the relaxed bound keeps the lemma of the theorem
(``β_i' >= min(β_i, -μ(1 + μ) h_i/|n_i|)``, ``y_s`` meets ``β_i'`` outside the expanded balls).
Then the property test (item 5a): 1,000 seeded second-order scenes, 500 in 2-D and 500 in 3-D,
gains ``k`` in 0.5-4, margins ``α`` and radii drawn per ball, ``ρ`` / ``τ`` per scene group,
integrated as one batch (``support.row_scenes``): no barrier below -1e-9 and no ball entered at
any step, >= 95 % converge, the rest certified spurious equilibria.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import linprog
from support import row_scenes as rs

from edsm_qp import (
    EDSM,
    ExpandedObstacle,
    SecondOrderSystem,
    exponential,
    find_spurious_equilibria,
    power,
    simulate_rk4,
    simulate_rk4_batch,
)
from edsm_qp.modulation import safe

#: Seed base of this file (issue 23, branch "gains"): distinct from every other test's.
SEED = 923_000


def _balls_clearance(obs, P):
    return min(float((np.linalg.norm(P - o.center, axis=-1) - o.radius).min()) for o in obs)


def _run(obs, system, x0, T, dt, scaling=None):
    d = len(obs[0].center)
    e = EDSM(obs, upper=list(range(d)), scaling=scaling)
    tr = simulate_rk4(lambda x, t: e.modulate(x, system(x), t), np.array(x0, float), T, dt,
                      obstacles=obs)
    every = max(1, int(round(0.05 / dt)))  # the diagnostics every 0.05 s
    infeasible = [e.diagnostics(x, system(x)).infeasible for x in tr.x[::every]]
    return tr, _balls_clearance(obs, tr.x[:, :d]), any(infeasible)


# -- the counterexamples ------------------------------------------------------------------
@pytest.mark.parametrize("dt", [0.01, 0.001])
def test_three_ball_pocket_is_not_entered(dt):
    """k = (2, 0.5, 0.5), power(3): ball 0 was entered by t = 0.152 (h = -0.323) at any step."""
    cs = [(1.4912, 0.0747), (-0.8794, 1.2066), (-0.9055, -1.1872)]
    obs = [ExpandedObstacle(c, 1.0, k=k) for c, k in zip(cs, [2.0, 0.5, 0.5])]
    system = SecondOrderSystem(2, kp=0.5266, kd=1.2271, goal=[0.3793, 0.019])
    tr, clearance, infeasible = _run(obs, system, [-0.2018, -0.285, 1.3931, 0.1067],
                                     1.0 if dt > 0.005 else 0.4, dt, power(3.0))
    assert tr.min_h.min() >= -1e-9 and clearance > 0.0, (tr.min_h, clearance)
    assert not infeasible


def test_two_ball_bounds_are_feasible_with_the_fallback():
    """Balls at (-1.501, 0), (1.05, 0), k = (2, 0.5), state (0, 0, -1, 0), u = 0: the plain
    bounds are infeasible (an independent LP; with k = (2, 2) feasible), the relaxed ones are
    met, and braking at μ = 2 keeps both balls."""
    x = np.array([0.0, 0.0, -1.0, 0.0])
    f = np.array([-1.0, 0.0, 0.0, 0.0])

    def plain_bounds_feasible(ks):
        # closed form: u_i·a >= |n_i| β_i - k_i ḋ_i - |w⊥|²/ρ (here w⊥ = 0), power(1)
        A, b = [], []
        for c, k in zip([(-1.501, 0.0), (1.05, 0.0)], ks):
            d = np.linalg.norm(x[:2] - c)
            u = (x[:2] - c) / d
            ddot = u @ x[2:]
            h = k * (d - 1.0) + ddot
            xi = 1.0 - 1.0 / (1.0 + h)
            phi = (1.0 - 1e-6 - xi) / (1.0 - 1e-6)
            gn = np.sqrt(k * k + 1.0)
            beta = min(0.0, xi * k * ddot / gn) - (1.0 - phi) / phi * 1.0
            A.append(-u)
            b.append(-(gn * beta - k * ddot))
        res = linprog(np.zeros(2), A_ub=np.array(A), b_ub=np.array(b), bounds=[(None, None)] * 2)
        return res.status == 0

    assert not plain_bounds_feasible((2.0, 0.5)) and plain_bounds_feasible((2.0, 2.0))
    obs = [ExpandedObstacle((-1.501, 0.0), 1.0, k=2.0), ExpandedObstacle((1.05, 0.0), 1.0, k=0.5)]
    e = EDSM(obs, upper=[0, 1])
    dg = e.diagnostics(x, f)
    assert not dg.infeasible and dg.relaxed == (1,)
    y = e.modulate(x, f)
    assert 1.99 <= y[2] <= 2.0 + 1e-9  # between the brake ball 0 needs and μ |v| = 2


@pytest.mark.parametrize("dt", [0.01, 0.001])
def test_corridor_is_not_entered(dt):
    """Balls at (∓1.25, 0), k = (4, 0.5): entered by 0.089 at dt = 0.01 and 0.001."""
    obs = [ExpandedObstacle((-1.25, 0.0), 1.0, k=4.0), ExpandedObstacle((1.25, 0.0), 1.0, k=0.5)]
    system = SecondOrderSystem(2, kp=1.0, kd=1.5, goal=[-0.23, 0.0])
    tr, clearance, infeasible = _run(obs, system, [0.1, 0.0, -1.0, 0.0],
                                     1.0 if dt > 0.005 else 0.4, dt)
    assert tr.min_h.min() >= -1e-9 and clearance > 0.0, (tr.min_h, clearance)
    assert not infeasible


def test_tetrahedral_pocket_is_not_entered():
    """3-D: four unit balls on a tetrahedron (centres 1.3 from the middle), k = (2, .5, .5, .5),
    power(3), 99 starts in the pocket heading for the stiff ball at 0.5-2 m/s (3 entered and 4
    crossed their barrier without the fallback)."""
    V = np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]]) / np.sqrt(3.0)
    obs = [ExpandedObstacle(1.3 * v, 1.0, k=k) for v, k in zip(V, [2.0, 0.5, 0.5, 0.5])]
    rng = np.random.default_rng(2)  # the draw that reproduced the crossings
    M = 2000
    P = rng.uniform(-0.3, 0.3, (M, 3)) - 0.2 * V[0]
    dirn = V[0] + rng.normal(size=(M, 3)) * 0.4
    Vv = dirn / np.linalg.norm(dirn, axis=1, keepdims=True) * rng.uniform(0.5, 2.0, (M, 1))
    X0 = np.hstack([P, Vv])
    gl = rng.uniform(-0.2, 0.2, (M, 3))
    kp = rng.uniform(0.5, 1.5, (M, 1))
    kd = 2 * np.sqrt(kp) * rng.uniform(0.8, 1.5, (M, 1))
    H = np.array([[o.h(x) for o in obs] for x in X0])
    B = np.array([[np.linalg.norm(x[:3] - o.center) - 1.0 for o in obs] for x in X0])
    sel = np.flatnonzero(np.all(H > 1e-3, axis=1) & np.all(B > 0.02, axis=1))[:99]
    X0, gl, kp, kd = X0[sel], gl[sel], kp[sel], kd[sel]
    e = EDSM(obs, upper=[0, 1, 2], scaling=power(3.0))

    def field(X, t):
        p, v = X[:, :3], X[:, 3:]
        return e.modulate(X, np.hstack([v, -kp * (p - gl) - kd * v]), t)

    tr = simulate_rk4_batch(field, X0, 1.0, 0.01, obstacles=obs)
    assert tr.min_h.min() >= -1e-9, tr.min_h.min()
    assert _balls_clearance(obs, tr.x[:, :, :3]) > 0.0


# -- the lemma of the theorem ---------------------------------------------------------------------
@settings(max_examples=300, deadline=None)
@given(st.integers(0, 2**31 - 1))
def test_relaxed_bound_lemma(seed):
    """Static expanded balls, gains 0.5-4, f_U = v: the relaxed bound is never below
    ``min(β, -μ(1 + μ) h/|n|)`` (so ``ḣ >= -C h``), ``y_s`` meets it on every ball outside its
    expanded radius, and with equal gains nothing is relaxed."""
    rng = np.random.default_rng(SEED + seed % 100_000)
    d = int(rng.integers(2, 4))
    N = int(rng.integers(2, 6))
    ks = rng.uniform(0.5, 4.0, N)
    obs = [ExpandedObstacle(rng.normal(size=d) * 1.5, rng.uniform(0.3, 1.0), k=k,
                            alpha=rng.uniform(0, 0.3)) for k in ks]
    sc = power(rng.uniform(0.5, 3.0)) if rng.random() < 0.5 else exponential(rng.uniform(.3, 3))
    e = EDSM(obs, upper=list(range(d)), scaling=sc)
    st_ = e._cfg
    assert st_.brake is not None and st_.brake.mu == ks.max()
    assert EDSM([ExpandedObstacle(o.center, o.radius, k=1.3) for o in obs],
                upper=list(range(d)))._cfg.brake is None
    p = rng.normal(size=d) * 1.5
    v = rng.normal(size=d) * rng.uniform(0.1, 3.0)
    x = np.concatenate([p, v])
    f = np.concatenate([v, rng.normal(size=d) * 3.0])
    Hh, G, Ht = e.obstacle_set.evaluate_batch(x[None], 0.0)
    h, gn = Hh[0], np.linalg.norm(G[0], axis=1)
    nh = G[0] / gn[:, None]
    xi = safe.xi_odd(sc, h)
    phi = safe.activeness(e, xi)
    scale = np.linalg.norm(f) + 0.0 * h
    beta = safe.bound(xi, np.where(phi > 0, phi, 1.0), nh @ f, scale)
    hp = np.maximum(h, 0.0)
    beta2 = safe.relax(st_.brake, beta, st_.brake.group, hp, nh, gn, 0.0 * h, x, f, 1.0)
    mu = ks.max()
    out = h > 0
    assert np.all(beta2[out] >= np.minimum(beta, -mu * (1 + mu) * h / gn)[out] - 1e-12 * (
        1 + np.abs(beta[out])))
    assert np.all(beta2 <= beta)
    ys = np.concatenate([v, -mu * v])
    b = np.array([np.linalg.norm(p - o.center) - o.radius - o.alpha for o in obs])
    assert np.all((nh @ ys)[out & (b >= 0)] >= beta2[out & (b >= 0)] - 1e-12 * (1 + scale[0]))


# -- the property test: 1,000 scenes a dimension, one batch ----------------------------------------
NMAX = 5  # balls a scene (pads fill up to it)
MU = 4.0  # the pads' gain: the largest in every scene, so one braking gain μ for the batch


def _ball_scenes(d: int, S: int, seed: int):
    """``S`` scenes: 2-5 balls (R 0.4-1.0, k 0.5-4, α 0-0.3 each) along the path from a start
    4-6 away to the goal 0, half of them in tight pairs, or (30 %) a pocket of d + 1 balls
    around the start; starts moving at 0-2 m/s towards the goal or the stiffest pocket ball,
    outside every expanded ball (``b_i(0) >= 0.02``) with every barrier ``h_i(0) > 1e-3``."""
    rng = np.random.default_rng(seed)
    C = np.zeros((S, NMAX, d))
    C[:, :, 0] = rs.FAR * (1.0 + np.arange(NMAX))
    R, A, K = np.ones((S, NMAX)), np.zeros((S, NMAX)), np.full((S, NMAX), MU)
    X0, kp, kd = np.zeros((S, 2 * d)), np.zeros(S), np.zeros(S)
    for s in range(S):
        while True:
            u = rng.normal(size=d)
            u /= np.linalg.norm(u)
            start = rng.uniform(4.0, 6.0) * u
            placed: list[tuple[np.ndarray, float, float, float]] = []
            pocket = rng.random() < 0.3
            m = d + 1 if pocket else int(rng.integers(2, 6))
            mid = start * rng.uniform(0.3, 0.7)
            for _ in range(200):
                if len(placed) == m:
                    break
                r, a, k = rng.uniform(0.4, 1.0), rng.uniform(0.0, 0.3), rng.uniform(0.5, 4.0)
                w = rng.normal(size=d)
                w /= np.linalg.norm(w)
                if pocket:
                    c = start + w * (r + a + rng.uniform(0.1, 0.6))
                elif placed and rng.random() < 0.5:
                    c0, r0, a0, _ = placed[int(rng.integers(len(placed)))]
                    c = c0 + w * (r0 + a0 + r + a + rng.uniform(0.1, 0.5))
                else:
                    c = mid + w * rng.uniform(0.0, 1.5)
                if np.linalg.norm(c) < r + a + 0.5:  # the goal stays clear
                    continue
                if not pocket and np.linalg.norm(c - start) < r + a + 0.5:
                    continue
                if any(np.linalg.norm(c - c2) < r + a + r2 + a2 + 0.1 for c2, r2, a2, _ in placed):
                    continue
                placed.append((c, r, a, k))
            if len(placed) < 2:
                continue
            if pocket:
                i0 = int(np.argmax([p[3] for p in placed]))
                head = placed[i0][0] - start
            else:
                head = -start
            v = head / np.linalg.norm(head) * rng.uniform(0.0, 2.0) + rng.normal(size=d) * 0.2
            x0 = np.concatenate([start, v])
            obs = [ExpandedObstacle(c, r, k=k, alpha=a) for c, r, a, k in placed]
            h0 = np.array([o.h(x0) for o in obs])
            b0 = np.array([np.linalg.norm(start - c) - r - a for c, r, a, _ in placed])
            if h0.min() > 1e-3 and b0.min() >= 0.02:
                break
        for i, (c, r, a, k) in enumerate(placed):
            C[s, i], R[s, i], A[s, i], K[s, i] = c, r, a, k
        X0[s] = x0
        kp[s] = rng.uniform(1.5, 3.0)
        kd[s] = 2.0 * np.sqrt(kp[s]) * rng.uniform(0.8, 1.5)
    return rs.RowBalls(C, R, A, K), X0, kp, kd


def _scalings(rng, S, d):
    """A scale-factor family per half of the scenes, its ρ / τ drawn (one EDSM each: the
    scale factors are the EDSM's, not an obstacle's)."""
    fams = [power(rng.uniform(0.5, 3.0)), exponential(rng.uniform(0.5, 4.0))]
    return fams, np.arange(S) % len(fams)


def _balls_nominal(kp, kd, d):
    def nominal(Z, scenes):
        p, v = Z[:, :d], Z[:, d:]
        return np.hstack([v, -kp[scenes, None] * p - kd[scenes, None] * v])
    return nominal


def test_row_scenes_equal_the_real_edsm():
    """The harness: a row-wise batch call is each scene's own ``EDSM.modulate``."""
    for d in (2, 3):
        balls, X0, kp, kd = _ball_scenes(d, 12, SEED + 10 + d)
        rng = np.random.default_rng(SEED + 20 + d)
        sc = power(2.0)
        S = X0.shape[0]
        X = X0 + np.hstack([rng.normal(size=(S, d)) * 0.3, rng.normal(size=(S, d))])
        F = np.hstack([X[:, d:], rng.normal(size=(S, d)) * 2.0])
        tmpl = EDSM(balls.obstacles(0), upper=list(range(d)), scaling=sc)
        Y = rs.modulate(rs.row_settings(tmpl, balls, MU), balls, np.arange(S), X, F)
        for s in range(S):
            e = EDSM(balls.obstacles(s), upper=list(range(d)), scaling=sc)
            np.testing.assert_allclose(Y[s], e.modulate(X[s], F[s]), rtol=1e-9, atol=1e-12)


#: RK4 at DT: a barrier undershoot below -1e-9 is the integrator's while a trajectory slides
#: along a surface (the field is only Lipschitz there) — it must stay above -TOL, and the
#: REFINE deepest must shrink, re-run at DT / 5, to a tenth or below FINE_TOL.
DT, T_FINAL, TOL, FINE_TOL, REFINE = 0.025, 16.0, 5e-3, 1e-6, 6


def _run_families(d, balls, X0, nominal, fams, fam_of, dt, only=None, T=None, dips=None):
    """The scenes (``only``: some of them) integrated, one batch per scale-factor family."""
    return rs.run_families(balls, X0, np.zeros_like(X0), nominal, fams, fam_of,
                           list(range(d)), dt, T_FINAL if T is None else T, 5e-2, mu=MU,
                           only=only, dips=dips)


@pytest.mark.parametrize("d", [2, 3])
def test_unequal_gains_second_order_never_enter(d):
    """Item 5(a): 500 scenes a dimension (1,000 in all), one batch per scale-factor family."""
    S = 500
    balls, X0, kp, kd = _ball_scenes(d, S, SEED + 100 * d)
    fams, fam_of = _scalings(np.random.default_rng(SEED + 100 * d + 1), S, d)
    nominal = _balls_nominal(kp, kd, d)
    t_dip: dict[int, float] = {}
    final, min_h, conv, clear = _run_families(d, balls, X0, nominal, fams, fam_of, DT,
                                              dips=t_dip)
    slow = np.flatnonzero(~conv)  # still on its way: integrate once more as long
    if slow.size:
        more = _run_families(d, balls, final, nominal, fams, fam_of, DT, only=slow)
        final[slow], conv[slow] = more[0][slow], more[2][slow]
        min_h[slow] = np.minimum(min_h[slow], more[1][slow])
        clear[slow] = np.minimum(clear[slow], more[3][slow])
    assert clear.min() > 0.0, clear.min()  # no ball is ever entered
    assert min_h.min() >= -TOL, min_h.min()
    deepest = np.argsort(min_h)[:REFINE]
    deepest = deepest[min_h[deepest] < -1e-9]
    if deepest.size:  # the integrator, not the field: a finer step (to past the dip) removes it
        T = max(t_dip.get(int(s), T_FINAL) for s in deepest) + 0.5
        fine = _run_families(d, balls, X0, nominal, fams, fam_of, DT / 5, only=deepest, T=T)[1]
        for s in deepest:
            assert fine[s] >= min(-FINE_TOL, 0.1 * min_h[s]), (s, min_h[s], fine[s])
    stuck = np.flatnonzero(~conv)
    assert len(stuck) <= 0.05 * S, len(stuck)
    unexplained = []
    for s in stuck:
        system = SecondOrderSystem(d, kp=kp[s], kd=kd[s], goal=np.zeros(d))
        found = find_spurious_equilibria(system, balls.obstacles(int(s)), near=final[s],
                                         upper=list(range(d)), tol=5e-2, h_tol=5e-2)
        if not found:
            unexplained.append((int(s), np.round(final[s], 3)))
    assert not unexplained, unexplained
