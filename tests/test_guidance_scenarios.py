"""Guidance scenarios: built-in files, dict round trip, errors naming the bad field."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from edsm_qp.errors import ScenarioError
from edsm_qp.guidance import GuidanceScenario, list_scenarios, load_scenario, scenario_dir

MINIMAL = {
    "uav": {"position": [0, 0], "speed": 30},
    "target": {"position": [500, 0]},
    "obstacles": [{"position": [250, 2], "radius": 10}],
}


def test_builtin_scenarios_are_listed_and_described() -> None:
    names = list_scenarios()
    assert {"paper-case1", "paper-case2", "alpha-sweep", "tau-sweep"} <= set(names)
    for name in names:
        sc = load_scenario(name)
        assert sc.name == name
        assert sc.description and "\n" not in sc.description
        assert "ours" in sc.notes.lower()  # the paper's tables are lost: values labelled ours
    case1 = load_scenario("paper-case1")
    assert len(case1.obstacles) == 5 and {o.radius for o in case1.obstacles} == {10.0}
    assert all(o.speed > 0 for o in case1.obstacles)
    assert case1.target.turn_rate == 0 and case1.target.weave_amplitude == 0
    case2 = load_scenario("paper-case2")
    assert case2.obstacles == case1.obstacles and case2.target.weave_amplitude > 0
    for name, par in (("alpha-sweep", "alpha"), ("tau-sweep", "tau")):
        sc = load_scenario(name)
        assert sc.sweep is not None and sc.sweep.parameter == par and len(sc.sweep.values) >= 3
        assert len(sc.obstacles) == 1 and sc.obstacles[0].speed == 0 and sc.target.speed == 0


def test_load_by_path_and_dict_round_trip(tmp_path: Path) -> None:
    by_path = load_scenario(scenario_dir() / "paper-case2.toml")
    assert by_path == load_scenario("paper-case2")
    again = GuidanceScenario.from_dict(by_path.to_dict())
    assert again.to_dict() == by_path.to_dict()
    assert again.target.weave_period == pytest.approx(by_path.target.weave_period)
    assert math.isclose(again.uav.heading, by_path.uav.heading, abs_tol=1e-15)
    f = tmp_path / "mine.toml"
    f.write_text('[uav]\nposition = [0, 0]\nspeed = 25\n[target]\nposition = [100, 10]\n')
    sc = load_scenario(f)
    assert sc.name == "mine" and sc.obstacles == () and sc.uav.speed == 25


def test_with_guidance_and_with_simulation_validate() -> None:
    sc = GuidanceScenario.from_dict(MINIMAL)
    assert sc.with_guidance(tau=2.0).guidance["tau"] == 2.0
    assert sc.with_simulation(t_max=5.0).simulation.t_max == 5.0
    with pytest.raises(ScenarioError, match="guidance.tau"):
        sc.with_guidance(tau=-1.0)
    with pytest.raises(ScenarioError, match="simulation.substeps"):
        sc.with_simulation(substeps=0)


@pytest.mark.parametrize("patch, field", [
    ({"uav": {"position": [0, 0]}}, r"uav\.speed is missing"),
    ({"uav": {"position": [0, float("nan")], "speed": 30}}, r"uav\.position\[1\]"),
    ({"uav": {"position": [0, 0], "speed": 30, "velocity": 3}}, r"uav: unknown field.*velocity"),
    ({"target": {"position": [1, 2, 3]}}, r"target\.position must be a pair"),
    ({"target": {"position": [1, 2], "speed": float("inf")}}, r"target\.speed must be finite"),
    ({"target": {"position": [1, 2], "weave_amplitude_deg": 10}}, r"target\.weave_period"),
    ({"obstacles": [{"position": [1, 2], "radius": -1}]}, r"obstacles\[0\]\.radius must be >"),
    ({"obstacles": [{"position": [1, 2], "radius": 1}, {"position": [1, 2]}]},
     r"obstacles\[1\]\.radius is missing"),
    ({"obstacles": {"position": [1, 2]}}, r"obstacles must be a list"),
    ({"guidance": {"tua": 1.0}}, r"guidance: unknown field.*tua"),
    ({"guidance": {"tau": float("nan")}}, r"guidance\.tau must be finite"),
    ({"guidance": {"m": 1.5}}, r"guidance\.m must be an integer"),
    ({"guidance": {"xi_form": "tanh"}}, r"guidance\.xi_form must be one of"),
    ({"simulation": {"control_rate": 0}}, r"simulation\.control_rate must be > 0"),
    ({"sweep": {"parameter": "rho", "values": [1]}}, r"sweep\.parameter"),
    ({"sweep": {"parameter": "tau", "values": []}}, r"sweep\.values"),
    ({"sweep": {"parameter": "tau", "values": [1], "law": "magic"}}, r"sweep\.law"),
    ({"colour": "red"}, r"scenario: unknown field.*colour"),
    ({"kind": "ds"}, r"scenario\.kind must be 'uav'"),
])
def test_bad_scenario_dicts_name_the_field(patch: dict, field: str) -> None:
    with pytest.raises(ScenarioError, match=field):
        GuidanceScenario.from_dict({**MINIMAL, **patch})


def test_bad_files_raise_scenario_error(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError, match="unknown guidance scenario 'nope'"):
        load_scenario("nope")
    bad = tmp_path / "bad.toml"
    bad.write_text("[uav\nposition = 1\n")
    with pytest.raises(ScenarioError, match="not valid TOML"):
        load_scenario(bad)
    nan = tmp_path / "nan.toml"
    nan.write_text('[uav]\nposition = [0, 0]\nspeed = nan\n[target]\nposition = [1, 1]\n')
    with pytest.raises(ScenarioError, match=r"nan\.toml: uav\.speed must be finite"):
        load_scenario(nan)
    with pytest.raises(ScenarioError, match="cannot read"):
        load_scenario(tmp_path / "missing.toml")


def test_scenarios_and_results_pickle_and_hash() -> None:
    import pickle

    from edsm_qp.guidance import simulate

    sc = load_scenario("alpha-sweep").with_simulation(t_max=0.5)
    assert pickle.loads(pickle.dumps(sc)) == sc and hash(sc) == hash(load_scenario(
        "alpha-sweep").with_simulation(t_max=0.5))
    with pytest.raises(TypeError):
        sc.guidance["tau"] = 3.0  # type: ignore[index]
    res = pickle.loads(pickle.dumps(simulate(sc, "pn+edsm")))
    assert res.metrics.stop_reason == "time_limit" and res.scenario == sc
