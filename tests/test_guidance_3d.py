"""3-D guidance: one engagement model for d = 2 and 3, 3-D PN, the 3-D EDSM law and QP filter.

Known answers are computed here independently (numpy cross products, finite differences of the
motion, scipy's SLSQP for the QP); the planar code is the d = 2 case, checked by flying planar
scenes lifted into 3-D.
"""

from __future__ import annotations

import copy
import math
from typing import Any

import numpy as np
import pytest
from support.guidance_harness import gamma_invariance

from edsm_qp.errors import InputError, ScenarioError, ShapeError
from edsm_qp.guidance import (
    G0,
    GuidanceScenario,
    Snapshot,
    body_terms,
    body_terms_3d,
    engagement,
    frame_3d,
    load_scenario,
    make_law,
    normal_basis,
    relative_kinematics,
    simulate,
)


def _lift(sc: GuidanceScenario) -> GuidanceScenario:
    """The planar scenario as a 3-D one with every position at z = 0."""
    d = sc.to_dict()
    d["uav"]["position"] = [*d["uav"]["position"], 0.0]
    d["target"]["position"] = [*d["target"]["position"], 0.0]
    for o in d["obstacles"]:
        o["position"] = [*o["position"], 0.0]
    return GuidanceScenario.from_dict(d)


def _basis(psi: float, gam: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Independent construction: rotate x by gamma about -y, then by psi about z."""
    rz = np.array([[math.cos(psi), -math.sin(psi), 0.0], [math.sin(psi), math.cos(psi), 0.0],
                   [0.0, 0.0, 1.0]])
    ry = np.array([[math.cos(gam), 0.0, -math.sin(gam)], [0.0, 1.0, 0.0],
                   [math.sin(gam), 0.0, math.cos(gam)]])
    rot = rz @ ry
    return rot[:, 0], rot[:, 1], rot[:, 2]


def _snap3(rng: np.random.Generator, n: int = 5) -> Snapshot:
    return Snapshot(
        t=0.0, uav_pos=rng.uniform(-50, 50, 3), heading=float(rng.uniform(-math.pi, math.pi)),
        speed=float(rng.uniform(15, 40)), target_pos=rng.uniform(-500, 500, 3),
        target_vel=rng.uniform(-8, 8, 3), obstacle_pos=rng.uniform(-120, 120, (n, 3)),
        obstacle_vel=rng.uniform(-6, 6, (n, 3)), obstacle_acc=rng.uniform(-1, 1, (n, 3)),
        flight_path=float(rng.uniform(-1.2, 1.2)))


def _planar_snaps(rng: np.random.Generator, k: int = 40) -> list[tuple[Snapshot, Snapshot]]:
    out = []
    for _ in range(k):
        p, tp, tv = rng.uniform(-50, 50, 2), rng.uniform(100, 500, 2), rng.uniform(-8, 8, 2)
        op, ov, oa = (rng.uniform(-80, 150, (5, 2)), rng.uniform(-6, 6, (5, 2)),
                      rng.uniform(-1, 1, (5, 2)))
        h = float(rng.uniform(-math.pi, math.pi))
        v = float(rng.uniform(15, 40))
        s2 = Snapshot(0.0, p, h, v, tp, tv, op, ov, oa)

        def z(a: np.ndarray) -> np.ndarray:
            return np.concatenate((a, np.zeros(a.shape[:-1] + (1,))), axis=-1)

        s3 = Snapshot(0.0, z(p), h, v, z(tp), z(tv), z(op), z(ov), z(oa), 0.0)
        out.append((s2, s3))
    return out


# -- the model -------------------------------------------------------------------------------
def test_normal_basis_is_the_rotated_frame_and_reduces_to_the_planar_one() -> None:
    rng = np.random.default_rng(1)
    for _ in range(20):
        psi, gam = float(rng.uniform(-3, 3)), float(rng.uniform(-1.4, 1.4))
        vh, E = normal_basis(psi, gam)
        x, y, z = _basis(psi, gam)
        np.testing.assert_allclose(vh, x, atol=1e-14)
        np.testing.assert_allclose(E[0], y, atol=1e-14)
        np.testing.assert_allclose(E[1], z, atol=1e-14)
        np.testing.assert_allclose(np.cross(vh, E[0]), E[1], atol=1e-14)  # right-handed
        np.testing.assert_allclose(frame_3d(psi, gam), np.concatenate((vh, E[0], E[1])),
                                   atol=0)
        vh2, E2 = normal_basis(psi)
        np.testing.assert_array_equal(vh2, [math.cos(psi), math.sin(psi)])
        np.testing.assert_array_equal(E2[0], [-math.sin(psi), math.cos(psi)])


def test_3d_distance_acceleration_matches_finite_differences_of_the_motion() -> None:
    # d_ddot = b + g . a: fly the UAV (constant speed, normal acceleration a) and a body with
    # constant acceleration for +-h and difference the distance
    rng = np.random.default_rng(2)
    h = 1e-4
    for _ in range(30):
        s = _snap3(rng, 1)
        a = rng.uniform(-20, 20, 2)
        vh, e1, e2 = _basis(s.heading, s.flight_path)
        acc = a[0] * e1 + a[1] * e2

        def dist(t: float, s: Snapshot = s, vh: np.ndarray = vh, acc: np.ndarray = acc) -> float:
            pu = s.uav_pos + s.speed * vh * t + 0.5 * acc * t * t
            pb = s.obstacle_pos[0] + s.obstacle_vel[0] * t + 0.5 * s.obstacle_acc[0] * t * t
            return float(np.linalg.norm(pb - pu))

        rk = relative_kinematics(s.uav_pos, s.heading, s.speed, s.obstacle_pos, s.obstacle_vel,
                                 s.obstacle_acc, flight_path=s.flight_path)
        ddot_fd = (dist(h) - 2 * dist(0.0) + dist(-h)) / h ** 2
        ddot = float(rk.b[0] + rk.g[0] @ a)
        assert ddot == pytest.approx(ddot_fd, rel=1e-4, abs=1e-3)
        assert float(rk.d_dot[0]) == pytest.approx((dist(h) - dist(-h)) / (2 * h), abs=1e-6)
        # LOS rate vector Omega = (r x r_dot) / |r|^2
        r = s.obstacle_pos[0] - s.uav_pos
        w = s.obstacle_vel[0] - s.speed * vh
        np.testing.assert_allclose(rk.theta_dot[0], np.cross(r, w) / (r @ r), atol=1e-12)
        # the scalar hot path agrees with the vectorised one
        bt = body_terms_3d(s.uav_pos.tolist(), frame_3d(s.heading, s.flight_path), s.speed,
                           s.obstacle_pos[0].tolist(), s.obstacle_vel[0].tolist(),
                           s.obstacle_acc[0].tolist())
        want = (rk.d[0], rk.d_dot[0], *rk.theta_dot[0], rk.b[0], *rk.g[0])
        np.testing.assert_allclose(bt, want, rtol=1e-12, atol=1e-12)


def test_3d_kinematics_in_a_plane_are_the_planar_ones() -> None:
    rng = np.random.default_rng(3)
    for s2, s3 in _planar_snaps(rng, 30):
        for j in range(5):
            p2 = body_terms(*s2.uav_pos, math.cos(s2.heading), math.sin(s2.heading), s2.speed,
                            *s2.obstacle_pos[j], *s2.obstacle_vel[j], *s2.obstacle_acc[j])
            p3 = body_terms_3d(s3.uav_pos.tolist(), frame_3d(s3.heading, 0.0), s3.speed,
                               s3.obstacle_pos[j].tolist(), s3.obstacle_vel[j].tolist(),
                               s3.obstacle_acc[j].tolist())
            d, dd, ox, oy, oz, b, g1, g2 = p3
            assert (d, dd, oz, b, g1) == pytest.approx(p2, rel=1e-14, abs=1e-14)
            assert ox == 0.0 and oy == 0.0 and g2 == 0.0
        e2 = engagement(s2.uav_pos, s2.heading, s2.speed, s2.target_pos, s2.target_vel,
                        s2.obstacle_pos, s2.obstacle_vel, s2.obstacle_acc)
        e3 = engagement(s3.uav_pos, s3.heading, s3.speed, s3.target_pos, s3.target_vel,
                        s3.obstacle_pos, s3.obstacle_vel, s3.obstacle_acc, flight_path=0.0)
        np.testing.assert_allclose(e3.g[..., 0], e2.g, atol=1e-14)
        np.testing.assert_allclose(e3.theta_dot[..., 2], e2.theta_dot, atol=1e-14)
        np.testing.assert_allclose(e3.b, e2.b, rtol=1e-13)
        assert float(e3.q_dot[2]) == pytest.approx(float(e2.q_dot), abs=1e-15)


def test_3d_run_in_a_plane_gives_the_planar_result_to_round_off() -> None:
    for name, law in (("paper-case1", "pn+edsm"), ("paper-case2", "tpn")):
        sc = load_scenario(name)
        r2, r3 = simulate(sc, law), simulate(_lift(sc), law)
        assert r3.dim == 3 and r3.uav.shape == (r2.t.shape[0], 3)
        np.testing.assert_array_equal(r3.uav[:, 2], 0.0)
        np.testing.assert_allclose(r3.uav[:, :2], r2.uav, atol=1e-9)
        np.testing.assert_allclose(r3.accel[:, 0], r2.accel, atol=1e-9)
        np.testing.assert_array_equal(r3.accel[:, 1], 0.0)
        np.testing.assert_allclose(r3.metrics.min_clearance, r2.metrics.min_clearance,
                                   atol=1e-9)
        assert r3.metrics.intercept_time == pytest.approx(r2.metrics.intercept_time, abs=1e-9)
        assert r3.metrics.peak_overload_g == pytest.approx(r2.metrics.peak_overload_g,
                                                           rel=1e-12)
        np.testing.assert_allclose(r3.gamma(), r2.gamma(), atol=1e-8)


# -- PN --------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", ["pn", "tpn"])
def test_3d_pn_is_n_v_omega_cross_vhat_and_the_planar_law_in_a_plane(name: str) -> None:
    rng = np.random.default_rng(4)
    law = make_law(name, n_max=math.inf, N=3.5)
    for _ in range(30):
        s = _snap3(rng, 0)
        vh, e1, e2 = _basis(s.heading, s.flight_path)
        r = s.target_pos - s.uav_pos
        rd = s.target_vel - s.speed * vh
        omega = np.cross(r, rd) / (r @ r)
        gain = 3.5 * (s.speed if name == "pn" else -(r @ rd) / np.linalg.norm(r))
        a_vec = gain * np.cross(omega, vh)
        a = law(s)
        assert a.shape == (2,)
        np.testing.assert_allclose(a, [a_vec @ e1, a_vec @ e2], rtol=1e-10, atol=1e-10)
        assert abs(a_vec @ vh) < 1e-9 * max(1.0, np.linalg.norm(a_vec))  # normal to v
    for s2, s3 in _planar_snaps(rng, 30):
        a3 = law(s3)
        assert float(a3[0]) == pytest.approx(law(s2), rel=1e-13, abs=1e-13)
        assert float(a3[1]) == 0.0


# -- EDSM ------------------------------------------------------------------------------------
def test_3d_edsm_in_a_plane_is_the_planar_law() -> None:
    rng = np.random.default_rng(5)
    cases = [("pn+edsm-sum", kw) for kw in ({}, {"m": 2}, {"side": "right"},
                                             {"n_max": math.inf, "alpha": 3.0})]
    cases += [("pn+edsm", kw) for kw in ({}, {"side": "right"}, {"n_max": math.inf})]
    for name, kw in cases:
        # the safe law keeps links and sides: one law object per dimension
        law = make_law(name, radii=[10.0] * 5, **kw)
        law3 = make_law(name, radii=[10.0] * 5, **kw)
        acted = 0
        for s2, s3 in _planar_snaps(rng, 40):
            a2, a3 = law(s2), law3(s3)
            if getattr(law, "diagnostics", None) is not None and not (
                    law.diagnostics.feasible and law3.diagnostics.feasible):
                continue  # the safe law's infeasible fallbacks differ: interval middle / disc
            pn = make_law("pn", n_max=law.n_max)(s2)
            acted += a2 != pn
            assert float(a3[0]) == pytest.approx(a2, rel=1e-12, abs=1e-12)
            assert float(a3[1]) == 0.0
        assert acted > 5  # the obstacles really acted


def test_3d_edsm_realises_xi_times_the_nominal_rate_for_one_obstacle() -> None:
    # Gamma_dot = c + g . a = xi(Gamma) Gamma_dot0 with the minimum-norm correction along g
    rng = np.random.default_rng(6)
    law = make_law("pn+edsm", radii=[10.0], n_max=math.inf)
    pn = make_law("pn", n_max=math.inf)
    checked = 0
    while checked < 50:
        s = _snap3(rng, 1)
        rk = relative_kinematics(s.uav_pos, s.heading, s.speed, s.obstacle_pos, s.obstacle_vel,
                                 s.obstacle_acc, flight_path=s.flight_path)
        g = rk.g[0]
        c = float(rk.d_dot[0] + rk.b[0])
        gam = float(rk.d[0] - 10.0 + rk.d_dot[0])
        a0 = pn(s)
        gd0 = c + g @ a0
        if gd0 >= 0 or np.linalg.norm(g) < 0.05 or gam < 0:
            continue
        a = law(s)
        xi = 1.0 - (1.0 + gam) ** -1.0
        assert c + g @ a == pytest.approx(xi * gd0, rel=1e-9, abs=1e-9)
        np.testing.assert_allclose(np.cross(np.append(a - a0, 0), np.append(g, 0))[2], 0.0,
                                   atol=1e-9 * max(1.0, np.linalg.norm(a - a0)))  # along g
        checked += 1


def test_3d_edsm_head_on_turns_towards_the_target_and_caps_the_norm() -> None:
    # obstacle dead ahead (g = 0): the correction is along the target LOS projected on the
    # normal plane -- here up and to the left in equal parts
    law = make_law("pn+edsm", radii=[10.0], n_max=2.5)
    s = Snapshot(0.0, np.zeros(3), 0.0, 30.0, np.array([400.0, 80.0, 80.0]), np.zeros(3),
                 np.array([[60.0, 0.0, 0.0]]), np.zeros((1, 3)), np.zeros((1, 3)), 0.0)
    a = law(s)
    assert a[0] > 1.0 and a[1] > 1.0
    assert a[0] == pytest.approx(a[1], rel=1e-9)
    assert math.hypot(*a) == pytest.approx(2.5 * G0, rel=1e-12)  # saturated, on the circle
    rng = np.random.default_rng(7)
    for _ in range(40):
        assert math.hypot(*law(_snap3(rng, 1))) <= 2.5 * G0 * (1 + 1e-12)


def _random_single_obstacle_3d(rng: np.random.Generator) -> GuidanceScenario:
    D = rng.uniform(60, 120)
    R = 10.0
    return GuidanceScenario.from_dict({
        "uav": {"position": [0.0, 0.0, 0.0], "speed": 30.0,
                "heading_deg": rng.uniform(-5, 5), "climb_deg": rng.uniform(-5, 5)},
        "target": {"position": [D + rng.uniform(50, 150), rng.uniform(-30, 30),
                                rng.uniform(-30, 30)],
                   "speed": rng.uniform(0, 8), "heading_deg": rng.uniform(0, 360),
                   "climb_deg": rng.uniform(-30, 30)},
        "obstacles": [{"position": [D, *(rng.uniform(-1.2, 1.2, 2) * R)], "radius": R,
                       "speed": rng.uniform(0, 6), "heading_deg": rng.uniform(0, 360),
                       "turn_rate_deg": rng.uniform(-10, 10),
                       "vertical_speed": rng.uniform(-4, 4)}],
        "guidance": {"k": float(rng.uniform(0.5, 2.0)), "tau": float(rng.uniform(0.3, 3.0)),
                     "alpha": float(rng.uniform(0.0, 5.0)), "n_max": math.inf},
        "simulation": {"t_max": D / 30.0 + 1.5, "substeps": 2},
    })


def test_gamma_stays_nonnegative_on_100_random_3d_single_obstacle_geometries() -> None:
    # the invariant of EDSMGuidance._avoid_3d: one obstacle, no saturation
    acted, worst, results = gamma_invariance(_random_single_obstacle_3d, 2026, 100)
    assert all(res.accel.shape[1] == 2 for res in results)
    assert acted > 30  # most geometries press against the surface
    assert worst < 1.0


# -- QP --------------------------------------------------------------------------------------
def test_polygon_filter_keeps_the_cap_and_matches_an_independent_qp() -> None:
    cp = pytest.importorskip("cvxpy")
    from edsm_qp.qp import UAVPolygonFilter

    a_max = 2.5 * G0
    filt = UAVPolygonFilter(2, a_max, sides=24)
    rng = np.random.default_rng(8)
    phi = (2 * np.arange(24) + 1) * math.pi / 24
    nk = np.column_stack([np.cos(phi), np.sin(phi)])
    x, sl = cp.Variable(2), cp.Variable(2)
    r_p, G_p, lo_p = cp.Parameter(2), cp.Parameter((2, 2)), cp.Parameter(2)
    prob = cp.Problem(cp.Minimize(0.5 * cp.sum_squares(x - r_p) + 0.5e4 * cp.sum_squares(sl)),
                      [nk @ x <= a_max * math.cos(math.pi / 24), G_p @ x + sl >= lo_p, sl >= 0])
    binding = 0
    for _ in range(60):
        r = rng.uniform(-40, 40, 2)
        G = rng.normal(size=(2, 2))
        lower = rng.uniform(-30, 5, 2)
        res = filt.filter(r, G, lower)
        a = np.asarray(res.value)
        assert res.solved and np.hypot(*a) <= a_max * (1 + 1e-6)
        r_p.value, G_p.value, lo_p.value = r, G, lower
        prob.solve(solver="CLARABEL")
        np.testing.assert_allclose(a, x.value, atol=1e-3)
        exact = filt._exact(r, G, lower)  # the DAQP rescue: the same QP, exactly
        assert exact.ok
        np.testing.assert_allclose(exact.z, x.value, atol=1e-5 * (1 + np.abs(x.value).max()))
        binding += np.hypot(*a) > 0.98 * a_max
    assert binding > 5  # the polygon really bounded some of them


def test_3d_qp_laws_cap_the_norm_and_meet_the_rows() -> None:
    rng = np.random.default_rng(9)
    for name in ("pn+edsm+qp", "pn+cbf-qp"):
        law = make_law(name, radii=[10.0] * 5, n_max=2.5)
        met = 0
        for _ in range(60):
            s = _snap3(rng)
            a = law(s)
            assert a.shape == (2,) and math.hypot(*a) <= 2.5 * G0 * (1 + 1e-12)
            res = law.last_result
            if res.solved and not res.violated.any():
                G, lower = law._G3, law._lower
                assert np.all(G @ a >= lower - 1e-2)  # every row met (within slack_tol)
                met += 1
        # random snapshots are harsh (obstacles around the UAV, conflicting rows): OSQP may
        # stall on a few, even from a cold start; DAQP then solves the same QP exactly
        assert law.solver_failures == 0, name
        assert met > 20, name


def test_3d_qp_in_a_plane_stays_in_the_plane() -> None:
    rng = np.random.default_rng(10)
    law = make_law("pn+cbf-qp", radii=[10.0] * 5)
    for s2, s3 in _planar_snaps(rng, 20):
        a2, a3 = law(s2), law(s3)
        assert abs(float(a3[1])) < 1e-5
        assert float(a3[0]) == pytest.approx(a2, abs=1e-3 * G0)


# -- scenarios -------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def runs_3d() -> dict[tuple[str, str], Any]:
    return {(sc, m): simulate(load_scenario(sc), m)
            for sc in ("paper-case1-3d", "paper-case2-3d")
            for m in ("pn", "pn+edsm", "pn+edsm+qp", "pn+cbf-qp")}


@pytest.mark.parametrize("scenario", ["paper-case1-3d", "paper-case2-3d"])
def test_paper_cases_in_3d_meet_the_papers_claims(runs_3d: dict[tuple[str, str], Any],
                                                  scenario: str) -> None:
    sc = load_scenario(scenario)
    assert sc.dim == 3
    pn = runs_3d[scenario, "pn"].metrics
    assert pn.collided
    hit = np.flatnonzero(pn.min_clearance < 0).tolist()
    vertical = [j for j in hit if sc.obstacles[j].vertical_speed != 0.0]
    assert len(vertical) >= 2  # PN collides with >= 2 obstacles crossing the LOS vertically
    for m in ("pn+edsm", "pn+edsm+qp", "pn+cbf-qp"):
        r = runs_3d[scenario, m]
        assert r.metrics.intercepted, m
        assert r.metrics.min_clearance.min() > 0.0, m
        assert r.metrics.peak_overload_g <= 2.5 + 1e-9, m
        assert np.max(np.abs(r.uav[:, 2] - r.uav[0, 2])) > 20.0  # really flies in 3-D
        assert r.metrics.solver_failures == 0
    if scenario == "paper-case2-3d":
        tfp = runs_3d[scenario, "pn"].target_flight_path
        assert np.ptp(tfp) > math.radians(30)  # the target weaves in climb too


# -- bad input -------------------------------------------------------------------------------
@pytest.mark.parametrize("patch, match", [
    ({"target": {"position": [1.0, 2.0]}}, r"target\.position must be a triple"),
    ({"uav": {"climb_deg": 95.0}}, r"uav\.climb_deg must lie in"),
    ({"target": {"climb_weave_amplitude_deg": 10.0}}, r"climb_weave_period must be > 0"),
])
def test_bad_3d_scenarios_name_the_field(patch: dict[str, Any], match: str) -> None:
    d = load_scenario("paper-case1-3d").to_dict()
    for key, sub in patch.items():
        d[key] = {**d[key], **sub}
    with pytest.raises(ScenarioError, match=match):
        GuidanceScenario.from_dict(d)


def test_3d_fields_in_a_planar_scenario_are_refused() -> None:
    d = load_scenario("paper-case1").to_dict()
    d2 = copy.deepcopy(d)
    d2["obstacles"][0]["vertical_speed"] = 2.0
    with pytest.raises(ScenarioError, match="3-D fields"):
        GuidanceScenario.from_dict(d2)
    assert "vertical_speed" not in d["obstacles"][0]  # planar round trip unchanged


def test_bad_3d_law_inputs_raise_input_errors() -> None:
    with pytest.raises(InputError, match="polygon"):
        make_law("pn+cbf-qp", radii=[10.0], polygon=3)
    from edsm_qp.qp import UAVPolygonFilter

    with pytest.raises(InputError, match="a_max"):
        UAVPolygonFilter(2, -1.0)
    with pytest.raises(InputError, match="sides"):
        UAVPolygonFilter(2, 5.0, sides=3)
    with pytest.raises(ShapeError, match=r"G must have shape \(2, 2\)"):
        UAVPolygonFilter(2, 5.0).filter(np.zeros(2), np.zeros((2, 1)), np.zeros(2))
    law = make_law("pn+edsm", radii=[10.0, 10.0])
    s = _snap3(np.random.default_rng(0), 3)
    with pytest.raises(ShapeError, match=r"\(2, 3\)"):
        law(s)
    sc = load_scenario("paper-case1-3d")
    with pytest.raises(ShapeError, match="two normal-acceleration components"):
        simulate(sc, lambda s: 0.0)  # type: ignore[arg-type]
    with pytest.raises(ShapeError, match="flight_path"):
        relative_kinematics(np.zeros(2), 0.0, 30.0, np.ones((1, 2)), np.zeros((1, 2)),
                            flight_path=0.1)


# -- comparison and report -------------------------------------------------------------------
def test_3d_scenarios_are_in_the_default_compare_with_a_3d_trace_and_figure(tmp_path) -> None:
    from edsm_qp.compare.runner import Task, default_scenarios, run_task

    names = [s for s in default_scenarios() if isinstance(s, str)]
    assert "paper-case1-3d" in names and "paper-case2-3d" in names
    row, trace = run_task(Task(0, "pn+edsm", "paper-case1-3d", 0, (), True))
    assert row["status"] == "ok" and row["collisions"] == 0 and row["intercepted"] is True
    assert trace is not None and trace["dim"] == 3 and trace["uav"].shape[1] == 3
    assert trace["obstacles_xy"].shape[-1] == 3
    # the overload history is |a| (the norm of both components), and its peak is the row's
    assert float(np.max(trace["overload_g"])) <= row["peak_overload_g"] + 1e-12
    assert float(np.max(trace["overload_g"])) > 1.0
    pytest.importorskip("matplotlib")
    from edsm_qp.report import make_figures

    paths = make_figures([trace], tmp_path)["paper-case1-3d"]
    assert all(p.is_file() and p.stat().st_size > 10_000 for p in paths)
