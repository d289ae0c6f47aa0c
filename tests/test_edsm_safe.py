"""EDSM's default safe rule: fast paths = reference, the paper's EDSM with one obstacle near,
the rate bounds (the impenetrability invariant), continuity, basis-free biased free vectors,
the least-distance projection, and the paper's rule failing where the safe rule holds."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from support.edsm_harness import draw_field

from edsm_qp import (
    EDSM,
    Ellipsoid,
    ExpandedObstacle,
    LinearAttractor,
    SecondOrderSystem,
    Sphere,
    evaluate_obstacles,
    exponential,
    find_spurious_equilibria,
    power,
    simulate_rk4,
)
from edsm_qp.modulation import safe as _safe
from edsm_qp.modulation.ldp import ldp, ldp_batch, nnls


def _close(a, b, rel):
    scale = 1.0 + np.abs(a).max() + np.abs(b).max()
    return np.abs(a - b).max() <= rel * scale


@st.composite
def scenes(draw, moving=False, min_upper=0, near=True, max_obs=6):
    """Dimension 2-6, 1-6 obstacles (some rotated superquadrics), upper part, scaling, free
    vectors; the state often just outside a surface, where bounds bind."""
    seed = draw(st.integers(0, 2**31 - 1))
    rng = np.random.default_rng(seed)
    n = draw(st.integers(2, 6))
    l = draw(st.integers(min_upper, n - 1))
    N = draw(st.integers(1, max_obs))
    obs = []
    for _ in range(N):
        c = rng.normal(size=n) * 2.5
        v = rng.normal(size=n) * 0.5 if moving else None
        kind = rng.random()
        if kind < 0.4:
            obs.append(Sphere(c, rng.uniform(0.3, 1.5), velocity=v))
        elif kind < 0.7:
            obs.append(Ellipsoid(c, rng.uniform(0.3, 1.5, n), exponents=rng.integers(1, 3, n),
                                 velocity=v))
        else:
            q, _ = np.linalg.qr(rng.normal(size=(n, n)))
            obs.append(Ellipsoid(c, rng.uniform(0.3, 1.5, n), exponents=rng.integers(1, 3, n),
                                 rotation=q, velocity=v))
    upper = tuple(sorted(rng.choice(n, size=l, replace=False).tolist()))
    x = rng.normal(size=n) * 3
    if near and rng.random() < 0.6:  # just outside a random obstacle's surface
        o = obs[int(rng.integers(N))]
        u = rng.normal(size=n)
        u /= np.linalg.norm(u)
        c0 = o.center_at(0.0)
        s = 1.0
        while o.h(c0 + s * u) < 0:
            s *= 1.5
        lo, hi = 0.0, s
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if o.h(c0 + mid * u) < 0 else (lo, mid)
        x = c0 + hi * u * (1 + rng.uniform(1e-6, 0.05))
    f, scaling, free, t = draw_field(rng, n, moving)
    return n, upper, obs, x, f, scaling, free, t


ANY = scenes() | scenes(moving=True) | scenes(min_upper=1) | scenes(moving=True, min_upper=1)


def _modulated(scene):
    """The default EDSM of a scene, its output and diagnostics at the scene's state."""
    n, upper, obs, x, f, scaling, free, t = scene
    e = EDSM(obs, upper=upper, free=free, scaling=scaling)
    return e, e.modulate(x, f, t), e.diagnostics(x, f, t)


@settings(max_examples=300, deadline=None)
@given(ANY)
def test_single_batch_and_reference_agree(scene):
    n, upper, obs, x, f, scaling, free, t = scene
    e, y1, d = _modulated(scene)
    X = np.stack([x, x + 0.3, x])
    Y = e.modulate(X, np.stack([f, -f, f]), t)
    # incompatible bounds: the least violation (slack weight 1e3) amplifies round-off
    rel = 1e-6 if d.infeasible else 1e-12
    assert _close(y1, Y[0], rel) and _close(y1, Y[2], rel)
    d1 = e.diagnostics(X[1], -f, t)
    assert _close(e.modulate(X[1], -f, t), Y[1], 1e-6 if d1.infeasible else 1e-12)
    y_ref = e.reference(x, f, t)
    # the reference projects with Lawson-Hanson NNLS, the fast paths by enumeration
    assert _close(y1, y_ref, 1e-6 if d.infeasible else 1e-9 if d.completed else 1e-12), (
        y1, y_ref, d.completed)
    assert np.all(np.isfinite(y1))


@settings(max_examples=300, deadline=None)
@given(ANY)
def test_output_meets_every_rate_bound(scene):
    """The invariant of the proof: r_i(ẋ) >= β_i for every obstacle within influence."""
    n, upper, obs, x, f, scaling, free, t = scene
    e, y, d = _modulated(scene)
    h, g, ht = evaluate_obstacles(obs, x, t)
    gn = np.linalg.norm(g, axis=1)
    r_y = (g @ y + ht) / gn
    r_f = (g @ f + ht) / gn
    xi = _safe.xi_odd(scaling, h)
    phi = np.where(d.in_influence, _safe.activeness(e, xi), 1.0)
    beta = _safe.bound(xi, phi, r_f, np.linalg.norm(f) + np.abs(ht) / gn)
    short = d.in_influence & (r_y < beta - 1e-8 * (1 + np.linalg.norm(f) + np.abs(ht) / gn))
    if not d.infeasible:
        assert not short.any(), (r_y[short], beta[short])
    if not upper and not any(np.any(o.velocity_at(t) != 0) for o in obs):
        assert not d.infeasible  # static, no upper part: ẋ = 0 meets every bound
    if upper:
        assert np.allclose(y[list(upper)], f[list(upper)], rtol=0, atol=1e-12 * (
            1 + np.abs(f).max()))  # P2: the upper part is exact


@settings(max_examples=200, deadline=None)
@given(scenes(max_obs=1) | scenes(moving=True, max_obs=1) | scenes(min_upper=1, max_obs=1))
def test_one_obstacle_is_the_papers_edsm(scene):
    """With one obstacle the safe rule is the paper's single-obstacle EDSM (P1-P6 hold)
    wherever the field leaves the obstacle or approaches it at more than the tail band
    (``r(f) <= -TAIL_BAND (|f| + |∂_t h|/|n|)``); in the band the free rows fade to ``f``
    (the tail blend) and P1 (normal rate ``ξ r(f)``) and P2 still hold exactly.

    Outside the obstacle: inside (round-off only) the safe rule's odd extension of ξ pushes
    back out where the paper's clamp ξ = 0 does not."""
    n, upper, obs, x, f, scaling, free, t = scene
    assume(obs[0].h(x, t) >= 0.0)
    safe = EDSM(obs, upper=upper, free=free, scaling=scaling)
    paper = EDSM(obs, upper=upper, free=free, scaling=scaling, selection="nearest")
    y, y_p = safe.modulate(x, f, t), paper.modulate(x, f, t)
    d = safe.diagnostics(x, f, t)
    h, g, ht = evaluate_obstacles(obs, x, t)
    gn = np.linalg.norm(g[0])
    r_f, r_y = (g[0] @ f + ht[0]) / gn, (g[0] @ y + ht[0]) / gn
    scale = np.linalg.norm(f) + abs(ht[0]) / gn
    band = -_safe.TAIL_BAND * scale < r_f < 0.0
    if not d.completed and not band:  # the paper's field meets its own bound
        assert _close(y, y_p, 1e-12), (y, y_p)
    if not d.completed and band and d.selected:  # P1 in the band: the normal rate is ξ r(f)
        assert abs(r_y - d.xi[0] * r_f) <= 1e-10 * (1.0 + scale), (r_y, d.xi[0] * r_f)
    assert not d.completed or d.infeasible or d.unreachable


def test_far_obstacles_change_nothing_and_equilibria_kept():
    rng = np.random.default_rng(3)
    for _ in range(200):
        n = int(rng.integers(2, 5))
        obs = [Sphere(rng.normal(size=n) * 2, 0.7) for _ in range(3)]
        x, f = rng.normal(size=n) * 3, rng.normal(size=n)
        if min(o.h(x) for o in obs) <= 0:
            continue
        y = EDSM(obs).modulate(x, f)
        far = obs + [Sphere(np.full(n, 1e7), 1.0), Sphere(-np.full(n, 3e6), 2.0)]
        assert _close(EDSM(far).modulate(x, f), y, 1e-13)  # P4: beyond influence: no effect
        assert np.array_equal(EDSM(obs).modulate(x, np.zeros(n)), np.zeros(n))  # P5
        far_only = [Sphere(x + 1e7, 1.0)]
        assert np.array_equal(EDSM(far_only).modulate(x, f), f)


def test_no_jump_when_a_far_obstacle_enters_influence():
    """The issue's case: power(3), a sphere at 1e6 used to swing the answer from
    [0.504, 0.488, 0.599] to [1.000, 1.694, 0.800]."""
    near = Sphere([2.0, 0.0, 0.0], 1.0)
    far = Sphere([1e6, 0.0, 0.0], 1.0)
    x, f = np.array([0.5, 0.6, 0.1]), np.array([1.0, 0.0, 0.3])
    for scaling in (power(3.0), power(1.0), exponential(1e-6), exponential(0.5)):
        y1 = EDSM([near], scaling=scaling).modulate(x, f)
        y2 = EDSM([near, far], scaling=scaling).modulate(x, f)
        assert _close(y1, y2, 1e-9), (scaling, y1, y2)
    # across the influence boundary itself: a sphere whose ξ crosses 1 - ε between two states
    eps = 1e-6
    sc = power(1.0)
    h_eps = 1.0 / eps - 1.0  # ξ = h/(1+h) = 1 - ε
    r = 1.0
    d_eps = r * np.sqrt(1.0 + h_eps)
    e = EDSM([near, Sphere([-d_eps, 0.0, 0.0], r)], scaling=sc, influence_eps=eps)
    xa = np.array([0.0, 0.6, 0.1])
    y_in = e.modulate(xa + [1e-7, 0, 0], f)
    y_out = e.modulate(xa - [1e-7, 0, 0], f)
    assert np.abs(y_in - y_out).max() < 1e-6


def test_biased_free_vectors_do_not_depend_on_the_basis():
    """The issue's 3-D case: the answer jumped from [10.71, 0.67, 0.54] to [7.70, -0.64, -2.16]
    across x1 = 0, where an SVD basis of the free plane flips."""
    obs = [Sphere([0.0, 0.0, 0.0], 1.0)]
    for sel in ("safe", "nearest"):
        e = EDSM(obs, free=("biased", 1.0), selection=sel)
        ys = []
        for s in (1e-9, -1e-9):
            x = np.array([s, -1.08, 0.52])
            ys.append(e.modulate(x, -x + np.array([5.0, 0.0, 0.0])))
        assert np.abs(ys[0] - ys[1]).max() < 1e-6, (sel, ys)
    # a rotation of the SVD basis cannot enter: same answer for single and batch in 6-D
    rng = np.random.default_rng(5)
    obs6 = [Sphere(rng.normal(size=6) * 2, 0.8) for _ in range(4)]
    for sel in ("safe", "nearest"):
        e = EDSM(obs6, free=("biased", 0.7), selection=sel, upper=[0])
        X = rng.normal(size=(50, 6)) * 2
        F = rng.normal(size=(50, 6))
        Y = e.modulate(X, F)
        for k in range(50):
            assert _close(e.modulate(X[k], F[k]), Y[k], 1e-12)


def test_reproducer_1_the_papers_rule_enters_the_safe_rule_does_not():
    spheres = [((0.232841, -0.178835), 0.670348), ((2.140549, -0.629150), 0.758093),
               ((-2.890554, -1.757710), 0.625084), ((2.468744, 2.075510), 0.761512),
               ((-3.135048, -3.884545), 1.025518), ((0.018249, -3.094975), 0.960197)]
    obs = [Sphere(c, r) for c, r in spheres]
    xs = np.array([2.741993, 0.348962])
    system = LinearAttractor(xs)
    x0 = np.array([-4.005065, -1.783681])
    paper = EDSM(obs, selection="nearest")
    safe = EDSM(obs)
    tr_p = simulate_rk4(lambda x, t: paper.modulate(x, system(x), t), x0, 5.0, 0.01,
                        obstacles=obs)
    tr_s = simulate_rk4(lambda x, t: safe.modulate(x, system(x), t), x0, 8.0, 0.01,
                        obstacles=obs, goal=xs, goal_tol=1e-2)
    assert tr_p.min_h[0] < -0.01  # the paper's rule enters the first circle (h = -0.022)
    assert tr_s.min_h.min() > 0.0 and tr_s.status == "converged"


def test_reproducer_2_second_order_stays_outside_the_expanded_barriers():
    balls = [((-0.7451, -5.1438), 1.4323), ((1.171, -7.087), 0.9035), ((1.3856, -5.3073), 0.4253)]
    obs = [ExpandedObstacle(c, R, k=0.6839, alpha=0.2504, dim=4) for c, R in balls]
    system = SecondOrderSystem(2, kp=1.0, kd=2.0, goal=[4.0743, -5.8697])
    x0 = np.array([-4.0954, -5.8022, 0.0, 0.0])
    runs = {}
    for sel in ("nearest", "safe"):
        e = EDSM(obs, upper=[0, 1], selection=sel)
        tr = simulate_rk4(lambda x, t, e=e: e.modulate(x, system(x), t), x0, 40.0, 0.01,
                          obstacles=obs)
        d = np.array([np.linalg.norm(tr.x[:, :2] - c, axis=1) - R for c, R in balls])
        runs[sel] = (tr, d.min())
        assert np.abs(tr.xdot[:, :2] - tr.x[:, 2:]).max() <= 1e-12  # ṗ = v exactly
    assert runs["nearest"][1] < 0.0  # the ball is entered (clearance -0.005)
    tr, clearance = runs["safe"]
    assert tr.min_h.min() >= -1e-5 and clearance >= 0.25  # d >= R + α, to RK4 round-off
    # balls 0 and 1 leave a gap of 0.39 < 2 α: the expanded barriers close the passage, and
    # the state stops in front of it, a spurious equilibrium of the two barriers
    stop = find_spurious_equilibria(system, obs, near=tr.final, upper=[0, 1], tol=1e-2,
                                    h_tol=1e-2)
    assert stop and set(stop[0].active) == {0, 1}


def test_static_expanded_balls_are_always_feasible():
    """Feasibility (ii) of the theorem: random states among static expanded balls, random
    nominal accelerations — the completion never reports infeasible bounds."""
    rng = np.random.default_rng(11)
    count = 0
    for _ in range(300):
        d = int(rng.integers(2, 4))
        obs = []
        for _ in range(int(rng.integers(2, 6))):
            obs.append(ExpandedObstacle(rng.normal(size=d) * 1.5, rng.uniform(0.3, 1.0),
                                        k=rng.uniform(0.5, 2.0), alpha=rng.uniform(0, 0.3),
                                        dim=2 * d))
        e = EDSM(obs, upper=list(range(d)))
        p = rng.normal(size=d) * 1.5
        # a velocity that puts up to d barriers just above zero at once (a corner of the set)
        act = obs[: min(d, len(obs))]
        U = np.array([(p - o.center) / np.linalg.norm(p - o.center) for o in act])
        gap = np.array([o.k * (np.linalg.norm(p - o.center) - o.radius - o.alpha) for o in act])
        v = np.linalg.lstsq(U, -gap + rng.uniform(1e-4, 0.05, len(act)), rcond=None)[0]
        x = np.concatenate([p, v])
        if min(o.h(x) for o in obs) <= 0:
            continue
        f = np.concatenate([x[d:], rng.normal(size=d) * 3])
        dg = e.diagnostics(x, f)
        count += dg.completed
        assert not dg.infeasible
    assert count > 10  # the completion did run on some of them


# -- the least-distance projection ------------------------------------------------------------
def test_ldp_matches_cvxpy_and_nnls_meets_its_kkt_conditions():
    import cvxpy as cp

    rng = np.random.default_rng(0)
    infeasible = 0
    for _ in range(150):
        n, p = int(rng.integers(2, 5)), int(rng.integers(1, 7))
        G, c = rng.normal(size=(p, n)), rng.normal(size=p)
        d1, ok1 = ldp(G, c)
        d2, ok2 = ldp_batch(G[None], c[None], n)
        x = cp.Variable(n)
        prob = cp.Problem(cp.Minimize(cp.sum_squares(x)), [G @ x >= c])
        prob.solve(solver="CLARABEL")
        if prob.status == "optimal":
            assert ok1 and ok2[0]
            assert np.abs(d1 - x.value).max() < 1e-5 and np.abs(d2[0] - x.value).max() < 1e-5
            assert np.abs(d1 - d2[0]).max() < 1e-9
        else:
            assert prob.status == "infeasible" and not ok1 and not ok2[0]
            infeasible += 1
        E, b = rng.normal(size=(n + 1, p)), rng.normal(size=n + 1)
        u = nnls(E, b)  # min |E u - b| over u >= 0 (scipy's NNLS behind it): its KKT conditions
        g = E.T @ (E @ u - b)
        tol = 1e-9 * (1.0 + np.abs(E).max() * (np.abs(b).max() + 1.0))
        assert u.min() >= 0.0 and g.min() >= -tol and abs(float(u @ g)) <= tol
    assert infeasible > 5


def test_selection_is_validated_and_matrix_is_for_the_papers_rule():
    from edsm_qp import InputError

    obs = [Sphere([2.0, 0.0], 1.0)]
    with pytest.raises(InputError, match="selection"):
        EDSM(obs, selection="closest")
    with pytest.raises(InputError, match="nearest"):
        EDSM(obs).matrix([0.0, 0.0], [1.0, 0.0])
    with pytest.raises(InputError, match="nearest"):
        EDSM(obs).rows([0.0, 0.0], [1.0, 0.0])
    G = EDSM(obs, selection="nearest").matrix([0.0, 0.0], [1.0, 0.0])
    assert G.shape == (2, 2)


def test_completion_is_scale_invariant_and_reports_rows_it_cannot_move():
    """:func:`safe.complete` (rows by their norms, bounds by the largest shortfall): rows and
    bounds scaled by any positive factors give the scaled answer, both solvers; a broken bound
    on a row of zero norm makes the problem infeasible, its other rows still solved."""
    rng = np.random.default_rng(250_126)
    for _ in range(200):
        n, p = int(rng.integers(2, 5)), int(rng.integers(1, 6))
        G = rng.normal(size=(1, p, n))
        c = rng.normal(size=(1, p))
        d1, ok1 = _safe.complete(G, c, n)
        dr, okr = _safe.complete(G, c, n, exact=True)
        assert ok1[0] == okr[0]
        if ok1[0]:
            assert np.abs(d1 - dr).max() <= 1e-9 * (1.0 + np.abs(d1).max())
        row = 10.0 ** rng.uniform(-6, 6, (1, p))
        for s in (1e-300, 1e-6, 1e6, 1e300):
            ds, oks = _safe.complete(G * row[..., None], c * row * s, n)
            assert oks[0] == ok1[0]
            assert np.abs(ds / s - d1).max() <= 1e-9 * (1.0 + np.abs(d1).max()), (s, ds, d1)
    G = np.array([[[1.0, 0.0], [0.0, 0.0]]])
    for c1, feasible in ((1.0, False), (-1.0, True)):
        d, ok = _safe.complete(G, np.array([[2.0, c1]]), 2)
        assert ok[0] == feasible and np.allclose(d[0], [2.0, 0.0])
