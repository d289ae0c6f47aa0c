"""Engagement kinematics: closed forms of MATH.md section 5 and finite differences of motion."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from edsm_qp.guidance import (
    GuidanceLaw,
    GuidanceScenario,
    Snapshot,
    body_terms,
    engagement,
    make_law,
    relative_kinematics,
    simulate,
)

finite = st.floats(-500.0, 500.0, allow_nan=False)
angle = st.floats(-math.pi, math.pi, allow_nan=False)
speed = st.floats(0.0, 40.0, allow_nan=False)


def _random_world(rng: np.random.Generator, n: int = 5) -> dict[str, Any]:
    return {
        "p": rng.uniform(-100, 100, 2), "sigma": float(rng.uniform(-np.pi, np.pi)),
        "v": float(rng.uniform(10, 40)),
        "tp": rng.uniform(-500, 500, 2), "tv": rng.uniform(-10, 10, 2),
        "op": rng.uniform(-300, 300, (n, 2)), "ov": rng.uniform(-8, 8, (n, 2)),
        "oa": rng.uniform(-2, 2, (n, 2)),
    }


def test_target_rates_match_the_trigonometric_forms_of_math_section5() -> None:
    # r_dot = v_t cos(s_t - q) - v cos(s - q),  r q_dot = v_t sin(s_t - q) - v sin(s - q)
    rng = np.random.default_rng(0)
    for _ in range(50):
        w = _random_world(rng)
        vt = float(np.hypot(*w["tv"]))
        st_ = math.atan2(w["tv"][1], w["tv"][0])
        e = engagement(w["p"], w["sigma"], w["v"], w["tp"], w["tv"], w["op"], w["ov"], w["oa"])
        q = float(e.q)
        assert math.isclose(q, math.atan2(w["tp"][1] - w["p"][1], w["tp"][0] - w["p"][0]))
        rdot = vt * math.cos(st_ - q) - w["v"] * math.cos(w["sigma"] - q)
        rqdot = vt * math.sin(st_ - q) - w["v"] * math.sin(w["sigma"] - q)
        assert float(e.r_dot) == pytest.approx(rdot, abs=1e-9)
        assert float(e.r * e.q_dot) == pytest.approx(rqdot, abs=1e-9)
        # obstacle gain g_i = sin(sigma - theta_i)
        np.testing.assert_allclose(e.g, np.sin(w["sigma"] - e.theta), atol=1e-12)


@settings(max_examples=60, deadline=None)
@given(px=finite, py=finite, sig=angle, v=st.floats(1.0, 40.0), bx=finite, by=finite,
       bvx=finite, bvy=finite, bax=finite, bay=finite)
def test_scalar_hot_path_equals_vectorised_kinematics(
    px: float, py: float, sig: float, v: float, bx: float, by: float,
    bvx: float, bvy: float, bax: float, bay: float,
) -> None:
    rk = relative_kinematics([px, py], sig, v, [[bx, by]], [[bvx, bvy]], [[bax, bay]])
    d, dd, thd, b, g = body_terms(px, py, math.cos(sig), math.sin(sig), v,
                                  bx, by, bvx, bvy, bax, bay)
    np.testing.assert_allclose([d, dd, thd, b, g],
                               [rk.d[0], rk.d_dot[0], rk.theta_dot[0], rk.b[0], rk.g[0]],
                               rtol=1e-9, atol=1e-9)


def test_broadcasting_over_time_axis_matches_per_sample_calls() -> None:
    rng = np.random.default_rng(1)
    ws = [_random_world(rng, 3) for _ in range(4)]
    stack = {k: np.stack([np.asarray(w[k]) for w in ws]) for k in ws[0]}
    e = engagement(stack["p"], stack["sigma"], stack["v"], stack["tp"], stack["tv"],
                   stack["op"], stack["ov"], stack["oa"])
    assert e.d.shape == (4, 3) and e.r.shape == (4,)
    for i, w in enumerate(ws):
        ei = engagement(w["p"], w["sigma"], w["v"], w["tp"], w["tv"], w["op"], w["ov"], w["oa"])
        np.testing.assert_allclose(e.b[i], ei.b, rtol=1e-12)
        np.testing.assert_allclose(e.q_dot[i], ei.q_dot, rtol=1e-12)


def test_coincident_body_gives_finite_values() -> None:
    e = engagement([5.0, 5.0], 0.3, 30.0, [5.0, 5.0], [1.0, 0.0], [[5.0, 5.0]], [[0.0, 0.0]])
    for arr in (e.r, e.q, e.r_dot, e.q_dot, e.d, e.theta, e.d_dot, e.theta_dot, e.b, e.g):
        assert np.all(np.isfinite(arr))
    assert float(e.q) == pytest.approx(0.3) and float(e.g[0]) == 0.0
    assert body_terms(0, 0, 1, 0, 30, 0, 0, 0, 0) == (0.0, -30.0, 0.0, 0.0, 0.0)


class _ConstantTurn(GuidanceLaw):
    """A constant command: the motion then has continuous second derivatives."""

    name = "constant"

    def __init__(self, a: float) -> None:
        super().__init__(n_max=math.inf)
        self.a = a

    def __call__(self, s: Snapshot) -> float:
        return self.a


def test_kinematics_match_finite_differences_of_simulated_motion() -> None:
    sc = GuidanceScenario.from_dict({
        "uav": {"position": [0, 0], "heading_deg": 10, "speed": 30},
        "target": {"position": [900, 300], "heading_deg": 100, "speed": 9,
                   "weave_amplitude_deg": 20, "weave_period": 6},
        "obstacles": [
            {"position": [200, 80], "radius": 10, "speed": 6, "heading_deg": 200,
             "turn_rate_deg": 15},
            {"position": [150, -60], "radius": 5, "speed": 3, "heading_deg": 45},
        ],
        "simulation": {"t_max": 4.0, "substeps": 8},
    })
    res = simulate(sc, _ConstantTurn(3.0))
    assert res.metrics.stop_reason == "time_limit"
    e = res.engagement()
    dt = float(res.t[1] - res.t[0])
    sl = slice(1, -2)  # central differences on the uniform control grid

    def central(x: np.ndarray) -> np.ndarray:
        return ((x[2:] - x[:-2]) / (2 * dt))[:-1]

    np.testing.assert_allclose(central(e.r), e.r_dot[sl], atol=2e-4)
    np.testing.assert_allclose(central(np.unwrap(e.q)), e.q_dot[sl], atol=1e-6)
    np.testing.assert_allclose(central(e.d), e.d_dot[sl], atol=2e-4)
    np.testing.assert_allclose(central(np.unwrap(e.theta, axis=0)), e.theta_dot[sl], atol=1e-5)
    d_ddot = ((e.d[2:] - 2 * e.d[1:-1] + e.d[:-2]) / dt**2)[:-1]
    np.testing.assert_allclose(d_ddot, (e.b + e.g * 3.0)[sl], atol=2e-3)
    # the heading really turns at a / v
    np.testing.assert_allclose(np.diff(res.heading[:-1]), 3.0 / 30.0 * dt, rtol=1e-9)


def test_pn_law_is_n_v_qdot_from_the_engagement() -> None:
    rng = np.random.default_rng(3)
    law = make_law("pn", N=3.5, n_max=math.inf)
    tlaw = make_law("tpn", N=3.5, n_max=math.inf)
    for _ in range(20):
        w = _random_world(rng, 2)
        snap = Snapshot(0.0, w["p"], w["sigma"], w["v"], w["tp"], w["tv"], w["op"], w["ov"],
                        w["oa"])
        e = engagement(w["p"], w["sigma"], w["v"], w["tp"], w["tv"], w["op"], w["ov"])
        assert law(snap) == pytest.approx(3.5 * w["v"] * float(e.q_dot), rel=1e-10)
        assert tlaw(snap) == pytest.approx(3.5 * -float(e.r_dot) * float(e.q_dot), rel=1e-10)


def test_public_names_exist() -> None:
    import edsm_qp.guidance as g

    missing = [n for n in g.__all__ if not hasattr(g, n)]
    assert missing == []
    for name in ("load_scenario", "list_scenarios", "simulate", "make_law", "GuidanceResult",
                 "GuidanceMetrics", "GuidanceScenario", "engagement", "relative_kinematics"):
        assert name in g.__all__
