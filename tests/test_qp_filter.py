"""SafetyFilter: random instances vs cvxpy/Clarabel, known cases, errors and closed loops."""

from __future__ import annotations

import numpy as np
import pytest

from edsm_qp import DSM, EDSM, Ellipsoid, Sphere, power
from edsm_qp.errors import InputError, NonFiniteError, ShapeError
from edsm_qp.qp import CvxpyFilter, SafetyFilter, normalise
from edsm_qp.simulate import simulate_rk4
from edsm_qp.systems import LinearAttractor, SecondOrderSystem

TOL = 1e-5


def random_scene(rng: np.random.Generator, n: int, N: int):
    """N spheres/ellipsoids in R^n around the origin (some overlapping, that is fine)."""
    obs = []
    for i in range(N):
        c = rng.uniform(-3.0, 3.0, n)
        if i % 3 == 2:
            obs.append(Ellipsoid(c, rng.uniform(0.4, 1.2, n)))
        else:
            obs.append(Sphere(c, float(rng.uniform(0.3, 1.0))))
    return obs


def outside_state(rng, obs, n):
    for _ in range(1000):
        x = rng.uniform(-4.0, 4.0, n)
        if all(float(o.evaluate(x)[0]) > 0.05 for o in obs):
            return x
    raise RuntimeError("no free state found")


def reference_solve(cvx: CvxpyFilter, d):
    """The filter's QP (normalised, see ``normalise``) solved by cvxpy/Clarabel, in state units."""
    nd = normalise(d)
    if not nd.scale > 0:
        return nd.z0
    want = cvx.solve(nd.r, nd.zl, nd.zu, nd.G, nd.b)
    assert want.ok, want.status
    return nd.z0 + nd.scale * want.z


def independent_bounds(flt: SafetyFilter, x, f, t=0.0):
    """Each obstacle row from the obstacle contract directly (no filter code)."""
    g_rows, rates, bounds = [], [], []
    for o in flt.obstacles:
        h, g, ht = o.evaluate(x, t)
        h, ht = float(h), float(ht)
        if flt.rows == "edsm":
            xi = float(flt.scaling.xi(np.array([h]))[0])
            bounds.append(min(xi * (float(g @ f) + ht), -flt.gamma * h))
        else:
            bounds.append(-flt.gamma * h)
        g_rows.append(g)
        rates.append(ht)
    return np.array(g_rows), np.array(rates), np.array(bounds)


def scene_params():
    rng = np.random.default_rng(2024)
    out = []
    for k in range(50):
        n = int(rng.integers(2, 7))
        N = int(rng.integers(1, 11))
        l = int(rng.integers(0, n // 2 + 1)) if k % 2 else 0  # half the scenes have an upper part
        upper = tuple(range(l))
        ref = ["edsm", "none", "dsm"][k % 3]
        rows = "edsm" if k % 4 != 3 else "cbf"
        out.append((k, n, N, upper, ref, rows))
    return out


@pytest.mark.parametrize("k,n,N,upper,ref,rows", scene_params())
def test_filter_matches_cvxpy_reference(k, n, N, upper, ref, rows):
    """50 scenes x 10 states = 500 instances: OSQP vs Clarabel to 1e-5, equality and limits to
    1e-6, every row (rebuilt from the obstacle contract) holds up to its reported slack."""
    rng = np.random.default_rng(k)
    obs = random_scene(rng, n, N)
    nl = n - len(upper)
    lim = rng.uniform(0.3, 1.5, nl)
    reference = {"edsm": lambda: EDSM(obs, upper=upper), "none": lambda: None,
                 "dsm": lambda: DSM(obs)}[ref]()
    flt = SafetyFilter(obs, upper=upper, input_limits=(-lim, lim), reference=reference,
                       rows=rows, gamma=float(rng.uniform(0.5, 2.0)))
    cvx = CvxpyFilter(flt.spec)
    low = np.asarray(flt.lower)
    for _ in range(10):
        x = outside_state(rng, obs, n)
        f = 1.5 * rng.standard_normal(n)
        res = flt.filter(x, f)
        want = reference_solve(cvx, flt.problem_data(x, f))
        assert res.solved, res.status
        z = res.velocity
        assert np.max(np.abs(z - want)) <= TOL
        assert np.all(np.abs(z[list(upper)] - f[list(upper)]) <= 1e-6)
        assert np.all(np.abs(z[low]) <= lim + 1e-6)
        G, ht, bound = independent_bounds(flt, x, f)
        rate = G @ z + ht
        scale = 1.0 + np.linalg.norm(G, axis=1)
        assert np.all(rate >= bound - res.slack - 1e-6 * scale)
        assert res.total_time >= res.solve_time > 0.0


def test_user_call_from_the_issue():
    obs = [Sphere([-2.0, 1.0], 1.0)]
    flt = SafetyFilter(obs, upper=[0], input_limits=([-1.5], [1.5]),
                       reference=EDSM(obs, upper=[0]), rows="edsm", gamma=1.0)
    x = np.array([-3.5, 0.6])
    f = np.array([x[1], -0.5 * x[0] - 1.2 * x[1]])
    res = flt.filter(x, f, t=0.0)
    assert res.velocity.shape == (2,) and res.slack.shape == (1,)
    assert res.status in ("solved", "solved_with_slack")
    assert res.velocity[0] == pytest.approx(f[0], abs=1e-9)


def test_feasible_reference_is_returned_unchanged():
    """Obstacle far away / receding: every row is loose, the reference comes back."""
    obs = [Sphere([5.0, 5.0], 1.0), Sphere([-6.0, 0.0], 0.5)]
    for reference in (None, EDSM(obs)):
        flt = SafetyFilter(obs, input_limits=(-2.0, 2.0), reference=reference)
        x, f = np.array([0.0, 0.0]), np.array([0.3, -0.4])
        res = flt.filter(x, f)
        ref = f if reference is None else reference.modulate(x, f)
        np.testing.assert_allclose(res.velocity, ref, atol=1e-7)
        np.testing.assert_allclose(res.reference, ref, atol=0)
        assert res.status == "solved" and not res.active.any() and not res.violated.any()
        np.testing.assert_array_equal(res.slack, 0.0)


def test_cbf_row_known_answer():
    """One circle, first order, no limits: the CBF-QP answer in closed form."""
    obs = [Sphere([2.0, 0.0], 1.0)]
    flt = SafetyFilter(obs, rows="cbf", gamma=1.0)
    x, f = np.array([0.0, 0.0]), np.array([1.0, 0.5])
    h, g, _ = obs[0].evaluate(x)
    # min |z - f|^2 s.t. g.z >= -h  ->  z = f + max(0, -h - g.f) g / |g|^2
    want = f + max(0.0, -float(h) - float(g @ f)) * g / float(g @ g)
    res = flt.filter(x, f)
    np.testing.assert_allclose(res.velocity, want, atol=1e-7)
    assert res.active.tolist() == [True] and res.status == "solved"


def test_unreachable_row_gets_the_slack_and_the_status_says_so():
    """A fast obstacle closing in while |z| <= 0.1: only that obstacle's row is slackened."""
    obs = [Sphere([1.5, 0.0], 1.0, velocity=[-2.0, 0.0]), Sphere([-5.0, 5.0], 1.0)]
    flt = SafetyFilter(obs, input_limits=(-0.1, 0.1), rows="cbf", gamma=1.0)
    x, f = np.zeros(2), np.zeros(2)
    res = flt.filter(x, f, t=0.0)
    assert res.status == "solved_with_slack" and res.solved and not res.fallback
    assert res.violated.tolist() == [True, False]
    assert res.slack[0] > 0.1 and res.slack[1] == 0.0
    np.testing.assert_allclose(res.velocity, [-0.1, 0.0], atol=1e-6)  # best effort: flee
    # the slack is the row's shortfall in hdot units
    h, g, ht = obs[0].evaluate(x, 0.0)
    assert res.slack[0] == pytest.approx(-float(h) - (float(g @ res.velocity) + float(ht)),
                                         rel=1e-6)


def test_upper_part_blocks_avoidance_reports_slack():
    """Double integrator heading straight at a circle with u unable to act on h (normal in the
    upper direction): slack on that obstacle, never a silent violation."""
    obs = [Sphere([-2.0, 1.0], 1.0)]
    flt = SafetyFilter(obs, upper=[0], input_limits=([-1.5], [1.5]), rows="cbf")
    x = np.array([-3.1, 1.0])
    f = np.array([1.0, 0.0])
    res = flt.filter(x, f)
    assert res.status == "solved_with_slack" and res.violated[0]
    h, g, _ = obs[0].evaluate(x)
    assert res.slack[0] == pytest.approx(-float(h) - float(g @ res.velocity), rel=1e-6)


def test_non_finite_and_bad_input_raise():
    obs = [Sphere([2.0, 0.0], 1.0)]
    flt = SafetyFilter(obs, reference=EDSM(obs))
    with pytest.raises(NonFiniteError):
        flt.filter(np.array([np.nan, 0.0]), np.zeros(2))
    with pytest.raises(NonFiniteError):
        flt.filter(np.zeros(2), np.array([0.0, np.inf]))
    with pytest.raises(NonFiniteError):
        flt.filter(np.zeros(2), np.zeros(2), t=float("nan"))
    with pytest.raises(ShapeError):
        flt.filter(np.zeros(3), np.zeros(3))
    with pytest.raises(InputError):
        SafetyFilter(obs, rows="qp")
    with pytest.raises(InputError):
        SafetyFilter(obs, gamma=0.0)
    with pytest.raises(InputError):
        SafetyFilter(obs, input_limits=([1.0, 1.0], [0.0, 2.0]))
    with pytest.raises(InputError):
        SafetyFilter(obs, rate_limit=1.0)  # dt missing
    with pytest.raises(InputError):
        SafetyFilter(obs, upper=[0, 1])
    with pytest.raises(ShapeError):
        SafetyFilter(obs, reference=EDSM([Sphere([0.0, 0.0, 3.0], 1.0)]))


def test_solver_choice_gives_the_same_answer():
    obs = [Sphere([-2.0, 1.0], 1.0), Sphere([1.0, -1.5], 0.7)]
    x, f = np.array([-3.3, 0.8]), np.array([0.8, 0.9])
    base = SafetyFilter(obs, upper=[0], input_limits=([-1.5], [1.5]), rows="cbf").filter(x, f)
    for solver in ("cvxpy", "clarabel", "daqp", "quadprog"):
        got = SafetyFilter(obs, upper=[0], input_limits=([-1.5], [1.5]), rows="cbf",
                           solver=solver).filter(x, f)
        np.testing.assert_allclose(got.velocity, base.velocity, atol=1e-4)


def test_scaling_argument_and_weights():
    obs = [Sphere([2.0, 0.0], 1.0)]
    x, f = np.array([0.0, 0.3]), np.array([1.0, 0.0])
    a = SafetyFilter(obs, scaling=power(0.5)).filter(x, f)
    b = SafetyFilter(obs, scaling=power(2.0)).filter(x, f)
    h = float(obs[0].evaluate(x)[0])
    hdot = [float(obs[0].evaluate(x)[1] @ r.velocity) for r in (a, b)]
    # each row is met with equality at its own xi h0dot (the looser of it and -gamma h)
    for sc, hd in zip((power(0.5), power(2.0)), hdot, strict=True):
        g = obs[0].evaluate(x)[1]
        assert hd == pytest.approx(min(float(sc.xi(np.array([h]))[0]) * float(g @ f), -h),
                                   abs=1e-6)
    # a heavy weight on z_1 moves the correction to z_2
    w = SafetyFilter(obs, rows="cbf", weights=[100.0, 1.0]).filter(np.array([0.0, 0.5]), f)
    u = SafetyFilter(obs, rows="cbf").filter(np.array([0.0, 0.5]), f)
    assert abs(w.velocity[0] - f[0]) < abs(u.velocity[0] - f[0])


# ---- closed loops ------------------------------------------------------------------------------
@pytest.mark.slow
@pytest.mark.parametrize("rows,use_ref", [("edsm", True), ("cbf", False)])
def test_double_integrator_with_acceleration_limit_stays_outside(rows, use_ref):
    """Paper Fig. 6 / Cases 4-5 (scenario fig6-double-integrator): x1' = x2, |u| <= 1.5."""
    obs = [Sphere([-3.0, 1.2], 0.8)]
    system = SecondOrderSystem(1, kp=0.5, kd=1.2, goal=[0.0])
    ref = EDSM(obs, upper=[0]) if use_ref else None
    flt = SafetyFilter(obs, upper=[0], input_limits=([-1.5], [1.5]), reference=ref,
                       rows=rows, gamma=1.0)
    statuses = []

    def field(x, t):
        res = flt.filter(x, system(x, t), t)
        statuses.append(res.status)
        return res.velocity

    for x0 in ([-6.0, 0.0], [-6.0, 1.0], [-5.0, -1.0]):
        tr = simulate_rk4(field, x0, 15.0, 0.01, control_dt=0.01, obstacles=obs)
        assert tr.min_h.min() > 0.0
        np.testing.assert_allclose(tr.xdot[:-1, 0], tr.x[:-1, 1], atol=1e-9)  # x1' = x2 held
        assert np.abs(tr.xdot[:-1, 1]).max() <= 1.5 + 1e-6
        assert np.linalg.norm(tr.final) < 0.1  # converged to the equilibrium
    assert not any(s not in ("solved", "solved_with_slack") for s in statuses)


@pytest.mark.slow
def test_first_order_with_rate_limit_stays_outside():
    obs = [Sphere([-2.0, 0.2], 0.8), Sphere([-4.0, -1.2], 0.6)]
    system = LinearAttractor([0.0, 0.0], A=-0.5)
    dt, a_max = 0.01, 3.0
    flt = SafetyFilter(obs, rate_limit=a_max, dt=dt, reference=EDSM(obs), rows="edsm")
    # one filter call per control period (zero-order hold over two integration steps)
    tr = simulate_rk4(lambda x, t: flt.filter(x, system(x, t), t).velocity,
                      [-5.5, 0.0], 15.0, dt / 2, control_dt=dt, obstacles=obs)
    assert tr.min_h.min() > 0.0
    steps = np.abs(np.diff(tr.xdot[:-1], axis=0))
    assert steps.max() <= a_max * dt + 1e-6
    assert np.linalg.norm(tr.final) < 0.01
    # reset forgets z_prev: the first call after it is not rate limited
    flt.reset()
    x = np.array([-5.5, 0.0])
    free = SafetyFilter(obs, reference=EDSM(obs), rows="edsm")
    np.testing.assert_allclose(flt.filter(x, system(x)).velocity,
                               free.filter(x, system(x)).velocity, atol=1e-6)


@pytest.mark.slow
def test_rate_limit_too_tight_is_reported_not_hidden():
    """Twice the speed with the same rate limit: the limits do not allow avoidance; the
    filter says so (violated rows) before the state enters the obstacle."""
    obs = [Sphere([-2.0, 0.2], 0.8), Sphere([-4.0, -1.2], 0.6)]
    system = LinearAttractor([0.0, 0.0], A=-1.0)
    dt, a_max = 0.01, 3.0
    flt = SafetyFilter(obs, rate_limit=a_max, dt=dt, reference=EDSM(obs), rows="edsm")
    flags: list[tuple[float, bool]] = []

    def field(x, t):
        res = flt.filter(x, system(x, t), t)
        flags.append((t, bool(res.violated.any())))
        return res.velocity

    tr = simulate_rk4(field, [-5.5, 0.0], 6.0, dt / 2, control_dt=dt, obstacles=obs)
    h = np.array([min(float(o.evaluate(x)[0]) for o in obs) for x in tr.x])
    assert h.min() < 0.0  # it does collide
    t_in = tr.t[np.argmax(h < 0.0)]
    assert any(v for t, v in flags if t < t_in)


def test_rate_limit_binds_with_explicit_z_prev():
    obs = [Sphere([5.0, 0.0], 1.0)]
    flt = SafetyFilter(obs, rate_limit=[1.0, 2.0], dt=0.1)
    res = flt.filter(np.zeros(2), np.array([1.0, 1.0]), z_prev=np.zeros(2))
    np.testing.assert_allclose(res.velocity, [0.1, 0.2], atol=1e-7)
    res2 = flt.filter(np.zeros(2), np.array([1.0, 1.0]))  # z_prev = last output
    np.testing.assert_allclose(res2.velocity, [0.2, 0.4], atol=1e-7)


def test_feasible_shortcut_is_exact():
    """The shortcut returns the QP optimum: same answers as solving, fewer solver calls."""
    rng = np.random.default_rng(77)
    obs = random_scene(rng, 3, 4)
    plain = SafetyFilter(obs, input_limits=(-1.0, 1.0), rows="edsm")
    quick = SafetyFilter(obs, input_limits=(-1.0, 1.0), rows="edsm", feasible_shortcut=True)
    skipped = 0
    for k in range(60):
        x = outside_state(rng, obs, 3)
        f = 2.0 * rng.standard_normal(3)
        if k % 2:  # head for the nearest obstacle: its row binds
            near = min(obs, key=lambda o: float(o.evaluate(x)[0]))
            f = 3.0 * (near.center - x)
        a, b = plain.filter(x, f), quick.filter(x, f)
        np.testing.assert_allclose(b.velocity, a.velocity, atol=1e-6)
        assert b.status == a.status
        skipped += b.iterations == 0
    assert 0 < skipped < 60


def test_unbounded_filter_matches_cvxpy_and_problem_data_reports_inf():
    """No input limits: the OSQP buffers hold ±1e30, problem_data reports ±inf."""
    rng = np.random.default_rng(5)
    obs = random_scene(rng, 4, 6)
    flt = SafetyFilter(obs, upper=[0], reference=EDSM(obs, upper=[0]), rows="cbf")
    cvx = CvxpyFilter(flt.spec)
    for _ in range(10):
        x = outside_state(rng, obs, 4)
        f = 2.0 * rng.standard_normal(4)
        d = flt.problem_data(x, f)
        assert np.all(np.isposinf(d.zu[1:])) and np.all(np.isneginf(d.zl[1:]))
        want = reference_solve(cvx, d)
        res = flt.filter(x, f)
        assert res.solved and np.max(np.abs(res.velocity - want)) <= TOL


def test_qpsolvers_prefix_forces_the_qpsolvers_route():
    from edsm_qp.qp import QpsolversBackend

    obs = [Sphere([2.0, 0.0], 1.0)]
    flt = SafetyFilter(obs, rows="cbf", solver="qpsolvers:osqp")
    assert isinstance(flt.backend, QpsolversBackend) and flt.backend.name == "osqp"
    x, f = np.zeros(2), np.array([1.0, 0.2])
    base = SafetyFilter(obs, rows="cbf").filter(x, f)
    np.testing.assert_allclose(flt.filter(x, f).velocity, base.velocity, atol=1e-3)


@pytest.mark.parametrize("speed", [1.0, 10.0, 300.0, 1e4])
def test_reference_far_outside_the_box_still_meets_a_reachable_row(speed):
    """A nominal field much larger than the limits must not turn a reachable row into slack."""
    obs = [Sphere([-2.0, 1.0], 1.0)]
    flt = SafetyFilter(obs, input_limits=([-1.0, -1.0], [1.0, 1.0]), rows="cbf", gamma=1.0)
    x = np.array([-3.5, 1.0])
    res = flt.filter(x, np.array([speed, 0.0]))
    # the same QP solved by cvxpy/Clarabel
    cvx = CvxpyFilter(flt.spec)
    ref = reference_solve(cvx, flt.problem_data(x, np.array([speed, 0.0])))
    assert res.status == "solved" and not res.violated.any()
    assert np.allclose(res.velocity, ref, atol=1e-5)
    h = obs[0].h(x)
    n = obs[0].gradient(x)
    assert n @ res.velocity >= -1.0 * h - 1e-6


def test_the_rescue_sets_osqps_iteration_limit_by_the_number_of_rows():
    """With the exact rescue OSQP gets 150 iterations below 8 rows and 250 from 8; a given
    max_iter wins; without the rescue OSQP keeps its own limit."""
    from edsm_qp.qp.core import DEFAULT_OSQP_SETTINGS
    from edsm_qp.qp.filter import RESCUE_MAX_ITER, SMALL_QP_ROWS, SMALL_RESCUE_MAX_ITER

    assert (SMALL_RESCUE_MAX_ITER, RESCUE_MAX_ITER, SMALL_QP_ROWS) == (150, 250, 8)

    def limit(N, **kw):
        obs = [Sphere([3.0 * i, 5.0], 1.0) for i in range(N)]
        return SafetyFilter(obs, input_limits=(-1.0, 1.0), rows="cbf", **kw).backend.settings[
            "max_iter"]

    assert [limit(N) for N in (1, 7, 8, 20)] == [150, 150, 250, 250]
    assert limit(3, max_iter=40) == 40 and limit(12, max_iter=40) == 40
    assert limit(3, rescue=False) == DEFAULT_OSQP_SETTINGS["max_iter"]
