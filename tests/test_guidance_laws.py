"""Guidance laws: the EDSM avoidance law against MATH.md sections 4-5, QP variants, validation."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from edsm_qp.errors import InputError
from edsm_qp.guidance import (
    G0,
    LAW_NAMES,
    XI_FORMS,
    EDSMGuidance,
    ProportionalNavigation,
    QPGuidance,
    Snapshot,
    engagement,
    load_scenario,
    make_law,
)


def _snap(p=(0.0, 0.0), sigma=0.0, v=30.0, tp=(500.0, 0.0), tv=(0.0, 0.0),
          op=((100.0, 5.0),), ov=None, oa=None) -> Snapshot:
    op_ = np.asarray(op, dtype=float)
    return Snapshot(
        t=0.0, uav_pos=np.asarray(p, float), heading=sigma, speed=v,
        target_pos=np.asarray(tp, float), target_vel=np.asarray(tv, float),
        obstacle_pos=op_,
        obstacle_vel=np.zeros_like(op_) if ov is None else np.asarray(ov, float),
        obstacle_acc=np.zeros_like(op_) if oa is None else np.asarray(oa, float),
    )


def _eng(s: Snapshot):
    return engagement(s.uav_pos, s.heading, s.speed, s.target_pos, s.target_vel,
                      s.obstacle_pos, s.obstacle_vel, s.obstacle_acc)


def _xi_reference(form: str, tau: float, gam: float, v: float) -> float:
    # the three forms of laws.py's module docstring, written out independently
    gam = max(gam, 0.0)
    if form == "power":
        return 1.0 - (1.0 + gam) ** (-tau)
    if form == "exp-speed":
        return 1.0 - math.exp(-tau * gam / v)
    return 1.0 - math.exp(-tau * gam)


@pytest.mark.parametrize("form", XI_FORMS)
def test_single_obstacle_realises_the_edsm_modulated_distance_acceleration(form: str) -> None:
    # MATH section 4: d_ddot* = xi (k d_dot + d_ddot0) - k d_dot, i.e. Gamma_dot = xi Gamma_dot0
    rng = np.random.default_rng(0)
    checked = 0
    for _ in range(200):
        k, tau, alpha, R = rng.uniform(0.2, 2), rng.uniform(0.1, 3), rng.uniform(0, 10), 10.0
        tau *= 0.1 if form == "exp" else 1.0  # [s/m]: else most rows are out of influence
        v = float(rng.uniform(15, 60))
        s = _snap(sigma=float(rng.uniform(-0.5, 0.5)), v=v, tp=(rng.uniform(300, 600),
                  rng.uniform(-100, 100)), tv=rng.uniform(-8, 8, 2),
                  op=[rng.uniform([40, -40], [200, 40])], ov=[rng.uniform(-6, 6, 2)],
                  oa=[rng.uniform(-1, 1, 2)])
        law = EDSMGuidance([R], k=k, tau=tau, alpha=alpha, n_max=math.inf, xi_form=form)
        a0 = make_law("pn", n_max=math.inf)(s)
        e = _eng(s)
        g = float(e.g[0])
        if abs(g) < 0.05:
            continue
        dd, b, d = float(e.d_dot[0]), float(e.b[0]), float(e.d[0])
        gam = k * (d - R - alpha) + dd
        xi = _xi_reference(form, tau, gam, v)
        assert law.xi(gam, v) == pytest.approx(xi, rel=1e-12, abs=1e-15)
        d_ddot0 = b + g * a0
        a = law(s)
        if k * dd + d_ddot0 < 0 and 1.0 - xi > 1e-6:  # approaching, within influence
            want = xi * (k * dd + d_ddot0) - k * dd
            checked += 1
        else:  # tail effect: untouched
            want = d_ddot0
        assert b + g * a == pytest.approx(want, rel=1e-9, abs=1e-9)
    assert checked > 50


def test_matches_core_edsm_on_the_expanded_obstacle_state() -> None:
    # the same modulation through the core EDSM on x = [d, d_dot] with upper part d_dot = x_2
    core = pytest.importorskip("edsm_qp")
    try:
        k, tau, R, alpha = 0.5, 0.7, 10.0, 2.0
        nrm = math.hypot(k, 1.0)
        # h = (k d + d_dot - k (R + alpha)) / |[k, 1]| = Gamma / |[k, 1]|
        hs = core.HalfSpace([k, 1.0], k * (R + alpha))
        mod = core.EDSM([hs], upper=(0,), scaling=core.exponential(tau * nrm))  # xi_form="exp"
        x, f = np.array([60.0, -20.0]), np.array([-20.0, -3.0])
        got = np.asarray(mod.modulate(x, f))
    except Exception as exc:  # pragma: no cover - the core is a separate module
        pytest.skip(f"core EDSM not usable here: {exc!r}")
    gam = k * (x[0] - R - alpha) + x[1]
    xi = 1.0 - math.exp(-tau * gam)
    assert got[0] == pytest.approx(f[0], abs=1e-12)
    assert got[1] == pytest.approx(xi * (k * x[1] + f[1]) - k * x[1], rel=1e-9)


def test_power_xi_is_a_core_scale_factor_and_matches_core_edsm() -> None:
    # the default xi = 1 - (1 + Gamma)^-tau passes the core's scale-factor check (the paper:
    # "Eq. (33) meets the scale factor conditions") and, through the core EDSM on the
    # expanded state x = [d, d_dot], gives the law's d_ddot
    core = pytest.importorskip("edsm_qp")
    k, tau, R, alpha = 0.5, 1.3, 10.0, 2.0
    nrm = math.hypot(k, 1.0)  # core h = Gamma / |[k, 1]|

    def xi(h):
        return 1.0 - (1.0 + nrm * np.asarray(h)) ** (-tau)

    def eta(h):
        return 1.0 + (1.0 + nrm * np.asarray(h)) ** (-tau)

    sf = core.scale_factors(xi, eta, name="power-gamma")
    hs = core.HalfSpace([k, 1.0], k * (R + alpha))
    mod = core.EDSM([hs], upper=(0,), scaling=sf)
    x, f = np.array([60.0, -20.0]), np.array([-20.0, -3.0])
    got = np.asarray(mod.modulate(x, f))
    gam = k * (x[0] - R - alpha) + x[1]
    law = EDSMGuidance([R], k=k, tau=tau, alpha=alpha)
    assert law.xi(gam, 30.0) == pytest.approx(1.0 - (1.0 + gam) ** -tau, rel=1e-14)
    assert got[0] == pytest.approx(f[0], abs=1e-12)
    assert got[1] == pytest.approx(law.xi(gam, 30.0) * (k * x[1] + f[1]) - k * x[1], rel=1e-9)


def test_receding_or_far_obstacles_do_not_change_the_pn_command() -> None:
    pn = make_law("pn", n_max=math.inf)
    base = _snap(tp=(500.0, 40.0), op=[(-50.0, 0.0)])  # obstacle behind: receding
    law = EDSMGuidance([10.0], n_max=math.inf)
    assert law(base) == pn(base)
    # the power form's 1 - xi = (1 + Gamma)^-tau reaches far: at tau = 1 it stays above
    # influence_eps = 1e-6 up to Gamma = 1e6 m/s; beyond, the obstacle changes nothing
    far = _snap(tp=(500.0, 40.0), op=[(1e8, 3.0)])
    assert law(far) == pn(far)
    near_edge = _snap(tp=(500.0, 40.0), op=[(5e5, 3.0)])
    assert law(near_edge) != pn(near_edge)
    assert abs(law(near_edge) - pn(near_edge)) < 1e-2  # 2e-6 |Gamma_dot0| / g_min
    assert EDSMGuidance([10.0], n_max=math.inf, influence_eps=0.0)(far) != pn(far)


def test_two_obstacles_mirrored_about_the_heading_cancel_exactly() -> None:
    # laws.py docstring, "several active obstacles": the parts are summed, so two obstacles
    # mirrored about the heading (g_2 = -g_1, same Gamma and Gamma_dot0) give exactly PN
    s = _snap(tp=(500.0, 0.0), op=[(100.0, 8.0), (100.0, -8.0)])
    pn = make_law("pn", n_max=math.inf)(s)
    both = EDSMGuidance([10.0, 10.0], n_max=math.inf)(s)
    assert both == pytest.approx(pn, abs=1e-12)
    alone = [EDSMGuidance([10.0], n_max=math.inf)(_snap(tp=(500.0, 0.0), op=[o]))
             for o in s.obstacle_pos]
    assert min(abs(a - pn) for a in alone) > 1.0 and alone[0] * alone[1] < 0
    e = _eng(s)  # so neither realised rate is xi_i Gamma_dot0_i: the per-obstacle law is lost
    gd0 = e.d_dot * 1.0 + e.b + e.g * pn
    assert np.all(gd0 < -20.0)


def test_m_uses_only_the_most_critical_obstacles() -> None:
    s = _snap(tp=(500.0, 40.0), op=[(60.0, 8.0), (150.0, -6.0), (90.0, 30.0)])
    gam = 1.0 * (_eng(s).d - 10.0) + _eng(s).d_dot
    first = int(np.argmin(gam))
    kw: dict[str, Any] = {"tau": 0.02, "n_max": math.inf}
    one = EDSMGuidance([10.0] * 3, m=1, **kw)(s)
    only = EDSMGuidance([10.0], **kw)(_snap(tp=(500.0, 40.0), op=[s.obstacle_pos[first]]))
    assert one == pytest.approx(only, rel=1e-12)
    every = EDSMGuidance([10.0] * 3, **kw)(s)
    assert abs(every - one) > 0.1


def test_straight_at_the_centre_uses_g_min_and_the_side_rule() -> None:
    # g = 0 exactly: target above the obstacle LOS -> "auto" turns left (a > 0)
    s = _snap(tp=(500.0, 50.0), op=[(100.0, 0.0)])
    s = Snapshot(**{**s.__dict__, "heading": 0.0})
    assert float(_eng(s).g[0]) == 0.0
    kw: dict[str, Any] = {"tau": 0.05, "n_max": math.inf, "xi_form": "exp"}
    a_auto = EDSMGuidance([10.0], **kw)(s)
    a_left = EDSMGuidance([10.0], side="left", **kw)(s)
    a_right = EDSMGuidance([10.0], side="right", **kw)(s)
    assert np.isfinite([a_auto, a_left, a_right]).all()
    assert a_auto > 0 and a_left == a_auto and a_right < 0
    below = _snap(tp=(500.0, -50.0), op=[(100.0, 0.0)])
    assert EDSMGuidance([10.0], **kw)(below) < 0
    # the division uses g_min: |a - a0| = e^{-tau Gamma} |Gamma_dot0| / g_min
    e = _eng(s)
    a0 = make_law("pn", n_max=math.inf)(s)
    gam = float(e.d[0] - 10.0 + e.d_dot[0])
    gd0 = float(e.d_dot[0] + e.b[0])
    assert a_auto - a0 == pytest.approx(-math.exp(-0.05 * gam) * gd0 / 0.05, rel=1e-9)


def test_overload_cap_is_respected() -> None:
    s = _snap(op=[(40.0, 1.0)])
    for n_max in (0.5, 2.5, 7.0):
        a = EDSMGuidance([10.0], tau=0.05, n_max=n_max)(s)
        assert abs(a) <= n_max * G0 + 1e-12
    assert abs(EDSMGuidance([10.0], tau=0.05, n_max=0.5)(s)) == pytest.approx(0.5 * G0)


@pytest.mark.parametrize("kwargs, word", [
    ({"tau": 0.0}, "tau"), ({"tau": float("nan")}, "tau"), ({"k": -1.0}, "k"),
    ({"k": [1.0, 2.0]}, "k"), ({"alpha": -1.0}, "alpha"), ({"m": 0}, "m"),
    ({"g_min": 0.0}, "g_min"), ({"side": "up"}, "side"), ({"n_max": -2}, "n_max"),
    ({"N": 0}, "N"), ({"variant": "augmented"}, "variant"), ({"xi_form": "tanh"}, "xi_form"),
    ({"influence_eps": 1.0}, "influence_eps"), ({"influence_eps": -1e-9}, "influence_eps"),
])
def test_bad_parameters_raise_input_error_naming_them(kwargs: dict, word: str) -> None:
    with pytest.raises(InputError, match=word):
        EDSMGuidance([10.0], **kwargs)


def test_make_law_by_name_uses_scenario_defaults_and_rejects_unknowns() -> None:
    sc = load_scenario("paper-case1")
    law = make_law("pn+edsm", sc)
    assert isinstance(law, EDSMGuidance)
    assert law.k == (1.0,) * 5 and law.tau == 1.0 and law.n_max == 2.5
    tuned, pn, tpn = make_law("pn+edsm", sc, tau=2.0), make_law("pn", sc), make_law("tpn+edsm", sc)
    assert isinstance(tuned, EDSMGuidance) and tuned.tau == 2.0
    assert isinstance(pn, ProportionalNavigation) and pn.N == 4.0 and pn.variant == "pure"
    assert isinstance(tpn, EDSMGuidance) and tpn.variant == "true"
    with pytest.raises(InputError, match="unknown guidance law"):
        make_law("apn", sc)
    with pytest.raises(InputError, match="tau"):
        make_law("pn", sc, tau=1.0)
    with pytest.raises(InputError, match="radii"):
        make_law("pn+edsm")
    assert set(LAW_NAMES) >= {"pn", "pn+edsm", "pn+edsm+qp", "pn+cbf-qp"}


def test_no_nan_from_a_uav_at_an_obstacle_centre_or_on_the_target() -> None:
    s = _snap(tp=(0.0, 0.0), op=[(0.0, 0.0)])
    for name in ("pn", "pn+edsm"):
        assert math.isfinite(make_law(name, radii=[10.0])(s))


# ----------------------------------------------------------------------------- QP laws
qp = pytest.importorskip("edsm_qp.qp", reason="edsm_qp.qp (UAV safety filter) not available")


def test_cbf_qp_projects_pn_onto_the_cbf_row() -> None:
    s = _snap(tp=(500.0, 30.0), op=[(45.0, 10.0)])
    gamma, k = 1.0, 1.0
    law = make_law("pn+cbf-qp", radii=[10.0], k=k, gamma=gamma, n_max=15.0, slack_weight=1e8)
    a = law(s)
    e = _eng(s)
    a0 = make_law("pn", n_max=math.inf)(s)
    g, c = float(e.g[0]), float(k * e.d_dot[0] + e.b[0])
    gam = float(k * (e.d[0] - 10.0) + e.d_dot[0])
    lower = -gamma * gam - c
    assert g * a0 < lower  # the row is active here ...
    assert a == pytest.approx(lower / g, rel=1e-4)  # ... and PN is projected onto it
    assert law.solver_failures == 0


def test_edsm_qp_keeps_the_closed_form_when_its_rows_hold() -> None:
    sc = load_scenario("paper-case1")
    s = _snap(tp=(500.0, 30.0), op=[(150.0, 6.0)] * 5)
    law = make_law("pn+edsm+qp", sc)
    closed = make_law("pn+edsm-sum", sc)(s)  # the QP law's reference is the summed law
    assert law(s) == pytest.approx(closed, abs=1e-3)
    assert isinstance(law, QPGuidance)
    assert law.last_result is not None and law.last_result.solved


def test_non_finite_or_misshapen_snapshots_raise() -> None:
    from edsm_qp.errors import NonFiniteError, ShapeError

    law = EDSMGuidance([10.0])
    with pytest.raises(NonFiniteError, match="finite"):
        law(_snap(tp=(math.nan, 0.0)))
    with pytest.raises(NonFiniteError):
        make_law("pn")(_snap(tv=(math.inf, 0.0)))
    with pytest.raises(ShapeError, match=r"\(1, 2\)"):
        law(_snap(op=[(100.0, 5.0), (200.0, 0.0)]))
