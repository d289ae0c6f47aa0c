"""The multirotor under wind, noise and latency, and the derived margin (edsm_qp.sim.margin).

Margin and validation tests need no rotorpy; the flights are skipped without it.  Seeds of this
file start at 2900 (issue 29), distinct from the other tests.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from edsm_qp.compare.multirotor import builtin_multirotor_scenarios, multirotor_scenario_from_dict
from edsm_qp.errors import InputError, ScenarioError
from edsm_qp.report.disturbances import disturbance_cells, disturbance_section
from edsm_qp.sim import VEHICLE_DRAG, VEHICLE_LAG, margin, rotorpy_available
from edsm_qp.sim.margin import lag_overshoot

needs_rotorpy = pytest.mark.skipif(
    not rotorpy_available(), reason='rotorpy is not installed (pip install "edsm_qp[sim]")'
)
SEED = 2900


def _overshoot_by_ode(k: float, tau: float) -> float:
    """The 1-D worst case integrated by scipy (independent of the closed form)."""
    from scipy.integrate import solve_ivp

    def f(t, y):
        return [y[1], y[2], (-k * y[1] - y[2]) / tau]

    def stops(t, y):  # the approach speed reaches zero: the deepest point
        return y[1]

    stops.terminal, stops.direction = True, 1.0
    sol = solve_ivp(f, [0.0, 20.0 / k + 40.0 * tau], [1.0 / k, -1.0, 0.0], events=stops,
                    rtol=1e-10, atol=1e-12)
    return max([0.0, -float(np.min(sol.y[0]))] + [-float(e[0]) for e in sol.y_events[0]])


# -- the margin formula --------------------------------------------------------------------------
@pytest.mark.parametrize(("k", "tau"), [(4.0, 0.155), (4.0, 0.165), (2.0, 0.3), (8.0, 0.05),
                                        (1.0, 0.2), (4.0, 0.05)])
def test_lag_overshoot_is_the_minimum_of_the_braking_loop(k, tau):
    assert lag_overshoot(k, tau) == pytest.approx(_overshoot_by_ode(k, tau), abs=2e-6)


def test_no_overshoot_when_the_braking_loop_does_not_oscillate():
    assert lag_overshoot(4.0, 1.0 / 16.0) == 0.0  # 4 k tau = 1
    assert lag_overshoot(4.0, 0.0) == 0.0


def test_margin_against_a_hand_computation():
    # k = 4 1/s, V = 2.5 m/s, tau = 0.15 s, dt = 0.01 s, L = 1, sigma 2 cm / 5 cm/s,
    # drag 0.25 1/s, wind 2 m/s
    m = margin(4.0, 2.5, 0.15, 0.01, latency=1, sigma_p=0.02, sigma_v=0.05, drag=0.25, wind=2.0)
    tau_e = 0.15 + 1.5 * 0.01  # = 0.165 s
    assert m.effective_lag == pytest.approx(0.165)
    # lag: 2.5 m/s x the overshoot per unit speed of the 1-D loop (scipy): 2.5 x 0.035496
    assert m.lag == pytest.approx(2.5 * _overshoot_by_ode(4.0, tau_e), rel=1e-5)
    assert m.lag == pytest.approx(0.08874, abs=1e-4)
    assert m.noise == pytest.approx(3 * (0.02 + 0.05 / 4))  # 0.0975 m
    assert m.wind == pytest.approx(0.25 * 2.0 * (0.165 + 0.25) / 4)  # 0.051875 m
    assert m.total == pytest.approx(m.lag + 0.0975 + 0.051875)
    # a rate limit J spreads the braking step k V over k V / J: half of it is extra lag
    r = margin(4.0, 2.5, 0.15, 0.01, rate_limit=100.0)
    assert r.effective_lag == pytest.approx(0.155 + 0.5 * 4.0 * 2.5 / 100.0)


def test_builtins_use_the_derived_margin():
    scens = builtin_multirotor_scenarios()
    assert {"quadrotor-forest-wind", "quadrotor-moving-noisy"} <= set(scens)
    noisy = scens["quadrotor-moving-noisy"]
    assert noisy.noise == (0.02, 0.05) and noisy.latency == 1
    parts = noisy.margin_parts
    assert parts.effective_lag == pytest.approx(0.15 + 1.5 * 0.01)
    assert parts.noise == pytest.approx(0.0975)
    assert noisy.margin == pytest.approx(parts.total)
    base = scens["quadrotor-moving"]
    assert base.margin < noisy.margin  # noise and latency cost clearance


# -- bad input ----------------------------------------------------------------------------------
def _base(**over):
    """A one-column scene to put one bad disturbance entry in."""
    return {"name": "gusty", "kind": "multirotor", "t_final": 4.0, "start": [-1.5, 0.0, 1.0],
            "goal": [1.5, 0.0, 1.0],
            "obstacles": [{"type": "column", "center": [0.0, 0.4], "radius": 0.2}]} | over


@pytest.mark.parametrize(
    ("over", "match"),
    [
        ({"winds": {"model": "constant"}}, r"unknown table 'winds' in the top level.*'wind'"),
        ({"sensor": {"sigma": 0.1}}, r"unknown key 'sigma' in \[sensor\]"),
        ({"sensor": {"sigma_p": -0.02}}, r"sensor.sigma_p must be a number >= 0.*-0.02"),
        ({"sensor": {"sigma_v": [0.1, 0.1]}}, r"sensor.sigma_v .* list of 3.*\[0.1, 0.1\]"),
        ({"sensor": {"sigma_v": float("nan")}}, r"sensor.sigma_v"),
        ({"sensor": {"latency": 1.5}}, r"sensor.latency must be an integer >= 0.*1.5"),
        ({"sensor": {"latency": -1}}, r"sensor.latency must be an integer >= 0.*-1"),
        ({"sensor": {"latency": True}}, r"sensor.latency"),
        ({"wind": {"model": "hurricane"}}, r"wind.model must be one of .*'hurricane'"),
        ({"wind": {"model": "constant", "sigma": [1, 1, 1]}},
         r"unknown key 'sigma' in wind \(model 'constant'\)"),
        ({"wind": {"model": "dryden", "sigma": [1, -1, 1]}}, r"wind.sigma .*>= 0.*\[1, -1, 1\]"),
        ({"wind": {"model": "dryden", "altitude": 0}}, r"wind.altitude must be .* > 0.*0"),
        ({"wind": {"model": "sinusoid", "frequency": [1, 1]}}, r"wind.frequency"),
        ({"wind": "strong"}, r"wind must be a table.*'strong'"),
        ({"vehicle": "x500"}, r"vehicle must be one of crazyflie, hummingbird, got 'x500'"),
        ({"rate_limit": 0}, r"rate_limit must be a finite number > 0, got 0"),
        ({"barrier": {"brake": 3.0}}, r"unknown key 'brake' in \[barrier\]"),
        ({"barrier": {"speed": -1.0}}, r"barrier.speed must be a finite number > 0.*-1.0"),
        ({"barrier": {"z": -1.0}}, r"z must be a finite number >= 0.*-1.0"),
        ({"filter": {"gama": 1.0}}, r"unknown key 'gama' in \[filter\]"),
        ({"obstacles": [{"type": "sphere", "center": [0, 1, 1], "radius": 0.3, "speed": 1}]},
         r"unknown key 'speed' in \[obstacles\[0\] \(sphere\)\]"),
    ],
)
def test_bad_disturbances_are_rejected_naming_key_and_value(over, match):
    with pytest.raises(ScenarioError, match=match):
        multirotor_scenario_from_dict(_base(**over))


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"latency": -1}, "latency"), ({"latency": 0.5}, "latency"),
        ({"sigma_p": -0.1}, "sigma_p"), ({"sigma_v": math.inf}, "sigma_v"),
        ({"wind": -1.0}, "wind"), ({"rate_limit": 0.0}, "rate_limit"), ({"z": -3.0}, "z"),
    ],
)
def test_margin_rejects_bad_input(kwargs, match):
    with pytest.raises(InputError, match=match):
        margin(4.0, 2.0, 0.15, 0.01, **kwargs)


def test_good_disturbance_tables_load():
    scen = multirotor_scenario_from_dict(_base(
        wind={"model": "sinusoid", "amplitude": [1, 0, 0], "frequency": [0.5, 0, 0]},
        sensor={"sigma_p": [0.01, 0.02, 0.0], "sigma_v": 0.05, "latency": 2},
        vehicle="hummingbird", rate_limit=200.0))
    assert scen.noise == (0.02, 0.05) and scen.latency == 2 and scen.rate_limit == 200.0
    assert scen.wind is not None and scen.wind["model"] == "sinusoid"
    assert scen.margin_parts.wind == pytest.approx(
        VEHICLE_DRAG["hummingbird"] * 1.0 * (scen.margin_parts.effective_lag + 1.0) / 1.0)


# -- the heat map's cells ------------------
def test_disturbance_cells_and_section(tmp_path):
    rows = []
    for w, s, mc, a in ((0.0, 0.0, 0.12, 0.09), (0.2, 0.0, 0.10, 0.09), (2.1, 0.02, -0.01, 0.2),
                        (1.9, 0.02, 0.03, 0.21), (2.2, 0.02, -0.04, 0.0)):
        rows.append({"kind": "multirotor", "status": "ok", "method": "edsm", "wind_max": w,
                     "noise_p": s, "collisions": int(mc < 0), "min_clearance": mc, "margin": a,
                     "bound": 3.0 if w > 1 else 0.0})
    rows.append({"kind": "ds", "status": "ok", "method": "edsm", "collisions": 5})
    cells = disturbance_cells(rows)
    assert cells[("edsm", 0.0, 0.0)] == {"flights": 2, "collisions": 0, "worst": 0.10,
                                         "margin": (0.09, 0.09)}
    assert cells[("edsm", 2.0, 0.02)] == {"flights": 2, "collisions": 1, "worst": -0.01,
                                          "margin": (0.2, 0.21)}
    # the margin-0 flight (ideal-model inflation) is a row of its own
    assert cells[("edsm (α = 0)", 2.0, 0.02)] == {"flights": 1, "collisions": 1,
                                                  "worst": -0.04, "margin": (0.0, 0.0)}
    assert set(disturbance_cells(rows, wind="bound")) == {
        ("edsm", 0.0, 0.0), ("edsm", 3.0, 0.02), ("edsm (α = 0)", 3.0, 0.02)}
    blocks, figs = disturbance_section(rows, tmp_path)
    assert len(blocks) == 2
    assert blocks[1].header[-1] == "margin α [m]"
    if figs:
        assert figs[0].read_bytes()[:4] == b"\x89PNG"
    assert disturbance_section(rows[:2], tmp_path) == ([], [])  # one cell: no section


# -- flights ------------------
@needs_rotorpy
def test_vehicle_constants_are_the_measured_ones():
    from edsm_qp.sim import acceleration_lag, drag_rate, vehicle_params

    assert acceleration_lag(3.0, 0.3, "hummingbird") == pytest.approx(
        VEHICLE_LAG["hummingbird"], abs=0.005)
    for v in ("crazyflie", "hummingbird"):
        assert drag_rate(vehicle_params(v)) == pytest.approx(VEHICLE_DRAG[v], rel=1e-3)


def _hover(x, t):
    return np.concatenate([x[3:], -2.0 * x[:3] - 2.0 * x[3:]])


@needs_rotorpy
def test_the_same_seed_flies_the_same_gusts_and_noise():
    from edsm_qp.sim import fly, make_wind

    wind = {"model": "dryden", "mean": [0.5, 0.0, 0.0], "sigma": [40.0, 40.0, 10.0]}
    np.random.seed(SEED)  # noqa: NPY002 -- the global state rotorpy's gusts must not touch
    before = np.random.get_state()[1].copy()  # noqa: NPY002
    gust = make_wind(wind, 0.01, SEED)
    for _ in range(5):
        gust.update(0.0, np.zeros(3))
    after = np.random.get_state()[1]  # noqa: NPY002
    assert np.array_equal(after, before)  # the caller's random state is untouched
    a, b, c = (fly(_hover, np.zeros(3), 0.3, wind=wind, noise=(0.02, 0.05), seed=s)
               for s in (SEED, SEED, SEED + 1))
    assert np.array_equal(a.p, b.p) and np.array_equal(a.wind, b.wind)
    assert np.array_equal(a.measured, b.measured)
    assert not np.array_equal(a.wind, c.wind) and not np.array_equal(a.measured, c.measured)
    assert np.all(np.linalg.norm(a.wind - [0.5, 0.0, 0.0], axis=1) > 0)  # gusts on the mean
    noise = a.measured[:, :3] - a.p[:-1]
    assert 0.005 < float(np.std(noise)) < 0.04  # sigma_p = 2 cm


@needs_rotorpy
def test_latency_hands_the_method_an_old_measurement():
    from edsm_qp.sim import fly

    seen = []

    def record(x, t):
        seen.append((t, x.copy()))
        return np.concatenate([x[3:], [1.0, 0.0, 0.0]])

    fl = fly(record, np.zeros(3), 0.1, latency=2)
    truth = np.concatenate([fl.p, fl.v], axis=1)
    for k, (t, x) in enumerate(seen):
        j = max(k - 2, 0)
        assert t == pytest.approx(j * 0.01)
        assert np.array_equal(x, truth[j])


@needs_rotorpy
def test_constant_and_sinusoid_wind_are_rotorpys():
    from rotorpy.wind.default_winds import ConstantWind

    from edsm_qp.sim import make_wind

    w = make_wind({"model": "constant", "mean": [1.0, 2.0, 0.0]}, 0.01)
    assert isinstance(w, ConstantWind) and np.allclose(w.update(0.0, np.zeros(3)), [1, 2, 0])
    s = make_wind({"model": "sinusoid", "amplitude": [1.0, 0, 0], "frequency": [0.5, 0, 0],
                   "mean": [0.0, 1.0, 0.0]}, 0.01)
    assert np.allclose(s.update(0.5, np.zeros(3)), [1.0, 1.0, 0.0])
    assert make_wind({"model": "none"}, 0.01) is None


@needs_rotorpy
def test_dryden_std_is_the_spread_of_the_gusts():
    from edsm_qp.sim.disturbances import dryden_std, make_wind

    ends = []
    for s in range(SEED, SEED + 100):
        w = make_wind({"model": "dryden", "sigma": [1.0, 1.0, 1.0]}, 0.01, s)
        for _ in range(199):
            w.update(0.0, np.zeros(3))
        ends.append(w.update(0.0, np.zeros(3)))
    want = dryden_std([1.0, 1.0, 1.0], 2.0, 0.01, 2.0)
    assert np.std(ends, axis=0) == pytest.approx(want, rel=0.25)


@needs_rotorpy
@pytest.mark.parametrize("name", ["quadrotor-forest-wind", "quadrotor-moving-noisy"])
def test_one_disturbed_flight_per_new_scene_is_safe(name):
    from edsm_qp.compare.runner import Task, run_task

    scen = builtin_multirotor_scenarios()[name]
    row, _ = run_task(Task(0, "edsm+qp", scen, seed=3))
    assert row["status"] == "ok", row["status"]
    assert row["collisions"] == 0 and row["min_clearance"] > 0.0
    assert row["converged"] == 1.0
    assert row["margin"] == pytest.approx(scen.margin)
    if name.endswith("wind"):
        assert 0.3 < row["wind_max"] <= 3.0
    else:
        assert (row["noise_p"], row["noise_v"], row["latency"]) == (0.02, 0.05, 1)


@needs_rotorpy
def test_rate_limit_bounds_the_change_of_the_command():
    from edsm_qp.sim import fly

    def jumpy(x, t):  # flips between +-5 m/s^2 every period
        return np.concatenate([x[3:], [5.0 if round(t / 0.01) % 2 else -5.0, 0.0, 0.0]])

    J = 50.0
    fl = fly(jumpy, np.zeros(3), 0.1, rate_limit=J)
    steps = np.linalg.norm(np.diff(np.vstack([np.zeros(3), fl.a_cmd]), axis=0), axis=1)
    assert np.all(steps <= J * 0.01 + 1e-12) and steps.max() == pytest.approx(J * 0.01)
    with pytest.raises(InputError, match="rate_limit"):
        fly(jumpy, np.zeros(3), 0.1, rate_limit=-1.0)
    with pytest.raises(InputError, match="latency"):
        fly(jumpy, np.zeros(3), 0.1, latency=-1)
    with pytest.raises(InputError, match="sigma_p"):
        fly(jumpy, np.zeros(3), 0.1, noise=(-0.1, 0.0))


# -- integral action on the nominal field (edsm_qp.sim.nominal) ---------------------------------
from hypothesis import given  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from edsm_qp import SecondOrderSystem  # noqa: E402
from edsm_qp.errors import ShapeError  # noqa: E402
from edsm_qp.sim import IntegralPD, integral_gain_bound  # noqa: E402

ISEED = SEED + 50  # the integral-action tests' seeds


@pytest.mark.parametrize("case", range(12))
def test_integral_gain_bound_is_where_the_lagged_loop_turns_unstable(case):
    rng = np.random.default_rng(ISEED + case)
    kp, kd, tau = rng.uniform(0.5, 4.0), rng.uniform(1.0, 5.0), rng.uniform(0.0, 0.3)
    top = integral_gain_bound(kp, kd, tau)
    assert top == pytest.approx(max(kd - tau * kp, 0.0) * kp)
    if top == 0.0:
        return
    for ki, stable in ((0.97 * top, True), (1.03 * top, False)):  # numpy's roots, independent
        roots = np.roots([tau, 1.0, kd, kp, ki]) if tau > 0 else np.roots([1.0, kd, kp, ki])
        assert bool(np.all(roots.real < 0)) is stable


_states = st.lists(st.tuples(st.floats(-2.0, 2.0), st.floats(-2.0, 2.0), st.floats(-2.0, 2.0),
                             st.floats(0.0, 0.2)), min_size=1, max_size=40)


@given(steps=_states, ki=st.floats(0.1, 5.0), limit=st.floats(0.05, 3.0),
       radius=st.floats(0.05, 3.0))
def test_integral_is_clamped_gated_and_stepped_once_per_time(steps, ki, limit, radius):
    goal = np.array([0.3, -0.2, 1.0])
    f = IntegralPD(3, 2.0, 3.0, ki, goal, limit=limit, radius=radius)
    pd = SecondOrderSystem(3, kp=2.0, kd=3.0, goal=goal)
    t = 0.0
    for i, (a, b, c, dt) in enumerate(steps):
        x = np.array([a, b, c, 0.1 * a, -0.2 * b, 0.0])
        before = f.integral
        t_prev, t = t, t + dt
        out = f(x, t)
        e = x[:3] - goal
        # clamp: |ki I| <= limit, always
        assert float(np.linalg.norm(f.bias)) <= limit * (1 + 1e-12)
        # gate and once per time: I moves only for a later time within the radius
        if i == 0 or dt == 0.0 or float(np.linalg.norm(e)) > radius:
            assert np.array_equal(f.integral, before)
        else:
            want = before + e * (t - t_prev)
            n = ki * float(np.linalg.norm(want))
            assert np.allclose(f.integral, want * (min(1.0, limit / n) if n > 0 else 1.0))
        # the field is the PD attractor plus the integral term, velocity upper part untouched
        assert np.allclose(out, pd(x, t) + np.concatenate([np.zeros(3), f.bias]))
        assert np.array_equal(out[:3], x[3:])
        assert np.allclose(f.control(x), out[3:])  # the input, stepping nothing
        # calling again at the same time changes nothing
        assert np.array_equal(f(x, t), out)
    f.reset()
    assert not np.any(f.integral)


def _lagged_double_integrator(f, delta, tau=0.15, dt=0.01, t_final=30.0):
    """The 1-axis loop v' = a_flown - delta, a_flown' = (a_cmd - a_flown) / tau (Euler)."""
    p, v, af = np.zeros(3), np.zeros(3), np.zeros(3)
    for k in range(int(t_final / dt)):
        a = f(np.concatenate([p, v]), k * dt)[3:]
        af = af + (a - af) * dt / tau
        v = v + (af - delta) * dt
        p = p + v * dt
    return p


@pytest.mark.parametrize(("limit", "rest"), [(None, "pd"), (1.0, "zero"), (0.2, "clamped")])
def test_steady_disturbance_rests_where_the_closed_form_says(limit, rest):
    # a constant acceleration disturbance -delta (rotor drag in a steady wind): PD rests at
    # -delta / kp; the integral removes it while |delta| <= limit, else rests at
    # -(|delta| - limit) / kp along it
    delta = np.array([0.0, 0.5, 0.0])
    kp, kd, ki = 2.0, 3.0, 1.5
    f = (SecondOrderSystem(3, kp=kp, kd=kd, goal=np.zeros(3)) if limit is None
         else IntegralPD(3, kp, kd, ki, np.zeros(3), limit=limit, radius=1.0))
    p = _lagged_double_integrator(f, delta)
    want = {"pd": -delta / kp, "zero": np.zeros(3),
            "clamped": -delta * (1 - 0.2 / 0.5) / kp}[rest]
    assert p == pytest.approx(want, abs=2e-3)


def test_integral_pd_rejects_bad_input():
    for kw, match in (({"ki": 0.0}, "ki"), ({"ki": -1.0}, "ki"), ({"limit": 0.0}, "limit"),
                      ({"radius": math.nan}, "radius")):
        args = {"ki": 1.0} | kw
        with pytest.raises(InputError, match=match):
            IntegralPD(3, 2.0, 3.0, args.pop("ki"), np.zeros(3), **args)
    f = IntegralPD(3, 2.0, 3.0, 1.0, np.zeros(3))
    with pytest.raises(ShapeError, match="one state of shape"):
        f(np.zeros((2, 6)), 0.0)
    f(np.zeros(6), 1.0)
    with pytest.raises(InputError, match="t must not decrease"):
        f(np.zeros(6), 0.5)
    with pytest.raises(InputError, match="t"):
        f(np.zeros(6), math.inf)
    with pytest.raises(InputError):  # NonFiniteError is an InputError
        f(np.full(6, math.nan), 2.0)
    assert not np.any(f.integral)  # the bad calls stepped nothing
    with pytest.raises(InputError, match="tau"):
        integral_gain_bound(2.0, 3.0, -0.1)


def test_scenarios_take_the_integral_gain_below_its_bound():
    scen = multirotor_scenario_from_dict(_base(system={"kp": 2.0, "kd": 3.0, "ki": 1.0,
                                                       "integral_limit": 0.8}))
    a, b = scen.realize(0).system, scen.realize(0).system
    assert isinstance(a, IntegralPD) and a is not b  # one per flight
    assert (a.ki, a.limit, a.radius) == (1.0, 0.8, 0.5)
    assert type(multirotor_scenario_from_dict(_base()).realize(0).system) is (
        SecondOrderSystem)  # ki absent: the PD attractor, as before
    top = integral_gain_bound(2.0, 3.0, VEHICLE_LAG["crazyflie"] + 0.5 * 0.01)  # 5.38 1/s^3
    with pytest.raises(ScenarioError, match=r"system.ki must be below 5.38.*got 6.0"):
        multirotor_scenario_from_dict(_base(system={"kp": 2.0, "kd": 3.0, "ki": 6.0}))
    assert top == pytest.approx(5.38, abs=0.01)
    with pytest.raises(ScenarioError, match=r"ki must be a finite number >= 0.*-1"):
        multirotor_scenario_from_dict(_base(system={"ki": -1.0}))
    with pytest.raises(ScenarioError, match=r"system.integral_radius must be a finite number"):
        multirotor_scenario_from_dict(_base(system={"ki": 1.0, "integral_radius": 0}))
    with pytest.raises(ScenarioError, match=r"unknown key 'ki_limit' in \[system\]"):
        multirotor_scenario_from_dict(_base(system={"ki_limit": 1.0}))


@needs_rotorpy
def test_integral_action_removes_the_crosswind_bias_of_the_flown_vehicle():
    # hovering at the goal in a steady 2 m/s crosswind: the PD attractor is pushed c w / kp
    # off (c the Crazyflie's drag rate, 0.244 m with kp = 2), more than the 0.15 m goal_tol;
    # with the integral it comes back
    from edsm_qp.sim import fly

    goal = np.array([0.0, 0.0, 1.0])
    wind = {"model": "constant", "mean": [0.0, 2.0, 0.0]}
    pd = SecondOrderSystem(3, kp=2.0, kd=3.0, goal=goal)
    pid = IntegralPD(3, 2.0, 3.0, 2.0, goal, limit=1.0, radius=0.5)
    off = [float(np.linalg.norm(fly(f, goal, 4.0, wind=wind, seed=ISEED).p[-1] - goal))
           for f in (pd, pid)]
    assert off[0] == pytest.approx(VEHICLE_DRAG["crazyflie"] * 2.0 / 2.0, rel=0.12)
    assert off[0] > 0.15 and off[1] < 0.05


@needs_rotorpy
def test_the_study_grid_flies_the_wind_bound_and_margins_it_is_labelled_with(tmp_path):
    # benchmarks/study_multirotor.py writes the heat map's scenarios; their wind bound
    # (edsm_qp.sim.disturbances.wind_speed_bound) is the cell's label, margin 0 or derived
    import importlib.util
    from pathlib import Path

    from edsm_qp.compare.multirotor import load_multirotor_scenario
    from edsm_qp.sim.disturbances import wind_speed_bound

    path = Path(__file__).resolve().parents[1] / "benchmarks" / "study_multirotor.py"
    spec = importlib.util.spec_from_file_location("study_multirotor", path)
    study = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(study)
    made = study.grid_scenarios(tmp_path)
    sizes = [study.GRID_WIDER.get(m, (study.GRID_WINDS, study.GRID_SIGMAS))
             for m in study.GRID_MARGINS]
    assert len(made) == sum(len(w) * len(s) for w, s in sizes)
    for p, cell in made:
        scen = load_multirotor_scenario(p)
        bound = wind_speed_bound(scen.wind, dt=scen.dt, duration=scen.t_final) if scen.wind else 0
        assert bound == pytest.approx(cell["wind"], rel=1e-3)
        assert scen.noise == pytest.approx((cell["sigma_p"], 2.5 * cell["sigma_p"]))
        want = scen.margin_parts.total if cell["margin"] == "auto" else float(cell["margin"])
        assert scen.margin == pytest.approx(want)
    for p, cell in study.crosswind_scenarios(tmp_path):
        scen = load_multirotor_scenario(p)
        assert float(scen.system.get("ki", 0.0)) == cell["ki"]
        assert scen.wind == {"model": "constant", "mean": pytest.approx([0, cell["wind"], 0])}
