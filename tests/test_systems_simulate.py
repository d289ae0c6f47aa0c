"""Systems, integrators, spurious equilibria and the public API surface."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import expm

import edsm_qp
from edsm_qp import (
    EDSM,
    Ellipsoid,
    HalfSpace,
    InputError,
    LinearAttractor,
    SecondOrderSystem,
    ShapeError,
    Sphere,
    find_spurious_equilibria,
    simulate_ivp,
    simulate_rk4,
)


def test_every_public_name_exists():
    for name in edsm_qp.__all__:
        assert getattr(edsm_qp, name) is not None, name
    assert callable(edsm_qp.SafetyFilter)


def test_linear_attractor_and_second_order_system():
    A = np.array([[-1.0, 2.0], [-2.0, -1.0]])
    sys_ = LinearAttractor([1.0, -1.0], A)
    x = np.array([3.0, 0.5])
    assert np.allclose(sys_(x), A @ (x - [1.0, -1.0]))
    assert np.allclose(sys_(np.vstack([x, x])), np.vstack([sys_(x)] * 2))
    so = SecondOrderSystem(2, kp=2.0, kd=3.0, goal=[1.0, 0.0])
    s = np.array([0.0, 1.0, 0.5, -0.5])
    assert np.allclose(so(s), [0.5, -0.5, -2 * (0 - 1) - 3 * 0.5, -2 * 1 - 3 * -0.5])
    assert so.upper == (0, 1) and np.allclose(so.equilibrium, [1.0, 0.0, 0.0, 0.0])
    with pytest.raises(ShapeError):
        LinearAttractor([0.0, 0.0], np.eye(3))
    with pytest.raises(InputError):
        SecondOrderSystem(0)


def test_rk4_matches_the_exact_solution_and_zoh_is_euler_at_control_rate():
    A = np.array([[-0.5, 1.0], [-1.0, -0.5]])
    sys_ = LinearAttractor([0.0, 0.0], A)
    x0 = np.array([1.0, 0.0])
    tr = simulate_rk4(sys_, x0, 2.0, 0.01)
    assert tr.status == "completed" and tr.t[-1] == pytest.approx(2.0)
    assert np.allclose(tr.final, expm(2.0 * A) @ x0, atol=1e-9)
    # zero-order hold: the field is sampled every 0.1 s and held, x_{k+1} = x_k + T f(x_k)
    held = simulate_rk4(sys_, x0, 1.0, 0.01, control_dt=0.1)
    x = x0.copy()
    for _ in range(10):
        x = x + 0.1 * (A @ x)
    assert np.allclose(held.final, x, atol=1e-12)
    with pytest.raises(InputError, match="multiple"):
        simulate_rk4(sys_, x0, 1.0, 0.01, control_dt=0.015)


def test_rk4_stages_are_the_fourth_order_taylor_step_and_serve_a_batch():
    """One step of :func:`edsm_qp.simulate.rk4_stages` on ``ẋ = A x`` is the Taylor polynomial
    of ``exp(hA)`` to order 4; a ``(K, n)`` batch gives each row's single-state answer; the
    batch integrator's rows equal separate single-state runs."""
    from edsm_qp.simulate import rk4_stages, simulate_rk4_batch

    A = np.array([[-0.5, 1.0], [-1.0, -0.5]])
    h = 0.1
    x = np.array([1.0, -2.0])
    k1, stages = rk4_stages(lambda z, t: z @ A.T, x, 0.0, h)
    hA = h * A
    taylor = np.eye(2) + hA + hA @ hA / 2 + hA @ hA @ hA / 6 + hA @ hA @ hA @ hA / 24
    np.testing.assert_allclose(k1, A @ x, rtol=0, atol=1e-15)
    np.testing.assert_allclose(x + h * stages / 6.0, taylor @ x, rtol=0, atol=1e-14)
    X = np.array([[1.0, -2.0], [0.5, 3.0], [-1.0, 0.0]])
    K1, S = rk4_stages(lambda Z, t: Z @ A.T, X, 0.0, h)
    for row, xr in enumerate(X):
        k1r, sr = rk4_stages(lambda z, t: z @ A.T, xr, 0.0, h)
        np.testing.assert_allclose(K1[row], k1r, rtol=0, atol=1e-15)
        np.testing.assert_allclose(S[row], sr, rtol=0, atol=1e-15)
    sys_ = LinearAttractor([0.0, 0.0], A)
    batch = simulate_rk4_batch(lambda Z, t: Z @ A.T, X, 1.0, 0.01)
    for row, xr in enumerate(X):
        np.testing.assert_allclose(batch.final[row], simulate_rk4(sys_, xr, 1.0, 0.01).final,
                                   rtol=0, atol=1e-12)


def test_ivp_stops_on_the_surface_and_on_convergence():
    obs = [Sphere([3.0, 0.0], 1.0)]
    sys_ = LinearAttractor([6.0, 0.0])
    hit = simulate_ivp(sys_, [0.0, 0.1], 20.0, obs)
    assert hit.status == "surface"
    assert abs(obs[0].h(hit.final)) < 1e-8 and hit.min_h.min() > -1e-8
    e = EDSM(obs)
    ok = simulate_ivp(lambda x, t: e.modulate(x, sys_(x), t), [0.0, 0.1], 40.0, obs,
                      goal=sys_.x_star, goal_tol=1e-3, rtol=1e-8, atol=1e-10)
    assert ok.status == "converged" and ok.min_h.min() > 0.0
    assert np.linalg.norm(ok.final - sys_.x_star) <= 1.001e-3


@pytest.mark.parametrize("n", [2, 3])
def test_spurious_equilibrium_of_a_sphere_behind_the_attractor_line(n):
    x_star = np.zeros(n)
    x_star[0] = 6.0
    c = np.zeros(n)
    c[0] = 3.0
    sys_ = LinearAttractor(x_star)
    found = find_spurious_equilibria(sys_, [Sphere(c, 1.0)], samples=360)
    # f ∥ -n only on the line through x* and c; approaching only on the far side, at x1 = 2
    expect = c.copy()
    expect[0] = 2.0
    assert len(found) >= 1
    for s in found:
        assert np.allclose(s.point, expect, atol=1e-5) and s.residual < 1e-6
    # there the modulated field vanishes (G f = 0 on the surface, f ∥ n)
    e = EDSM([Sphere(c, 1.0)])
    p = expect.copy()
    p[0] -= 1e-9
    assert np.linalg.norm(e.modulate(p, sys_(p))) < 1e-6


def test_spurious_equilibria_of_an_ellipse_match_the_normal_lines():
    # normals of x²/4 + (y-2)²/0.25 = 1 through x* = (0, 5): the vertex (0, 1.5) and the two
    # points with y = 1.8 (p - x* = 2 ∇h there), x = ±2 sqrt(1 - 0.16)
    sys_ = LinearAttractor([0.0, 5.0])
    found = find_spurious_equilibria(sys_, [Ellipsoid([0.0, 2.0], [2.0, 0.5])])
    pts = sorted((tuple(s.point) for s in found), key=lambda p: p[0])
    xe = 2 * np.sqrt(0.84)
    assert np.allclose(pts, [(-xe, 1.8), (0.0, 1.5), (xe, 1.8)], atol=1e-8)
    # a circle has only the far-side point on the line through x* and its centre
    assert len(find_spurious_equilibria(sys_, [Sphere([0.0, 2.0], 0.5)])) == 1
    with pytest.raises(InputError, match="Ellipsoid"):
        find_spurious_equilibria(sys_, [HalfSpace([0.0, 1.0], 0.0)])


def test_the_filter_call_imports_only_numpy_and_the_solver():
    import subprocess
    import sys

    code = (
        "import sys, numpy as np\n"
        "from edsm_qp import EDSM, SafetyFilter, Sphere\n"
        "obs = [Sphere([-2.0, 1.0], 1.0)]\n"
        "flt = SafetyFilter(obs, upper=[0], input_limits=([-1.5], [1.5]),\n"
        "                   reference=EDSM(obs, upper=[0]))\n"
        "flt.filter(np.array([-3.5, 0.3]), np.array([0.3, 0.5]))\n"
        "heavy = ('cvxpy', 'matplotlib', 'dask', 'distributed', 'qpsolvers', 'tqdm',\n"
        "         'scipy.optimize', 'scipy.integrate')\n"
        "print(sorted(m for m in heavy if m in sys.modules))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120, check=True)
    assert out.stdout.strip() == "[]", out.stdout
