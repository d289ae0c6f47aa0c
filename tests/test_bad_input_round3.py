"""The third bad-input round (issue #25), table-driven, warnings as errors.

Every row of ``CASES`` is ``(id, call, error class, text)``: the call must raise exactly
``error class`` (from :mod:`edsm_qp.errors`) and its message must name the bad value
(``text``).  Every row of ``FINITE`` is ``(id, call)``: the call must return a finite answer
(an array, or a result whose ``value`` / ``velocity`` / ``status`` is read) without a warning.
The surfaces: multirotor scenario dictionaries (``[modulation]``, ``[filter]``, ``[random]``,
the step count, the sensor, the lengths; they used to fail per row, or hang), :func:`fly`
(commands, vehicles, integrator, wind, callables), obstacle coordinates beyond the float range's
room (a centre at 1e308 against a state at -1e308 overflowed ``x - c``), the modulation / filter
/ integrator / equilibria surfaces at extreme geometry, and the guidance kinematics
(``engagement``: mismatched dimensions, complex input, 1e308).  The command line of a bad
multirotor file is at the end (one line, exit 2).  Rounds one and two:
``tests/test_input_contract.py``, ``tests/test_bad_input_round2*.py``.
"""

from __future__ import annotations

import copy
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from edsm_qp import (
    DSM,
    EDSM,
    LinearAttractor,
    SafetyFilter,
    find_spurious_equilibria,
    simulate_rk4_batch,
)
from edsm_qp.compare.multirotor import multirotor_scenario_from_dict
from edsm_qp.compare.scenarios import builtin_tomls
from edsm_qp.errors import EDSMError, InputError, NonFiniteError, ScenarioError, ShapeError
from edsm_qp.guidance import engagement
from edsm_qp.obstacles import Ellipsoid, ExpandedObstacle, HalfSpace, Sphere
from edsm_qp.sim import rotorpy_available

pytestmark = pytest.mark.filterwarnings("error")

# --- multirotor scenario dictionaries ---------------------------------------------------------
_FOREST = dict(builtin_tomls("multirotor"))["quadrotor-forest.toml"]


def _mr(**over: Any) -> dict[str, Any]:
    """quadrotor-forest with ``table__key=value`` (or top-level ``key=value``) replaced."""
    d = copy.deepcopy(_FOREST)
    for path, value in over.items():
        table = d
        *head, key = path.split("__")
        for part in head:
            table = table.setdefault(part, {})
        table[key] = value
    return d


def _load(**over: Any) -> Any:
    return multirotor_scenario_from_dict(_mr(**over))


Case = tuple[str, Callable[[], Any], type[EDSMError], str]
CASES: list[Case] = []


def add(name: str, fn: Callable[[], Any], exc: type[EDSMError], text: str) -> None:
    CASES.append((name, fn, exc, text))


_BOX = [[-1.7, 1.7], [-1.3, 1.3], [0.4, 1.6]]
MULTIROTOR: list[tuple[str, dict[str, Any], str]] = [
    # [modulation]: was accepted and failed per row (exit 0)
    ("rho_negative", {"modulation__rho": -1}, "modulation.rho must be a finite number > 0, got -1"),
    ("rho_zero", {"modulation__rho": 0}, "modulation.rho"),
    ("rho_string", {"modulation__rho": "1"}, "got '1'"),
    ("tau_nan", {"modulation__tau": float("nan")}, "modulation.tau"),
    ("scaling", {"modulation__scaling": "linear"}, "'linear'"),
    ("free", {"modulation__free": "random"}, "'random'"),
    ("m_zero", {"modulation__m": 0}, "modulation.m must be an integer >= 1, got 0"),
    ("m_float", {"modulation__m": 1.5}, "got 1.5"),
    ("tail_effect", {"modulation__tail_effect": 0.5}, "tail_effect must be true or false"),
    ("beta_inf", {"modulation__beta": float("inf")}, "modulation.beta"),
    # [filter]
    ("limits_reversed", {"filter__input_limits": [6.0, -6.0]}, "got [6.0, -6.0]"),
    ("limits_equal", {"filter__input_limits": [1.0, 1.0]}, "lo < hi"),
    ("limits_three", {"filter__input_limits": [-1.0, 0.0, 1.0]}, "[lo, hi]"),
    ("limits_string", {"filter__input_limits": "6"}, "got '6'"),
    ("limits_nan", {"filter__input_limits": [float("nan"), 1.0]}, "input_limits"),
    ("gamma_negative", {"filter__gamma": -1.0}, "filter.gamma"),
    ("filter_rate_limit", {"filter__rate_limit": 0}, "filter.rate_limit"),
    ("slack_weight", {"filter__slack_weight": -5}, "filter.slack_weight"),
    # [random]: box lo > hi was a numpy ValueError (traceback); counts hung
    ("box_reversed", {"random__box": [[1.7, -1.7], [-1.3, 1.3], [0.4, 1.6]]},
     "x: [1.7, -1.7] (lo > hi)"),
    ("box_z_reversed", {"random__box": [[-1.7, 1.7], [-1.3, 1.3], [1.6, 0.4]]}, "z: [1.6, 0.4]"),
    ("box_short", {"random__box": [[-1.7, 1.7]]}, "random.box must be"),
    ("box_string", {"random__box": "big"}, "'big'"),
    ("box_nan", {"random__box": [[-1.7, float("nan")], [-1.3, 1.3], [0.4, 1.6]]},
     "random.box must be"),
    ("box_huge", {"random__box": [[-1e300, 1e300], [-1.3, 1.3], [0.4, 1.6]]}, "1e+300"),
    ("n_spheres_1e9", {"random__n_spheres": 10**9}, "[0, 1000], got 1000000000"),
    ("n_columns_1e9", {"random__n_columns": 10**9}, "random.n_columns"),
    ("n_crossing_1e9", {"random__n_crossing": 10**9}, "random.n_crossing"),
    ("n_total", {"random__n_spheres": 600, "random__n_columns": 600}, "at most 1000, got 1200"),
    ("jitter_negative", {"random__jitter": -0.1}, "random.jitter"),
    ("jitter_huge", {"random__jitter": 1e300}, "random.jitter"),
    ("gap_huge", {"random__gap": 1e300}, "random.gap"),
    ("height_huge", {"random__height": 1e300}, "random.height"),
    ("keep_out_huge", {"random__keep_out": 1e300}, "random.keep_out"),
    ("sphere_radius_huge", {"random__sphere_radius": [1e300, 1e300]}, "random.sphere_radius"),
    ("speed_huge", {"random__n_crossing": 1, "random__speed": [1e300, 1e300]}, "random.speed"),
    ("crowded", {"random__box": [[-0.1, 0.1], [-0.1, 0.1], [0.9, 1.1]]}, "placed only"),
    # step counts: hung (10^9 rotorpy steps per period, 1e302 periods)
    ("substeps_1e9", {"substeps": 10**9}, "t_final / (dt / substeps)"),
    ("t_final_1e100", {"t_final": 1e100}, "1e+100 s"),
    ("t_final_1e300", {"t_final": 1e300}, "t_final must be at most"),
    ("dt_1e-12", {"dt": 1e-12}, "1e-12 s"),
    # the sensor, lengths, the goal tolerance, the vehicle
    ("latency_1e9", {"sensor__latency": 10**9}, "sensor.latency must be below"),
    ("start_1e308", {"start": [1e308, 0.0, 1.0]}, "start must be a list of 3"),
    ("goal_huge", {"goal": [1e7, 0.0, 1.0]}, "goal must be a list of 3"),
    ("goal_tol_covers_start", {"goal_tol": 1e300}, "goal_tol"),
    ("goal_tol_5", {"goal_tol": 5.0}, "start-goal distance"),
    ("vehicle_list", {"vehicle": ["crazyflie"]}, "vehicle must be one of"),
    ("name_list", {"name": ["a"]}, "name must be a string"),
    ("description_number", {"description": 3}, "description must be a string"),
    ("obstacle_center_1e308", {"obstacles": [{"type": "sphere", "center": [0.0, 1e308, 1.0],
                                              "radius": 0.2}]}, "center must be a list of 3"),
    ("obstacle_radius_1e300", {"obstacles": [{"type": "sphere", "center": [0.0, 3.0, 1.0],
                                              "radius": 1e300}]}, "radius must be at most"),
    ("column_height_1e300", {"obstacles": [{"type": "column", "center": [0.0, 3.0],
                                            "radius": 0.1, "height": 1e300}]}, "height"),
    ("obstacle_velocity_string", {"obstacles": [{"type": "sphere", "center": [0.0, 3.0, 1.0],
                                                 "radius": 0.2, "velocity": "fast"}]},
     "velocity must be a list of 3"),
    ("kp_huge", {"system__kp": 1e300}, "system.kp"),
]
for tag, over, text in MULTIROTOR:
    add(f"multirotor.{tag}", lambda over=over: _load(**over), ScenarioError, text)


# --- fly(): the rotorpy loop --------------------------------------------------------------------
def _hover(x: np.ndarray, t: float) -> np.ndarray:
    return np.zeros(6)


def _fly(**kw: Any) -> Any:
    from edsm_qp.sim import fly

    args: dict[str, Any] = {"avoidance": _hover, "start": [0.0, 0.0, 1.0], "t_final": 0.02}
    args.update(kw)
    return fly(**args)


def _command(z: Any) -> Callable[[np.ndarray, float], Any]:
    return lambda x, t: z


_NAN = float("nan")
FLY: list[tuple[str, dict[str, Any], type[EDSMError], str]] = [
    ("start_nan", {"start": [_NAN, 0.0, 1.0]}, NonFiniteError, "start must be finite"),
    ("start_1e300", {"start": [1e300, 0.0, 1.0]}, InputError, "1e+300"),
    ("goal_inf", {"goal": [0.0, np.inf, 1.0]}, NonFiniteError, "goal must be finite"),
    ("goal_1e308", {"goal": [1e308, 1e308, 1e308]}, InputError, "goal must have coordinates"),
    ("command_nan", {"avoidance": _command(np.full(6, _NAN))}, NonFiniteError, "nan"),
    ("command_inf", {"avoidance": _command(np.r_[0, 0, 0, np.inf, 0, 0])}, NonFiniteError,
     "inf"),
    ("command_1e300", {"avoidance": _command(np.r_[0, 0, 0, 1e300, 0, 0])}, InputError,
     "cannot be flown"),
    ("command_6_tuple", {"avoidance": _command((0.0,) * 6)}, InputError, "a tuple of 6 items"),
    ("command_3_tuple", {"avoidance": _command((np.zeros(6), None, 1))}, InputError,
     "a tuple of 3 items"),
    ("command_string", {"avoidance": _command("up")}, InputError, "'up'"),
    ("command_complex", {"avoidance": _command(np.zeros(6) + 1j)}, InputError, "complex"),
    ("command_bool", {"avoidance": _command(np.ones(6, dtype=bool))}, InputError, "booleans"),
    ("command_none", {"avoidance": _command(None)}, InputError, "None"),
    ("command_5", {"avoidance": _command(np.zeros(5))}, ShapeError, "shape (5,)"),
    ("command_2x3", {"avoidance": _command(np.zeros((2, 3)))}, ShapeError, "shape (2, 3)"),
    ("avoidance_none", {"avoidance": None}, InputError, "avoidance must be a callable"),
    ("avoidance_string", {"avoidance": "edsm"}, InputError, "'edsm'"),
    ("stop_string", {"stop": "collision"}, InputError, "stop must be None or a callable"),
    ("stop_returns_int", {"stop": lambda t, p, v: 1}, InputError, "got 1"),
    ("vehicle_empty", {"vehicle": {}}, InputError, "k_eta"),
    ("vehicle_partial", {"vehicle": {"k_eta": 1.0, "mass": 0.03}}, InputError, "misses"),
    ("vehicle_list", {"vehicle": ["crazyflie"]}, InputError, "unknown vehicle ['crazyflie']"),
    ("integrator_string", {"integrator": "rk4"}, InputError, "'rk4'"),
    ("integrator_method", {"integrator": {"method": "euler"}}, InputError, "'euler'"),
    ("integrator_option", {"integrator": {"foo": 1}}, InputError, "'foo'"),
    ("integrator_rtol", {"integrator": {"rtol": -1.0}}, InputError, "rtol"),
    ("wind_string", {"wind": "strong"}, InputError, "'strong'"),
    ("wind_number", {"wind": 3.0}, InputError, "3.0"),
    ("wind_object", {"wind": object()}, InputError, "wind must be None"),
    ("t_final_1e300", {"t_final": 1e300}, InputError, "1e+300 s"),
    ("substeps_1e9", {"t_final": 10.0, "substeps": 10**9}, InputError, "1e+12 steps"),
    ("dt_1e-12", {"t_final": 1.0, "dt": 1e-12}, InputError, "1e-12 s"),
]
for tag, kw, exc, text in FLY:
    add(f"fly.{tag}", lambda kw=kw: _fly(**kw), exc, text)


def _vehicle_with(key: str, value: Any) -> dict[str, Any]:
    from edsm_qp.sim import vehicle_params

    return dict(vehicle_params("crazyflie"), **{key: value})


for tag, key, value, text in [("mass_zero", "mass", 0.0, "vehicle['mass']"),
                              ("k_eta_nan", "k_eta", _NAN, "vehicle['k_eta']"),
                              ("rotors_float", "num_rotors", 4.0, "num_rotors"),
                              ("rotor_speeds", "rotor_speed_min", 1e9, "rotor_speed_min")]:
    add(f"fly.vehicle_{tag}", lambda key=key, value=value: _fly(vehicle=_vehicle_with(key, value)),
        InputError, text)

# --- obstacle coordinates: x - c must not overflow --------------------------------------------
for tag, make, text in [
    ("sphere_centre_1e308", lambda: Sphere([1e308, 0.0], 1.0), "center must have entries"),
    ("sphere_centre_-1e300", lambda: Sphere([0.0, -1e300], 1.0), "-1e+300"),
    ("ellipsoid_centre_1e308", lambda: Ellipsoid([1e308, -1e308], [1.0, 2.0], exponents=2),
     "1e+308"),
    ("callable_centre_1e300", lambda: Ellipsoid(lambda t: [1e300, 0.0], [1.0, 1.0]),
     "center(0)"),
    ("velocity_1e300", lambda: Sphere([0.0, 0.0], 1.0, velocity=[1e300, 0.0]), "velocity"),
    ("expanded_centre_1e308", lambda: ExpandedObstacle([1e308, 0.0], 1.0), "center"),
    ("expanded_velocity_1e300",
     lambda: ExpandedObstacle([0.0, 0.0], 1.0, velocity=[0.0, 1e300]), "velocity"),
    ("halfspace_offset_1e308", lambda: HalfSpace([1.0, 0.0], -1e308), "offset / |normal|"),
    ("halfspace_offset_over_tiny_normal", lambda: HalfSpace([1e-300, 0.0], 1e10), "offset"),
]:
    add(f"obstacle.{tag}", make, InputError, text)

# --- guidance kinematics ----------------------------------------------------------------------
_ENG = {"uav_pos": [0.0, 0.0], "heading": 0.0, "speed": 10.0, "target_pos": [100.0, 0.0],
        "target_vel": [0.0, 0.0], "obstacle_pos": [[50.0, 1.0]], "obstacle_vel": [[0.0, 0.0]]}
for tag, over, exc, text in [
    ("uav_3d_rest_2d", {"uav_pos": [0.0, 0.0, 0.0]}, ShapeError, "target_pos must end in 3"),
    ("obstacle_3d", {"obstacle_pos": [[50.0, 1.0, 0.0]]}, ShapeError, "obstacle_pos must end"),
    ("obstacle_vel_3d", {"obstacle_vel": [[0.0, 0.0, 0.0]]}, ShapeError, "obstacle_vel"),
    ("target_vel_3d", {"target_vel": [0.0, 0.0, 1.0]}, ShapeError, "target_vel"),
    ("uav_complex", {"uav_pos": [0j, 0.0]}, InputError, "complex"),
    ("target_complex", {"target_pos": [100.0 + 1j, 0.0]}, InputError, "complex"),
    ("target_1e308", {"target_pos": [1e308, 0.0]}, InputError, "1e+308"),
    ("obstacle_-1e308", {"obstacle_pos": [[-1e308, 1.0]]}, InputError, "obstacle_pos"),
    ("speed_1e300", {"speed": 1e300}, InputError, "speed"),
]:
    add(f"engagement.{tag}", lambda over=over: engagement(**dict(_ENG, **over)), exc, text)


def _needs_rotorpy(name: str) -> bool:
    return name.startswith(("fly.", "multirotor."))


@pytest.mark.parametrize(("name", "fn", "exc", "text"), CASES, ids=[c[0] for c in CASES])
def test_bad_input_raises_the_library_error_naming_the_value(
    name: str, fn: Callable[[], Any], exc: type[EDSMError], text: str
) -> None:
    if _needs_rotorpy(name) and not rotorpy_available():
        pytest.skip("needs rotorpy (the sim extra)")
    with pytest.raises(EDSMError) as info:
        fn()
    assert type(info.value) is exc, f"{name}: {type(info.value).__name__}: {info.value}"
    assert text in str(info.value), f"{name}: {text!r} not in {str(info.value)!r}"


# --- extreme geometry: a finite answer and no warning -----------------------------------------
_TINY_AXES = [Ellipsoid([2.0, 0.0], [1e-50, 1e50])]
_TINY = [Sphere([2.0, 0.0], 1e-50), Sphere([-1.0, 3.0], 0.5)]
_FAR = [Sphere([1e290, -1e290], 1.0), Sphere([2.0, 0.0], 1.0)]
_MIXED = [HalfSpace([1.0, 1.0], -1e290), Sphere([0.0, 2.0], 1e-50),
          Ellipsoid([1e290, 0.0], [1e-50, 1.0], rotation=[[0.6, -0.8], [0.8, 0.6]])]
GEOMETRIES = {"tiny_axes": _TINY_AXES, "tiny_radius": _TINY, "far_centres": _FAR,
              "mixed": _MIXED}
STATES = {"far_negative": [-1.7e308, -1.7e308], "far_mixed": [1.7e308, -1e308],
          "x_1e200": [1e200, -1e200], "near": [1.0, 0.5]}
FORCES = {"unit": [1.0, 0.3], "f_1e300": [1e300, -1e300]}


def _finite(out: Any) -> bool:
    for attr in ("value", "velocity"):
        if hasattr(out, attr):
            out = getattr(out, attr)
    return bool(np.isfinite(np.asarray(out, dtype=float)).all())


FINITE: list[tuple[str, Callable[[], Any]]] = []
for gname, obs in GEOMETRIES.items():
    e = EDSM(obs)
    flt = SafetyFilter(obs, reference=e)
    cbf = SafetyFilter(obs, rows="cbf")
    for xname, x in STATES.items():
        for fname, f in FORCES.items():
            tag = f"{gname}.{xname}.{fname}"
            X, F = np.array([x, x]), np.array([f, f])
            FINITE += [
                (f"modulate.{tag}", lambda e=e, x=x, f=f: e.modulate(np.array(x), np.array(f))),
                (f"modulate_batch.{tag}", lambda e=e, X=X, F=F: e.modulate(X, F)),
                (f"diagnostics.{tag}", lambda e=e, x=x, f=f: e.diagnostics(x, f).xi),
                (f"filter.{tag}", lambda flt=flt, x=x, f=f: flt.filter(x, f)),
                (f"filter_cbf.{tag}", lambda cbf=cbf, x=x, f=f: cbf.filter(x, f)),
                (f"filter_batch.{tag}", lambda flt=flt, X=X, F=F: flt.filter_batch(X, F)),
            ]
    FINITE.append((f"rk4_batch.{gname}", lambda e=e, obs=obs: simulate_rk4_batch(
        lambda Y, t: e.modulate(Y, -Y, t), [[-1e300, 1e300], [1.0, 0.5]], 0.05, 0.01,
        obstacles=obs).x))
    FINITE.append((f"dsm.{gname}", lambda obs=obs: DSM(obs).modulate([1.0, 0.5], [1.0, 0.3])))
    balls = [o for o in obs if isinstance(o, Ellipsoid)]  # the search takes ellipsoids only
    if gname == "far_centres":  # a surface at 1e290 is a slow search (20 s): the near one
        balls = balls[1:]
    FINITE.append((f"equilibria.{gname}", lambda balls=balls: [
        q.point for q in find_spurious_equilibria(LinearAttractor([0.0, 0.0]), balls, samples=90)]
        or np.zeros(2)))


def _finite_or_library_error(fn: Callable[[], Any]) -> bool:
    """A finite answer, or (for overflowing obstacle rows) the library's NonFiniteError."""
    try:
        return _finite(fn())
    except NonFiniteError:
        return True


@pytest.mark.parametrize(("name", "fn"), FINITE, ids=[c[0] for c in FINITE])
def test_extreme_geometry_gives_a_finite_answer_and_no_warning(
    name: str, fn: Callable[[], Any]
) -> None:
    """Was: RuntimeWarning (overflow in subtract / multiply) from obstacles.py at centres near
    1e308 against states at -1e308, and at axes 1e-50 far from the state (|x - c| / a > 1e308)."""
    if name.startswith(("filter", "filter_batch", "filter_cbf")):
        assert _finite_or_library_error(fn), name
    else:
        assert _finite(fn()), name


def test_far_states_equal_the_reference_evaluation() -> None:
    """The clip before the division (fast paths) equals the reference formulas far out."""
    from edsm_qp.obstacles import ObstacleSet, evaluate_obstacles

    obs = [Sphere([2.0, 0.0], 1e-50), Ellipsoid([1e290, 0.0], [1e-50, 1e50])]
    X = np.array([[-1.7e308, 1.7e308], [1e200, -1e200], [1.0, 0.5], [2.0, 1e-40]])
    for x in X:
        h1, g1, _ = evaluate_obstacles(ObstacleSet(obs), x)
        for i, o in enumerate(obs):
            h2, g2, _ = o.evaluate(x)
            np.testing.assert_allclose(h1[i], h2, rtol=1e-12)
            np.testing.assert_allclose(g1[i], g2, rtol=1e-12)
    H, G, _ = evaluate_obstacles(ObstacleSet(obs), np.repeat(X, 20, axis=0))  # K > 64 path
    for k, x in enumerate(X):
        h1, g1, _ = evaluate_obstacles(ObstacleSet(obs), x)
        np.testing.assert_allclose(H[20 * k], h1, rtol=1e-12)
        np.testing.assert_allclose(G[20 * k], g1, rtol=1e-12)


def test_values_at_the_limits_are_accepted() -> None:
    """The bounds are inclusive and leave ordinary input alone."""
    assert Sphere([1e290, -1e290], 1.0).center.tolist() == [1e290, -1e290]
    assert HalfSpace([1.0, 0.0], -1e290).offset == -1e290
    assert np.isfinite(engagement(**dict(_ENG, target_pos=[1e150, 0.0])).r).all()
    scen = _load(modulation={"rho": 2.0}, filter={"gamma": 1.0, "input_limits": [-3.0, 3.0]},
                 random__box=[[-1.7, 1.7], [-1.3, 1.3], [1.0, 1.0]])
    assert scen.modulation == {"rho": 2.0}
    assert scen.random is not None and scen.random["box"][2] == [1.0, 1.0]


@pytest.mark.skipif(not rotorpy_available(), reason="needs rotorpy (the sim extra)")
def test_fly_accepts_the_command_forms_it_documents() -> None:
    """A (6,) array, a list of 6 and (z, info) fly; info is kept; a lean vehicle dictionary."""
    for cmd in (np.zeros(6), [0.0] * 6, (np.zeros(6), "info")):
        fl = _fly(avoidance=_command(cmd))
        assert fl.status == "timeout" and fl.p.shape == (3, 3)
    assert _fly(avoidance=_command((np.zeros(6), "info"))).infos == ["info", "info"]
    assert _fly(integrator={"method": "RK23", "rtol": 1e-4}).status == "timeout"
    from edsm_qp.sim import vehicle_params

    lean = vehicle_params("crazyflie")  # rotorpy has defaults for these: they may be left out
    for key in ("k_h", "motor_noise_std", "k_w", "k_v", "kp_att", "kd_att", "rI"):
        lean.pop(key, None)
    assert _fly(vehicle=lean).status == "timeout"


def test_a_bad_multirotor_file_is_one_line_exit_2(tmp_path: Path) -> None:
    """``compare --scenario FILE`` with ``rho = -1``: one line naming the key, exit 2, nothing
    written (was: every row failed and the command exited 0)."""
    import subprocess
    import sys

    if not rotorpy_available():
        pytest.skip("needs rotorpy (the sim extra)")
    text = (Path(__file__).resolve().parents[1] / "edsm_qp" / "scenarios" / "multirotor"
            / "quadrotor-forest.toml").read_text(encoding="utf-8")
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace("[filter]", "[modulation]\nrho = -1\n\n[filter]"),
                   encoding="utf-8")
    out = tmp_path / "out"
    env = {"PYTHONPATH": str(Path(__file__).resolve().parents[1])}
    import os

    res = subprocess.run([sys.executable, "-m", "edsm_qp.cli", "compare", "--scenario", str(bad),
                          "--out", str(out), "--workers", "0"], capture_output=True, text=True,
                         timeout=120, env=dict(os.environ, **env))
    assert res.returncode == 2, res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "modulation.rho" in lines[0] and "-1" in lines[0], res.stderr
    assert "Traceback" not in res.stderr and not out.exists()
