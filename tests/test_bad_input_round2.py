"""The second bad-input round (issue #25), table-driven: the Python API.

Every row is ``(id, call, error class, text)``: the call must raise exactly ``error class``
(from :mod:`edsm_qp.errors`), with warnings turned into errors, and its message must name the
bad value (``text``).  The surfaces: the integrators (step counts, NaN batches), EDSM / DSM
constructor arguments that used to be accepted and ignored, obstacle geometry outside the
float range, ``find_spurious_equilibria``, ``clutter_scene``, DS scenario dictionaries and
files (limits on counts and steps, ``goal_tol``, ``[random] kind``, ``expanded`` on a
first-order system, over-long TOML integers), guidance simulation settings (control rate and
step counts), the DS method parameters of a sweep and the run-count guards.  The command line
is in ``tests/test_bad_input_round2_cli.py``.

Guidance laws, ``engagement()``, ``body_terms()``, ``UAVSafetyFilter``, ``fly()`` and the
multirotor scenario options are not covered here (other work on issue #25).
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from support.ds_dicts import ds_dict

from edsm_qp import (
    DSM,
    EDSM,
    EDSMError,
    Ellipsoid,
    HalfSpace,
    InputError,
    LinearAttractor,
    NonFiniteError,
    SafetyFilter,
    ScenarioError,
    ShapeError,
    Sphere,
    clutter_scene,
    find_spurious_equilibria,
    power,
    simulate_ivp,
    simulate_rk4,
    simulate_rk4_batch,
)
from edsm_qp._validate import MAX_STEPS, step_count
from edsm_qp.compare.methods import build_ds_step
from edsm_qp.compare.runner import compare_tasks, resolve_scenario, sweep_tasks
from edsm_qp.compare.scenarios import ds_scenario_from_dict, load_ds_scenario
from edsm_qp.guidance.scenarios import GuidanceScenario, load_scenario
from edsm_qp.guidance.simulation import run_sweep

pytestmark = pytest.mark.filterwarnings("error")

LA = LinearAttractor([0.0, 0.0])
OBS = [Sphere([2.0, 0.0], 1.0)]
X = [-1.0, 0.2]


_ds = ds_dict


def _ds2(**over: Any) -> dict[str, Any]:
    """A second-order DS scenario (state [p; v], expanded balls allowed)."""
    d = _ds(dim=4, system={"type": "second-order", "dim_p": 2},
            obstacles=[{"type": "expanded", "center": [2.0, 0.0], "radius": 0.5}],
            x0=[[-2.0, 0.1, 0.0, 0.0]])
    d.update(over)
    return d


def _random(**rnd: Any) -> dict[str, Any]:
    r = {"n_obstacles": 1, "n_starts": 1}
    r.update(rnd)
    return _ds(x0=[], obstacles=[], random=r)


_DS = ds_scenario_from_dict(_ds())
_REAL = _DS.realize(0)
_RANDOM_DS = ds_scenario_from_dict(_random())
_BIASED = ds_scenario_from_dict(_ds(modulation={"free": "biased", "beta": 1.0}))


def _guidance() -> GuidanceScenario:
    return load_scenario("paper-case1")


def _gs(**sim: Any) -> GuidanceScenario:
    return _guidance().with_simulation(**sim)


def _gs_dict(**sim: Any) -> GuidanceScenario:
    d = _guidance().to_dict()
    d["simulation"] = dict(d["simulation"], **sim)
    return GuidanceScenario.from_dict(d, name="t")


def _nan_field(x: Any, t: float) -> np.ndarray:
    return np.full(np.shape(x), np.nan)


def _inf_field(x: Any, t: float) -> np.ndarray:
    return np.full(np.shape(x), np.inf)


Case = tuple[str, Callable[[], Any], type[EDSMError], str]
CASES: list[Case] = []


def add(name: str, fn: Callable[[], Any], exc: type[EDSMError], text: str) -> None:
    CASES.append((name, fn, exc, text))


# Bad scalars for a number that must be finite and > 0, with the text the message names.
BAD_POSITIVE: list[tuple[str, Any, str]] = [
    ("str", "a", "'a'"), ("none", None, "None"), ("nan", np.nan, "nan"), ("inf", np.inf, "inf"),
    ("negative", -1.0, "-1.0"), ("zero", 0.0, "0.0"), ("complex", 1j, "1j"),
    ("bool", True, "True"), ("list", [1.0, 2.0], "[1.0, 2.0]"),
]

# --- 1. the integrators ---------------------------------------------------------------------
# step counts that cannot fit in memory or time: refused up front (were a MemoryError /
# ValueError, or an endless loop for the batch integrator)
STEPS = [("dt_1e-12", 1.0, 1e-12, "1e-12 s"), ("dt_1e-300", 1.0, 1e-300, "1e-300 s"),
         ("t_1e300", 1e300, 1.0, "1e+300 s"), ("t_1e8", 1e8, 1.0, "1e+08 s"),
         ("t_1e308_dt_1e-308", 1e308, 1e-308, "1e+308 s"), ("dt_1e-8", 1.0, 1e-8, "1e-08 s")]
for tag, T, h, text in STEPS:
    add(f"rk4.steps_{tag}", lambda T=T, h=h: simulate_rk4(LA, X, T, h), InputError, text)
    add(f"rk4_batch.steps_{tag}", lambda T=T, h=h: simulate_rk4_batch(LA, [X], T, h),
        InputError, text)
    add(f"rk4_held.steps_{tag}",
        lambda T=T, h=h: simulate_rk4(LA, X, T, h, control_dt=2 * h), InputError, text)
add("rk4_batch.stored_numbers", lambda: simulate_rk4_batch(LA, np.zeros((100_000, 2)) + 1.0,
                                                           1e5, 0.1), InputError,
    "stored numbers")
for tag, v, text in BAD_POSITIVE:
    add(f"rk4.t_final_{tag}", lambda v=v: simulate_rk4(LA, X, v, 0.1), InputError, text)
    add(f"rk4.dt_{tag}", lambda v=v: simulate_rk4(LA, X, 1.0, v), InputError, text)
    add(f"rk4.goal_tol_{tag}", lambda v=v: simulate_rk4(LA, X, 1.0, 0.1, goal_tol=v),
        InputError, text)
    if tag != "none":  # control_dt = None is the default (no hold)
        add(f"rk4.control_dt_{tag}", lambda v=v: simulate_rk4(LA, X, 1.0, 0.1, control_dt=v),
            InputError, text)
    add(f"rk4_batch.t_final_{tag}", lambda v=v: simulate_rk4_batch(LA, [X], v, 0.1),
        InputError, text)
    add(f"rk4_batch.dt_{tag}", lambda v=v: simulate_rk4_batch(LA, [X], 1.0, v), InputError,
        text)
    add(f"rk4_batch.goal_tol_{tag}", lambda v=v: simulate_rk4_batch(LA, [X], 1.0, 0.1,
                                                                   goal_tol=v),
        InputError, text)
    add(f"ivp.t_final_{tag}", lambda v=v: simulate_ivp(LA, X, v), InputError, text)
    add(f"ivp.rtol_{tag}", lambda v=v: simulate_ivp(LA, X, 1.0, rtol=v), InputError, text)
    add(f"ivp.atol_{tag}", lambda v=v: simulate_ivp(LA, X, 1.0, atol=v), InputError, text)
    if tag != "inf":  # max_step = inf is the default
        add(f"ivp.max_step_{tag}", lambda v=v: simulate_ivp(LA, X, 1.0, max_step=v),
            InputError, text)
add("ivp.max_step_array", lambda: simulate_ivp(LA, X, 1.0, max_step=np.array([1.0, 2.0])),
    InputError, "array([1., 2.])")
add("rk4.control_dt_not_multiple", lambda: simulate_rk4(LA, X, 1.0, 0.1, control_dt=0.15),
    InputError, "0.15")
add("rk4_batch.X0_nan", lambda: simulate_rk4_batch(LA, [[np.nan, 0.0]], 1.0, 0.1),
    NonFiniteError, "NaN")
add("rk4_batch.X0_empty", lambda: simulate_rk4_batch(LA, np.zeros((0, 2)), 1.0, 0.1),
    ShapeError, "(0, 2)")
add("rk4_batch.X0_3d", lambda: simulate_rk4_batch(LA, np.zeros((1, 1, 2)), 1.0, 0.1),
    ShapeError, "(1, 1, 2)")
add("rk4_batch.goal_shape", lambda: simulate_rk4_batch(LA, [X], 1.0, 0.1, goal=[0.0]),
    ShapeError, "(1,)")

# --- 2. EDSM / DSM constructor arguments accepted and ignored before ---------------------------
for tag, v, text in [("array", np.array(["safe"]), "array(['safe']"), ("list", ["safe"],
                     "['safe']"), ("tuple", ("safe",), "('safe',)"), ("int", 1, "1"),
                     ("none", None, "None"), ("bytes", b"safe", "b'safe'"),
                     ("upper_case", "SAFE", "'SAFE'"), ("prefix", "near", "'near'"),
                     ("array_nearest", np.array(["nearest"]), "array(['nearest']")]:
    add(f"edsm.selection_{tag}", lambda v=v: EDSM(OBS, selection=v), InputError, text)
for tag, v, text in [("int", 1, "got 1"), ("float", 1.0, "got 1.0"), ("none", None, "None"),
                     ("bool", True, "True"), ("list", ["biased", 1.0], "['biased', 1.0]"),
                     ("biased_only", ("biased",), "('biased',)"),
                     ("beta_str", ("biased", "a"), "'a'"), ("beta_inf", ("biased", np.inf),
                                                            "inf"),
                     ("beta_huge", ("biased", 1e7), "10000000.0"),
                     ("beta_bool", ("biased", False), "False"),
                     ("array", np.array(["orthogonal"]), "array(['orthogonal']"),
                     ("capital", "Orthogonal", "'Orthogonal'"),
                     ("four", ("biased", 1.0, [1.0, 0.0], 2), "2)")]:
    add(f"edsm.free_{tag}", lambda v=v: EDSM(OBS, free=v), InputError, text)
for tag, v, text in [("int", 1, "got 1"), ("float", 1.0, "got 1.0"), ("str", "power",
                     "'power'"), ("function", power, "function power"),
                     ("tuple", (1.0, 2.0), "(1.0, 2.0)"), ("lambda", lambda h: h, "lambda")]:
    add(f"edsm.scaling_{tag}", lambda v=v: EDSM(OBS, scaling=v), InputError, text)
for tag, v, text in [("float", 1.5, "1.5"), ("zero", 0, "got 0"), ("negative", -1, "-1"),
                     ("too_large", 3, "got 3"), ("str", "1", "'1'"), ("bool", True, "True"),
                     ("numpy_float", np.float64(1.0), "1.0"), ("list", [1], "[1]")]:
    add(f"edsm.m_{tag}", lambda v=v: EDSM(OBS, m=v), InputError, text)
for tag, v, text in [("half", 0.5, "0.5"), ("str_no", "no", "'no'"), ("str_yes", "yes",
                     "'yes'"), ("none", None, "None"), ("int_one", 1, "got 1"),
                     ("int_zero", 0, "got 0"), ("array", np.array([True]), "array([ True])"),
                     ("list", [True], "[True]"), ("float_one", 1.0, "1.0"),
                     ("nan", np.nan, "nan")]:
    add(f"dsm.tail_effect_{tag}", lambda v=v: DSM(OBS, tail_effect=v), InputError, text)
for tag, v, text in BAD_POSITIVE:
    add(f"dsm.rho_{tag}", lambda v=v: DSM(OBS, rho=v), InputError, text)
    if tag != "none":
        add(f"edsm.influence_eps_{tag}", lambda v=v: EDSM(OBS, influence_eps=v), InputError,
            text)
        add(f"edsm.indep_tol_{tag}", lambda v=v: EDSM(OBS, indep_tol=v), InputError, text)

# --- 3. obstacle geometry beyond the float range (was a RuntimeWarning at every call) ----------
for tag, r, text in [("1e-300", 1e-300, "1e-300"), ("5e-324", 5e-324, "5e-324"),
                     ("1e-51", 1e-51, "1e-51"), ("1e51", 1e51, "1e+51"),
                     ("1e300", 1e300, "1e+300")]:
    add(f"sphere.radius_{tag}", lambda r=r: Sphere([2.0, 0.0], r), InputError, text)
    add(f"ellipsoid.axes_{tag}", lambda r=r: Ellipsoid([2.0, 0.0], [1.0, r]), InputError,
        text)
    add(f"edsm.sphere_radius_{tag}", lambda r=r: EDSM([Sphere([2.0, 0.0], r)]), InputError,
        text)
    add(f"filter.sphere_radius_{tag}", lambda r=r: SafetyFilter([Sphere([2.0, 0.0], r)]),
        InputError, text)
add("ellipsoid.axes_scalar_1e-150", lambda: Ellipsoid([0.0, 0.0], 1e-150), InputError,
    "1e-150")

# --- 4. find_spurious_equilibria --------------------------------------------------------------
for tag, v, text in [("1e9", 10**9, "1000000000"), ("1e7", 10**7, "10000000"),
                     ("zero", 0, "got 0"), ("negative", -1, "-1"), ("float", 1.5, "1.5"),
                     ("str", "a", "'a'"), ("none", None, "None"), ("bool", True, "True")]:
    add(f"equilibria.samples_{tag}", lambda v=v: find_spurious_equilibria(LA, OBS, samples=v),
        InputError, text)
    add(f"equilibria.samples_3d_{tag}", lambda v=v: find_spurious_equilibria(
        LinearAttractor([0.0, 0.0, 0.0]), [Sphere([2.0, 0.0, 0.0], 1.0)], samples=v),
        InputError, text)
for tag, v, text in [("negative", -1, "-1"), ("very_negative", -2**63, "-9223372036854775808"),
                     ("too_large", 2**64, "18446744073709551616"), ("float", 1.5, "1.5"),
                     ("str", "0", "'0'"), ("none", None, "None"), ("bool", False, "False")]:
    add(f"equilibria.seed_{tag}", lambda v=v: find_spurious_equilibria(LA, OBS, seed=v),
        InputError, text)
for tag, v, text in [("none", None, "None"), ("int", 1, "got 1"), ("str", "sphere",
                     "'sphere'"), ("one_obstacle", OBS[0], "Sphere("),
                     ("dict", {"a": 1}, "{'a': 1}")]:
    add(f"equilibria.obstacles_{tag}", lambda v=v: find_spurious_equilibria(LA, v), InputError,
        text)
add("equilibria.obstacles_none_near",
    lambda: find_spurious_equilibria(LA, None, near=[3.0, 0.0]), InputError, "None")
add("equilibria.halfspace", lambda: find_spurious_equilibria(LA, [HalfSpace([1.0, 0.0], 1.0)]),
    InputError, "HalfSpace")
for tag, fld in [("nan", _nan_field), ("inf", _inf_field)]:
    text = "nan" if tag == "nan" else "inf"
    add(f"equilibria.field_{tag}_2d", lambda fld=fld: find_spurious_equilibria(fld, OBS),
        NonFiniteError, text)
    add(f"equilibria.field_{tag}_3d", lambda fld=fld: find_spurious_equilibria(
        fld, [Sphere([2.0, 0.0, 0.0], 1.0)], samples=20), NonFiniteError, text)
    add(f"equilibria.field_{tag}_near", lambda fld=fld: find_spurious_equilibria(
        fld, OBS, near=[1.0, 0.0]), NonFiniteError, text)

# --- 5. clutter_scene -------------------------------------------------------------------------
for tag, v, text in [("1e12", 10**12, "1000000000000"), ("1e6", 10**6, "1000000"),
                     ("zero", 0, "got 0"), ("negative", -1, "-1"), ("float", 1.5, "1.5"),
                     ("str", "2", "'2'"), ("none", None, "None"), ("bool", True, "True")]:
    add(f"clutter.n_starts_{tag}", lambda v=v: clutter_scene(1, 2, 0, n_starts=v), InputError,
        text)
    add(f"clutter.n_starts_order2_{tag}", lambda v=v: clutter_scene(2, 2, 0, n_starts=v),
        InputError, text)
for tag, v, text in [("str_no", "no", "'no'"), ("str_yes", "yes", "'yes'"),
                     ("half", 0.5, "0.5"), ("int_one", 1, "got 1"), ("int_zero", 0, "got 0"),
                     ("none", None, "None"), ("list", [True], "[True]"),
                     ("array", np.array(True), "array(True)")]:
    add(f"clutter.moving_{tag}", lambda v=v: clutter_scene(1, 2, 0, moving=v), InputError, text)
for tag, v, text in [("negative", -1, "-1"), ("too_large", 2**64, "18446744073709551616"),
                     ("float", 0.5, "0.5"), ("str", "0", "'0'"), ("none", None, "None")]:
    add(f"clutter.seed_{tag}", lambda v=v: clutter_scene(1, 2, v), InputError, text)
for tag, o, d, text in [("order_3", 3, 2, "order=3"), ("order_0", 0, 2, "order=0"),
                        ("dim_4", 1, 4, "dim=4"), ("dim_1", 1, 1, "dim=1")]:
    add(f"clutter.{tag}", lambda o=o, d=d: clutter_scene(o, d, 0), InputError, text)

# --- 6. DS scenario dictionaries --------------------------------------------------------------
for tag, v, text in [("negative", -1, "-1"), ("zero", 0, "got 0"), ("tiny_negative", -1e-9,
                     "-1e-09"), ("str", "a", "'a'"), ("nan", float("nan"), "nan"),
                     ("inf", float("inf"), "inf"), ("bool", True, "True"),
                     ("list", [0.1], "[0.1]")]:
    add(f"ds.goal_tol_{tag}", lambda v=v: ds_scenario_from_dict(_ds(goal_tol=v)),
        ScenarioError, text)
for tag, v, text in [("chaos", "chaos", "'chaos'"), ("int", 1, "got 1"),
                     ("capital", "Clutter", "'Clutter'"), ("list", ["clutter"], "['clutter']"),
                     ("empty", "", "''")]:
    add(f"ds.random_kind_{tag}", lambda v=v: ds_scenario_from_dict(_random(kind=v)),
        ScenarioError, text)
for tag, system in [("linear", {"type": "linear"}),
                    ("uniform", {"type": "uniform", "velocity": [1.0, 0.0]})]:
    for otag, centre in [("2d_centre", [2.0, 0.0]), ("1d_centre", [2.0])]:
        add(f"ds.expanded_on_{tag}_{otag}", lambda s=system, c=centre: ds_scenario_from_dict(
            _ds(system=s, obstacles=[{"type": "expanded", "center": c, "radius": 0.5}])),
            ScenarioError, "'expanded'")
for tag, v, text in [("1e7", 10**7, "10000000"), ("1001", 1001, "1001"), ("zero", 0, "got 0"),
                     ("negative", -1, "-1")]:
    add(f"ds.dim_{tag}", lambda v=v: ds_scenario_from_dict(_ds(dim=v, x0=[], random={
        "n_starts": 1, "n_obstacles": 0}, obstacles=[])), ScenarioError, text)
for key, values in [("n_starts", [("1e12", 10**12, "1000000000000"), ("100001", 100_001,
                                  "100001"), ("zero", 0, "got 0"), ("negative", -5, "-5")]),
                    ("n_obstacles", [("1e9", 10**9, "1000000000"), ("1001", 1001, "1001"),
                                     ("negative", -1, "-1")])]:
    for tag, v, text in values:
        add(f"ds.random_{key}_{tag}", lambda k=key, v=v: ds_scenario_from_dict(
            _random(**{k: v})), ScenarioError, text)
        add(f"ds.random_clutter_{key}_{tag}", lambda k=key, v=v: ds_scenario_from_dict(
            _random(kind="clutter", **{k: v})), ScenarioError, text)
for tag, T, h, text in STEPS:
    if h <= T:
        add(f"ds.steps_{tag}", lambda T=T, h=h: ds_scenario_from_dict(_ds(t_final=T, dt=h)),
            ScenarioError, text)
        add(f"ds2.steps_{tag}", lambda T=T, h=h: ds_scenario_from_dict(_ds2(t_final=T, dt=h)),
            ScenarioError, text)
add("ds.dt_above_t_final", lambda: ds_scenario_from_dict(_ds(t_final=1.0, dt=2.0)),
    ScenarioError, "dt=2.0")
add("ds.sphere_radius_1e-300", lambda: ds_scenario_from_dict(_ds(obstacles=[
    {"type": "sphere", "center": [2.0, 0.0], "radius": 1e-300}])), ScenarioError, "1e-300")
add("ds.ellipsoid_axes_1e200", lambda: ds_scenario_from_dict(_ds(obstacles=[
    {"type": "ellipsoid", "center": [2.0, 0.0], "axes": [1.0, 1e200]}])), ScenarioError,
    "1e+200")
for tag, mod, text in [("scaling_int", {"scaling": 1}, "got 1"),
                       ("free_int", {"free": 1}, "got 1"),
                       ("m_float", {"m": 1.5}, "1.5"), ("m_zero", {"m": 0}, "got 0"),
                       ("tail_half", {"tail_effect": 0.5}, "0.5"),
                       ("tail_str", {"tail_effect": "yes"}, "'yes'"),
                       ("tail_int", {"tail_effect": 1}, "got 1"),
                       ("rho_negative", {"rho": -1.0}, "-1.0"),
                       ("tau_zero", {"tau": 0}, "got 0"), ("beta_str", {"beta": "a"}, "'a'")]:
    add(f"ds.modulation_{tag}", lambda m=mod: ds_scenario_from_dict(_ds(modulation=m)),
        ScenarioError, text)


# --- 7. TOML files (DS, UAV and multirotor loaders; the CLI's resolver) -----------------------
def _file(text: str | bytes, name: str = "bad.toml") -> Path:
    import tempfile

    folder = Path(tempfile.mkdtemp(prefix="edsm_round2_"))
    path = folder / name
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text, encoding="utf-8")
    return path


_LONG_INT = 'name = "t"\ndim = ' + "9" * 4301 + "\n"
_NON_UTF8 = b'name = "caf\xe9"\ndim = 2\n'
for tag, content in [("long_int", _LONG_INT), ("non_utf8", _NON_UTF8)]:
    add(f"toml.ds_{tag}", lambda c=content: load_ds_scenario(_file(c)), ScenarioError,
        "not valid TOML")
    add(f"toml.resolve_{tag}", lambda c=content: resolve_scenario(str(_file(c))),
        ScenarioError, "not valid TOML")
    add(f"toml.uav_{tag}", lambda c=content: load_scenario(_file(c)), ScenarioError,
        "not valid TOML")

# --- 8. guidance simulation settings: control rate, step counts --------------------------------
for tag, sim, text in [("rate_1e-9", {"control_rate": 1e-9}, "1e-09 Hz"),
                       ("rate_1e-3", {"control_rate": 1e-3}, "0.001 Hz"),
                       ("rate_below_1_over_t_max", {"control_rate": 0.01, "t_max": 60.0},
                        "0.01 Hz"),
                       ("rate_1e12", {"control_rate": 1e12}, "1e+12 Hz"),
                       ("rate_1e6", {"control_rate": 1e6}, "1e+06 Hz"),
                       ("t_max_1e300", {"t_max": 1e300}, "1e+300 s"),
                       ("t_max_1e6", {"t_max": 1e6}, "1e+06 s"),
                       ("substeps_1e9", {"substeps": 10**9}, "1000000000"),
                       ("substeps_1e5", {"substeps": 10**5}, "100000"),
                       ("t_max_tiny", {"t_max": 1e-300}, "1e-300 s"),
                       ("substeps_zero", {"substeps": 0}, "got 0"),
                       ("substeps_float", {"substeps": 2.5}, "2.5"),
                       ("rate_negative", {"control_rate": -1.0}, "-1.0")]:
    add(f"guidance.with_simulation_{tag}", lambda s=sim: _gs(**s), ScenarioError, text)
    add(f"guidance.simulation_table_{tag}", lambda s=sim: _gs_dict(**s), ScenarioError, text)
for tag, values, text in [("1.7", [1.7], "1.7"), ("1.5", [1.0, 1.5], "1.5"),
                          ("0.5", [0.5], "0.5"), ("str", ["2"], "'2'"),
                          ("bool", [True], "True")]:
    add(f"guidance.run_sweep_m_{tag}", lambda v=values: run_sweep(_guidance(), "pn+edsm",
                                                                  values=v, parameter="m"),
        InputError, text)

# --- 9. DS method parameters (a sweep's values are numbers) -----------------------------------
for method, params, text in [
    ("edsm-nearest", {"m": 1.5}, "1.5"), ("edsm-nearest", {"m": 0.5}, "0.5"),
    ("edsm-nearest", {"m": "1"}, "'1'"), ("edsm-nearest", {"m": True}, "True"),
    ("edsm", {"scaling": 1.0}, "1.0"), ("edsm", {"scaling": 0.0}, "0.0"),
    ("edsm", {"scaling": "pow"}, "'pow'"), ("edsm", {"scaling": None}, "None"),
    ("edsm+qp", {"scaling": 1.0}, "1.0"), ("edsm-nearest", {"scaling": 2.0}, "2.0"),
    ("edsm", {"free": 1.0}, "1.0"), ("edsm", {"free": "orth"}, "'orth'"),
    ("edsm-nearest", {"free": 0.0}, "0.0"), ("edsm+qp", {"free": 1.0}, "1.0"),
    ("dsm", {"tail_effect": 0.5}, "0.5"), ("dsm", {"tail_effect": 2.0}, "2.0"),
    ("dsm", {"tail_effect": -1.0}, "-1.0"), ("dsm", {"tail_effect": "true"}, "'true'"),
    ("dsm+qp", {"tail_effect": 0.5}, "0.5"),
    ("edsm", {"beta": 2.0}, "beta=2.0"), ("edsm", {"beta": 0.0}, "beta=0.0"),
    ("edsm-nearest", {"beta": -3.0}, "beta=-3.0"), ("edsm+qp", {"beta": 1.0}, "beta=1.0"),
    ("edsm", {"m": 1.0}, "m=1.0"), ("edsm", {"m": 2.0}, "m=2.0"),
    ("edsm+qp", {"m": 1.0}, "m=1.0"),
]:
    add(f"method.{method}_{'_'.join(f'{k}={v}' for k, v in params.items())}",
        lambda n=method, p=params: build_ds_step(n, _DS, _REAL, p), InputError, text)
for method, grid, text in [
    ("edsm-nearest", {"m": [1.5]}, "1.5"), ("edsm-nearest", {"m": [1.0, 1.25]}, "1.25"),
    ("edsm", {"m": [1.0]}, "['m']"), ("edsm+qp", {"m": [1.0, 2.0]}, "['m']"),
    ("edsm", {"beta": [0.5, 1.0]}, "beta=0.5"), ("edsm", {"scaling": [1.0]}, "1.0"),
    ("dsm", {"tail_effect": [0.5]}, "0.5"), ("edsm", {"free": [1.0]}, "1.0"),
]:
    add(f"sweep.{method}_{'_'.join(grid)}_{text}",
        lambda n=method, g=grid: sweep_tasks(_DS, n, g), InputError, text)
add("sweep.biased_m_on_safe", lambda: sweep_tasks(_BIASED, "edsm", {"m": [1.0]}), InputError,
    "['m']")
add("sweep.uav_m_1.5", lambda: sweep_tasks("paper-case1", "pn+edsm+qp", {"m": [1.5]}), InputError,
    "1.5")
add("sweep.grid_too_large", lambda: sweep_tasks(_DS, "edsm", {"rho": [1.0] * 1001,
                                                             "tau": [1.0] * 1000}),
    InputError, "1,001,000 runs")
add("sweep.seeds_too_many", lambda: sweep_tasks(_RANDOM_DS, "edsm", {"rho": [1.0, 2.0]},
                                                seeds=10**6), InputError, "2,000,000 runs")
add("compare.seeds_1e8", lambda: compare_tasks([_RANDOM_DS], seeds=10**8), InputError,
    "seeds = 100000000")
add("compare.seeds_1e6_methods", lambda: compare_tasks([_RANDOM_DS], seeds=10**6), InputError,
    "seeds = 1000000")


@pytest.mark.parametrize(("fn", "exc", "text"), [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_bad_input_raises_the_library_error_naming_the_value(
    fn: Callable[[], Any], exc: type[EDSMError], text: str
) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(EDSMError) as info:
            fn()
    assert type(info.value) is exc, f"{type(info.value).__name__}: {info.value}"
    assert text in str(info.value), str(info.value)
    assert "\n" not in str(info.value)  # one line (the CLI prints it as it is)


def test_table_size_and_names() -> None:
    names = [c[0] for c in CASES]
    assert len(set(names)) == len(names)
    assert len(CASES) >= 350


# --- values that must come back (the other half of the contract) ------------------------------
def _blow_up_second(X: np.ndarray, t: float) -> np.ndarray:
    """``-x``, but NaN from t = 0.3 on for the state with x_0 = 0 (the second one)."""
    out = -np.asarray(X, dtype=float).copy()
    if t >= 0.3:
        out[X[:, 0] == 0.0] = np.nan
    return out


def test_batch_integrator_reports_a_non_finite_trajectory() -> None:
    """Was: the NaN row went on as NaN, with no status (simulate_rk4 says "non-finite")."""
    X0 = np.array([[1.0, 0.0], [0.0, 1.0], [2.0, 2.0]])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        bt = simulate_rk4_batch(_blow_up_second, X0, 1.0, 0.1, goal=[0.0, 0.0], goal_tol=1e-9)
    assert bt.status == ("completed", "non-finite", "completed")
    assert bt.finite.tolist() == [True, False, True]
    assert np.isfinite(bt.x).all()  # the broken row keeps its last finite state
    assert not bt.converged[1]
    single = simulate_rk4(lambda x, t: -x, X0[0], 1.0, 0.1)
    np.testing.assert_allclose(bt.x[:, 0], single.x, rtol=1e-15)  # other rows unaffected
    frozen = bt.x[3:, 1]
    assert (frozen == frozen[0]).all()


def test_batch_integrator_status_converged_and_all_nan() -> None:
    bt = simulate_rk4_batch(LA, [[1.0, 0.0], [0.5, 0.5]], 20.0, 0.1, goal=[0.0, 0.0],
                            goal_tol=1e-3)
    assert bt.status == ("converged", "converged") and bt.converged.all()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        nan = simulate_rk4_batch(_nan_field, [[1.0, 0.0]], 1.0, 0.1)
    assert nan.status == ("non-finite",) and len(nan.t) == 2


def test_limits_are_not_refused_at_the_edge() -> None:
    """The guards sit past what a real run uses: the edge values still work."""
    assert Sphere([0.0, 0.0], 1e-50).radius == 1e-50
    assert Sphere([0.0, 0.0], 1e50).radius == 1e50
    assert step_count(1.0, 1e-7) == MAX_STEPS  # exactly the limit: accepted
    with pytest.raises(InputError, match="10,000,000"):
        step_count(1.0, 0.99e-7)
    assert len(clutter_scene(1, 2, 0, n_starts=3).x0) == 3
    assert DSM(OBS, tail_effect=np.bool_(False)).tail_effect is False
    g = _gs(control_rate=1.0 / 60.0)  # one control period == t_max
    assert g.simulation.control_rate == pytest.approx(1.0 / 60.0)


def test_sweep_values_that_must_be_accepted() -> None:
    """UAV --param m=1,2 was refused (m arrived as 1.0); tail_effect 0/1 is a flag."""
    tasks = sweep_tasks("paper-case1", "pn+edsm+qp", {"m": [1.0, 2.0]})
    assert [dict(t.params)["m"] for t in tasks] == [1, 2]
    assert all(type(dict(t.params)["m"]) is int for t in tasks)
    assert len(sweep_tasks(_DS, "edsm-nearest", {"m": [1.0]})) == 1
    assert len(sweep_tasks(_DS, "dsm", {"tail_effect": [0.0, 1.0]})) == 2
    assert len(sweep_tasks(_BIASED, "edsm", {"beta": [0.5, 1.0]})) == 2
    step = build_ds_step("dsm", _DS, _REAL, {"tail_effect": 0.0})
    z, _ = step(np.array([-1.0, 0.2]), 0.0)
    assert np.isfinite(z).all()


def test_equilibria_of_a_huge_field_give_no_warning() -> None:
    """|f| ~ 1e308 used to overflow the cross product (a RuntimeWarning); the search is scale
    free, so a scaled field gives the same points."""
    big = LinearAttractor([0.0, 0.0], A=-1e306)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        a = find_spurious_equilibria(big, OBS, samples=90)
    b = find_spurious_equilibria(LA, OBS, samples=90)
    assert len(a) == len(b) == 1
    np.testing.assert_allclose(a[0].point, b[0].point, rtol=1e-12)


EDGE_OBSTACLES = {
    "radius_1e-50": [Sphere([2.0, 0.0], 1e-50)],
    "radius_1e50": [Sphere([0.0, 3e50], 1e50)],
    "axes_mixed": [Ellipsoid([2.0, 0.0], [1e-50, 1e50])],
    # a superquadric's gradient grows like |y/a|^(2p-1) / a: with a = 1e-50 and p = 3 the
    # paper rule's |grad|^2 still overflows (a known limit, docs/design.rst); 1e-5 is fine
    "superquadric": [Ellipsoid([2.0, 0.0], [1e-5, 1.0], exponents=[3, 2])],
    "centre_1e290": [Sphere([1e290, 0.0], 1.0)],  # centres within +-1e290 (COORD_LIMIT)
    "two": [Sphere([2.0, 0.0], 1e-50), Sphere([1e290, 0.0], 1e50)],
}


@pytest.mark.parametrize("name", sorted(EDGE_OBSTACLES))
def test_edge_geometry_gives_finite_answers_and_no_warning(name: str) -> None:
    """Was: a 1e-300 radius gave RuntimeWarnings from every surface (6 lines on the CLI)."""
    obs = EDGE_OBSTACLES[name]
    states = np.array([[0.0, 0.0], [1.0, 0.5], [1e-300, 0.0], [-3.0, 1e-20]])
    forces = {"unit": np.array([1.0, 0.0]), "zero": np.zeros(2), "tiny": np.array([1e-300, 0.0]),
              "large": np.array([1e20, -1e20])}
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        e, near, dsm = EDSM(obs), EDSM(obs, selection="nearest"), DSM(obs)
        flt = SafetyFilter(obs, reference=e)
        for x in states:
            for f in forces.values():
                outs = [e.modulate(x, f), near.modulate(x, f), dsm.modulate(x, f),
                        e.diagnostics(x, f).xi, flt.filter(x, f).value]
                assert all(np.isfinite(o).all() for o in outs)
        F = np.tile(forces["unit"], (len(states), 1))
        assert np.isfinite(e.modulate(states, F)).all()
        assert np.isfinite(flt.filter_batch(states, F).value).all()
