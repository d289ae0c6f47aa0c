"""Closed-loop guidance: the paper's claims on our scenarios, the Gamma >= 0 invariant, trends,
degenerate geometry and the bookkeeping of the results."""

from __future__ import annotations

import importlib.util
import math

import numpy as np
import pytest
from support.guidance_harness import gamma_invariance

from edsm_qp.errors import InputError, ScenarioError
from edsm_qp.guidance import (
    G0,
    GuidanceResult,
    GuidanceScenario,
    load_scenario,
    make_law,
    run_sweep,
    simulate,
)

HAVE_QP = importlib.util.find_spec("edsm_qp.qp") is not None
CASES = ("paper-case1", "paper-case2")


@pytest.fixture(scope="module")
def paper_runs() -> dict[tuple[str, str], GuidanceResult]:
    laws = ["pn", "pn+edsm"] + (["pn+edsm+qp", "pn+cbf-qp"] if HAVE_QP else [])
    return {(c, law): simulate(load_scenario(c), law) for c in CASES for law in laws}


@pytest.mark.parametrize("case", CASES)
def test_pn_alone_collides_in_the_paper_scenarios(paper_runs, case: str) -> None:
    m = paper_runs[case, "pn"].metrics
    assert m.collided and np.sum(m.min_clearance < 0) >= 2


@pytest.mark.parametrize("case", CASES)
def test_edsm_law_intercepts_clear_of_every_obstacle_below_2_5_g(paper_runs, case: str) -> None:
    m = paper_runs[case, "pn+edsm"].metrics
    assert m.intercepted and m.stop_reason == "intercepted"
    assert m.miss_distance <= load_scenario(case).simulation.hit_radius
    assert np.all(m.min_clearance > 0.0) and not m.collided
    # the safe default law turns at the cap for the first ~0.1 s (an obstacle dead ahead at the
    # start, its urgency: safe_law.py); the summed law stays below it
    assert m.peak_overload_g <= 2.5 + 1e-9
    assert simulate(load_scenario(case), "pn+edsm-sum").metrics.peak_overload_g < 2.5


@pytest.mark.skipif(not HAVE_QP, reason="edsm_qp.qp (UAV safety filter) not available")
@pytest.mark.parametrize("case", CASES)
@pytest.mark.parametrize("law", ["pn+edsm+qp", "pn+cbf-qp"])
def test_qp_laws_intercept_clear_of_every_obstacle(paper_runs, case: str, law: str) -> None:
    m = paper_runs[case, law].metrics
    assert m.intercepted and np.all(m.min_clearance > 0.0)
    assert m.peak_overload_g <= 2.5 + 1e-6
    assert m.solver_failures == 0 and m.law_calls > 100


def test_result_bookkeeping(paper_runs) -> None:
    res = paper_runs["paper-case1", "pn+edsm"]
    sc = res.scenario
    T, N = res.t.shape[0], len(sc.obstacles)
    assert res.uav.shape == (T, 2) and res.target.shape == (T, 2) and res.heading.shape == (T,)
    assert res.obstacles.shape == (T, N, 2) and res.obstacle_distance.shape == (T, N)
    assert res.accel.shape == (T,) and res.range_.shape == (T,)
    for arr in (res.t, res.uav, res.accel, res.obstacle_distance, res.metrics.min_clearance):
        assert not arr.flags.writeable and np.all(np.isfinite(arr))
    m = res.metrics
    dt = np.diff(res.t)
    assert m.effort == pytest.approx(float(np.sum(res.accel[:-1] ** 2 * dt)))
    assert m.peak_overload_g == pytest.approx(np.max(np.abs(res.accel)) / G0)
    # constant speed: the path length is v t and matches the sampled polyline
    assert m.path_length == pytest.approx(sc.uav.speed * res.t[-1])
    poly = np.sum(np.hypot(*np.diff(res.uav, axis=0).T))
    assert poly == pytest.approx(m.path_length, rel=1e-4)
    # substep tracking is at least as tight as the control-rate samples
    assert np.all(m.min_clearance <= res.obstacle_distance.min(axis=0) - 10.0 + 1e-12)
    assert m.miss_distance <= res.range_.min() + 1e-12
    assert m.intercept_time == pytest.approx(res.t[-1], abs=1.0 / sc.simulation.control_rate)
    assert 0 < m.compute_time_median <= m.compute_time_p95 <= m.compute_time_max
    assert m.law_calls == T - 1 and m.as_dict()["min_clearance"] == list(m.min_clearance)


def _random_single_obstacle(rng: np.random.Generator, xi_form: str = "power") -> GuidanceScenario:
    k, tau, alpha, R = rng.uniform(0.3, 2.0), rng.uniform(0.2, 2.0), rng.uniform(0, 10), \
        rng.uniform(5, 20)
    gap = R + alpha + 30.0 / k
    D = rng.uniform(gap + 5.0, gap + 120.0)
    return GuidanceScenario.from_dict({
        "uav": {"position": [0, 0], "heading_deg": 0, "speed": 30},
        "target": {"position": [D + rng.uniform(50, 200), rng.uniform(-30, 30)],
                   "speed": rng.uniform(0, 8), "heading_deg": rng.uniform(0, 360)},
        "obstacles": [{"position": [D, rng.uniform(-1.2, 1.2) * R], "radius": R,
                       "speed": rng.uniform(0, 8), "heading_deg": rng.uniform(0, 360),
                       "turn_rate_deg": rng.uniform(-10, 10)}],
        "guidance": {"k": k, "tau": tau, "alpha": alpha, "n_max": math.inf, "xi_form": xi_form},
        "simulation": {"t_max": D / 30.0 + 1.5, "substeps": 2},
    })


@pytest.mark.parametrize("xi_form, n_runs", [("power", 100), ("exp-speed", 40), ("exp", 40)])
def test_gamma_stays_nonnegative_on_random_single_obstacle_geometries(xi_form: str,
                                                                      n_runs: int) -> None:
    # MATH section 4 and the laws.py docstring: one active obstacle, no saturation ->
    # Gamma >= 0 is invariant for every xi_form (xi(0) = 0, xi(Gamma) <= L Gamma)
    acted, worst, _ = gamma_invariance(lambda rng: _random_single_obstacle(rng, xi_form), 2024,
                                       n_runs)
    assert acted > 0.3 * n_runs  # most geometries actually press against the surface
    assert worst < 1.0


def _reaction_time(res: GuidanceResult, offset: float = 2.0) -> float:
    """First time the UAV is ``offset`` [m] off its initial line of sight to the target."""
    p0 = res.uav[0]
    los = res.target[0] - p0
    los = los / np.hypot(*los)
    lateral = np.abs((res.uav - p0) @ np.array([-los[1], los[0]]))
    idx = np.flatnonzero(lateral > offset)
    return float(res.t[idx[0]]) if idx.size else math.inf


@pytest.fixture(scope="module")
def tau_runs() -> dict[str, tuple[tuple[float, GuidanceResult], ...]]:
    sc = load_scenario("tau-sweep")
    assert sc.sweep is not None and sc.sweep.values[0] == 0.1 and sc.sweep.values[-1] == 3.0
    old = sc.with_guidance(xi_form="exp")
    return {"power": run_sweep(sc), "exp": run_sweep(old, values=(0.1, 0.6, 1.0, 1.8, 3.0))}


def test_alpha_sweep_larger_alpha_larger_minimum_distance_same_overload() -> None:
    # the paper's Fig. 10: alpha sets the minimum distance, "rarely affects the overall
    # characteristics of the overload"; ours: peak and integral of |a| within 15 %
    sc = load_scenario("alpha-sweep")
    assert sc.sweep is not None
    out = run_sweep(sc, values=sc.sweep.values[::2])  # 0, 10, 20 m
    clear = [float(r.metrics.min_clearance[0]) for _, r in out]
    assert all(b > a + 2.0 for a, b in zip(clear, clear[1:], strict=False))
    assert all(r.metrics.intercepted for _, r in out)
    for alpha, r in out:  # Gamma >= 0 means d - R >= alpha once settled
        assert r.metrics.min_clearance[0] > alpha
    peak = np.array([r.metrics.peak_overload_g for _, r in out])
    abs_int = np.array([float(np.sum(np.abs(r.accel[:-1]) * np.diff(r.t))) for _, r in out])
    assert peak.max() / peak.min() < 1.15 and abs_int.max() / abs_int.min() < 1.15
    times = [r.metrics.intercept_time for _, r in out]  # "only alters ... interception time"
    assert all(a < b for a, b in zip(times, times[1:], strict=False))


def test_tau_sweep_smaller_tau_reacts_earlier(tau_runs) -> None:
    out = [(tau, r) for tau, r in tau_runs["power"] if tau in (0.1, 0.6, 1.8, 3.0)]
    assert len(out) == 4
    react = [_reaction_time(r) for _, r in out]
    assert all(a < b for a, b in zip(react, react[1:], strict=False))
    assert all(r.metrics.intercepted and r.metrics.min_clearance[0] > 0 for _, r in out)


def test_tau_sweep_has_an_interior_optimum_with_the_shortest_interception(tau_runs) -> None:
    # the paper's Fig. 9 (in its units: best near 1.8-2.2, "less energy consumption and the
    # shorter interception time"); ours, with the power-form xi: an interior optimum
    taus = np.array([tau for tau, _ in tau_runs["power"]])
    effort = np.array([r.metrics.effort for _, r in tau_runs["power"]])
    t_int = np.array([r.metrics.intercept_time for _, r in tau_runs["power"]])
    best = int(np.argmin(effort))
    assert 0 < best < len(taus) - 1 and 0.5 <= taus[best] <= 2.0
    assert effort[0] >= 1.1 * effort[best] and effort[-1] >= 1.1 * effort[best]
    assert abs(int(np.argmin(t_int)) - best) <= 1  # shortest interception at or next to it
    peak = np.array([r.metrics.peak_overload_g for _, r in tau_runs["power"]])
    assert peak[best] < 0.5 < 2.0 < min(peak[0], peak[-1])


def test_old_exponential_xi_is_reachable_and_has_no_interior_optimum(tau_runs) -> None:
    # xi_form="exp" (tau in s/m): the behaviour before the choice, effort rising with tau
    effort = [r.metrics.effort for _, r in tau_runs["exp"]]
    assert all(a < b for a, b in zip(effort, effort[1:], strict=False))
    assert effort[-1] > 3.0 * effort[0]


def _pair(y1: float, y2: float) -> GuidanceScenario:
    return GuidanceScenario.from_dict({
        "uav": {"position": [0, 0], "heading_deg": 0, "speed": 30},
        "target": {"position": [600, 0], "speed": 0},
        "obstacles": [{"position": [300, y1], "radius": 10}, {"position": [300, y2], "radius": 10}],
        "guidance": {"k": 0.5, "alpha": 5.0, "tau": 1.0, "n_max": 2.5},
        "simulation": {"t_max": 40.0},
    })


def test_worst_case_two_overlapping_obstacles_astride_the_line_of_sight() -> None:
    # (the safe default law "pn+edsm" flies round the pair: tests/test_guidance_safe.py)
    # the summed multi-obstacle law (laws.py docstring) is not exact: two overlapping circles
    # mirrored about the line of sight cancel each other and the UAV flies PN's path through
    # both; each one alone is avoided.  Measured worst case, documented in the README.
    sym = _pair(8.0, -8.0)
    pn, edsm = simulate(sym, "pn"), simulate(sym, "pn+edsm-sum")
    np.testing.assert_allclose(edsm.uav, pn.uav, atol=1e-6)
    assert np.all(edsm.metrics.min_clearance < -1.9) and edsm.metrics.intercepted
    assert float(edsm.gamma().min()) < -20.0  # Gamma >= 0 is lost
    for y in (8.0, -8.0):
        one = GuidanceScenario.from_dict({**sym.to_dict(), "obstacles": [
            {"position": [300, y], "radius": 10}]})
        assert simulate(one, "pn+edsm-sum").metrics.min_clearance[0] > 5.0
    # not only at exact symmetry: shifted by 4 m, PN alone clears the upper circle, the summed
    # law is steered into the middle of the lens (where the parts cancel) and enters both
    shifted = _pair(12.0, -4.0)
    pn_s, edsm_s = simulate(shifted, "pn").metrics, simulate(shifted, "pn+edsm-sum").metrics
    assert pn_s.min_clearance[0] > 1.0 and pn_s.min_clearance[1] < 0.0
    assert np.all(edsm_s.min_clearance < -1.5)
    # m = 1 (only the most critical obstacle) gets round the shifted pair
    assert np.all(simulate(shifted, "pn+edsm-sum", m=1).metrics.min_clearance > 20.0)
    if HAVE_QP:  # the QP law imposes both rows at once and reports that it cannot
        assert simulate(sym, "pn+edsm+qp").metrics.max_slack > 1.0


def test_head_on_obstacle_with_zero_gain_is_avoided() -> None:
    # target straight behind the obstacle centre: g = 0 exactly at the start
    sc = GuidanceScenario.from_dict({
        "uav": {"position": [0, 0], "heading_deg": 0, "speed": 30},
        "target": {"position": [500, 0]},
        "obstacles": [{"position": [250, 0], "radius": 10}],
        "guidance": {"k": 0.5, "tau": 0.5, "n_max": 2.5},
    })
    pn = simulate(sc, "pn")
    assert pn.metrics.min_clearance[0] == pytest.approx(-10.0, abs=0.05)  # straight through
    for side, sign in (("auto", 1.0), ("left", 1.0), ("right", -1.0)):
        res = simulate(sc, "pn+edsm", side=side)
        assert res.metrics.intercepted and res.metrics.min_clearance[0] > 0
        assert np.sign(res.uav[np.argmin(res.obstacle_distance[:, 0]), 1]) == sign


def test_target_inside_an_obstacle_is_flagged_and_the_uav_stays_out() -> None:
    sc = GuidanceScenario.from_dict({
        "uav": {"position": [0, 0], "speed": 30},
        "target": {"position": [300, 0]},
        "obstacles": [{"position": [302, 1], "radius": 15}],
        "guidance": {"k": 0.5, "tau": 0.5},
        "simulation": {"t_max": 20},
    })
    res = simulate(sc, "pn+edsm")
    assert any("target starts inside obstacle 0" in n for n in res.notes)
    assert not res.metrics.intercepted and res.metrics.min_clearance[0] > 0
    assert res.metrics.miss_distance > 10.0
    assert np.all(np.isfinite(res.accel))


def test_zero_range_start_is_an_immediate_interception() -> None:
    sc = GuidanceScenario.from_dict({
        "uav": {"position": [10, 10], "speed": 30}, "target": {"position": [10, 10]},
        "obstacles": [{"position": [50, 0], "radius": 5}],
    })
    res = simulate(sc, "pn+edsm")
    assert res.metrics.intercepted and res.metrics.intercept_time == 0.0
    assert res.t.shape == (1,) and res.metrics.stop_reason == "intercepted"
    assert res.metrics.miss_distance == 0.0 and np.all(np.isfinite(res.accel))
    assert any("zero-range start" in n for n in res.notes)


def test_passing_the_target_stops_the_run_with_its_miss_distance() -> None:
    sc = GuidanceScenario.from_dict({
        "uav": {"position": [0, 0], "speed": 30}, "target": {"position": [200, 40]},
        "obstacles": [], "guidance": {"n_max": 0.01},
    })
    res = simulate(sc, "pn")
    assert res.metrics.stop_reason == "passed" and not res.metrics.intercepted
    assert res.metrics.intercept_time is None
    # barely turning: the miss is close to the initial lateral offset
    assert 30.0 < res.metrics.miss_distance <= 40.0
    assert res.t[-1] < 8.0


def test_time_limit_and_bad_arguments() -> None:
    sc = GuidanceScenario.from_dict({
        "uav": {"position": [0, 0], "speed": 30},
        "target": {"position": [2000, 0], "speed": 40, "heading_deg": 0},
        "simulation": {"t_max": 1.0},
    })
    res = simulate(sc, "pn")
    assert res.metrics.stop_reason == "time_limit" and res.t[-1] == pytest.approx(1.0)
    assert res.t.shape == (101,)
    with pytest.raises(InputError, match="scenario must be"):
        simulate({"uav": {}}, "pn")  # type: ignore[arg-type]
    with pytest.raises(InputError, match="law parameters"):
        simulate(sc, make_law("pn"), N=3)
    with pytest.raises(ScenarioError, match="uav.position"):
        GuidanceScenario.from_dict({"uav": {"position": [math.nan, 0], "speed": 3},
                                    "target": {"position": [0, 0]}})


@pytest.mark.parametrize("law", ["pn", "pn+edsm"] + (["pn+cbf-qp"] if HAVE_QP else []))
def test_no_obstacles_every_law_is_plain_guidance(law: str) -> None:
    sc = GuidanceScenario.from_dict({"uav": {"position": [0, 0], "speed": 30},
                                     "target": {"position": [300, 50]}})
    res = simulate(sc, law)
    assert res.metrics.intercepted and res.metrics.min_clearance.shape == (0,)
    assert res.obstacles.shape == (res.t.shape[0], 0, 2)
    ref = simulate(sc, "pn")
    assert res.metrics.intercept_time == pytest.approx(ref.metrics.intercept_time, abs=1e-6)
