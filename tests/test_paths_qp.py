"""Every fast path of the filter QP held equal to its reference, by name.

* the normalisation (:mod:`edsm_qp.qp.problem`): ``normalise`` against ``PATHS``
  ``python_single`` / ``batch_numpy`` / ``c_prepare``;
* the rows (:mod:`edsm_qp.qp.rows`): ``rows_reference`` against ``PATHS`` ``python_single`` /
  ``batch`` / ``c_eval_rows``.

Each path is called directly on seeded inputs chosen so that its rare branches run (shortcut
and round-off shortcut, inactive rows, unbounded and fixed components, clamping to the solvers'
infinity, C's hand-back; half-spaces, moving obstacles, rows at a centre, far-out states).
``CASES`` names the inputs of each path; a path added to a ``PATHS`` table without a case
fails :func:`test_every_normalisation_path_has_cases` / :func:`test_every_row_path_has_cases`.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from edsm_qp.constants import CODE_NONFINITE, SOLVER_INF
from edsm_qp.obstacles import Ellipsoid, ExpandedObstacle, HalfSpace, ObstacleSet, Sphere
from edsm_qp.qp import exact
from edsm_qp.qp import problem as qp_problem
from edsm_qp.qp import rows as qp_rows
from edsm_qp.qp.problem import NormalisedProblem, ProjectionData, as_infinite, normalise
from edsm_qp.scaling import exponential, power

NATIVE = exact.native_available()


# ------------------------------------------------------------------------------------------
# normalisation
def _unit(G: np.ndarray) -> np.ndarray:
    return G / np.linalg.norm(G, axis=1, keepdims=True)


def _data(r, zl, zu, G, b) -> ProjectionData:
    G = np.asarray(G, dtype=float)
    return ProjectionData(np.asarray(r, dtype=float), np.asarray(zl, dtype=float),
                          np.asarray(zu, dtype=float), G, np.asarray(b, dtype=float),
                          np.ones(G.shape[0]))


def _random_solving(seed: int, n: int, N: int) -> ProjectionData:
    """A reference that misses some row (σ > 0), a finite box."""
    rng = np.random.default_rng(seed)
    G = _unit(rng.standard_normal((N, n)))
    r = rng.uniform(-1.0, 1.0, n)
    b = G @ r + rng.uniform(-0.5, 1.0, N)
    b[0] = G[0] @ r + 0.7  # the first row is missed
    return _data(r, np.full(n, -2.0), np.full(n, 2.0), G, b)


def _norm_cases() -> dict[str, ProjectionData]:
    rng = np.random.default_rng(20)
    c: dict[str, ProjectionData] = {}
    for k, (n, N) in enumerate([(2, 1), (2, 5), (3, 8), (4, 20)]):
        c[f"solving_{n}x{N}"] = _random_solving(100 + k, n, N)
    d = _random_solving(7, 3, 4)
    # the reference meets every row: the shortcut
    c["shortcut_feasible"] = d._replace(b=d.G @ d.r - 1.0)
    # a shortfall of round-off size: still the shortcut (σ below the floor)
    c["shortcut_roundoff"] = d._replace(b=d.G @ d.r + np.array([1e-15, -1.0, -1.0, -1.0]))
    # inactive rows (-inf; one with a zero gradient) beside active ones
    G = d.G.copy()
    G[2] = 0.0
    c["inactive_rows"] = d._replace(G=G, b=np.array([d.G[0] @ d.r + 0.3, -np.inf, -np.inf,
                                                     d.G[3] @ d.r - 0.2]))
    # unbounded and half-bounded components, one fixed component (upper part: zl = zu)
    r = rng.uniform(-1.0, 1.0, 4)
    G = _unit(rng.standard_normal((3, 4)))
    c["unbounded_fixed"] = _data(r, [-np.inf, -1.0, r[2], -np.inf], [np.inf, np.inf, r[2], 0.5],
                                 G, G @ r + np.array([0.4, 0.1, -0.3]))
    # the reference outside the box, by far, and a tiny σ: |r − z0|/σ beyond SOLVER_INF
    # (clamped by the solvers' paths, +-inf after as_infinite)
    G = _unit(np.array([[1.0, 0.5], [-0.2, 1.0]]))
    c["clamp_to_solver_inf"] = _data([1e25, -3e24], [-1.0, -1.0], [1.0, 1.0], G,
                                     G @ np.array([1.0, -1.0]) + np.array([1e-6, -1.0]))
    # a reference beyond the solvers' range: C hands the call back to Python
    c["c_hand_back"] = c["clamp_to_solver_inf"]._replace(r=np.array([2.0 * SOLVER_INF, 0.0]))
    # large and small scales (normalisation is scale-free)
    big = _random_solving(11, 2, 3)
    c["scale_1e6"] = _data(big.r * 1e6, big.zl * 1e6, big.zu * 1e6, big.G, big.b * 1e6)
    c["scale_1e-6"] = _data(big.r * 1e-6, big.zl * 1e-6, big.zu * 1e-6, big.G, big.b * 1e-6)
    return c


NORM_INPUTS = _norm_cases()
_PYTHON_NORM = sorted(NORM_INPUTS)
#: the inputs of every normalisation path (all of them reach every branch named above)
CASES: dict[str, list[str]] = {
    "python_single": _PYTHON_NORM,
    "batch_numpy": _PYTHON_NORM,
    "c_prepare": _PYTHON_NORM,
}


def _solves(p: NormalisedProblem, d: ProjectionData) -> bool:
    gap = d.b - d.G @ p.z0
    return bool(p.scale > qp_problem.shortcut_floor(p.z0, d.b, gap))


def _assert_same(p: NormalisedProblem, ref: NormalisedProblem, d: ProjectionData) -> None:
    np.testing.assert_allclose(p.z0, ref.z0, rtol=1e-13, atol=0.0)
    assert _solves(p, d) == _solves(ref, d)
    if not _solves(ref, d):
        return
    assert p.scale == pytest.approx(ref.scale, rel=1e-12)
    for name in ("r", "zl", "zu", "G", "b"):
        got, want = as_infinite(getattr(p, name)), as_infinite(getattr(ref, name))
        np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-12, err_msg=name)


@pytest.mark.parametrize("name", sorted(qp_problem.PATHS))
def test_normalisation_path_equals_the_reference(name: str) -> None:
    if name.startswith("c_") and not NATIVE:
        pytest.skip("extension not built")
    path = qp_problem.PATHS[name]
    for case in CASES[name]:
        d = NORM_INPUTS[case]
        ref = normalise(d)
        got = path(d)
        try:
            _assert_same(got, ref, d)
        except AssertionError as exc:
            raise AssertionError(f"{name} on {case}: {exc}") from exc


def test_every_normalisation_path_has_cases() -> None:
    assert set(qp_problem.PATHS) == set(CASES)


def test_the_normalisation_cases_reach_their_branches() -> None:
    """The inputs really run the rare branches: shortcuts (feasible and round-off), clamping
    to the solvers' infinity, and C's hand-back."""
    ref = {k: normalise(d) for k, d in NORM_INPUTS.items()}
    for k in ("shortcut_feasible", "shortcut_roundoff"):
        assert not _solves(ref[k], NORM_INPUTS[k]), k
    assert 0.0 < ref["shortcut_roundoff"].scale
    assert np.abs(ref["clamp_to_solver_inf"].r).max() > SOLVER_INF
    assert np.isneginf(ref["inactive_rows"].b).sum() == 2
    assert np.isinf(ref["unbounded_fixed"].zl).any() and np.isinf(ref["unbounded_fixed"].zu).any()
    if NATIVE:
        d = NORM_INPUTS["c_hand_back"]
        n, N = d.G.shape[1], d.G.shape[0]
        ws = exact.workspace(n, N, np.ones(n), 1.0, 0.0, 1.0, 1e-6, 0.0)
        code, _, _ = ws.prepare_osqp_rows(
            d.G, d.b, d.r, d.zl, d.zu, np.empty(n + N), np.empty(2 * N, dtype=bool),
            np.zeros(n * (N + 1) + 2 * N + 1), np.zeros(n + N + 1), np.zeros(n + 2 * N + 1),
            np.zeros(n + 2 * N + 1), math.inf)
        assert code == CODE_NONFINITE


def test_batch_normalisation_of_many_states_equals_one_by_one() -> None:
    """``normalise_batch`` on all the cases stacked (same n, N) equals the reference per
    state (the K = 1 adapter above does not mix states)."""
    ds = [_random_solving(300 + k, 3, 4) for k in range(6)]
    ds.append(ds[0]._replace(b=ds[0].G @ ds[0].r - 1.0))  # a shortcut among them
    p = qp_problem.normalise_batch(*(np.array([getattr(d, f) for d in ds])
                                     for f in ("r", "zl", "zu", "G", "b")))
    idx = list(np.flatnonzero(p.solve))
    for k, d in enumerate(ds):
        ref = normalise(d)
        np.testing.assert_allclose(p.z0[k], ref.z0, rtol=1e-13)
        assert bool(p.solve[k]) == _solves(ref, d)
        if p.solve[k]:
            j = idx.index(k)
            for got, want in ((p.r[j], ref.r), (p.zl[j], ref.zl), (p.zu[j], ref.zu),
                              (p.b[j], ref.b)):
                np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-14)


# ------------------------------------------------------------------------------------------
# rows
def _rows_cases() -> dict[str, tuple[ObstacleSet, np.ndarray, np.ndarray, float,
                                      qp_rows.RowSpec]]:
    rng = np.random.default_rng(21)
    out = {}
    spheres = ObstacleSet([Sphere(rng.uniform(-3, 3, 2), float(rng.uniform(0.3, 1.0)))
                           for _ in range(5)])
    for rows, sc in (("edsm", power(1.0)), ("edsm", power(2.0)), ("cbf", power(1.0))):
        x, f = rng.uniform(-4, 4, 2), rng.uniform(-1, 1, 2)
        out[f"spheres_{rows}_{sc.power_inv:g}"] = (spheres, x, f, 0.0,
                                                   qp_rows.RowSpec(rows, 1.5, sc))
    moving = ObstacleSet([Ellipsoid(rng.uniform(-2, 2, 3), rng.uniform(0.5, 1.5, 3),
                                    velocity=rng.uniform(-1, 1, 3)) for _ in range(4)])
    out["moving_ellipsoids_edsm"] = (moving, rng.uniform(-3, 3, 3), rng.uniform(-1, 1, 3), 0.7,
                                     qp_rows.RowSpec("edsm", 0.8, power(1.0)))
    out["moving_ellipsoids_cbf"] = (moving, rng.uniform(-3, 3, 3), rng.uniform(-1, 1, 3), 1.3,
                                    qp_rows.RowSpec("cbf", 2.0, power(1.0)))
    halves = ObstacleSet([HalfSpace(rng.standard_normal(2), float(rng.uniform(-1, 1)))
                          for _ in range(4)])
    out["halfspaces_edsm"] = (halves, rng.uniform(-2, 2, 2), rng.uniform(-1, 1, 2), 0.0,
                              qp_rows.RowSpec("edsm", 1.0, power(1.0)))
    out["halfspaces_cbf"] = (halves, rng.uniform(-2, 2, 2), rng.uniform(-1, 1, 2), 0.0,
                             qp_rows.RowSpec("cbf", 1.0, power(1.0)))
    # at the centre of the second sphere: a vanishing gradient, an inactive row; and inside
    # an obstacle (h < 0: ξ of the clamped h)
    c1 = spheres.obstacles[1].center
    out["inactive_at_centre"] = (spheres, np.array(c1), np.array([0.3, -0.2]), 0.0,
                                 qp_rows.RowSpec("edsm", 1.0, power(1.0)))
    out["inside_obstacle"] = (spheres, np.array(c1) + 0.01, np.array([0.3, -0.2]), 0.0,
                              qp_rows.RowSpec("edsm", 1.0, power(1.0)))
    # far out (|x| ~ 1e160): C hands the rows back to Python
    out["far_out"] = (spheres, np.array([1e160, -1e160]), np.array([1.0, 0.5]), 0.0,
                      qp_rows.RowSpec("edsm", 1.0, power(1.0)))
    # h = (x_1 + x_2) / sqrt(2) + 1e290 overflows at x = (1.5e308, 1.5e308) (offsets are
    # bounded by 1e290, the product is not): C hands back, Python's bound is -inf
    far = ObstacleSet([HalfSpace([1.0, 1.0], -1e290), HalfSpace([0.0, 1.0], 0.5)])
    out["far_halfspaces"] = (far, np.array([1.5e308, 1.5e308]), np.array([1.0, 0.5]), 0.0,
                             qp_rows.RowSpec("cbf", 1.0, power(1.0)))
    # obstacles and ξ that C does not evaluate (Python paths only)
    mixed = ObstacleSet([Sphere([0.0, 0.0], 1.0), HalfSpace([0.0, 1.0], -2.0),
                         Ellipsoid([2.0, 1.0], [1.0, 0.5], exponents=2),
                         Ellipsoid([-2.0, 1.0], [1.0, 0.5],
                                   rotation=[[0.6, -0.8], [0.8, 0.6]], velocity=[0.2, 0.1])])
    out["mixed_kinds"] = (mixed, np.array([1.2, -0.4]), np.array([-0.5, 0.7]), 0.4,
                          qp_rows.RowSpec("edsm", 1.0, power(1.0)))
    out["exponential_xi"] = (spheres, rng.uniform(-4, 4, 2), rng.uniform(-1, 1, 2), 0.0,
                             qp_rows.RowSpec("edsm", 1.0, exponential(0.5)))
    balls = ObstacleSet([ExpandedObstacle([0.5, -0.5], 0.8, k=2.0, alpha=0.1,
                                          velocity=[0.3, 0.0])])
    out["expanded_ball"] = (balls, np.array([1.5, 0.2, 0.4, -0.3]),
                            np.array([0.4, -0.3, 0.1, 0.2]), 0.5,
                            qp_rows.RowSpec("edsm", 1.0, power(1.0)))
    return out


ROW_INPUTS = _rows_cases()
_C_ROWS = ["spheres_edsm_1", "spheres_edsm_0.5", "spheres_cbf_1", "moving_ellipsoids_edsm",
           "moving_ellipsoids_cbf", "halfspaces_edsm", "halfspaces_cbf", "inactive_at_centre",
           "inside_obstacle", "far_out", "far_halfspaces"]
ROW_CASES: dict[str, list[str]] = {
    "python_single": sorted(ROW_INPUTS),
    "batch": sorted(ROW_INPUTS),
    "c_eval_rows": _C_ROWS,
}


@pytest.mark.parametrize("name", sorted(qp_rows.PATHS))
def test_row_path_equals_the_reference(name: str) -> None:
    if name.startswith("c_") and not NATIVE:
        pytest.skip("extension not built")
    path = qp_rows.PATHS[name]
    for case in ROW_CASES[name]:
        oset, x, f, t, spec = ROW_INPUTS[case]
        G0, b0 = qp_rows.rows_reference(oset, x, f, t, spec)
        G1, b1 = path(oset, x, f, t, spec)
        np.testing.assert_allclose(G1, G0, rtol=1e-12, atol=1e-15, err_msg=f"{name} {case} G")
        np.testing.assert_allclose(b1, b0, rtol=1e-12, atol=1e-13, err_msg=f"{name} {case} b")


def test_every_row_path_has_cases() -> None:
    assert set(qp_rows.PATHS) == set(ROW_CASES)
    assert set(ROW_CASES["c_eval_rows"]) <= set(ROW_INPUTS)


def test_the_row_cases_reach_their_branches() -> None:
    """An inactive row at a centre, h < 0 inside, moving obstacles (∂h/∂t ≠ 0), and the C
    hand-back far out; the C cases are all ones C evaluates."""
    _, b = qp_rows.rows_reference(*ROW_INPUTS["inactive_at_centre"])
    assert np.isneginf(b).sum() == 1
    oset, x, _, t, _ = ROW_INPUTS["inside_obstacle"]
    assert (oset.evaluate_one(x, t)[0] < 0).any()
    oset, x, _, t, _ = ROW_INPUTS["moving_ellipsoids_edsm"]
    assert (oset.evaluate_one(x, t)[2] != 0).all()
    if not NATIVE:
        return
    for case in _C_ROWS:
        oset, x, f, t, spec = ROW_INPUTS[case]
        n, N = x.shape[0], len(oset)
        ws = exact.workspace(n, N, np.ones(n), 1.0, 0.0, 1.0, 1e-6, 0.0)
        assert qp_rows.load_native_obstacles(ws, oset, spec.rows, spec.gamma,
                                             spec.scaling.power_inv), case
        code = ws.rows(x, f, float(t), np.empty((N, n)), np.empty(N))
        assert (code == CODE_NONFINITE) == case.startswith("far_"), case


def test_batch_rows_of_many_states_equal_one_by_one() -> None:
    """The batch rows of several states at once equal the reference per state."""
    oset, _, _, t, spec = ROW_INPUTS["moving_ellipsoids_edsm"]
    rng = np.random.default_rng(22)
    X, F = rng.uniform(-3, 3, (7, 3)), rng.uniform(-1, 1, (7, 3))
    H, Gr, Ht = oset.evaluate_batch(X, t)
    xi_fn, xi = qp_rows.xi_functions(spec)
    target, norm = qp_rows.row_bounds_batch(H, Gr, Ht, F, -spec.gamma, xi_fn, xi)
    G, b = qp_rows.unit_rows_batch(target, Gr, norm)
    for k in range(7):
        G0, b0 = qp_rows.rows_reference(oset, X[k], F[k], t, spec)
        np.testing.assert_allclose(G[k], G0, rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(b[k], b0, rtol=1e-12, atol=1e-13)
