"""SafetyFilter fuzz (issue 13): no fallback, honest status, scale invariance, settings errors,
the DAQP rescue and the time limit.  Rows are rebuilt here from the obstacles' definitions; the
optimum is checked against Clarabel called directly."""

from __future__ import annotations

import collections

import numpy as np
import pytest
from support.qp_optimum import assert_optimal

from edsm_qp import Sphere
from edsm_qp.errors import InputError
from edsm_qp.qp import DAQPCore, ProjectionSpec, SafetyFilter, normalise
from edsm_qp.scaling import power
from edsm_qp.testing.qp_fuzz import FuzzCase, build_filter, fuzz_cases

XI = power(1.0)


def rows_of(case: FuzzCase, x: np.ndarray, f: np.ndarray):
    """``grad (N, n)``, ``rate offset ∂h/∂t (N,)`` and ``bound (N,)`` from the definitions
    (half-space ``h = n̂ᵀx − b``; sphere ``h = |x − c|²/R² − 1``), no filter code."""
    if case.centres is not None and case.radii is not None:
        d = x - case.centres
        R2 = case.radii**2
        h = (d * d).sum(axis=1) / R2 - 1.0
        grad = 2.0 * d / R2[:, None]
    else:
        assert case.normals is not None and case.offsets is not None
        h = case.normals @ x - case.offsets
        grad = case.normals.copy()
    if case.rows == "cbf":
        bound = -case.gamma * h
    else:
        xi = XI.xi(np.maximum(h, 0.0))
        bound = np.minimum(xi * (grad @ f), -case.gamma * h)
    return grad, np.zeros(h.size), bound


N_CASES = 5000  # x 4 calls = 20,000 filter calls


@pytest.fixture(scope="module")
def fuzz_run():
    cases = fuzz_cases(N_CASES, seed=13)
    out = []
    for case in cases:
        flt = build_filter(case)
        for x, f, kind in case.calls:
            out.append((case, flt, x, f, kind, flt.filter(x, f)))
    return out


def test_fuzz_never_falls_back(fuzz_run):
    """20,000 calls: every one answered by a solver (OSQP, the DAQP rescue or the exact
    shortcut), none by the clipped-reference fallback."""
    assert len(fuzz_run) == 4 * N_CASES
    by = collections.Counter((res.status, res.solver) for *_, res in fuzz_run)
    bad = {k: v for k, v in by.items() if k[0] not in ("solved", "solved_with_slack")}
    assert not bad, bad
    assert all(res.solved and not res.fallback for *_, res in fuzz_run)
    assert by[("solved", "shortcut")] > 0 and by[("solved_with_slack", "osqp")] > 0
    assert sum(v for k, v in by.items() if k[1] == "osqp") > 0.8 * len(fuzz_run) - sum(
        v for k, v in by.items() if k[1] == "shortcut")


def test_fuzz_box_upper_part_and_rows_hold_up_to_the_reported_slack(fuzz_run):
    """Box and upper-part equality exact; every row, rebuilt from its definition, holds up to
    the reported slack; ``solved`` only where no row is short by more than the tolerance."""
    for case, flt, x, f, kind, res in fuzz_run:
        z = res.velocity
        assert np.isfinite(z).all()
        up = list(case.upper)
        assert np.array_equal(z[up], f[up]), (case.index, kind)
        low = list(flt.lower)
        if case.lb is not None:
            assert np.all(z[low] >= case.lb) and np.all(z[low] <= case.ub), (case.index, kind)
        grad, ht, bound = rows_of(case, x, f)
        norm = np.linalg.norm(grad, axis=1)
        ok = norm > 1e-12
        rate = grad @ z + ht
        mag = np.abs(bound) + np.abs(grad) @ np.abs(z) + 1e-300
        # round-off of z = z0 + σ δ: relative to the call's scale and the clipped reference
        d = flt.problem_data(x, f)
        z0 = np.clip(res.reference, d.zl, d.zu)
        slop = 1e-9 * (mag[ok] / norm[ok] + res.scale + np.abs(z0).max())
        assert np.all((rate - bound + res.slack)[ok] >= -slop * norm[ok]), (case.index, kind)
        short = np.maximum(bound - rate, 0.0)[ok] / norm[ok]  # unit-normal rows [state units/s]
        tol = flt.slack_tol * res.scale
        if res.status == "solved":
            assert np.all(short <= tol + slop), (case.index, kind, short.max(), tol)
        v = res.violated[ok]
        assert np.all(short[v] > tol - slop[v]), (case.index, kind)
        assert np.all(short[~v] <= tol + slop[~v]), (case.index, kind)


def test_fuzz_optimum_matches_clarabel(fuzz_run):
    """Every 10th call (2,000): the filter's answer is the normalised QP's optimum, to 1e-5 of
    the call's scale, against Clarabel at 1e-10."""
    worst = 0.0
    for _case, flt, x, f, _kind, res in fuzz_run[::10]:
        nd = normalise(flt.problem_data(x, f))
        if not nd.scale > 0:
            assert res.solver == "shortcut"
            np.testing.assert_array_equal(res.velocity, nd.z0)
            continue
        assert res.scale == pytest.approx(nd.scale, rel=1e-12)
        got = (res.velocity - nd.z0) / nd.scale
        worst = max(worst, assert_optimal(flt.spec, nd, got, 1e-5))
    assert worst > 0.0


@pytest.mark.parametrize("factor", [1e-6, 1e6])
def test_scaled_copies_give_the_same_answer(factor):
    """A case and its copy scaled by 1e-6 / 1e6: same status, same ``violated``, solution
    scaled.  Half-space "edsm" rows are left out: their ``ξ(h)`` sees the unscaled ``h``."""
    cases = [c for c in fuzz_cases(400, seed=7, many=0.05)
             if c.rows == "cbf" or c.centres is not None]
    mismatched = 0
    for case in cases:
        base = case.scaled(1.0 / case.scale)
        copy = base.scaled(factor)
        a, b = build_filter(base), build_filter(copy)
        for (x, f, _), (xc, fc, _) in zip(base.calls, copy.calls):
            ra, rb = a.filter(x, f), b.filter(xc, fc)
            assert ra.solved and rb.solved
            same = (ra.status == rb.status and np.array_equal(ra.violated, rb.violated)
                    and np.allclose(rb.velocity / factor, ra.velocity, rtol=1e-6,
                                    atol=1e-6 * (ra.scale + 1e-300)))
            mismatched += not same
    assert mismatched == 0


def test_bad_solver_settings_are_input_errors_and_nothing_is_printed(capfd):
    obs = [Sphere([2.0, 0.0], 1.0)]
    for kw, name in [({"eps_abs": -1}, "eps_abs"), ({"alpha": 2.5}, "alpha"),
                     ({"max_iter": 0}, "max_iter"), ({"rho": float("nan")}, "rho"),
                     ({"polishing": "yes"}, "polishing"), ({"no_such": 1}, "no_such"),
                     ({"scaling": -1}, "scaling")]:
        with pytest.raises(InputError, match=name):
            SafetyFilter(obs, **kw)
    with pytest.raises(InputError, match="time_limit"):
        SafetyFilter(obs, time_limit=-1.0)
    with pytest.raises(InputError, match="time_limit"):
        SafetyFilter(obs, time_limit=float("inf"))
    spec = ProjectionSpec(2, 1, (1.0, 1.0), 1.0)
    with pytest.raises(InputError, match="iter_limit"):
        DAQPCore(spec, iter_limit=0)
    with pytest.raises(InputError, match="bogus"):
        DAQPCore(spec, bogus=1.0)
    out = capfd.readouterr()
    assert out.out == "" and out.err == ""


@pytest.mark.parametrize("native", [True, False])
def test_rescue_answers_where_osqp_stops_and_matches_clarabel(native, monkeypatch):
    """OSQP limited to 5 iterations: the exact rescue answers every call — the compiled
    active-set solve (``solver == "exact"``), or DAQP without the extension — and the status
    says so."""
    from edsm_qp.qp import exact

    if native and not exact.native_available():
        pytest.skip("edsm_qp._native was not built")
    if not native:
        monkeypatch.setattr(exact, "_native", None)
    cases = fuzz_cases(60, seed=3, many=0.1)
    rescued = 0
    for case in cases:
        flt = build_filter(case, max_iter=5, check_termination=1, polishing=False)
        for x, f, _ in case.calls:
            res = flt.filter(x, f)
            assert res.solved and not res.fallback
            nd = normalise(flt.problem_data(x, f))
            if not nd.scale > 0:
                continue
            rescued += res.solver == ("exact" if native else "daqp")
            assert_optimal(flt.spec, nd, (res.velocity - nd.z0) / nd.scale, 1e-6)
    assert rescued > 50
    # without the rescue the same limit is a fallback
    case = next(c for c in cases if c.n_obstacles >= 50)
    flt = build_filter(case, max_iter=5, check_termination=1, polishing=False, rescue=False)
    statuses = {flt.filter(x, f).status for x, f, _ in case.calls}
    assert "max_iter_reached" in statuses


def test_daqp_solver_matches_clarabel():
    for case in fuzz_cases(80, seed=21, many=0.1):
        flt = build_filter(case, solver="daqp")
        for x, f, _ in case.calls:
            res = flt.filter(x, f)
            assert res.solved and res.solver in ("daqp", "shortcut")
            nd = normalise(flt.problem_data(x, f))
            if nd.scale > 0:
                assert_optimal(flt.spec, nd, (res.velocity - nd.z0) / nd.scale, 1e-6)


def test_time_limit_returns_a_safe_best_effort_answer():
    """A time limit too short for any solver: status ``time_limit_reached``, the value inside
    the box and on the upper part, its unmet rows reported; a generous one changes nothing."""
    case = next(c for c in fuzz_cases(200, seed=5, many=0.5)
                if c.n_obstacles >= 50 and c.limits == "box" and c.upper)
    tight = build_filter(case, time_limit=1e-9)
    free = build_filter(case)
    loose = build_filter(case, time_limit=10.0)
    hit = 0
    for x, f, _ in case.calls:
        a, b, c = tight.filter(x, f), free.filter(x, f), loose.filter(x, f)
        np.testing.assert_allclose(c.velocity, b.velocity, atol=1e-12)
        assert c.status == b.status
        if a.solver == "shortcut":
            continue
        hit += 1
        assert a.status == "time_limit_reached" and not a.solved and not a.fallback
        z = a.velocity
        assert z[0] == f[0]
        assert np.all(z[1:] >= case.lb) and np.all(z[1:] <= case.ub)
        grad, ht, bound = rows_of(case, x, f)
        assert np.all(grad @ z + ht >= bound - a.slack - 1e-9 * (1 + np.abs(bound)))
    assert hit > 0


def box_of(flt: SafetyFilter, f: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    lb, ub = flt.input_limits
    zl, zu = np.empty(flt.dim), np.empty(flt.dim)
    zl[list(flt.lower)], zu[list(flt.lower)] = lb, ub
    up = list(flt.upper)
    zl[up] = zu[up] = f[up]
    return zl, zu


# ---- batch call --------------------------------------------------------------------------------
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_filter_batch_equals_single_exact_calls(seed):
    """filter_batch against one-by-one exact calls (DAQP) on fuzz cases with 1–7 obstacles
    and 40 states each: same status and violated rows, values to 1e-7 of the call scale;
    optimum checked against Clarabel on a tenth of the states."""
    rng = np.random.default_rng(100 + seed)
    cases = [c for c in fuzz_cases(60, seed=seed, many=0.0)]
    checked = 0
    for case in cases:
        flt = build_filter(case)
        exact = build_filter(case, solver="daqp")
        X = np.array([x for x, _, _ in case.calls] * 10)
        F = np.array([f for _, f, _ in case.calls] * 10)
        X = X + rng.standard_normal(X.shape) * 0.3 * case.scale
        res = flt.filter_batch(X, F)
        assert res.value.shape == X.shape and res.slack.shape == (X.shape[0], case.n_obstacles)
        assert res.solved.all()
        for k in range(X.shape[0]):
            one = exact.filter(X[k], F[k])
            assert res.status[k] == one.status, (case.index, k)
            assert np.array_equal(res.violated[k], one.violated), (case.index, k)
            dz = np.abs(one.velocity - np.clip(one.reference, *box_of(flt, F[k]))).max()
            tol = 1e-7 * (one.scale + dz) + 1e-12 * np.abs(one.velocity).max()
            assert np.abs(res.value[k] - one.velocity).max() <= tol, (case.index, k)
            np.testing.assert_allclose(res.slack[k], one.slack, rtol=1e-6,
                                       atol=1e-6 * (one.scale + dz) * 10)
            if k % 10 == 0 and res.solver[k] != "shortcut":
                nd = normalise(flt.problem_data(X[k], F[k]))
                assert_optimal(flt.spec, nd, (res.value[k] - nd.z0) / nd.scale, 1e-6)
                checked += 1
    assert checked > 50


def test_filter_batch_with_edsm_reference_and_upper_part():
    from edsm_qp import EDSM

    rng = np.random.default_rng(4)
    obs = [Sphere(rng.uniform(-3.0, 3.0, 3), float(rng.uniform(0.4, 1.0))) for _ in range(5)]
    ref = EDSM(obs, upper=[0])
    flt = SafetyFilter(obs, upper=[0], input_limits=([-1.0, -1.0], [1.0, 1.0]),
                       reference=ref, rows="edsm")
    exact = SafetyFilter(obs, upper=[0], input_limits=([-1.0, -1.0], [1.0, 1.0]),
                         reference=ref, rows="edsm", solver="daqp")
    X = rng.uniform(-4.0, 4.0, (300, 3))
    F = -X + rng.standard_normal(X.shape)
    res = flt.filter_batch(X, F)
    np.testing.assert_array_equal(res.value[:, 0], F[:, 0])
    for k in range(0, 300, 3):
        one = exact.filter(X[k], F[k])
        assert res.status[k] == one.status
        np.testing.assert_allclose(res.value[k], one.velocity, atol=1e-7)
        np.testing.assert_allclose(res.reference[k], one.reference, atol=1e-12)


def test_filter_batch_input_errors():
    from edsm_qp.errors import NonFiniteError, ShapeError

    obs = [Sphere([2.0, 0.0], 1.0)]
    flt = SafetyFilter(obs)
    with pytest.raises(ShapeError):
        flt.filter_batch(np.zeros((3, 2)), np.zeros((4, 2)))
    with pytest.raises(ShapeError):
        flt.filter_batch(np.zeros((3, 3)), np.zeros((3, 3)))
    with pytest.raises(NonFiniteError):
        flt.filter_batch(np.array([[np.nan, 0.0]]), np.zeros((1, 2)))
    with pytest.raises(InputError, match="rate_limit"):
        SafetyFilter(obs, rate_limit=1.0, dt=0.1).filter_batch(np.zeros((1, 2)),
                                                                 np.zeros((1, 2)))


@pytest.mark.parametrize("native", [True, False])
def test_filter_batch_many_obstacles(native, monkeypatch):
    """20 circles: the compiled path answers every state ("exact"); without it (the numpy
    reference of filter_batch) DAQP answers state by state.  Both equal single DAQP calls."""
    from edsm_qp.qp.exact import native_available
    from edsm_qp.testing.cbf_scenes import scenes

    if native and not native_available():
        pytest.skip("edsm_qp._native was not built")
    if not native:
        monkeypatch.setattr(SafetyFilter, "_batch_workspace", lambda self: None)
    sc = scenes(200)[2]  # 20 circles
    obs = [Sphere(c, float(r)) for c, r in zip(sc["centres"], sc["radii"])]
    kw = {"input_limits": (-2.0, 2.0), "rows": "cbf"}
    res = SafetyFilter(obs, **kw).filter_batch(sc["X"], sc["U_des"])
    exact = SafetyFilter(obs, solver="daqp", **kw)
    assert set(res.solver) <= ({"exact", "shortcut"} if native else {"daqp", "shortcut"})
    for k in range(0, 200, 5):
        one = exact.filter(sc["X"][k], sc["U_des"][k])
        assert res.status[k] == one.status
        np.testing.assert_allclose(res.value[k], one.velocity, atol=1e-9)


def test_time_limit_never_falls_back_on_the_fuzz():
    """With time_limit=100 µs every fuzz call is solved or returns the best effort, marked
    ``time_limit_reached``; none returns the plain clipped-reference fallback."""
    seen: collections.Counter[str] = collections.Counter()
    for case in fuzz_cases(300, seed=17, many=0.3):
        flt = build_filter(case, time_limit=1e-4)
        for x, f, _ in case.calls:
            res = flt.filter(x, f)
            seen[res.status] += 1
            assert not res.fallback, res.status
            assert res.status in ("solved", "solved_with_slack", "time_limit_reached")
            assert np.isfinite(res.velocity).all()
    assert seen["time_limit_reached"] > 0


def test_solvers_print_nothing_on_the_fuzz(capfd):
    """OSQP (with its DAQP rescue) and DAQP print nothing on 800 fuzz calls (file-descriptor
    level: the C libraries' own output would show)."""
    for case in fuzz_cases(100, seed=99, many=0.2):
        for kw in ({}, {"solver": "daqp"}, {"max_iter": 5, "polishing": False}):
            flt = build_filter(case, **kw)
            for x, f, _ in case.calls:
                flt.filter(x, f)
    out = capfd.readouterr()
    assert out.out == "" and out.err == ""


def normalised_batch(flt: SafetyFilter, X: np.ndarray, F: np.ndarray):
    """``[r, zl, zu, G, b]`` stacked over the states of ``X`` whose normalised QP needs a
    solve (``scale > 0``), or ``None`` if none does."""
    nds = [normalise(flt.problem_data(x, f)) for x, f in zip(X, F)]
    nds = [d for d in nds if d.scale > 0]
    if not nds:
        return None
    return [np.array([getattr(d, a) for d in nds]) for a in ("r", "zl", "zu", "G", "b")]


def jittered_states(case: FuzzCase, rng: np.random.Generator):
    """``X, F (40, n)``: the case's 4 calls, 10 times each, the states jittered by 0.3 of the
    case's scale."""
    X = np.array([x for x, _, _ in case.calls] * 10)
    F = np.array([f for _, f, _ in case.calls] * 10)
    return X + rng.standard_normal(X.shape) * 0.3 * case.scale, F


def test_the_two_batch_solvers_agree():
    """solve_batch_rows (slacks eliminated, used by filter_batch) and solve_batch (the stacked
    formulation) on the normalised QPs of fuzz states: same optimum where both settle."""
    from support.batch_stacked import solve_batch

    from edsm_qp.qp.batch import solve_batch_rows

    rng = np.random.default_rng(8)
    settled = 0
    for case in fuzz_cases(40, seed=8, many=0.0):
        flt = build_filter(case)
        data = normalised_batch(flt, *jittered_states(case, rng))
        if data is None:
            continue
        z1, ok1, _ = solve_batch(flt.spec, *data)
        z2, ok2, _ = solve_batch_rows(flt.spec, *data)
        both = ok1 & ok2
        settled += int(both.sum())
        scale = 1.0 + np.abs(z1).max(axis=1)
        assert np.all(np.abs(z1 - z2).max(axis=1)[both] <= 1e-8 * scale[both]), case.index
    assert settled > 500


def test_the_enumeration_agrees_with_the_active_set_loop_and_daqp():
    """solve_batch_enum (every working set at once, at most two free components) against
    solve_batch_rows and one exact DAQP solve per state, on the normalised QPs of fuzz states
    (random, clustered and contradictory rows, boxes, zero-width limits, upper parts)."""
    from edsm_qp.qp.batch import ENUM_MAX_FREE, solve_batch_enum, solve_batch_rows

    rng = np.random.default_rng(9)
    settled = tried = 0
    for case in fuzz_cases(120, seed=9, many=0.0):
        flt = build_filter(case)
        data = normalised_batch(flt, *jittered_states(case, rng))
        if data is None:
            continue
        fixed = np.isfinite(data[1]) & (data[1] == data[2])
        z1, ok1 = solve_batch_enum(flt.spec, *data)
        if (~fixed[0]).sum() > ENUM_MAX_FREE or case.n_obstacles > 8:
            assert not ok1.any()  # out of its range: everything is handed on
            continue
        tried += len(data[0])
        z2, ok2, _ = solve_batch_rows(flt.spec, *data)
        both = ok1 & ok2
        settled += int(ok1.sum())
        scale = 1.0 + np.abs(z2).max(axis=1)
        assert np.all(np.abs(z1 - z2).max(axis=1)[both] <= 1e-8 * scale[both]), case.index
        core = DAQPCore(flt.spec)
        for k in np.flatnonzero(ok1)[::7]:
            raw = core.solve(*(a[k] for a in data))
            assert raw.ok
            assert np.abs(z1[k] - raw.z).max() <= 1e-7 * scale[k], (case.index, k)
    # the fuzz is harsh (contradictory rows need slack, which the enumeration leaves to the
    # loop): 420 of 1,018 states settled when written
    assert tried > 300 and settled > 0.3 * tried, (tried, settled)


def test_the_enumeration_settles_the_cbf_benchmark_scenes():
    """The 2-D CBF-QP of the cbfpy comparison (box |u| <= 2, 1 and 5 circles): every state
    that needs a solve is settled by the enumeration, and filter_batch equals DAQP calls."""
    from edsm_qp.qp.batch import solve_batch_enum
    from edsm_qp.testing.cbf_scenes import GAMMA, U_MAX, scenes

    for sc in scenes(400)[:2]:
        obs = [Sphere(c, float(r)) for c, r in zip(sc["centres"], sc["radii"])]
        lim = (-U_MAX * np.ones(2), U_MAX * np.ones(2))
        flt = SafetyFilter(obs, rows="cbf", gamma=GAMMA, input_limits=lim)
        exact = SafetyFilter(obs, rows="cbf", gamma=GAMMA, input_limits=lim, solver="daqp")
        data = normalised_batch(flt, sc["X"], sc["U_des"])
        assert data is not None
        _, ok = solve_batch_enum(flt.spec, *data)
        assert len(ok) > 50 and ok.all()
        res = flt.filter_batch(sc["X"], sc["U_des"])
        for k in range(0, 400, 9):
            one = exact.filter(sc["X"][k], sc["U_des"][k])
            np.testing.assert_allclose(res.value[k], one.velocity, atol=1e-8)
