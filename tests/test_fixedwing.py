"""The JSBSim fixed-wing loop (edsm_qp.sim.fixedwing, .autopilot) and the ``fixedwing`` kind.

Flights are short (a few seconds of simulated time, JSBSim at 100 Hz); the seeded study of 20
seeds per case is run by ``edsm-qp compare --scenario fixedwing-case1 --scenario
fixedwing-case2 --seeds 20`` (numbers in docs/tutorials_fixedwing.rst), not here.
"""

from __future__ import annotations

import dataclasses
import math
import subprocess
import sys
from types import SimpleNamespace

import numpy as np
import pytest

from edsm_qp.compare.fixedwing import (
    builtin_fixedwing_scenarios,
    fixedwing_scenario_from_dict,
    run_fixedwing,
)
from edsm_qp.errors import EDSMError, InputError, NonFiniteError, ScenarioError
from edsm_qp.sim import (
    KinematicTarget,
    MovingSphere,
    TrimError,
    fixedwing_lag,
    fly_fixedwing,
    jsbsim_available,
)
from edsm_qp.sim.autopilot import STATED_LAG, AircraftState, Autopilot

needs_jsbsim = pytest.mark.skipif(not jsbsim_available(),
                                  reason="jsbsim is not installed (the sim extra)")

FAR = KinematicTarget((1e6, 0.0, 0.0), 1.0, 0.0)


def _state(**kw: float) -> AircraftState:
    base = dict(t=0.0, p=np.zeros(3), v=np.array([45.0, 0.0, 0.0]), phi=0.0, theta=0.05,
                psi=math.pi / 2, p_rate=0.0, q_rate=0.0, r_rate=0.0, alpha=0.05, beta=0.0,
                airspeed=45.0, nz=1.0)
    base.update(kw)
    return AircraftState(**base)  # type: ignore[arg-type]


# -- the autopilot (no JSBSim) ---------------------------------------------------------------
def test_lift_command_is_the_coordinated_turn() -> None:
    ap = Autopilot(45.0, 2.5, 3.8)
    phi, n = ap.lift_command((9.80665, 0.0), 0.0)  # a left turn at 1 g lateral
    assert phi == pytest.approx(-math.pi / 4)      # left wing down: negative bank
    assert n == pytest.approx(math.sqrt(2.0))
    phi, n = ap.lift_command((0.0, 0.0), 0.0)
    assert (phi, n) == (0.0, pytest.approx(1.0))
    _, n = ap.lift_command((0.0, 50.0), 0.0)       # clipped to the cap
    assert n == 2.5


def test_load_factor_cap_above_airframe_limit_raises() -> None:
    with pytest.raises(InputError, match="above the airframe's limit"):
        Autopilot(45.0, 4.0, 3.8)


def test_nan_in_measured_state_raises_own_error() -> None:
    ap = Autopilot(45.0, 2.5, 3.8)
    with pytest.raises(NonFiniteError, match="phi"):
        ap.update(_state(phi=math.nan), (0.0, 0.0), 0.01)
    with pytest.raises(NonFiniteError, match="p ="):
        ap.update(_state(p=np.array([0.0, math.inf, 0.0])), (0.0, 0.0), 0.01)


# -- the JSBSim loop --------------------------------------------------------------------------
@pytest.fixture(scope="module")
def steps() -> dict[str, object]:
    """Step responses of the achieved normal acceleration (lateral and vertical), 4 s each."""
    out: dict[str, object] = {}
    for axis, a in (("lateral", (5.0, 0.0)), ("vertical", (0.0, 3.0))):
        out[axis] = fly_fixedwing(lambda s, a=a: a, FAR, (), 4.0, stop_at_target=False)
    return out


@needs_jsbsim
@pytest.mark.parametrize("axis,i,step", [("lateral", 0, 5.0), ("vertical", 1, 3.0)])
def test_step_response_meets_stated_bandwidth(steps: dict[str, object], axis: str, i: int,
                                              step: float) -> None:
    fl = steps[axis]
    af = fl.a_flown[:, i]  # type: ignore[attr-defined]
    t = fl.t  # type: ignore[attr-defined]
    lag = (step * t[-1] - float(np.sum(af * np.diff(t)))) / step
    assert 0.05 < lag <= STATED_LAG
    # a first-order lag of STATED_LAG reaches 1 - e^-1 = 63 % at t = STATED_LAG: we are there
    k63 = int(np.argmax(af >= 0.63 * step))
    assert af[k63] >= 0.63 * step and t[k63] <= 1.5 * STATED_LAG
    # and settles: the last second within 15 % of the command, no runaway
    assert np.all(np.abs(af[-100:] - step) < 0.15 * step)
    assert fl.status == "timeout"  # type: ignore[attr-defined]


@needs_jsbsim
def test_fixedwing_lag_matches_the_flown_step() -> None:
    tau = fixedwing_lag(duration=2.0)
    assert 0.3 < tau <= STATED_LAG


@needs_jsbsim
def test_interception_of_a_close_target_and_clearance_record(tmp_path: object,
                                                              monkeypatch: object) -> None:
    import os

    from edsm_qp.guidance import make_law

    monkeypatch.chdir(tmp_path)  # type: ignore[attr-defined]

    tg = KinematicTarget((300.0, 40.0, 0.0), 5.0, math.pi / 2)
    obs = (MovingSphere((150.0, 80.0, 0.0), 10.0),)
    fl = fly_fixedwing(make_law("pn", N=4.0, n_max=1.0), tg, obs, 15.0)
    assert fl.status == "intercepted" and fl.intercept_time is not None
    assert fl.miss_distance <= 5.0
    d = np.linalg.norm(fl.p - np.array([150.0, 80.0, 0.0]), axis=1) - 10.0
    assert fl.min_clearance[0] <= d.min() + 1e-9  # every JSBSim step is checked
    assert fl.a_cmd.shape == fl.a_flown.shape == (len(fl.t) - 1, 2)
    assert os.listdir(".") == []  # JSBSim's own output file is redirected


@needs_jsbsim
def test_departure_is_a_status_not_an_exception() -> None:
    # a mis-signed roll loop rolls the aircraft over (the stall protection keeps a plain
    # pull from stalling: the cap at the stall speed)
    from edsm_qp.sim import AutopilotGains

    fl = fly_fixedwing(lambda s: (3.0, 0.0), FAR, (), 10.0, gains=AutopilotGains(k_p=-3.0),
                       stop_at_target=False)
    assert fl.status.startswith("departed: bank")
    assert fl.t[-1] < 10.0 and len(fl.a_flown) == len(fl.t) - 1
    pull = fly_fixedwing(lambda s: (0.0, 30.0), FAR, (), 6.0, speed=30.0, n_cap=3.8,
                         stop_at_target=False)
    assert pull.status == "timeout"  # flown at the stall-protected load factor, not stalled


def test_unknown_aircraft_and_bad_cap_raise_before_jsbsim() -> None:
    with pytest.raises(InputError, match="unknown aircraft 'x99'"):
        fly_fixedwing(lambda s: (0.0, 0.0), FAR, (), 1.0, aircraft="x99")
    with pytest.raises(InputError, match="limit load factor"):
        fly_fixedwing(lambda s: (0.0, 0.0), FAR, (), 1.0, n_cap=5.0)


@needs_jsbsim
def test_failed_trim_raises_trim_error() -> None:
    with pytest.raises(TrimError, match="could not trim"):
        fly_fixedwing(lambda s: (0.0, 0.0), FAR, (), 1.0, speed=150.0)
    assert issubclass(TrimError, EDSMError)


@needs_jsbsim
def test_nan_from_the_sensor_model_raises_own_error() -> None:
    def bad(s: AircraftState) -> AircraftState:
        return dataclasses.replace(s, nz=math.nan) if s.t > 0.05 else s

    with pytest.raises(NonFiniteError, match="nz"):
        fly_fixedwing(lambda s: (0.0, 0.0), FAR, (), 1.0, measure=bad)


# -- the scenario kind ------------------------------------------------------------------------
@needs_jsbsim
@pytest.mark.parametrize("name", ["fixedwing-case1", "fixedwing-case2"])
def test_short_flight_per_case(name: str) -> None:
    """One short flight per built-in (8 s of the nominal engagement, pn+edsm): the row is
    filled, the law used the measured state and the first sphere is passed clear."""
    scen = dataclasses.replace(builtin_fixedwing_scenarios()[name], t_final=8.0)
    row: dict[str, object] = {}
    tr = run_fixedwing(SimpleNamespace(scenario=scen, seed=0, method="pn+edsm", params=(),
                                       trace=True), row)
    assert row["collisions"] == 0 and float(row["min_clearance"]) > 0.0  # type: ignore[arg-type]
    assert 1.0 < float(row["peak_load_factor"]) < 3.8  # type: ignore[arg-type]
    assert row["calls"] == 800
    assert tr is not None and tr["kind"] == "fixedwing"


def test_scenario_bad_input() -> None:
    base = {"name": "x", "kind": "fixedwing", "target": {"position": [500.0, 0.0, 0.0]}}
    fixedwing_scenario_from_dict(base)
    with pytest.raises(ScenarioError, match="unknown aircraft 'zz'"):
        fixedwing_scenario_from_dict({**base, "aircraft": "zz"})
    with pytest.raises(ScenarioError, match="above the limit load factor"):
        fixedwing_scenario_from_dict({**base, "n_cap": 4.5})
    with pytest.raises(ScenarioError, match="target.position"):
        fixedwing_scenario_from_dict({**base, "target": {"position": [1.0, "a", 2.0]}})
    # a sweep's value is checked by building the law (no flight)
    case1 = builtin_fixedwing_scenarios()["fixedwing-case1"]
    assert case1.margin == pytest.approx(0.8 * 9.80665 / 1.0)
    assert case1.law_params("pn+edsm")["alpha"] == pytest.approx(case1.margin)
    case1.check_law("pn+edsm", {"alpha": 3.0})
    with pytest.raises(InputError, match="alpha"):
        case1.check_law("pn+edsm", {"alpha": -1.0})


def _bad_file(tmp_path: object, extra: str) -> str:
    from pathlib import Path

    p = Path(str(tmp_path)) / "bad.toml"
    p.write_text(f'kind = "fixedwing"\nname = "bad"\n{extra}\n'
                 '[target]\nposition = [1.0, 2.0, 3.0]\n', encoding="utf-8")
    return str(p)


@pytest.mark.parametrize("extra,message", [
    ("n_cap = 9.0", "limit load factor"),
    ('aircraft = "b52"', "unknown aircraft 'b52'"),
    pytest.param("speed = 150.0", "could not trim", marks=needs_jsbsim),
])
def test_cli_bad_scenario_is_one_line_and_exit_2(tmp_path: object, capsys: object,
                                                 extra: str, message: str) -> None:
    from edsm_qp.cli import main

    code = main(["compare", "--scenario", _bad_file(tmp_path, extra), "--out",
                 str(tmp_path) + "/o"])
    err = capsys.readouterr().err  # type: ignore[attr-defined]
    assert code == 2 and message in err and len(err.strip().splitlines()) == 1


@needs_jsbsim
def test_cli_failed_trim_exits_without_traceback(tmp_path: object) -> None:
    cmd = [sys.executable, "-c", "from edsm_qp.cli import main; raise SystemExit(main())",
           "compare", "--scenario", _bad_file(tmp_path, "speed = 150.0"), "--out",
           str(tmp_path) + "/o"]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert r.returncode == 2
    assert "Traceback" not in r.stderr and "could not trim" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    assert "trimmable" not in r.stdout  # JSBSim's own trim report is silenced


@needs_jsbsim
def test_default_compare_flies_both_cases_once_per_method() -> None:
    from edsm_qp.compare.runner import compare_tasks, default_scenarios

    fw = [s for s in default_scenarios() if getattr(s, "kind", "") == "fixedwing"]
    assert [s.name for s in fw] == ["fixedwing-case1", "fixedwing-case2"]
    tasks = compare_tasks(fw, seeds=2, multirotor_seeds=1)  # what the CLI does by default
    assert sorted((t.scenario_name, t.method, t.seed) for t in tasks) == sorted(
        (n, m, 0) for n in ("fixedwing-case1", "fixedwing-case2")
        for m in ("pn", "pn+edsm", "pn+edsm+qp", "pn+cbf-qp"))


def test_import_edsm_qp_does_not_import_jsbsim() -> None:
    code = ("import sys, edsm_qp, edsm_qp.sim, edsm_qp.compare.fixedwing; "
            "print('jsbsim' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120)
    assert out.stdout.strip() == "False", out.stderr
