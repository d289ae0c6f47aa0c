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
    for w, s, mc in ((0.0, 0.0, 0.12), (0.2, 0.0, 0.10), (2.1, 0.02, -0.01), (1.9, 0.02, 0.03)):
        rows.append({"kind": "multirotor", "status": "ok", "method": "edsm", "wind_max": w,
                     "noise_p": s, "collisions": int(mc < 0), "min_clearance": mc})
    rows.append({"kind": "ds", "status": "ok", "method": "edsm", "collisions": 5})
    cells = disturbance_cells(rows)
    assert cells[("edsm", 0.0, 0.0)] == {"flights": 2, "collisions": 0, "worst": 0.10}
    assert cells[("edsm", 2.0, 0.02)] == {"flights": 2, "collisions": 1, "worst": -0.01}
    blocks, figs = disturbance_section(rows, tmp_path)
    assert len(blocks) == 2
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
