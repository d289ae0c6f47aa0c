"""Obstacle contract: values, analytic gradients vs finite differences, numerics, bad input."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from edsm_qp import (
    Ellipsoid,
    ExpandedObstacle,
    HalfSpace,
    InputError,
    NonFiniteError,
    ShapeError,
    Sphere,
    evaluate_obstacles,
)


def fd_grad(obs, x, t, eps=1e-6):
    g = np.zeros_like(x)
    for j in range(x.size):
        e = np.zeros_like(x)
        e[j] = eps
        g[j] = (obs.h(x + e, t) - obs.h(x - e, t)) / (2 * eps)
    dt = (obs.h(x, t + eps) - obs.h(x, t - eps)) / (2 * eps)
    return g, dt


def random_rotation(n, rng):
    q, r = np.linalg.qr(rng.normal(size=(n, n)))
    return q * np.sign(np.diag(r))


@pytest.mark.parametrize("n", [2, 3, 4, 6])
def test_ellipsoid_gradient_matches_finite_differences(n, rng):
    for trial in range(10):
        obs = Ellipsoid(
            rng.normal(size=n), rng.uniform(0.5, 2.0, n),
            exponents=rng.integers(1, 4, n), rotation=random_rotation(n, rng),
            velocity=rng.normal(size=n),
        )
        x = rng.normal(size=n) * 1.5
        t = float(rng.uniform(0, 1))
        h, g, ht = obs.evaluate(x, t)
        g_fd, ht_fd = fd_grad(obs, x, t)
        scale = 1 + np.abs(g).max()
        assert np.allclose(g, g_fd, atol=1e-5 * scale), (trial, g, g_fd)
        assert ht == pytest.approx(ht_fd, abs=1e-5 * scale)


def test_callable_center_velocity_by_central_difference():
    obs = Sphere(lambda t: [np.cos(t), np.sin(t)], 0.5)
    t = 0.7
    assert np.allclose(obs.velocity_at(t), [-np.sin(t), np.cos(t)], atol=1e-8)
    x = np.array([2.0, 0.3])
    _, ht_fd = fd_grad(obs, x, t)
    assert obs.dhdt(x, t) == pytest.approx(ht_fd, rel=1e-6)


def test_sphere_values_and_surface():
    s = Sphere([1.0, 2.0], 2.0)
    assert s.h([3.0, 2.0]) == pytest.approx(0.0)
    assert s.h([1.0, 2.0]) == pytest.approx(-1.0)
    assert s.h([5.0, 2.0]) == pytest.approx(3.0)  # Gamma = (4/2)^2 = 4
    assert np.allclose(s.gradient([3.0, 2.0]), [1.0, 0.0])


def test_halfspace_and_expanded_gradients(rng):
    hs = HalfSpace([0.0, 2.0, 0.0], 2.0)
    assert hs.h([0.0, 3.0, 5.0]) == pytest.approx(2.0)
    x = rng.normal(size=3)
    g_fd, _ = fd_grad(hs, x, 0.0)
    assert np.allclose(hs.gradient(x), g_fd, atol=1e-8)
    for d in (1, 2, 3):
        ex = ExpandedObstacle(rng.normal(size=d) * 3, 1.0, k=1.7, alpha=0.3,
                              velocity=rng.normal(size=d))
        x = rng.normal(size=2 * d) * 2 + 4
        t = 0.4
        h, g, ht = ex.evaluate(x, t)
        g_fd, ht_fd = fd_grad(ex, x, t)
        assert np.allclose(g, g_fd, atol=1e-6 * (1 + abs(g).max()))
        assert ht == pytest.approx(ht_fd, abs=1e-6 * (1 + abs(g).max()))
        # h = k (d - R - alpha) + d_dot with d_dot from the relative velocity
        p, v = x[:d], x[d:]
        c = ex.center_at(t)
        dist = np.linalg.norm(p - c)
        ddot = (p - c) @ (v - ex.velocity) / dist
        assert h == pytest.approx(1.7 * (dist - 1.3) + ddot)


def test_far_away_and_large_exponents_stay_finite():
    e = Ellipsoid([0.0, 0.0, 0.0], [1.0, 1.0, 1.0], exponents=[1, 5, 60])
    X = np.array([[1e6, 0, 0], [0, 1e3, 0], [0, 0, 1e3], [1e200, 1e200, 1e200]])
    h, g, ht = e.evaluate(X)
    assert np.all(np.isfinite(h)) and np.all(np.isfinite(g)) and np.all(np.isfinite(ht))
    assert h[0] == pytest.approx(1e12 - 1)
    assert np.all(h > 1e11)
    s = Sphere([0.0, 0.0], 1.0)
    h2, g2, _ = evaluate_obstacles([s], np.array([[1e200, 0.0]]))
    assert np.all(np.isfinite(h2)) and np.all(np.isfinite(g2))


def test_normal_defined_at_the_centre():
    rot = Rotation.from_euler("z", 30, degrees=True).as_matrix()
    e = Ellipsoid([1.0, 2.0, 3.0], [1.0, 2.0, 3.0], rotation=rot)
    nrm = e.unit_normal([1.0, 2.0, 3.0])
    assert np.all(np.isfinite(nrm)) and np.linalg.norm(nrm) == pytest.approx(1.0)
    assert np.allclose(nrm, rot[:, 0])
    ex = ExpandedObstacle([0.0, 0.0], 1.0)
    h, g, ht = ex.evaluate([0.0, 0.0, 1.0, 0.0])
    assert np.isfinite(h) and np.all(np.isfinite(g)) and np.isfinite(ht)


def test_batch_equals_single_and_set_equals_objects(rng):
    obs = [Sphere(rng.normal(size=3), 1.0, velocity=rng.normal(size=3)),
           Ellipsoid(rng.normal(size=3), [1, 2, 3], exponents=2),
           HalfSpace([0, 0, 1], -3.0),
           Ellipsoid(rng.normal(size=3), [1, 1, 2], rotation=random_rotation(3, rng))]
    X = rng.normal(size=(7, 3))
    H, G, Ht = evaluate_obstacles(obs, X, 0.3)
    for i, o in enumerate(obs):
        h, g, ht = o.evaluate(X, 0.3)
        assert np.allclose(H[:, i], h) and np.allclose(G[:, i], g) and np.allclose(Ht[:, i], ht)
        h1, g1, ht1 = o.evaluate(X[2], 0.3)
        assert h1 == pytest.approx(h[2]) and np.allclose(g1, g[2])


@pytest.mark.parametrize(
    "make, exc, text",
    [
        (lambda: Sphere([0.0, 0.0], 0.0), InputError, "radius"),
        (lambda: Sphere([0.0, 0.0], -1.0), InputError, "-1"),
        (lambda: Ellipsoid([0.0, 0.0], [1.0, -2.0]), InputError, "axes"),
        (lambda: Ellipsoid([0.0, 0.0], [1.0, 2.0, 3.0]), ShapeError, "(2,)"),
        (lambda: Ellipsoid([0.0, 0.0], 1.0, exponents=1.5), InputError, "exponents"),
        (lambda: Ellipsoid([0.0, 0.0], 1.0, rotation=[[1, 1], [0, 1]]), InputError, "orthogonal"),
        (lambda: Sphere([0.0, np.nan], 1.0), NonFiniteError, "center"),
        (lambda: HalfSpace([0.0, 0.0], 1.0), InputError, "non-zero"),
        (lambda: ExpandedObstacle([0.0, 0.0], 1.0, k=0.0), InputError, "k"),
        (lambda: ExpandedObstacle([0.0, 0.0], 1.0, alpha=-1.0), InputError, "alpha"),
        (lambda: Sphere(lambda t: [t, 0.0], 1.0, velocity=[1.0, 0.0]), InputError, "callable"),
        (lambda: Sphere([0.0, 0.0], 1.0, velocity=lambda t: [1.0, 0.0]), InputError, "callable"),
    ],
)
def test_bad_construction_raises_named_errors(make, exc, text):
    with pytest.raises(exc, match=None) as info:
        make()
    assert text in str(info.value)
    assert isinstance(info.value, ValueError)


def test_bad_state_raises():
    s = Sphere([0.0, 0.0], 1.0)
    with pytest.raises(ShapeError, match=r"\(2,\) or \(K, 2\)"):
        s.evaluate([1.0, 2.0, 3.0])
    with pytest.raises(NonFiniteError, match="nan"):
        s.evaluate([1.0, np.nan])
    with pytest.raises(ShapeError, match="same dimension"):
        evaluate_obstacles([s, Sphere([0.0, 0.0, 0.0], 1.0)], [0.0, 0.0])


def test_single_state_cache_never_returns_stale_values(rng):
    from edsm_qp import ObstacleSet

    oset = ObstacleSet([Sphere([0.0, 0.0], 1.0, velocity=[0.3, 0.0]), Sphere([3.0, 1.0], 0.5)])
    xs = rng.normal(size=(5, 2))
    for k in range(20):
        x, t = xs[k % 5], 0.1 * (k % 3)
        h, g, ht = oset.evaluate_one(x, t)
        H, G, Ht = oset.evaluate_batch(x[None, :], t)
        assert np.array_equal(h, H[0]) and np.array_equal(g, G[0]) and np.array_equal(ht, Ht[0])
        assert not h.flags.writeable  # shared result: read-only
