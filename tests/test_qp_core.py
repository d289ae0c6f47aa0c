"""Projection QP: OSQP core vs the cvxpy/Clarabel reference, backends, UAV filter, errors."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from edsm_qp.errors import InputError, NonFiniteError, ShapeError, SolverNotFoundError
from edsm_qp.qp import (
    CvxpyFilter,
    FilterResult,
    OSQPCore,
    ProjectionSpec,
    UAVSafetyFilter,
    available_solvers,
    make_backend,
)
from edsm_qp.qp.projection import RawSolution, finish

TOL = 1e-5


def random_instance(rng: np.random.Generator, spec: ProjectionSpec):
    """Random data for ``spec``: binding box, some inactive and some unreachable rows."""
    nz, N = spec.nz, spec.n_rows
    r = 2.0 * rng.standard_normal(nz)
    half = rng.uniform(0.2, 1.5, nz)
    centre = 0.5 * rng.standard_normal(nz)
    zl, zu = centre - half, centre + half
    unbounded = rng.random(nz) < 0.15
    zl[unbounded], zu[unbounded] = -np.inf, np.inf
    fixed = np.asarray(spec.fixed, dtype=int)
    if fixed.size:
        fv = rng.uniform(-1.0, 1.0, fixed.size)
        zl[fixed], zu[fixed] = fv, fv
    G = rng.standard_normal((N, nz))
    G /= np.linalg.norm(G, axis=1, keepdims=True)
    b = G @ r + rng.uniform(-1.0, 2.5, N)  # mostly binding, some beyond reach
    b[rng.random(N) < 0.15] = -np.inf
    return r, zl, zu, G, b


def shapes():
    rng = np.random.default_rng(7)
    out = []
    for nz in range(2, 7):
        for N in range(1, 11):
            k = int(rng.integers(0, min(3, nz - 1) + 1))  # 0..2 fixed (upper) components
            fixed = tuple(sorted(rng.choice(nz, size=k, replace=False).tolist()))
            sw, lin = [(1e4, 0.0), (1e2, 1e2), (1.0, 1e2), (1e2, 0.0)][int(rng.integers(0, 4))]
            out.append((nz, N, fixed, sw, lin))
    return out


@pytest.mark.parametrize("nz,N,fixed,sw,lin", shapes())
def test_osqp_matches_cvxpy_clarabel(nz, N, fixed, sw, lin):
    """600 seeded instances (50 shapes x 12): agreement to 1e-5, equality/limits to 1e-6."""
    spec = ProjectionSpec(nz, N, tuple(np.linspace(0.5, 2.0, nz)), sw, lin, fixed)
    core = OSQPCore(spec)
    ref = CvxpyFilter(spec)
    rng = np.random.default_rng(1000 * nz + N)
    for _ in range(12):
        r, zl, zu, G, b = random_instance(rng, spec)
        raw = core.solve(r, zl, zu, G, b)
        res = finish(raw, r, zl, zu, G, b, slack_tol=1e-5, active_tol=1e-5)
        want = ref.solve(r, zl, zu, G, b)
        assert want.ok and res.solved, (res.status, want.status)
        assert np.max(np.abs(res.value - want.z)) <= TOL
        f = list(fixed)
        assert np.all(np.abs(res.value[f] - zl[f]) <= 1e-6)
        assert np.all(res.value >= zl - 1e-6) and np.all(res.value <= zu + 1e-6)
        act = np.isfinite(b)
        assert np.all((G @ res.value + res.slack)[act] >= b[act] - 1e-9)
        assert np.all(res.slack >= 0.0) and np.all(res.slack[~act] == 0.0)


def test_exact_penalty_leaves_reachable_rows_unslackened():
    spec = ProjectionSpec(2, 1, (1.0, 1.0), 1e4, 1e3)
    core = OSQPCore(spec)
    r = np.array([0.0, 0.0])
    G = np.array([[1.0, 0.0]])
    res = finish(core.solve(r, -np.ones(2) * 5, np.ones(2) * 5, G, np.array([1.0])),
                 r, -np.ones(2) * 5, np.ones(2) * 5, G, np.array([1.0]),
                 slack_tol=1e-5, active_tol=1e-5)
    np.testing.assert_allclose(res.value, [1.0, 0.0], atol=1e-6)
    assert res.status == "solved" and not res.violated[0] and res.active[0]


def test_quadratic_penalty_residual_is_correction_over_weight():
    """Without the linear term the row is missed by d / (1 + rho_s) (known answer)."""
    spec = ProjectionSpec(1, 1, (1.0,), 100.0, 0.0)
    r, zl, zu = np.zeros(1), np.full(1, -10.0), np.full(1, 10.0)
    G, b = np.ones((1, 1)), np.array([1.0])
    raw = OSQPCore(spec).solve(r, zl, zu, G, b)
    np.testing.assert_allclose(raw.z, [100.0 / 101.0], atol=1e-7)


def test_fallback_on_failure_is_flagged_and_clipped():
    r, zl, zu = np.array([3.0, -3.0]), -np.ones(2), np.ones(2)
    G, b = np.array([[1.0, 0.0]]), np.array([2.0])
    res = finish(RawSolution(None, "max_iter_reached", False, 4000), r, zl, zu, G, b,
                 slack_tol=1e-5, active_tol=1e-5)
    assert res.fallback and not res.solved and res.status == "max_iter_reached"
    np.testing.assert_array_equal(res.value, [1.0, -1.0])
    np.testing.assert_allclose(res.slack, [1.0])
    assert res.violated[0]
    nan = finish(RawSolution(np.array([np.nan, 0.0]), "solved", True, 3), r, zl, zu, G, b,
                 slack_tol=1e-5, active_tol=1e-5)
    assert nan.fallback and nan.status == "non_finite_solution" and np.isfinite(nan.value).all()


def test_max_iter_status_triggers_fallback():
    spec = ProjectionSpec(3, 4, (1.0, 1.0, 1.0), 1e4, 1e3)
    core = OSQPCore(spec, max_iter=1, polishing=False, check_termination=1)
    rng = np.random.default_rng(3)
    r, zl, zu, G, b = random_instance(rng, spec)
    raw = core.solve(r, zl, zu, G, b)
    res = finish(raw, r, zl, zu, G, b, slack_tol=1e-5, active_tol=1e-5)
    assert raw.status == "max_iter_reached" and res.fallback and not res.solved
    np.testing.assert_array_equal(res.value, np.clip(r, zl, zu))


def test_result_is_frozen_and_read_only():
    res = UAVSafetyFilter(1, 10.0).filter(0.0, np.array([[1.0]]), np.array([-np.inf]))
    assert isinstance(res, FilterResult)
    with pytest.raises(AttributeError):
        res.status = "x"  # type: ignore[misc]
    with pytest.raises(ValueError):
        res.value[0] = 1.0
    assert res.velocity is res.value and res.input is res.value


@pytest.mark.parametrize("name", ["clarabel", "daqp", "quadprog", "highs"])
def test_qpsolvers_backends_agree(name):
    if name not in available_solvers():
        pytest.skip(f"{name} not installed")
    rng = np.random.default_rng(11)
    for nz, N, fixed in [(2, 5, (0,)), (4, 3, ()), (6, 10, (0, 1, 2))]:
        spec = ProjectionSpec(nz, N, (1.0,) * nz, 1e4, 1e3, fixed)
        be = make_backend(spec, name)
        ref = CvxpyFilter(spec)
        for _ in range(5):
            r, zl, zu, G, b = random_instance(rng, spec)
            got, want = be.solve(r, zl, zu, G, b), ref.solve(r, zl, zu, G, b)
            assert got.ok, got.status
            assert np.max(np.abs(got.z - want.z)) <= 1e-4  # qpsolvers' default tolerances


def test_unknown_and_missing_solvers():
    spec = ProjectionSpec(2, 1, (1.0, 1.0), 1e4)
    with pytest.raises(InputError, match="unknown solver"):
        make_backend(spec, "no-such-solver")
    missing = [s for s in ("piqp", "proxqp", "qpalm", "ecos", "cvxopt")
               if s not in available_solvers()]
    if not missing:
        pytest.skip("every optional solver is installed")
    with pytest.raises(SolverNotFoundError, match="pip install"):
        make_backend(spec, missing[0])


def test_spec_validation():
    with pytest.raises(ShapeError):
        ProjectionSpec(2, 1, (1.0,), 1.0)
    with pytest.raises(InputError):
        ProjectionSpec(2, 1, (1.0, -1.0), 1.0)
    with pytest.raises(InputError):
        ProjectionSpec(2, 1, (1.0, 1.0), 0.0)
    with pytest.raises(InputError):
        ProjectionSpec(2, 1, (1.0, 1.0), 1.0, fixed=(2,))
    with pytest.raises(InputError, match="settings"):
        OSQPCore(ProjectionSpec(2, 1, (1.0, 1.0), 1.0), not_a_setting=1)


# ---- UAV filter ------------------------------------------------------------------------------
@pytest.mark.parametrize("dims", [1, 2])
def test_uav_filter_matches_cvxpy(dims):
    rng = np.random.default_rng(20 + dims)
    N, a_max = 5, 24.5
    flt = UAVSafetyFilter(N, a_max, dims=dims)
    ref = CvxpyFilter(flt.spec)
    box = np.full(dims, a_max)
    for _ in range(40):
        a_ref = rng.uniform(-40.0, 40.0, dims)
        G = rng.uniform(-1.0, 1.0, (N, dims))
        lower = G @ a_ref + rng.uniform(-20.0, 30.0, N)
        lower[rng.random(N) < 0.3] = -np.inf
        if rng.random() < 0.2:
            lower[0] = -1e20  # the contract's other spelling of "inactive"
        res = flt.filter(a_ref if dims > 1 else float(a_ref[0]), G, lower)
        want = ref.solve(a_ref, -box, box, G, lower)
        assert res.solved and want.ok
        assert np.max(np.abs(res.value - want.z)) <= TOL
        assert np.all(np.abs(res.value) <= a_max + 1e-9)
        act = lower > -1e20
        assert np.all((G @ res.value + res.slack)[act] >= lower[act] - 1e-9)
        assert res.solve_time > 0.0 and res.total_time == res.solve_time


def test_uav_feasible_reference_unchanged_and_unreachable_row_reported():
    flt = UAVSafetyFilter(2, 10.0)
    res = flt.filter(3.0, np.array([[1.0], [0.5]]), np.array([0.0, -np.inf]))
    np.testing.assert_allclose(res.value, [3.0], atol=1e-7)
    assert res.status == "solved" and not res.violated.any() and not res.active.any()
    # row 1 asks a >= 30 with |a| <= 10: unreachable, so slack ~ 20 on that row only
    bad = flt.filter(0.0, np.array([[1.0], [1.0]]), np.array([-np.inf, 30.0]))
    np.testing.assert_allclose(bad.value, [10.0], atol=1e-6)
    assert bad.status == "solved_with_slack" and bad.violated.tolist() == [False, True]
    np.testing.assert_allclose(bad.slack, [0.0, 20.0], atol=1e-6)


def test_uav_input_errors():
    flt = UAVSafetyFilter(2, 10.0)
    with pytest.raises(NonFiniteError):
        flt.filter(np.nan, np.ones((2, 1)), np.zeros(2))
    with pytest.raises(NonFiniteError):
        flt.filter(0.0, np.ones((2, 1)), np.array([np.nan, 0.0]))
    with pytest.raises(ShapeError):
        flt.filter(0.0, np.ones((3, 1)), np.zeros(2))
    with pytest.raises(InputError):
        UAVSafetyFilter(2, -1.0)
    flat = flt.filter(0.0, np.ones(2), np.array([1.0, -np.inf]))  # (N,) rows for dims = 1
    np.testing.assert_allclose(flat.value, [1.0], atol=1e-3)


@settings(max_examples=30, deadline=None)
@given(
    a_ref=st.floats(-50.0, 50.0),
    g=st.floats(-1.0, 1.0),
    lo=st.floats(-60.0, 60.0),
)
def test_uav_scalar_known_answer(a_ref, g, lo):
    """One row, one component: OSQP vs the exact minimiser of the piecewise quadratic."""
    rho_s, rho_1, a_max = 1e4, 10.0, 25.0
    flt = UAVSafetyFilter(1, a_max, slack_weight=rho_s, slack_linear=rho_1)
    res = flt.filter(a_ref, np.array([[g]]), np.array([lo]))
    # the per-call exact-penalty weight: ρ_1 · max(1, |a_ref - clip(a_ref)|)
    rho_1 *= max(1.0, abs(a_ref - float(np.clip(a_ref, -a_max, a_max))))

    def phi(a: float) -> float:
        s = max(lo - g * a, 0.0)
        return 0.5 * (a - a_ref) ** 2 + 0.5 * rho_s * s * s + rho_1 * s

    # the minimum of a convex piecewise quadratic on [-a_max, a_max] is the clipped stationary
    # point of one piece, the breakpoint, or an end of the box
    stat = (a_ref + rho_s * g * lo + rho_1 * g) / (1.0 + rho_s * g * g)
    cands = [a_ref, stat, -a_max, a_max] + ([lo / g] if g != 0.0 else [])
    cands = [float(np.clip(c, -a_max, a_max)) for c in cands]
    want = min(cands, key=phi)
    assert res.solved
    assert abs(res.value[0] - want) <= 1e-5 * (1 + abs(want))


def test_extension_fast_path_equals_public_api():
    """The filter talks to OSQP's extension object directly; same answers as the public API."""
    rng = np.random.default_rng(99)
    spec = ProjectionSpec(4, 6, (1.0, 2.0, 1.0, 0.5), 1e2, 1e2, (0,))
    fast, slow = OSQPCore(spec), OSQPCore(spec, fast=False)
    assert fast._ext is not None and slow._ext is None
    for _ in range(30):
        d = random_instance(rng, spec)
        a, b = fast.solve(*d), slow.solve(*d)
        assert a.status == b.status and a.iterations == b.iterations
        np.testing.assert_array_equal(a.z, b.z)


def test_auto_scaling_follows_the_slack_weight():
    from edsm_qp.qp.core import resolve_settings

    light = ProjectionSpec(2, 1, (1.0, 1.0), 1e2)
    heavy = ProjectionSpec(2, 1, (1.0, 1.0), 1e4)
    assert resolve_settings(light, {})["scaling"] == 10
    assert resolve_settings(heavy, {})["scaling"] == 0
    assert resolve_settings(heavy, {"scaling": 5})["scaling"] == 5


def test_no_stdout_from_osqp_when_nothing_is_active(capfd):
    """OSQP 1.x prints a polishing notice when no constraint is active; the anchor row keeps
    the filter silent."""
    flt = UAVSafetyFilter(3, 10.0)
    for a in (0.0, 1.0, -2.0):
        flt.filter(a, np.ones((3, 1)), np.full(3, -100.0))
    assert capfd.readouterr().out == ""


def test_public_names_exist():
    import edsm_qp.qp as qp

    assert sorted(qp.__all__) == sorted(set(qp.__all__))
    for name in qp.__all__:
        assert getattr(qp, name) is not None


# ---- the two-stage OSQP solve (hard QP first) ------------------------------------------------
def test_hard_stage_answers_with_the_slackened_optimum():
    """600 seeded instances (reachable, unreachable and inactive rows; linear slack weights
    that the multipliers exceed and that they do not): the two-stage core, the one-stage core
    and DAQP on the slackened QP give the same optimum, and the hard stage answers a fair
    share of them (so the test exercises it).  OSQP alone (no rescue) stops at ``max_iter`` on
    a few; those are counted, not compared."""
    from edsm_qp.qp.daqp_core import DAQPCore

    rng = np.random.default_rng(2027)
    answered = tried = stopped = 0
    for k in range(50):
        nz, N = 2 + k % 5, 1 + k % 9
        lin = (0.3, 3.0, 1e2)[k % 3]
        spec = ProjectionSpec(nz, N, tuple(np.linspace(0.5, 2.0, nz)), 1e2, lin,
                              (0,) if k % 4 == 0 else ())
        two, one, exact = OSQPCore(spec), OSQPCore(spec, two_stage=False), DAQPCore(spec)
        for i in range(12):
            d = random_instance(rng, spec)
            if i % 2:  # rows that a point p in the box meets: the hard QP is feasible
                r, zl, zu, G, b = d
                p = np.clip(rng.uniform(-1.0, 1.0, nz), zl, zu)
                d = (r, zl, zu, G, G @ p - rng.uniform(0.0, 0.3, N))
            before = two.hard_solves
            a, b, c = two.solve(*d), one.solve(*d), exact.solve(*d)
            assert c.ok
            answered += two.hard_solves - before
            tried += 1
            for got in (a, b):  # OSQP without the filter's rescue stops at max_iter on a few
                if got.ok:
                    np.testing.assert_allclose(got.z, c.z, atol=1e-6)
                else:
                    stopped += 1
    assert 0.2 * tried <= answered <= 0.9 * tried, (answered, tried)
    assert stopped <= 0.02 * tried, stopped


@pytest.mark.parametrize("rho_1", [0.5, 5.0])
def test_hard_stage_only_where_the_penalty_is_exact(rho_1):
    """One row ``z >= 2`` from ``r = 0``: the hard QP's multiplier is 2.  With ``ρ_1 = 5`` the
    hard stage answers ``z = 2``; with ``ρ_1 = 0.5`` the slackened optimum (minimise
    ``½z² + 5 s² + 0.5 s`` on ``z + s = 2``: ``z = 20.5/11``) has slack, and the hard stage
    must not answer."""
    spec = ProjectionSpec(1, 1, (1.0,), 10.0, rho_1)
    core = OSQPCore(spec)
    r, zl, zu, G, b = np.zeros(1), np.full(1, -10.0), np.full(1, 10.0), np.ones((1, 1)), [2.0]
    raw = core.solve(r, zl, zu, G, np.array(b))
    want = 2.0 if rho_1 > 2.0 else 20.5 / 11.0
    assert raw.ok and abs(raw.z[0] - want) <= 1e-8
    assert core.hard_solves == (1 if rho_1 > 2.0 else 0)


def test_a_call_with_slack_makes_the_next_skip_the_hard_stage():
    spec = ProjectionSpec(1, 1, (1.0,), 10.0, 0.5)
    core = OSQPCore(spec)
    r, zl, zu, G = np.zeros(1), np.full(1, -10.0), np.full(1, 10.0), np.ones((1, 1))
    core.solve(r, zl, zu, G, np.array([2.0]))  # slack (test above): hard stage rejected
    assert core.hard_solves == 0
    small = core.solve(r, zl, zu, G, np.array([0.3]))  # multiplier 0.3 < 0.5: no slack ...
    assert abs(small.z[0] - 0.3) <= 1e-8 and core.hard_solves == 0  # ... by the slack stage
    again = core.solve(r, zl, zu, G, np.array([0.4]))
    assert abs(again.z[0] - 0.4) <= 1e-8 and core.hard_solves == 1  # hard stage again


def test_stall_exit_returns_the_hard_stage_failure():
    spec = ProjectionSpec(3, 4, (1.0, 1.0, 1.0), 1e2, 1e2)
    d = random_instance(np.random.default_rng(3), spec)
    tight = {"max_iter": 1, "check_termination": 1}
    out = OSQPCore(spec, stall_exit=True, **tight).solve(*d)
    assert not out.ok and out.z is None and out.status == "max_iter_reached"
    assert out.iterations == 1  # the slackened QP was not tried
    both = OSQPCore(spec, restart=False, **tight).solve(*d)
    assert not both.ok and both.iterations == 2  # hard stage, then the slackened QP
    # the filter hands such a call to its exact rescue
    from edsm_qp import Sphere
    from edsm_qp.qp import SafetyFilter

    flt = SafetyFilter([Sphere([1.0, 0.0], 0.5)], input_limits=(-2.0, 2.0), rows="cbf",
                       max_iter=1, check_termination=1)
    res = flt.filter(np.array([0.2, 0.05]), np.array([1.0, 0.0]))
    assert res.solved and res.solver in ("exact", "daqp") and res.iterations >= 1


def test_no_hard_stage_without_polishing_linear_weight_or_with_a_time_limit():
    rng = np.random.default_rng(5)
    for kw, lin in (({"polishing": False}, 1e2), ({}, 0.0), ({"time_limit": 1.0}, 1e2)):
        spec = ProjectionSpec(2, 3, (1.0, 1.0), 1e2, lin)
        core = OSQPCore(spec, **kw)
        for _ in range(5):
            assert core.solve(*random_instance(rng, spec)).ok
        assert core.hard_solves == 0


def test_osqp_answers_the_cbf_benchmark_scenes_itself():
    """The CBF-QP of benchmarks/bench_cbfpy.py (2-D, 5 and 20 circles, |u| <= 2): the OSQP
    default answers >= 95 % of 400 states itself (the rest by the exact rescue), with the
    compiled exact path's optimum."""
    from edsm_qp import Sphere
    from edsm_qp.qp import SafetyFilter
    from edsm_qp.testing.cbf_scenes import GAMMA, U_MAX, scenes

    for sc in scenes(400)[1:]:
        obs = [Sphere(c, float(r)) for c, r in zip(sc["centres"], sc["radii"])]
        kw = {"input_limits": (-U_MAX, U_MAX), "rows": "cbf", "gamma": GAMMA}
        flt, ref = SafetyFilter(obs, **kw), SafetyFilter(obs, solver="daqp", **kw)
        by = {"osqp": 0, "rescue": 0}
        for x, u in zip(sc["X"], sc["U_des"]):
            res, want = flt.filter(x, u), ref.filter(x, u)
            assert res.solved and want.solved
            np.testing.assert_allclose(res.velocity, want.velocity, atol=1e-8)
            by["osqp" if res.solver == "osqp" else "rescue"] += 1
        assert by["osqp"] >= 0.95 * 400, (int(sc["N"]), by)


def test_one_osqp_iteration_limit_per_call():
    """The slackened QP gets the iterations the hard stage left (at least 25): a call never
    costs two OSQP limits.  400 seeded instances with ``max_iter = 100``: some use both
    stages, none more than 125 iterations."""
    rng = np.random.default_rng(11)
    its = []
    for k in range(40):
        nz, N = 2 + k % 5, 2 + k % 7
        spec = ProjectionSpec(nz, N, tuple(np.linspace(0.5, 2.0, nz)), 1e2, (3.0, 1e2)[k % 2])
        core = OSQPCore(spec, max_iter=100, restart=False, refine=False)
        for i in range(10):
            r, zl, zu, G, b = random_instance(rng, spec)
            if i % 2:
                p = np.clip(rng.uniform(-1.0, 1.0, nz), zl, zu)
                b = G @ p - rng.uniform(0.0, 0.3, N)
            its.append(core.solve(r, zl, zu, G, b).iterations)
    assert max(its) <= 125 and sum(i > 100 for i in its) >= 10


def test_rows_reachable_known_answers_and_the_compiled_flag():
    """``rows_reachable``: a row beyond the box is caught (1-D known answers); and the flag
    the compiled OSQP path computes equals it on every fuzz call that reaches OSQP."""
    spec = ProjectionSpec(1, 1, (1.0,), 10.0, 1.0)
    core = OSQPCore(spec)
    for bound, want in ((1.5, True), (2.0, True), (2.5, False)):
        core.solve(np.zeros(1), np.full(1, -2.0), np.full(1, 2.0), np.ones((1, 1)),
                   np.array([bound]))
        assert core.rows_reachable() is want
    from edsm_qp.qp import exact
    from edsm_qp.testing.qp_fuzz import build_filter, fuzz_cases

    if not exact.native_available():
        pytest.skip("the compiled extension is not built")
    seen: list[tuple[bool, bool]] = []
    real = OSQPCore.solve_loaded

    def spy(self, hard=True):
        seen.append((bool(hard), self.rows_reachable()))
        return real(self, hard)

    OSQPCore.solve_loaded = spy  # type: ignore[method-assign]
    try:
        for case in fuzz_cases(300, seed=41):
            flt = build_filter(case)
            if not getattr(flt, "_native_osqp", False):
                continue
            for x, f, _ in case.calls:
                flt.filter(x, f)
    finally:
        OSQPCore.solve_loaded = real  # type: ignore[method-assign]
    assert seen and all(a == b for a, b in seen)
    assert {a for a, _ in seen} == {True, False}


def test_the_solver_registry():
    """Every backend of the registry builds where it is installed and answers the same QP;
    ``SafetyFilter``'s solver names map to their records (case-insensitive); other names
    pass through to qpsolvers; a non-string is an InputError."""
    from edsm_qp.qp.backends import BACKENDS, SOLVERS, SolverChoice, solver_choice
    from edsm_qp.qp.rescue import RESCUES

    spec = ProjectionSpec(nz=2, n_rows=1, weights=(1.0, 1.0), slack_weight=1e2,
                          slack_linear=10.0)  # an exact penalty: the row holds
    r, zl, zu = np.array([1.0, 0.0]), np.full(2, -2.0), np.full(2, 2.0)
    G, b = np.array([[-1.0, 0.0]]), np.array([-0.5])  # z_0 <= 0.5
    for name, record in BACKENDS.items():
        assert record.available(), name
        raw = record.build(spec).solve(r, zl, zu, G, b)
        assert raw.ok and np.allclose(raw.z, [0.5, 0.0], atol=1e-4), name
    for name, choice in SOLVERS.items():
        assert solver_choice(name.upper()) == choice
        assert choice.backend in BACKENDS
        assert choice.rescue is None or choice.rescue in RESCUES
        assert choice.compiled in (None, "call", "osqp")
    assert solver_choice("Clarabel") == SolverChoice("clarabel", None, False, None)
    with pytest.raises(InputError, match="solver must be a string"):
        solver_choice(3)


def test_obstacle_set_public_data_for_the_compiled_rows():
    """``ObstacleSet.fast_data`` / ``halfspace_data``: the stacked, read-only arrays the
    compiled rows use, None where not every obstacle is of that kind."""
    from edsm_qp.obstacles import Ellipsoid, HalfSpace, ObstacleSet, Sphere

    quads = ObstacleSet([Sphere([1.0, 2.0], 0.5),
                         Ellipsoid([0.0, -1.0], [2.0, 4.0], velocity=[0.5, 0.0])])
    fast = quads.fast_data()
    assert fast is not None and fast.moving
    np.testing.assert_array_equal(fast.C0, [[1.0, 2.0], [0.0, -1.0]])
    np.testing.assert_array_equal(fast.V, [[0.0, 0.0], [0.5, 0.0]])
    np.testing.assert_array_equal(fast.inv_a, [[2.0, 2.0], [0.5, 0.25]])
    assert not fast.C0.flags.writeable and quads.halfspace_data() is None
    halves = ObstacleSet([HalfSpace([3.0, 4.0], 1.0), HalfSpace([0.0, -1.0], 2.0)])
    hs = halves.halfspace_data()
    assert hs is not None and halves.fast_data() is None
    np.testing.assert_allclose(hs.normals, [[0.6, 0.8], [0.0, -1.0]])
    np.testing.assert_array_equal(hs.offsets, [halves.obstacles[0].offset, 2.0])
    assert not hs.normals.flags.writeable
    mixed = ObstacleSet([Sphere([0.0, 0.0], 1.0), HalfSpace([0.0, 1.0], 1.0)])
    assert mixed.fast_data() is None and mixed.halfspace_data() is None
