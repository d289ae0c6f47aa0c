"""The input contract of the public API, table-driven (issue #11).

Every bad input gets the library's own error (:class:`edsm_qp.InputError` or a subclass), with
warnings turned into errors: a numpy ``ComplexWarning`` / ``RuntimeWarning`` or a raw
``ValueError``/``TypeError`` fails the case.  Valid unusual inputs (ints, lists, tuples,
``float32``, big-endian, non-contiguous, read-only and 0-d arrays, numpy scalars) give exactly
the float64 answer of the plain call.

The first rows of ``BAD`` are the cases a seeded sweep of 155 inputs found mishandled
(issue #11), then their relatives.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from support.ds_dicts import ds_dict

from edsm_qp import (
    DSM,
    EDSM,
    EDSMError,
    Ellipsoid,
    ExpandedObstacle,
    HalfSpace,
    InputError,
    LinearAttractor,
    NonFiniteError,
    SafetyFilter,
    ScaleFactorError,
    ScenarioError,
    SecondOrderSystem,
    ShapeError,
    Sphere,
    clutter_scene,
    evaluate_obstacles,
    exponential,
    find_spurious_equilibria,
    power,
    scale_factors,
    simulate_ivp,
    simulate_rk4,
    simulate_rk4_batch,
)
from edsm_qp.compare.scenarios import ds_scenario_from_dict
from edsm_qp.guidance import EDSMGuidance, ProportionalNavigation, QPGuidance
from edsm_qp.guidance.scenarios import GuidanceScenario
from edsm_qp.qp import UAVSafetyFilter

pytestmark = pytest.mark.filterwarnings("error")

OBS = [Sphere([2.0, 0.0], 1.0)]
X = [0.5, 0.25]  # exactly representable in float32: the float32 case gives the same answer
F = [1.0, 0.0]
CX = np.array([0.5 + 1j, 0.25])  # a complex ndarray (numpy would drop the imaginary part)


def _flt(**kw: Any) -> SafetyFilter:
    return SafetyFilter(OBS, **kw)


def _edsm(**kw: Any) -> EDSM:
    return EDSM(OBS, **kw)


def _nearest() -> EDSM:
    return EDSM(OBS, selection="nearest")


def _rate_flt() -> SafetyFilter:
    return SafetyFilter(OBS, rate_limit=1.0, dt=0.1)


_ds = ds_dict


def _gs(**uav: Any) -> dict[str, Any]:
    u = {"position": [0.0, 0.0], "heading_deg": 0.0, "speed": 20.0}
    u.update(uav)
    return {"uav": u, "target": {"position": [1000.0, 0.0]}}


def _wrong_shape(x: Any, t: float) -> np.ndarray:
    return np.zeros(3)


def _complex_field(x: Any, t: float) -> np.ndarray:
    return np.asarray(x) * (1 + 1j)


def _string_field(x: Any, t: float) -> list[str]:
    return ["a", "b"]


def _batch_wrong_shape(X: Any, t: float) -> np.ndarray:
    return np.zeros((np.shape(X)[0], 3))


Case = tuple[str, Callable[[], Any], type[Exception]]

BAD: list[Case] = [
    # --- the cases named in issue #11 (HalfSpace([1e308, 1e308], 0) is exact now: see
    # test_halfspace_with_a_huge_normal_is_exact), then close relatives --------------------
    ("filter.gamma_str", lambda: _flt(gamma="a"), InputError),
    ("filter.slack_weight_str", lambda: _flt(slack_weight="a"), InputError),
    ("filter.dt_str", lambda: _flt(dt="a"), InputError),
    ("filter.limits_complex", lambda: _flt(input_limits=([-1j, -1.0], [1.0, 1.0])), InputError),
    ("filter.limits_str", lambda: _flt(input_limits=(["a", -1.0], [1.0, 1.0])), InputError),
    ("filter.upper_str", lambda: _flt(upper=["a"]), InputError),
    ("filter.t_str", lambda: _flt().filter(X, F, t="a"), InputError),
    ("filter.t_none", lambda: _flt().filter(X, F, t=None), InputError),  # type: ignore[arg-type]
    ("filter.x_str", lambda: _flt().filter(["a", "b"], F), InputError),
    ("filter.x_complex_list", lambda: _flt().filter([0.5 + 1j, 0.2], F), InputError),
    ("edsm.indep_tol_str", lambda: _edsm(indep_tol="a"), InputError),
    ("ellipsoid.exponents_str", lambda: Ellipsoid([2.0, 0.0], 1.0, exponents="a"), InputError),
    ("linear.A_complex", lambda: LinearAttractor([0.0, 0.0], A=1j), InputError),
    ("rk4.field_wrong_shape", lambda: simulate_rk4(_wrong_shape, X, 1.0, 0.1), ShapeError),
    ("edsm.modulate_x_complex_ndarray", lambda: _edsm().modulate(CX, F), InputError),
    ("filter.x_complex_ndarray", lambda: _flt().filter(CX, F), InputError),
    ("filter.upper_float", lambda: _flt(upper=[0.7]), InputError),
    ("filter.upper_bool", lambda: _flt(upper=[True]), InputError),
    ("expanded.position_speed_float",
     lambda: ExpandedObstacle([0.0], 1.0, position=[0.7], speed=[1.2]), InputError),
    ("expanded.dim_float", lambda: ExpandedObstacle([0.0], 1.0, dim=2.9), InputError),
    ("edsm.free_biased_1e308", lambda: _edsm(free=("biased", 1e308)), InputError),
    ("filter.x_inf", lambda: _flt().filter([np.inf, 0.0], [0.0, 0.0]), NonFiniteError),
    ("filter.x_f_1e200", lambda: _flt().filter([1e200, 0.0], [1e200, 0.0]), NonFiniteError),
    ("edsm.modulate_f_complex_ndarray", lambda: _edsm().modulate(X, CX), InputError),
    ("filter.f_complex_ndarray", lambda: _flt().filter(X, CX), InputError),
    ("filter.limits_upper_complex", lambda: _flt(input_limits=(-1.0, [1.0, 1j])), InputError),
    ("filter.slack_weight_complex", lambda: _flt(slack_weight=1j), InputError),
    ("filter.gamma_complex", lambda: _flt(gamma=2j), InputError),
    ("edsm.free_side_zero_lower", lambda: EDSM(OBS, upper=[0], free=("biased", 1.0, [1.0, 0.0])),
     InputError),
    # --- SafetyFilter constructor -------------------------------------------------------------
    ("filter.gamma_none", lambda: _flt(gamma=None), InputError),
    ("filter.gamma_bool", lambda: _flt(gamma=True), InputError),
    ("filter.gamma_list", lambda: _flt(gamma=[1.0, 2.0]), InputError),
    ("filter.gamma_nan", lambda: _flt(gamma=np.nan), InputError),
    ("filter.gamma_inf", lambda: _flt(gamma=np.inf), InputError),
    ("filter.gamma_zero", lambda: _flt(gamma=0.0), InputError),
    ("filter.gamma_negative", lambda: _flt(gamma=-1), InputError),
    ("filter.gamma_complex_numpy", lambda: _flt(gamma=np.complex128(1.0)), InputError),
    ("filter.slack_weight_zero", lambda: _flt(slack_weight=0.0), InputError),
    ("filter.slack_linear_str", lambda: _flt(slack_linear="a"), InputError),
    ("filter.slack_linear_negative", lambda: _flt(slack_linear=-1.0), InputError),
    ("filter.slack_tol_str", lambda: _flt(slack_tol="a"), InputError),
    ("filter.slack_tol_zero", lambda: _flt(slack_tol=0.0), InputError),
    ("filter.dt_complex", lambda: _flt(dt=1j), InputError),
    ("filter.dt_negative", lambda: _flt(dt=-0.1), InputError),
    ("filter.dt_bool", lambda: _flt(dt=True), InputError),
    ("filter.time_limit_str", lambda: _flt(time_limit="a"), InputError),
    ("filter.time_limit_zero", lambda: _flt(time_limit=0.0), InputError),
    ("filter.time_limit_complex", lambda: _flt(time_limit=1j), InputError),
    ("filter.limits_not_pair", lambda: _flt(input_limits=([1.0],)), InputError),
    ("filter.limits_shape", lambda: _flt(input_limits=([-1.0, -1.0, -1.0], 1.0)), ShapeError),
    ("filter.limits_crossed", lambda: _flt(input_limits=(1.0, -1.0)), InputError),
    ("filter.limits_nan", lambda: _flt(input_limits=(np.nan, 1.0)), InputError),
    ("filter.limits_none_entry", lambda: _flt(input_limits=(None, 1.0)), InputError),
    ("filter.limits_bool", lambda: _flt(input_limits=([False, False], 1.0)), InputError),
    ("filter.upper_out_of_range", lambda: _flt(upper=[5]), InputError),
    ("filter.upper_negative", lambda: _flt(upper=[-1]), InputError),
    ("filter.upper_repeated", lambda: SafetyFilter([Sphere([2, 0, 0], 1.0)], upper=[0, 0]),
     InputError),
    ("filter.upper_numpy_float", lambda: _flt(upper=[np.float64(0.0)]), InputError),
    ("filter.upper_float_array", lambda: _flt(upper=np.array([0.0])), InputError),
    ("filter.upper_bool_array", lambda: _flt(upper=np.array([True])), InputError),
    ("filter.upper_string", lambda: _flt(upper="0"), InputError),
    ("filter.upper_scalar", lambda: _flt(upper=0), InputError),
    ("filter.upper_nested", lambda: _flt(upper=[[0]]), InputError),
    ("filter.upper_all", lambda: _flt(upper=[0, 1]), InputError),
    ("filter.rate_limit_str", lambda: _flt(rate_limit="a", dt=0.1), InputError),
    ("filter.rate_limit_complex", lambda: _flt(rate_limit=1j, dt=0.1), InputError),
    ("filter.rate_limit_negative", lambda: _flt(rate_limit=-1.0, dt=0.1), InputError),
    ("filter.rate_limit_without_dt", lambda: _flt(rate_limit=1.0), InputError),
    ("filter.rate_limit_dt_str", lambda: _flt(rate_limit=1.0, dt="a"), InputError),
    ("filter.weights_str", lambda: _flt(weights=["a", 1.0]), InputError),
    ("filter.weights_complex", lambda: _flt(weights=[1j, 1.0]), InputError),
    ("filter.weights_zero", lambda: _flt(weights=[0.0, 1.0]), InputError),
    ("filter.weights_shape", lambda: _flt(weights=[1.0, 1.0, 1.0]), ShapeError),
    ("filter.rows_unknown", lambda: _flt(rows="x"), InputError),
    ("filter.reference_no_modulate", lambda: _flt(reference=object()), InputError),
    ("filter.scaling_not_scaling", lambda: _flt(scaling=3), InputError),
    ("filter.obstacles_empty", lambda: SafetyFilter([]), InputError),
    ("filter.obstacles_not_obstacles", lambda: SafetyFilter([1]), InputError),
    ("filter.obstacles_mixed_dims", lambda: SafetyFilter([OBS[0], Sphere([0, 0, 5], 1.0)]),
     ShapeError),
    ("filter.osqp_setting_str", lambda: _flt(eps_abs="a"), InputError),
    # --- SafetyFilter.filter / filter_batch / problem_data -------------------------------------
    ("filter.t_complex", lambda: _flt().filter(X, F, t=1j), InputError),
    ("filter.t_nan", lambda: _flt().filter(X, F, t=np.nan), NonFiniteError),
    ("filter.t_inf", lambda: _flt().filter(X, F, t=np.inf), NonFiniteError),
    ("filter.t_array", lambda: _flt().filter(X, F, t=[0.0, 1.0]), InputError),
    ("filter.t_bool", lambda: _flt().filter(X, F, t=True), InputError),
    ("filter.x_shape", lambda: _flt().filter([1.0, 2.0, 3.0], F), ShapeError),
    ("filter.x_batch", lambda: _flt().filter([X], F), ShapeError),
    ("filter.x_nan", lambda: _flt().filter([np.nan, 0.0], F), NonFiniteError),
    ("filter.x_minus_inf", lambda: _flt().filter([-np.inf, 0.0], F), NonFiniteError),
    ("filter.x_bool", lambda: _flt().filter([True, False], F), InputError),
    ("filter.x_none", lambda: _flt().filter(None, F), InputError),
    ("filter.x_none_entry", lambda: _flt().filter([None, 1.0], F), InputError),
    ("filter.x_ragged", lambda: _flt().filter([[1.0], [1.0, 2.0]], F), InputError),
    ("filter.x_dict", lambda: _flt().filter({"a": 1}, F), InputError),
    ("filter.f_str", lambda: _flt().filter(X, ["1", "0"]), InputError),
    ("filter.f_inf", lambda: _flt().filter(X, [np.inf, 0.0]), NonFiniteError),
    ("filter.f_nan", lambda: _flt().filter(X, [0.0, np.nan]), NonFiniteError),
    ("filter.f_shape", lambda: _flt().filter(X, [1.0]), ShapeError),
    ("filter.f_beyond_solver_range", lambda: _flt().filter(X, [1e31, 0.0]), NonFiniteError),
    ("filter.x_1e308_f_1e308", lambda: _flt().filter([1.7e308, 1.7e308], [1.7e308, 1.7e308]),
     NonFiniteError),
    ("filter.edsm_ref_1e200", lambda: SafetyFilter(OBS, reference=_edsm()).filter(
        [1e200, 0.0], [1e200, 0.0]), NonFiniteError),
    ("filter.z_prev_str", lambda: _rate_flt().filter(X, F, z_prev=["a", "b"]), InputError),
    ("filter.z_prev_complex", lambda: _rate_flt().filter(X, F, z_prev=CX), InputError),
    ("filter.z_prev_shape", lambda: _rate_flt().filter(X, F, z_prev=[1.0]), ShapeError),
    ("filter.z_prev_inf", lambda: _rate_flt().filter(X, F, z_prev=[np.inf, 0.0]),
     NonFiniteError),
    ("filter.call_complex", lambda: _flt()(CX, F), InputError),
    ("filter.problem_data_complex", lambda: _flt().problem_data(CX, F), InputError),
    ("filter_batch.X_complex", lambda: _flt().filter_batch(CX[None, :], [F]), InputError),
    ("filter_batch.X_str", lambda: _flt().filter_batch([["a", "b"]], [F]), InputError),
    ("filter_batch.shape", lambda: _flt().filter_batch([X, X], [F]), ShapeError),
    ("filter_batch.t_str", lambda: _flt().filter_batch([X], [F], t="a"), InputError),
    ("filter_batch.rate_limit", lambda: _rate_flt().filter_batch([X], [F]), InputError),
    # --- EDSM / DSM constructors ---------------------------------------------------------------
    ("edsm.indep_tol_zero", lambda: _edsm(indep_tol=0.0), InputError),
    ("edsm.indep_tol_one", lambda: _edsm(indep_tol=1.0), InputError),
    ("edsm.indep_tol_complex", lambda: _edsm(indep_tol=1e-6j), InputError),
    ("edsm.influence_eps_str", lambda: _edsm(influence_eps="a"), InputError),
    ("edsm.influence_eps_none", lambda: _edsm(influence_eps=None), InputError),
    ("edsm.influence_eps_nan", lambda: _edsm(influence_eps=np.nan), InputError),
    ("edsm.upper_float", lambda: EDSM([Sphere([2, 0, 0], 1.0)], upper=[0.7]), InputError),
    ("edsm.upper_bool", lambda: EDSM([Sphere([2, 0, 0], 1.0)], upper=[True]), InputError),
    ("edsm.upper_str", lambda: EDSM([Sphere([2, 0, 0], 1.0)], upper=["a"]), InputError),
    ("edsm.upper_mixed_bool", lambda: EDSM([Sphere([2, 0, 0], 1.0)], upper=[2, False]),
     InputError),
    ("edsm.m_float", lambda: _edsm(m=1.0), InputError),
    ("edsm.m_bool", lambda: _edsm(m=True), InputError),
    ("edsm.m_too_large", lambda: _edsm(m=2), InputError),
    ("edsm.free_biased_complex", lambda: _edsm(free=("biased", 1j)), InputError),
    ("edsm.free_biased_str", lambda: _edsm(free=("biased", "a")), InputError),
    ("edsm.free_biased_nan", lambda: _edsm(free=("biased", np.nan)), InputError),
    ("edsm.free_biased_bool", lambda: _edsm(free=("biased", True)), InputError),
    ("edsm.free_side_complex", lambda: _edsm(free=("biased", 1.0, CX)), InputError),
    ("edsm.free_side_shape", lambda: _edsm(free=("biased", 1.0, [1.0])), ShapeError),
    ("edsm.free_unknown", lambda: _edsm(free="sideways"), InputError),
    ("edsm.selection_unknown", lambda: _edsm(selection="closest"), InputError),
    ("edsm.scaling_not_scaling", lambda: _edsm(scaling=1.0), InputError),
    ("edsm.obstacles_empty", lambda: EDSM([]), InputError),
    ("edsm.obstacles_not_obstacles", lambda: EDSM(["sphere"]), InputError),
    ("dsm.rho_str", lambda: DSM(OBS, rho="a"), InputError),
    ("dsm.rho_complex", lambda: DSM(OBS, rho=1j), InputError),
    ("dsm.rho_zero", lambda: DSM(OBS, rho=0.0), InputError),
    ("dsm.rho_bool", lambda: DSM(OBS, rho=True), InputError),
    # --- EDSM / DSM calls ----------------------------------------------------------------------
    ("edsm.modulate_x_complex_list", lambda: _edsm().modulate([0.5 + 1j, 0.2], F), InputError),
    ("edsm.modulate_x_str", lambda: _edsm().modulate(["a", "b"], F), InputError),
    ("edsm.modulate_x_bool", lambda: _edsm().modulate([True, False], F), InputError),
    ("edsm.modulate_x_none", lambda: _edsm().modulate(None, F), InputError),
    ("edsm.modulate_x_shape", lambda: _edsm().modulate([1.0, 2.0, 3.0], F), ShapeError),
    ("edsm.modulate_f_shape", lambda: _edsm().modulate(X, [F, F]), ShapeError),
    ("edsm.modulate_x_inf", lambda: _edsm().modulate([np.inf, 0.0], F), NonFiniteError),
    ("edsm.modulate_f_nan", lambda: _edsm().modulate(X, [np.nan, 0.0]), NonFiniteError),
    ("edsm.modulate_x_1e400_int", lambda: _edsm().modulate([10**400, 0], F), InputError),
    ("edsm.modulate_t_str", lambda: _edsm().modulate(X, F, t="a"), InputError),
    ("edsm.modulate_t_none", lambda: _edsm().modulate(X, F, t=None), InputError),
    ("edsm.modulate_t_complex", lambda: _edsm().modulate(X, F, t=1j), InputError),
    ("edsm.modulate_t_nan", lambda: _edsm().modulate(X, F, t=np.nan), NonFiniteError),
    ("edsm.modulate_batch_complex", lambda: _edsm().modulate(CX[None, :], [F]), InputError),
    ("edsm.modulate_batch_inf", lambda: _edsm().modulate([[np.inf, 0.0]], [F]), NonFiniteError),
    ("edsm.matrix_complex", lambda: _nearest().matrix(CX, F), InputError),
    ("edsm.matrix_t_str", lambda: _nearest().matrix(X, F, t="a"), InputError),
    ("edsm.matrix_safe_rule", lambda: _edsm().matrix(X, F), InputError),
    ("edsm.rows_complex", lambda: _nearest().rows(CX, F), InputError),
    ("edsm.rows_batch", lambda: _nearest().rows([X, X], [F, F]), InputError),
    ("edsm.diagnostics_complex", lambda: _edsm().diagnostics(CX, F), InputError),
    ("edsm.diagnostics_t_none", lambda: _edsm().diagnostics(X, F, t=None), InputError),
    ("edsm.diagnostics_batch", lambda: _edsm().diagnostics([X, X], [F, F]), InputError),
    ("edsm.reference_complex", lambda: _edsm().reference(CX, F), InputError),
    ("dsm.modulate_complex", lambda: DSM(OBS).modulate(CX, F), InputError),
    ("dsm.modulate_t_str", lambda: DSM(OBS).modulate(X, F, t="a"), InputError),
    ("dsm.matrix_complex", lambda: DSM(OBS).matrix(CX, F), InputError),
    # --- obstacles -----------------------------------------------------------------------------
    ("sphere.radius_str", lambda: Sphere([0.0, 0.0], "a"), InputError),
    ("sphere.radius_complex", lambda: Sphere([0.0, 0.0], 1j), InputError),
    ("sphere.radius_zero", lambda: Sphere([0.0, 0.0], 0.0), InputError),
    ("sphere.radius_bool", lambda: Sphere([0.0, 0.0], True), InputError),
    ("sphere.radius_array", lambda: Sphere([0.0, 0.0], [1.0, 2.0]), InputError),
    ("sphere.center_complex", lambda: Sphere(CX, 1.0), InputError),
    ("sphere.center_str", lambda: Sphere("ab", 1.0), InputError),
    ("sphere.center_empty", lambda: Sphere([], 1.0), ShapeError),
    ("sphere.center_2d", lambda: Sphere([[0.0, 0.0]], 1.0), ShapeError),
    ("sphere.center_inf", lambda: Sphere([np.inf, 0.0], 1.0), NonFiniteError),
    ("sphere.velocity_complex", lambda: Sphere([0.0, 0.0], 1.0, velocity=CX), InputError),
    ("sphere.center_fn_complex", lambda: Sphere(lambda t: CX, 1.0), InputError),
    ("ellipsoid.exponents_fraction", lambda: Ellipsoid([0.0, 0.0], 1.0, exponents=1.5),
     InputError),
    ("ellipsoid.exponents_zero", lambda: Ellipsoid([0.0, 0.0], 1.0, exponents=0), InputError),
    ("ellipsoid.exponents_complex", lambda: Ellipsoid([0.0, 0.0], 1.0, exponents=1j),
     InputError),
    ("ellipsoid.exponents_bool", lambda: Ellipsoid([0.0, 0.0], 1.0, exponents=True),
     InputError),
    ("ellipsoid.exponents_shape", lambda: Ellipsoid([0.0, 0.0], 1.0, exponents=[1, 2, 3]),
     ShapeError),
    ("ellipsoid.axes_str", lambda: Ellipsoid([0.0, 0.0], "a"), InputError),
    ("ellipsoid.axes_complex", lambda: Ellipsoid([0.0, 0.0], [1.0, 1j]), InputError),
    ("ellipsoid.axes_negative", lambda: Ellipsoid([0.0, 0.0], -1.0), InputError),
    ("ellipsoid.axes_shape", lambda: Ellipsoid([0.0, 0.0], [1.0, 1.0, 1.0]), ShapeError),
    ("ellipsoid.rotation_complex", lambda: Ellipsoid([0.0, 0.0], 1.0, rotation=np.eye(2) * 1j),
     InputError),
    ("ellipsoid.rotation_shape", lambda: Ellipsoid([0.0, 0.0], 1.0, rotation=np.eye(3)),
     ShapeError),
    ("ellipsoid.rotation_not_orthogonal",
     lambda: Ellipsoid([0.0, 0.0], 1.0, rotation=2 * np.eye(2)), InputError),
    ("ellipsoid.rotation_nan", lambda: Ellipsoid([0.0, 0.0], 1.0, rotation=np.full((2, 2),
                                                                                    np.nan)),
     NonFiniteError),
    ("halfspace.normal_zero", lambda: HalfSpace([0.0, 0.0], 0.0), InputError),
    ("halfspace.normal_complex", lambda: HalfSpace(CX, 0.0), InputError),
    ("halfspace.normal_inf", lambda: HalfSpace([np.inf, 0.0], 0.0), NonFiniteError),
    ("halfspace.offset_str", lambda: HalfSpace([1.0, 0.0], "a"), InputError),
    ("halfspace.offset_complex", lambda: HalfSpace([1.0, 0.0], 1j), InputError),
    ("halfspace.offset_inf", lambda: HalfSpace([1.0, 0.0], np.inf), NonFiniteError),
    ("expanded.position_bool", lambda: ExpandedObstacle([0.0], 1.0, position=[True]),
     InputError),
    ("expanded.position_str", lambda: ExpandedObstacle([0.0], 1.0, position="0"), InputError),
    ("expanded.speed_float_array",
     lambda: ExpandedObstacle([0.0], 1.0, speed=np.array([1.0])), InputError),
    ("expanded.dim_bool", lambda: ExpandedObstacle([0.0], 1.0, dim=True), InputError),
    ("expanded.dim_str", lambda: ExpandedObstacle([0.0], 1.0, dim="3"), InputError),
    ("expanded.dim_too_small", lambda: ExpandedObstacle([0.0], 1.0, dim=1), InputError),
    ("expanded.indices_overlap",
     lambda: ExpandedObstacle([0.0], 1.0, position=[0], speed=[0]), InputError),
    ("expanded.radius_complex", lambda: ExpandedObstacle([0.0], 1j), InputError),
    ("expanded.k_str", lambda: ExpandedObstacle([0.0], 1.0, k="a"), InputError),
    ("expanded.alpha_negative", lambda: ExpandedObstacle([0.0], 1.0, alpha=-1.0), InputError),
    ("expanded.velocity_complex", lambda: ExpandedObstacle([0.0], 1.0, velocity=[1j]),
     InputError),
    ("obstacle.evaluate_complex", lambda: OBS[0].evaluate(CX), InputError),
    ("obstacle.evaluate_t_str", lambda: OBS[0].evaluate(X, t="a"), InputError),
    ("obstacle.h_str", lambda: OBS[0].h(["a", "b"]), InputError),
    ("evaluate_obstacles.complex", lambda: evaluate_obstacles(OBS, CX), InputError),
    ("evaluate_obstacles.t_complex", lambda: evaluate_obstacles(OBS, X, 1j), InputError),
    # --- systems and scale factors -------------------------------------------------------------
    ("linear.A_str", lambda: LinearAttractor([0.0, 0.0], A="a"), InputError),
    ("linear.A_complex_matrix", lambda: LinearAttractor([0.0, 0.0], A=np.eye(2) * 1j),
     InputError),
    ("linear.A_shape", lambda: LinearAttractor([0.0, 0.0], A=np.eye(3)), ShapeError),
    ("linear.A_nan", lambda: LinearAttractor([0.0, 0.0], A=np.nan), NonFiniteError),
    ("linear.x_star_complex", lambda: LinearAttractor(CX), InputError),
    ("linear.call_complex", lambda: LinearAttractor([0.0, 0.0])(CX), InputError),
    ("second_order.dim_float", lambda: SecondOrderSystem(2.0), InputError),
    ("second_order.dim_bool", lambda: SecondOrderSystem(True), InputError),
    ("second_order.dim_zero", lambda: SecondOrderSystem(0), InputError),
    ("second_order.kp_str", lambda: SecondOrderSystem(1, kp="a"), InputError),
    ("second_order.kd_complex", lambda: SecondOrderSystem(1, kd=1j), InputError),
    ("second_order.kp_negative", lambda: SecondOrderSystem(1, kp=-1.0), InputError),
    ("second_order.goal_complex", lambda: SecondOrderSystem(1, goal=[1j]), InputError),
    ("power.rho_str", lambda: power("a"), InputError),
    ("power.rho_complex", lambda: power(1j), InputError),
    ("exponential.tau_bool", lambda: exponential(True), InputError),
    ("scale_factors.complex_xi",
     lambda: scale_factors(lambda h: h / (1 + h) + 0j, lambda h: 1 + 0 * h), ScaleFactorError),
    ("scale_factors.atol_str",
     lambda: scale_factors(lambda h: h / (1 + h), lambda h: 1 + 0 * h, atol="a"), InputError),
    ("scaling.xi_complex_h", lambda: power(1.0).xi(CX), InputError),
    # --- integrators ---------------------------------------------------------------------------
    ("rk4.field_complex", lambda: simulate_rk4(_complex_field, X, 1.0, 0.1), InputError),
    ("rk4.field_str", lambda: simulate_rk4(_string_field, X, 1.0, 0.1), InputError),
    ("rk4.held_field_wrong_shape",
     lambda: simulate_rk4(_wrong_shape, X, 1.0, 0.1, control_dt=0.2), ShapeError),
    ("rk4.x0_complex", lambda: simulate_rk4(LinearAttractor([0, 0]), CX, 1.0, 0.1), InputError),
    ("rk4.t_final_str", lambda: simulate_rk4(LinearAttractor([0, 0]), X, "a", 0.1), InputError),
    ("rk4.dt_complex", lambda: simulate_rk4(LinearAttractor([0, 0]), X, 1.0, 1j), InputError),
    ("rk4.control_dt_str",
     lambda: simulate_rk4(LinearAttractor([0, 0]), X, 1.0, 0.1, control_dt="a"), InputError),
    ("rk4.goal_tol_str",
     lambda: simulate_rk4(LinearAttractor([0, 0]), X, 1.0, 0.1, goal=[0, 0], goal_tol="a"),
     InputError),
    ("rk4.goal_complex",
     lambda: simulate_rk4(LinearAttractor([0, 0]), X, 1.0, 0.1, goal=CX), InputError),
    ("rk4_batch.field_wrong_shape",
     lambda: simulate_rk4_batch(_batch_wrong_shape, [X], 1.0, 0.1), ShapeError),
    ("rk4_batch.X0_complex",
     lambda: simulate_rk4_batch(LinearAttractor([0, 0]), CX[None, :], 1.0, 0.1), InputError),
    ("rk4_batch.X0_str",
     lambda: simulate_rk4_batch(LinearAttractor([0, 0]), [["a", "b"]], 1.0, 0.1), InputError),
    ("rk4_batch.X0_inf",
     lambda: simulate_rk4_batch(LinearAttractor([0, 0]), [[np.inf, 0]], 1.0, 0.1),
     NonFiniteError),
    ("rk4_batch.goal_tol_complex",
     lambda: simulate_rk4_batch(LinearAttractor([0, 0]), [X], 1.0, 0.1, goal_tol=1j),
     InputError),
    ("ivp.field_wrong_shape", lambda: simulate_ivp(_wrong_shape, X, 1.0), ShapeError),
    ("ivp.rtol_str", lambda: simulate_ivp(LinearAttractor([0, 0]), X, 1.0, rtol="a"),
     InputError),
    ("ivp.max_step_complex",
     lambda: simulate_ivp(LinearAttractor([0, 0]), X, 1.0, max_step=1j), InputError),
    ("uav_filter.a_max_str", lambda: UAVSafetyFilter(1, a_max="a"), InputError),
    ("uav_filter.n_obstacles_float", lambda: UAVSafetyFilter(1.5, a_max=1.0), InputError),
    ("uav_filter.dims_bool", lambda: UAVSafetyFilter(1, a_max=1.0, dims=True), InputError),
    ("uav_filter.slack_tol_complex", lambda: UAVSafetyFilter(1, a_max=1.0, slack_tol=1j),
     InputError),
    ("uav_filter.a_ref_complex", lambda: UAVSafetyFilter(1, a_max=1.0).filter(
        1j, [1.0], [0.0]), InputError),
    ("uav_filter.G_str", lambda: UAVSafetyFilter(1, a_max=1.0).filter(0.0, ["a"], [0.0]),
     InputError),
    ("equilibria.samples_float",
     lambda: find_spurious_equilibria(LinearAttractor([0, 0]), OBS, samples=360.0), InputError),
    ("equilibria.samples_bool",
     lambda: find_spurious_equilibria(LinearAttractor([0, 0]), OBS, samples=True), InputError),
    ("equilibria.tol_str",
     lambda: find_spurious_equilibria(LinearAttractor([0, 0]), OBS, tol="a"), InputError),
    ("equilibria.t_complex",
     lambda: find_spurious_equilibria(LinearAttractor([0, 0]), OBS, t=1j), InputError),
    ("equilibria.near_complex",
     lambda: find_spurious_equilibria(LinearAttractor([0, 0]), OBS, near=CX), InputError),
    ("equilibria.field_wrong_shape",
     lambda: find_spurious_equilibria(_wrong_shape, OBS, near=[1.0, 0.0]), ShapeError),
    ("clutter.order_float", lambda: clutter_scene(1.0, 2, 0), InputError),
    ("clutter.dim_bool", lambda: clutter_scene(1, True, 0), InputError),
    ("clutter.seed_float", lambda: clutter_scene(1, 2, 0.5), InputError),
    ("clutter.n_starts_zero", lambda: clutter_scene(1, 2, 0, n_starts=0), InputError),
    # --- guidance laws and loaders ---------------------------------------------------------------
    ("pn.N_str", lambda: ProportionalNavigation(N="a"), InputError),
    ("pn.n_max_complex", lambda: ProportionalNavigation(n_max=1j), InputError),
    ("edsm_guidance.radii_complex", lambda: EDSMGuidance([1j]), InputError),
    ("edsm_guidance.radii_str", lambda: EDSMGuidance(["a"]), InputError),
    ("edsm_guidance.k_complex", lambda: EDSMGuidance([10.0], k=1j), InputError),
    ("edsm_guidance.tau_str", lambda: EDSMGuidance([10.0], tau="a"), InputError),
    ("edsm_guidance.g_min_str", lambda: EDSMGuidance([10.0], g_min="a"), InputError),
    ("edsm_guidance.influence_eps_complex",
     lambda: EDSMGuidance([10.0], influence_eps=1j), InputError),
    ("edsm_guidance.m_float", lambda: EDSMGuidance([10.0], m=1.5), InputError),
    ("qp_guidance.gamma_str", lambda: QPGuidance([10.0], gamma="a"), InputError),
    ("guidance_scenario.speed_bool", lambda: GuidanceScenario.from_dict(_gs(speed=True)),
     ScenarioError),
    ("guidance_scenario.speed_str", lambda: GuidanceScenario.from_dict(_gs(speed="20")),
     ScenarioError),
    ("guidance_scenario.position_complex",
     lambda: GuidanceScenario.from_dict(_gs(position=[1j, 0.0])), ScenarioError),
    ("ds_scenario.dim_float", lambda: ds_scenario_from_dict(_ds(dim=2.5)), ScenarioError),
    ("ds_scenario.dim_bool", lambda: ds_scenario_from_dict(_ds(dim=True)), ScenarioError),
    ("ds_scenario.t_final_str", lambda: ds_scenario_from_dict(_ds(t_final="1")), ScenarioError),
    ("ds_scenario.dt_bool", lambda: ds_scenario_from_dict(_ds(dt=True)), ScenarioError),
    ("ds_scenario.x0_str", lambda: ds_scenario_from_dict(_ds(x0=[["a", "b"]])), ScenarioError),
    ("ds_scenario.x0_complex", lambda: ds_scenario_from_dict(_ds(x0=[[1j, 0.0]])),
     ScenarioError),
    ("ds_scenario.radius_bool", lambda: ds_scenario_from_dict(_ds(obstacles=[
        {"type": "sphere", "center": [2.0, 0.0], "radius": True}])), ScenarioError),
    ("ds_scenario.center_str", lambda: ds_scenario_from_dict(_ds(obstacles=[
        {"type": "sphere", "center": ["2", "0"], "radius": 1.0}])), ScenarioError),
    ("ds_scenario.A_complex", lambda: ds_scenario_from_dict(_ds(system={
        "type": "linear", "A": [[1j, 0.0], [0.0, -1.0]]})), ScenarioError),
    ("ds_scenario.dim_p_float", lambda: ds_scenario_from_dict(_ds(dim=4, system={
        "type": "second-order", "dim_p": 2.0}, obstacles=[], x0=[[1.0, 0.0, 0.0, 0.0]])),
     ScenarioError),
    ("ds_scenario.random_n_starts_float", lambda: ds_scenario_from_dict(_ds(
        random={"n_starts": 2.5})), ScenarioError),
]


@pytest.mark.parametrize(("fn", "exc"), [c[1:] for c in BAD], ids=[c[0] for c in BAD])
def test_bad_input_raises_the_library_error(fn: Callable[[], Any], exc: type[Exception]) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(exc) as info:
            fn()
    assert isinstance(info.value, EDSMError)
    assert type(info.value) is exc or exc is InputError  # exactly the kind in the table
    assert str(info.value)  # a message


def test_table_size_and_names() -> None:
    assert len(BAD) >= 150
    names = [c[0] for c in BAD]
    assert len(set(names)) == len(names)


# --- valid unusual inputs: the float64 answer ---------------------------------------------------
def _variants(v: list[float]) -> dict[str, Any]:
    a = np.asarray(v, dtype=np.float64)
    wide = np.zeros(2 * a.size)
    wide[::2] = a
    ro = a.copy()
    ro.setflags(write=False)
    out: dict[str, Any] = {
        "list": list(v),
        "tuple": tuple(v),
        "float32": a.astype(np.float32),
        "float16": a.astype(np.float16),
        "big_endian": a.astype(">f8"),
        "non_contiguous": wide[::2],
        "read_only": ro,
        "numpy_scalars": [np.float64(c) for c in v],
        "object_floats": np.array(list(v), dtype=object),
    }
    if all(float(c).is_integer() for c in v):
        out["ints"] = [int(c) for c in v]
        out["int32_array"] = a.astype(np.int32)
        out["uint8_array"] = a.astype(np.uint8)
    return out


XV = _variants(X)
FV = _variants(F)
XI = _variants([1.0, 0.0])  # integer-valued state for the int variants
FI = _variants([2.0, 1.0])
T_VARIANTS: dict[str, Any] = {
    "int": 0, "numpy_int": np.int64(0), "float32": np.float32(0.0), "zero_d": np.array(0.0),
    "zero_d_int": np.array(0, dtype=np.int16), "big_endian_0d": np.array(0.0, dtype=">f8"),
}


def _same(a: Any, b: Any) -> None:
    a, b = np.asarray(a), np.asarray(b)
    assert a.dtype == np.float64 and b.dtype == np.float64
    np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("kind", sorted(XV))
def test_edsm_modulate_unusual_arrays(kind: str) -> None:
    e = _edsm()
    _same(e.modulate(XV[kind], FV[kind]), e.modulate(np.array(X), np.array(F)))
    _same(e.modulate([XV[kind]], [FV[kind]]), e.modulate(np.array([X]), np.array([F])))


@pytest.mark.parametrize("kind", sorted(XI))
def test_edsm_modulate_integer_valued(kind: str) -> None:
    e = _edsm()
    _same(e.modulate(XI[kind], FI[kind]), e.modulate(np.array([1.0, 0.0]), np.array([2.0, 1.0])))


@pytest.mark.parametrize("kind", sorted(T_VARIANTS))
def test_edsm_and_filter_unusual_time(kind: str) -> None:
    moving = [Sphere([2.0, 0.0], 1.0, velocity=[-0.5, 0.0])]
    e = EDSM(moving)
    _same(e.modulate(X, F, T_VARIANTS[kind]), e.modulate(X, F, 0.0))
    r1 = SafetyFilter(moving).filter(X, F, T_VARIANTS[kind]).value
    _same(r1, SafetyFilter(moving).filter(X, F, 0.0).value)


@pytest.mark.parametrize("kind", sorted(XV))
def test_filter_unusual_arrays(kind: str) -> None:
    ref = SafetyFilter(OBS, reference=_edsm(), input_limits=(-0.8, 0.8)).filter(
        np.array(X), np.array(F)).value
    got = SafetyFilter(OBS, reference=_edsm(), input_limits=(-0.8, 0.8)).filter(
        XV[kind], FV[kind]).value
    _same(got, ref)


@pytest.mark.parametrize("kind", ["list", "float32", "big_endian", "non_contiguous", "read_only"])
def test_dsm_obstacles_and_systems_unusual_arrays(kind: str) -> None:
    x, f = np.array(X), np.array(F)
    _same(DSM(OBS).modulate(XV[kind], FV[kind]), DSM(OBS).modulate(x, f))
    _same(OBS[0].evaluate(XV[kind])[1], OBS[0].evaluate(x)[1])
    _same(evaluate_obstacles(OBS, XV[kind])[0], evaluate_obstacles(OBS, x)[0])
    la = LinearAttractor([0.0, 0.0])
    _same(la(XV[kind]), la(x))
    _same(_nearest().matrix(XV[kind], FV[kind]), _nearest().matrix(x, f))


def test_unusual_constructor_arguments_give_the_float64_object() -> None:
    plain = SafetyFilter(OBS, upper=[0], gamma=2.0, input_limits=(-1.0, 1.0), dt=0.1)
    odd = SafetyFilter(OBS, upper=np.array([0], dtype=np.int32), gamma=np.array(2.0),
                       input_limits=(np.float32(-1.0), np.int64(1)), dt=np.float32(0.1))
    assert odd.upper == plain.upper == (0,)
    assert odd.gamma == plain.gamma and type(odd.gamma) is float
    _same(odd.input_limits[0], plain.input_limits[0])
    assert isinstance(odd.dt, float)
    assert SafetyFilter(OBS, upper=(np.int64(1),)).upper == (1,)
    s1, s2 = Sphere(np.array([2, 0], dtype=np.int8), np.float32(1.0)), Sphere([2.0, 0.0], 1.0)
    _same(s1.h([X])[0:1], s2.h([X])[0:1])
    e1 = Ellipsoid([0, 0], np.array([1, 2]), exponents=np.array([2, 1], dtype=np.uint8))
    e2 = Ellipsoid([0.0, 0.0], [1.0, 2.0], exponents=[2.0, 1.0])
    assert e1.h(X) == e2.h(X)
    ex = ExpandedObstacle([0.0], 1.0, position=np.array([1]), speed=(np.int64(0),),
                          dim=np.int32(3))
    assert ex.position == (1,) and ex.speed == (0,) and ex.dim == 3
    assert type(ex.dim) is int
    assert EDSM([Sphere([2, 0, 0], 1.0)], m=np.int64(1)).m == 1
    assert SecondOrderSystem(np.int64(2), kp=np.float32(2.0)).d == 2
    la = LinearAttractor(np.array([1, 2], dtype=np.int16), A=np.array(-2))
    _same(la.A, -2.0 * np.eye(2))


def test_halfspace_with_a_huge_normal_is_exact() -> None:
    """Was: |normal| overflowed to inf, the normal became 0 and h == 0 everywhere."""
    hs = HalfSpace([1e308, 1e308], 0.0)
    np.testing.assert_allclose(hs.normal, [2**-0.5, 2**-0.5], rtol=1e-15)
    assert hs.h([1.0, 1.0]) == pytest.approx(2**0.5, rel=1e-15)
    assert hs.h([-1.0, 0.0]) < 0.0


def test_huge_but_finite_states_keep_working() -> None:
    """Far away (1e200, 1.7e308) EDSM returns a finite answer and no numpy warning."""
    e = _edsm()
    for x in ([1e200, 0.0], [1.7e308, 1.7e308], [-1.7e308, 1e-300]):
        y = e.modulate(np.array(x), np.array(F))
        assert np.isfinite(y).all()
        np.testing.assert_array_equal(y, F)  # far away and leaving / outside influence
    hs = HalfSpace([1.7e308, 1.7e308], 1e308)
    assert hs.offset == pytest.approx((1e308 / 1.7e308) / 2**0.5, rel=1e-14)


def test_expanded_obstacle_far_away_keeps_its_direction() -> None:
    """|p - c| beyond 1e154 used to overflow |p - c|^2: h was inf and the gradient 0."""
    ob = ExpandedObstacle([2.0, 0.0], 1.0)
    for x in ([1e200, 0.0, 0.0, 0.0], [-1e300, 1e300, 0.0, 0.0]):
        h1, g1, _ = ob.evaluate(x)  # the object's own formulas
        h2, g2, _ = evaluate_obstacles([ob], x)  # the vectorised group
        u = np.array(x[:2]) / np.abs(x[0])
        u /= np.linalg.norm(u)
        np.testing.assert_allclose(g1[2:], u, rtol=1e-15)
        np.testing.assert_allclose(g2[0], g1, rtol=1e-15)
        assert np.isfinite(h1) and h1 == pytest.approx(float(h2[0]), rel=1e-15)
    assert ob.h([3.0, 0.0, 0.0, 0.0]) == pytest.approx(0.0, abs=1e-15)


def test_messages_name_the_value_and_what_was_expected() -> None:
    with pytest.raises(InputError, match=r"gamma must be a real number > 0 \[1/s\], got 'a'"):
        SafetyFilter(OBS, gamma="a")
    with pytest.raises(InputError, match=r"upper\[0\] must be an integer, got 0\.7"):
        SafetyFilter(OBS, upper=[0.7])
    with pytest.raises(InputError, match="complex values are not accepted"):
        _edsm().modulate(CX, F)
    with pytest.raises(ShapeError, match=r"field _wrong_shape returned shape \(3,\), expected"):
        simulate_rk4(_wrong_shape, X, 1.0, 0.1)
    with pytest.raises(ScenarioError, match=r"scenario t \(dict\): 'dim' must be an integer"):
        ds_scenario_from_dict(_ds(dim=2.5))
