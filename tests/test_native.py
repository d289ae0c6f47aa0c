"""The compiled exact path (``SafetyFilter(solver="exact")``, ``edsm_qp/_native.c``) against the
Python reference of the same call (``solver="daqp"``: rows, normalisation and finish in numpy,
the QP by DAQP) and against Clarabel, on the seeded fuzz of ``tests/test_qp_fuzz.py`` and on
closed loops; the batch call against its numpy reference."""

from __future__ import annotations

import collections
import os

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from support.qp_optimum import assert_optimal

from edsm_qp import EDSM, Sphere
from edsm_qp.errors import NonFiniteError, ShapeError
from edsm_qp.obstacles import HalfSpace
from edsm_qp.qp import SafetyFilter, exact, normalise
from edsm_qp.scaling import exponential
from edsm_qp.testing.qp_fuzz import build_filter, fuzz_cases

pytestmark = pytest.mark.skipif(not exact.native_available(),
                                reason="edsm_qp._native was not built (no C compiler)")


def test_the_extension_is_built_where_required():
    """CI sets EDSM_QP_REQUIRE_NATIVE=1: there the optional extension must have been built."""
    if os.environ.get("EDSM_QP_REQUIRE_NATIVE") == "1":
        assert exact.native_available()


def same_call(a, b, tol: float = 1e-7) -> None:
    """Two results of the same call: same status and violated rows, values to ``tol`` of the
    call scale, same scale (to 1e-8: the scale is a difference ``b − n z₀`` that can cancel,
    and the two paths sum in different orders)."""
    assert a.status == b.status
    np.testing.assert_array_equal(a.violated, b.violated)
    assert a.scale == pytest.approx(b.scale, rel=1e-8)
    sc = b.scale if b.solver != "shortcut" else 1.0
    np.testing.assert_allclose(a.value, b.value, rtol=0, atol=tol * sc)
    np.testing.assert_allclose(a.slack, b.slack, rtol=0, atol=tol * sc * (1 + b.slack.max()))


N_CASES = 5000  # x 4 calls = 20,000 calls


@pytest.fixture(scope="module")
def fuzz_pairs():
    out = []
    for case in fuzz_cases(N_CASES, seed=13):
        fe, fd = build_filter(case, solver="exact"), build_filter(case, solver="daqp")
        for x, f, _kind in case.calls:
            out.append((case, fe, x, f, fe.filter(x, f), fd.filter(x, f)))
    return out


def test_exact_equals_the_python_path_on_the_fuzz(fuzz_pairs):
    """20,000 calls (dimension 2–6, 1–7 or 50–100 obstacles, scales 1e-6 … 1e6, every kind
    of limit): the compiled path gives the reference's status, violated rows and scale, and
    its value to 1e-7 of the call scale; it answers every call with < 8 obstacles itself and
    leaves at most 3 % of the others to DAQP."""
    assert len(fuzz_pairs) == 4 * N_CASES
    by = collections.Counter()
    active_diff = 0
    for case, _flt, _x, _f, a, b in fuzz_pairs:
        same_call(a, b)
        active_diff += int((a.active != b.active).any())
        by[(case.n_obstacles >= 50, a.solver)] += 1
    assert by[(False, "daqp")] == 0, by
    many = sum(v for (m, _), v in by.items() if m)
    assert by[(True, "daqp")] <= 0.03 * many, by
    assert by[(False, "exact")] > 10_000 and by[(False, "shortcut")] > 1_000
    assert active_diff <= 5


def test_exact_is_the_optimum_against_clarabel(fuzz_pairs):
    """Every 10th call the compiled path answered (about 1,400): Clarabel's optimum of the
    normalised QP to 1e-6 of the call scale."""
    checked = 0
    for _case, flt, x, f, a, _b in fuzz_pairs[::10]:
        if a.solver != "exact":
            continue
        nd = normalise(flt.problem_data(x, f))
        assert_optimal(flt.spec, nd, (a.velocity - nd.z0) / nd.scale, 1e-6)
        checked += 1
    assert checked > 500


def _spheres(rng, n, N, moving=False):
    out = []
    for _ in range(N):
        v = rng.normal(0.0, 0.5, n) if moving else None
        out.append(Sphere(rng.uniform(-2.0, 2.0, n), float(rng.uniform(0.3, 0.9)), velocity=v))
    return out


@pytest.mark.parametrize("moving", [False, True])
@pytest.mark.parametrize("rows", ["cbf", "edsm"])
def test_fused_obstacles_equal_the_python_rows(rows, moving):
    """The obstacles evaluated in C (spheres, static or moving; "cbf" rows, or "edsm" rows with
    the power ξ) give the call of the Python rows, with an EDSM reference and an upper part
    (a second-order system [p; v], upper = p)."""
    rng = np.random.default_rng(7 + 2 * moving + (rows == "edsm"))
    n = 4
    obs = _spheres(rng, n, 5, moving)
    kw = dict(upper=[0, 1], input_limits=(-1.5, 1.5), rows=rows, gamma=1.3,
              reference=EDSM(obs, upper=[0, 1]))
    fe, fd = SafetyFilter(obs, solver="exact", **kw), SafetyFilter(obs, solver="daqp", **kw)
    assert fe._fused
    unfused = SafetyFilter(obs, solver="exact", **kw)
    unfused._fused = False
    seen = collections.Counter()
    for _ in range(300):
        x = rng.uniform(-3.0, 3.0, n)
        f = np.concatenate([x[2:], -x[:2] - x[2:]])
        t = float(rng.uniform(0.0, 2.0))
        a, b, c = fe.filter(x, f, t), fd.filter(x, f, t), unfused.filter(x, f, t)
        same_call(a, b)
        same_call(c, b)
        np.testing.assert_array_equal(a.value[:2], f[:2])  # the upper part is kept exactly
        seen[a.solver] += 1
    assert seen["exact"] > 20  # most EDSM references already meet the "edsm" rows


def _halfspaces(rng, n, N):
    return [HalfSpace(rng.normal(size=n), float(rng.uniform(-2.5, -0.5))) for _ in range(N)]


@pytest.mark.parametrize("rows", ["cbf", "edsm"])
def test_fused_halfspaces_equal_the_python_rows(rows):
    """A set of half-spaces only is evaluated in C as well (h = n̂·x − b): the compiled exact
    path and the compiled OSQP default give the call of the Python rows, with an EDSM
    reference and an upper part; and the reference path's (solver="daqp") answer."""
    rng = np.random.default_rng(41 + (rows == "edsm"))
    n = 4
    obs = _halfspaces(rng, n, 6)
    kw = dict(upper=[0, 1], input_limits=(-1.5, 1.5), rows=rows, gamma=1.3,
              reference=EDSM(obs, upper=[0, 1]))
    flt = {s: SafetyFilter(obs, solver=s, **kw) for s in ("exact", "osqp", "daqp")}
    assert flt["exact"]._fused and flt["osqp"]._fused and flt["osqp"]._native_osqp
    unfused = {s: SafetyFilter(obs, solver=s, **kw) for s in ("exact", "osqp")}
    for f in unfused.values():
        f._fused = False
    seen = collections.Counter()
    for _ in range(300):
        x = rng.uniform(-3.0, 3.0, n)
        f = np.concatenate([x[2:], -x[:2] - x[2:]])
        want = flt["daqp"].filter(x, f)
        a = flt["exact"].filter(x, f)
        same_call(a, want)
        same_call(a, unfused["exact"].filter(x, f), tol=1e-12)
        o, u = flt["osqp"].filter(x, f), unfused["osqp"].filter(x, f)
        # (round-off in the rows can move a call between OSQP and its exact rescue)
        assert o.status == u.status == want.status
        np.testing.assert_array_equal(o.violated, want.violated)
        for b in (u, want):
            np.testing.assert_allclose(o.value, b.value, rtol=0, atol=1e-6 * max(1.0, b.scale))
        np.testing.assert_array_equal(a.value[:2], f[:2])  # the upper part is kept exactly
        seen[(a.solver, a.status)] += 1
    assert seen[("exact", "solved")] > 20 and seen[("shortcut", "solved")] > 20, seen
    if rows == "cbf":
        assert seen[("exact", "solved_with_slack")] > 5, seen


def test_fused_halfspaces_hand_overflowing_states_back_to_python():
    """Where n̂·x overflows the C evaluation declines the call: the exact path answers as the
    Python reference (solver="daqp"), the OSQP default as its Python rows do."""
    obs = [HalfSpace([1.0, 1.0], 0.5), HalfSpace([0.0, -1.0], -3.0)]
    kw = {"input_limits": (-2.0, 2.0), "rows": "cbf"}
    flt = {s: SafetyFilter(obs, solver=s, **kw) for s in ("exact", "osqp", "daqp")}
    py_osqp = SafetyFilter(obs, **kw)
    py_osqp._fused = False
    rng = np.random.default_rng(308)
    with np.errstate(over="ignore", invalid="ignore"):
        for _ in range(10):
            x = np.full(2, 1.5e308) * rng.uniform(0.9, 1.0, 2)
            f = rng.uniform(-3.0, 3.0, 2)
            want, a = flt["daqp"].filter(x, f), flt["exact"].filter(x, f)
            assert a.solver == "daqp" and a.status == want.status
            np.testing.assert_array_equal(a.value, want.value)
            o, u = flt["osqp"].filter(x, f), py_osqp.filter(x, f)
            assert o.status == u.status
            np.testing.assert_array_equal(o.value, u.value)


def test_a_failed_set_of_obstacles_leaves_the_workspace_without_obstacles():
    """set_halfspaces / set_obstacles with an array of the wrong size: ValueError naming it,
    and the workspace refuses the fused call afterwards instead of using half-copied data."""
    obs = [HalfSpace([1.0, 0.0], 0.0), HalfSpace([0.0, 1.0], 1.0)]
    ws = SafetyFilter(obs, input_limits=(-1.0, 1.0), rows="cbf", solver="exact")._native
    args = (np.zeros(2), np.zeros(2), 0.0, np.zeros(2), -np.ones(2), np.ones(2), np.empty(4),
            np.empty(4, dtype=bool))
    assert ws.call(*args)[0] in (exact.SOLVED, exact.SLACK, exact.SHORTCUT)
    with pytest.raises(ValueError, match="offsets"):
        ws.set_halfspaces(np.eye(2), np.zeros(3), 1.0, 0, 0.0)
    with pytest.raises(RuntimeError, match="first"):
        ws.call(*args)
    with pytest.raises(ValueError, match="inv_a"):
        ws.set_obstacles(np.zeros((2, 2)), np.zeros((2, 2)), np.ones(3), False, 1.0, 0, 0.0)
    with pytest.raises(RuntimeError, match="first"):
        ws.call(*args)


def test_other_scale_factors_and_obstacles_use_the_python_rows():
    """Exponential ξ and half-spaces: rows from Python, the rest compiled; same answers."""
    rng = np.random.default_rng(3)
    obs = [HalfSpace(rng.normal(size=3), float(rng.uniform(-1, 1))) for _ in range(4)]
    obs += _spheres(rng, 3, 2)
    kw = dict(input_limits=(-1.0, 1.0), rows="edsm", scaling=exponential(2.0))
    fe, fd = SafetyFilter(obs, solver="exact", **kw), SafetyFilter(obs, solver="daqp", **kw)
    assert not fe._fused and fe._native is not None
    for _ in range(200):
        x, f = rng.uniform(-2, 2, 3), rng.normal(size=3)
        a = fe.filter(x, f)
        same_call(a, fd.filter(x, f))
        assert a.solver in ("exact", "shortcut")


def test_rate_limit_closed_loop_equals_the_reference():
    """A first-order system under a rate limit, 400 steps: the compiled path keeps the same
    z_prev history as the Python path (same outputs step by step)."""
    rng = np.random.default_rng(11)
    obs = _spheres(rng, 2, 4)
    kw = dict(input_limits=(-2.0, 2.0), rate_limit=5.0, dt=0.01, rows="cbf")
    fe, fd = SafetyFilter(obs, solver="exact", **kw), SafetyFilter(obs, solver="daqp", **kw)
    x = np.array([-3.0, 0.2])
    for _ in range(400):
        f = np.array([3.0, 0.0]) - x
        a, b = fe.filter(x, f), fd.filter(x, f)
        same_call(a, b, tol=1e-9)
        x = x + 0.01 * a.value
    fe.reset()
    assert fe._z_prev is None


def test_deferred_calls_are_answered_by_daqp(monkeypatch):
    """With a compiled iteration limit of 1 the calls that need more go to DAQP, and say so;
    the answers are the reference's."""
    monkeypatch.setattr(exact, "max_iterations", lambda n, N: 2)
    rng = np.random.default_rng(5)
    obs = _spheres(rng, 2, 6)
    fe = SafetyFilter(obs, input_limits=(-1.0, 1.0), rows="cbf", solver="exact")
    fd = SafetyFilter(obs, input_limits=(-1.0, 1.0), rows="cbf", solver="daqp")
    seen = collections.Counter()
    for _ in range(300):
        x, f = rng.uniform(-3, 3, 2), rng.normal(size=2) * 3
        a = fe.filter(x, f)
        same_call(a, fd.filter(x, f))
        seen[a.solver] += 1
    assert seen["daqp"] > 10 and seen["exact"] > 10


def test_osqp_default_goes_to_daqp_once_osqp_and_the_compiled_solve_failed(monkeypatch):
    """The OSQP default where OSQP (1 iteration) and then the compiled exact solve (limit 1)
    both fail: the Python path answers with DAQP at once, without running OSQP a second time,
    and the answers are the reference's (solver="daqp")."""
    monkeypatch.setattr(exact, "max_iterations", lambda n, N: 1)
    seen = collections.Counter()
    for case in fuzz_cases(120, seed=5):
        flt, ref = build_filter(case, max_iter=1), build_filter(case, solver="daqp")
        assert flt._native_osqp
        again = flt.backend.solve_prepared  # the Python path's OSQP solve

        def spy(*a, _again=again, **k):
            seen["osqp_again"] += 1
            return _again(*a, **k)

        flt.backend.solve_prepared = spy
        for x, f, _ in case.calls:
            a, b = flt.filter(x, f), ref.filter(x, f)
            assert a.status == b.status and not a.fallback
            np.testing.assert_array_equal(a.violated, b.violated)
            np.testing.assert_allclose(a.value, b.value, rtol=0, atol=1e-6 * max(1.0, b.scale))
            seen[a.solver] += 1
    assert seen["daqp"] > 100 and seen["osqp_again"] == 0, seen


def test_without_the_extension_exact_is_the_daqp_path(monkeypatch):
    monkeypatch.setattr(exact, "_native", None)
    obs = [Sphere([1.0, 0.0], 0.5)]
    flt = SafetyFilter(obs, input_limits=(-1.0, 1.0), rows="cbf", solver="exact")
    assert flt._native is None and flt._batch_workspace() is None
    res = flt.filter(np.array([0.0, 0.01]), np.array([1.0, 0.0]))
    assert res.solver == "daqp" and res.status == "solved"


def test_inputs_are_checked_and_results_are_fresh_read_only_arrays():
    obs = [Sphere([1.0, 0.0], 0.5), Sphere([0.0, 2.0], 0.5)]
    flt = SafetyFilter(obs, input_limits=(-1.0, 1.0), rows="cbf", solver="exact")
    with pytest.raises(NonFiniteError):
        flt.filter(np.array([np.nan, 0.0]), np.zeros(2))
    with pytest.raises(NonFiniteError):
        flt.filter(np.zeros(2), np.array([np.inf, 0.0]))
    with pytest.raises(NonFiniteError):
        flt.filter(np.zeros(2), np.array([1e300, 0.0]))
    with pytest.raises(ShapeError):
        flt.filter(np.zeros(3), np.zeros(3))
    x, f = np.array([0.0, 0.01]), np.array([1.0, 0.0])
    f0 = f.copy()
    a, b = flt.filter(x, f), flt.filter(x, f)
    np.testing.assert_array_equal(f, f0)
    assert a.value is not b.value and a.reference is not f
    for arr in (a.value, a.reference, a.slack, a.active, a.violated):
        assert not arr.flags.writeable
    # lists, float32 and non-contiguous input take the same path
    big = np.zeros((2, 4))
    big[:, 0] = x
    c = flt.filter(big[:, 0], [1.0, 0.0])
    np.testing.assert_array_equal(c.value, a.value)


@settings(max_examples=200, deadline=None, derandomize=True)
@given(seed=st.integers(0, 2**31 - 1), scale=st.sampled_from([1e-6, 1e-3, 1.0, 1e3, 1e6]))
def test_scale_invariance_of_the_compiled_path(seed, scale):
    """A problem and its copy scaled by c: same status and violated rows, value scaled."""
    rng = np.random.default_rng(seed)
    n, N = int(rng.integers(2, 5)), int(rng.integers(1, 7))
    C, R = rng.uniform(-2, 2, (N, n)), rng.uniform(0.3, 1.0, N)
    lim = rng.uniform(0.2, 2.0)
    x, f = rng.uniform(-3, 3, n), rng.normal(size=n) * 2
    out = []
    for c in (1.0, scale):
        obs = [Sphere(ci * c, float(ri * c)) for ci, ri in zip(C, R)]
        flt = SafetyFilter(obs, input_limits=(-lim * c, lim * c), rows="cbf", solver="exact")
        out.append(flt.filter(x * c, f * c))
    a, b = out
    assert a.status == b.status
    np.testing.assert_array_equal(a.violated, b.violated)
    np.testing.assert_allclose(b.value / scale, a.value, rtol=1e-7, atol=1e-7 * a.scale)


@pytest.mark.parametrize("many", [0.0, 1.0])
def test_filter_batch_compiled_equals_its_numpy_reference(many, monkeypatch):
    """filter_batch by the compiled path against its numpy reference (batch solvers, DAQP) on
    fuzz cases, 40 states each: same status, violated rows, solver-independent values."""
    rng = np.random.default_rng(41)
    checked = 0
    for case in fuzz_cases(30 if many else 120, seed=23, many=many):
        if case.rows == "edsm" and case.centres is None:
            continue
        flt = build_filter(case)
        calls = case.calls
        X = np.array([x for x, _, _ in calls] * 10)
        F = np.array([f for _, f, _ in calls] * 10) * rng.uniform(0.5, 2.0, (40, 1))
        a = flt.filter_batch(X, F)
        with monkeypatch.context() as m:
            m.setattr(SafetyFilter, "_batch_workspace", lambda self: None)
            b = flt.filter_batch(X, F)
        np.testing.assert_array_equal(a.status, b.status)
        np.testing.assert_array_equal(a.violated, b.violated)
        np.testing.assert_allclose(a.scale, b.scale, rtol=1e-8)
        sc = np.where(b.solver == "shortcut", 1.0, b.scale)[:, None]
        assert np.all(np.abs(a.value - b.value) <= 1e-7 * sc)
        assert set(a.solver) <= {"exact", "shortcut", "daqp", "batch"}
        checked += len(X)
    assert checked > 500


def test_osqp_default_with_compiled_rows_equals_the_python_path(monkeypatch):
    """The OSQP default prepares and finishes the call in C when the extension is there: on
    4,000 fuzz calls it gives the Python path's status, violated rows and value (to OSQP's
    accuracy, 1e-6 of the call scale); its rescue is the compiled exact solve."""
    cases = fuzz_cases(1000, seed=29)
    compiled = [build_filter(c) for c in cases]
    with monkeypatch.context() as m:
        m.setattr(exact, "_native", None)
        python = [build_filter(c) for c in cases]
    assert all(f._native_osqp and f._native is not None for f in compiled)
    assert all(f._native is None for f in python)
    seen = collections.Counter()
    for case, a_flt, b_flt in zip(cases, compiled, python):
        for x, f, _ in case.calls:
            a, b = a_flt.filter(x, f), b_flt.filter(x, f)
            assert a.status == b.status
            np.testing.assert_array_equal(a.violated, b.violated)
            sc = b.scale if b.solver != "shortcut" else 1.0
            np.testing.assert_allclose(a.value, b.value, rtol=0, atol=1e-6 * sc)
            seen[(a.solver, b.solver)] += 1
    assert seen[("osqp", "osqp")] > 1000 and seen[("exact", "daqp")] > 10
    # the rows are summed in another order in C: a borderline call can move between OSQP and
    # the rescue (2 of the 4,000 calls here); the answers above are the same either way
    moved = seen[("osqp", "daqp")] + seen[("exact", "osqp")]
    assert moved <= 0.005 * sum(seen.values()), seen
    # ("daqp", "daqp"): the compiled exact solve did not settle either
    assert set(seen) <= {("osqp", "osqp"), ("exact", "daqp"), ("shortcut", "shortcut"),
                         ("osqp", "daqp"), ("exact", "osqp"), ("daqp", "daqp")}, seen


def test_time_limit_of_the_exact_path_bounds_its_daqp_calls(monkeypatch):
    """solver="exact" with a time limit: the compiled solve answers as without one; the calls
    it leaves (here: all that need more than one iteration) go to DAQP under the limit, and
    a limit too short for DAQP (50–100 rows) gives the best effort, marked
    ``time_limit_reached``, never the fallback."""
    cases = fuzz_cases(40, seed=5, many=1.0)
    seen = collections.Counter()
    for case in cases:
        loose = build_filter(case, solver="exact", time_limit=1.0)
        free = build_filter(case, solver="exact")
        with monkeypatch.context() as m:
            m.setattr(exact, "max_iterations", lambda n, N: 1)
            tight = build_filter(case, solver="exact", time_limit=1e-9)
        for x, f, _ in case.calls:
            a, b, c = loose.filter(x, f), free.filter(x, f), tight.filter(x, f)
            same_call(a, b)
            seen[(c.solver, c.status)] += 1
            assert not c.fallback
    assert seen[("daqp", "time_limit_reached")] > 50, seen
    assert set(seen) <= {("daqp", "time_limit_reached"), ("shortcut", "solved"),
                         ("exact", "solved"), ("exact", "solved_with_slack")}, seen


@pytest.mark.parametrize("moving", [False, True])
def test_far_states_give_the_python_answer_on_every_compiled_path(moving):
    """States so far out that the fused row evaluation declines them (|x - c| / a >= 1e149):
    the compiled exact path and the compiled OSQP default hand the call back to Python and
    return the answer of the Python reference (solver="daqp"); the OSQP default once raised
    ValueError here (its prepare call returned one value too few)."""
    obs = [Sphere([1.0, 0.0], 0.5, velocity=[0.1, 0.0] if moving else None),
           Sphere([0.0, 2.0], 0.5)]
    kw = {"input_limits": (-2.0, 2.0), "rows": "cbf"}
    flts = {s: SafetyFilter(obs, solver=s, **kw) for s in ("exact", "osqp", "daqp")}
    assert flts["osqp"]._native_osqp and flts["osqp"]._fused and flts["exact"]._fused
    rng = np.random.default_rng(149)
    for _ in range(20):
        x = rng.choice([-1.0, 1.0], 2) * 10.0 ** rng.uniform(149.0, 250.0, 2)
        f = rng.uniform(-3.0, 3.0, 2)
        want = flts["daqp"].filter(x, f, 0.5)
        for s in ("exact", "osqp"):
            got = flts[s].filter(x, f, 0.5)
            assert got.status == want.status and got.violated.tolist() == want.violated.tolist()
            np.testing.assert_allclose(got.value, want.value, rtol=1e-12, atol=1e-12)
