"""DSM baseline: E D E⁻¹ form, the 2012 weights, moving obstacles, tail effect."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import null_space

from edsm_qp import DSM, InputError, Sphere, evaluate_obstacles
from edsm_qp.dsm import dsm_weights


@pytest.mark.parametrize("n", [2, 3, 5])
def test_single_obstacle_matches_E_D_Einv(n, rng):
    obs = [Sphere(rng.normal(size=n), 1.2)]
    dsm = DSM(obs, rho=1.5, tail_effect=False)
    for _ in range(20):
        x = rng.normal(size=n) * 3
        f = rng.normal(size=n)
        h, g, _ = evaluate_obstacles(obs, x)
        gamma = max(1 + h[0], 1.0)
        E = np.column_stack([g[0], null_space(g[0][None, :])])  # [n, e_1 ... e_{n-1}]
        lam_n, lam_e = 1 - gamma ** (-1 / 1.5), 1 + gamma ** (-1 / 1.5)
        D = np.diag([lam_n] + [lam_e] * (n - 1))
        M = E @ D @ np.linalg.inv(E)
        assert np.allclose(dsm.matrix(x, f), M, atol=1e-12)
        assert np.allclose(dsm.modulate(x, f), M @ f, atol=1e-12)


def test_weights_match_hand_computation():
    h = np.array([1.0, 2.0, 4.0])
    w0 = (2 / (1 + 2)) * (4 / (1 + 4))
    w1 = (1 / (2 + 1)) * (4 / (2 + 4))
    w2 = (1 / (4 + 1)) * (2 / (4 + 2))
    assert np.allclose(dsm_weights(h), [w0, w1, w2])
    assert np.allclose(dsm_weights(np.array([0.0, 3.0])), [1.0, 0.0])  # on a surface
    assert np.allclose(dsm_weights(np.array([[5.0]])), [[1.0]])


def test_multi_obstacle_product_by_hand(rng):
    obs = [Sphere([0.0, 0.0], 1.0), Sphere([3.0, 1.0], 1.0), Sphere([-2.0, 3.0], 0.5)]
    dsm = DSM(obs, rho=1.0, tail_effect=False)
    x, f = np.array([1.2, 1.4]), np.array([-1.0, 0.3])
    h, g, _ = evaluate_obstacles(obs, x)
    w = dsm_weights(h)
    M = np.eye(2)
    for k in range(3):
        nh = g[k] / np.linalg.norm(g[k])
        ln, le = 1 - w[k] / (1 + h[k]), 1 + w[k] / (1 + h[k])
        M = M @ (le * np.eye(2) + (ln - le) * np.outer(nh, nh))
    assert np.allclose(dsm.matrix(x, f), M)
    assert np.allclose(dsm.modulate(x, f), M @ f)


def test_moving_obstacle_relative_velocity_and_tail_effect():
    c_dot = np.array([0.5, -0.2])
    obs = [Sphere([2.0, 0.0], 1.0, velocity=c_dot)]
    dsm = DSM(obs)
    x, f = np.array([0.5, 0.3]), np.array([1.0, 0.0])
    M = dsm.matrix(x, f)
    assert np.allclose(dsm.modulate(x, f), M @ (f - c_dot) + c_dot)
    # moving with the obstacle: relative velocity zero, output is the obstacle velocity
    assert np.allclose(dsm.modulate(x, c_dot), c_dot)
    # leaving the obstacle (tail effect): unmodulated
    away = np.array([-1.0, 0.0])
    assert np.allclose(DSM([Sphere([2.0, 0.0], 1.0)]).modulate(x, away), away)
    no_tail = DSM([Sphere([2.0, 0.0], 1.0)], tail_effect=False)
    assert not np.allclose(no_tail.modulate(x, away), away)


def test_surface_normal_rate_vanishes():
    obs = [Sphere([0.0, 0.0, 0.0], 1.0)]
    x = np.array([1.0, 0.0, 0.0])
    y = DSM(obs).modulate(x, np.array([-1.0, 0.4, 0.1]))
    assert abs(y[0]) < 1e-12


def test_bad_input():
    with pytest.raises(InputError, match="rho"):
        DSM([Sphere([0.0, 0.0], 1.0)], rho=0.0)
    with pytest.raises(InputError):
        DSM([Sphere([0.0, 0.0], 1.0)]).modulate([np.nan, 0.0], [1.0, 0.0])
