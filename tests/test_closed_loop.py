"""Closed loop: EDSM and DSM trajectories stay outside obstacles and reach the attractor.

Event-based integration (solve_ivp with a terminal event on every obstacle surface); seeded
random scenes of 1-5 non-overlapping spheres / ellipses in 2-D and 3-D.

rtol = 1e-5: EDSM's nearest-m selection switches rows where a nearer obstacle starts to
approach, a discontinuity of the field along which a tight-tolerance adaptive integrator
crawls (1e-7 took up to 37,000 steps on one run); the surface events are located exactly either
way.
"""

from __future__ import annotations

import numpy as np
import pytest

from edsm_qp import (
    DSM,
    EDSM,
    Ellipsoid,
    LinearAttractor,
    SecondOrderSystem,
    Sphere,
    find_spurious_equilibria,
    simulate_ivp,
)


def random_scene(n, rng):
    """1-5 non-overlapping obstacles between a start region and the attractor at the origin."""
    N = int(rng.integers(1, 6))
    obs, rad = [], []
    while len(obs) < N:
        c = rng.uniform(-4, 4, n)
        c[0] = rng.uniform(1.5, 7.0)
        if rng.random() < 0.5:
            r = rng.uniform(0.4, 1.0)
            o, bound = Sphere(c, r), r
        else:
            a = rng.uniform(0.4, 1.2, n)
            q, _ = np.linalg.qr(rng.normal(size=(n, n)))
            o, bound = Ellipsoid(c, a, rotation=q), float(a.max())
        if np.linalg.norm(c) < bound + 0.5:
            continue
        if all(np.linalg.norm(c - p.center) > bound + b + 0.4 for p, b in zip(obs, rad)):
            obs.append(o)
            rad.append(bound)
    return obs, rad


def random_start(n, obs, rad, rng):
    while True:
        x0 = rng.uniform(-3, 3, n)
        x0[0] = rng.uniform(8.5, 10.0)
        if all(np.linalg.norm(x0 - o.center) > b + 0.3 for o, b in zip(obs, rad)):
            return x0


def run(method, system, x0, obs):
    return simulate_ivp(lambda x, t: method.modulate(x, system(x), t), x0, 40.0, obs,
                        goal=system.x_star, goal_tol=1e-2, rtol=1e-5, atol=1e-7)


@pytest.mark.parametrize("n, scenes, starts", [(2, 12, 10), (3, 10, 10)])
def test_random_scenes_never_enter_and_converge(n, scenes, starts):
    rng = np.random.default_rng(1000 + n)
    system = LinearAttractor(np.zeros(n))
    total = stuck = 0
    for _ in range(scenes):
        obs, rad = random_scene(n, rng)
        methods = [EDSM(obs), DSM(obs)]
        spurious = None
        for _ in range(starts):
            x0 = random_start(n, obs, rad, rng)
            for method in methods:
                tr = run(method, system, x0, obs)
                total += 1
                assert tr.status != "surface", (method, x0, tr.min_h)
                assert tr.min_h.min() >= -1e-6
                if tr.status != "converged":
                    # only a spurious equilibrium (f ∥ n on a surface) may hold it back
                    if spurious is None:
                        spurious = find_spurious_equilibria(system, obs, samples=360)
                    d = min((np.linalg.norm(tr.final - s.point) for s in spurious), default=np.inf)
                    assert d < 0.1, (method, x0, tr.final, tr.status)
                    stuck += 1
    assert total >= 2 * scenes * starts
    assert stuck <= 0.05 * total


def test_seed_case5_double_integrator_dsm_breaks_upper_part_edsm_keeps_it():
    """The seed's Case 4/5: ẋ₁ = x₂ with a circle in the (x₁, x₂) plane."""
    so = SecondOrderSystem(1, kp=1.0, kd=1.0)
    obs = [Sphere([-2.5, 2.2], 0.6)]
    x0 = np.array([-4.0, 2.0])
    nominal = simulate_ivp(lambda x, t: so(x), x0, 30.0, obs, rtol=1e-9, atol=1e-12)
    assert nominal.status == "surface"  # the original trajectory hits the obstacle
    results = {}
    for name, method in (("edsm", EDSM(obs, upper=so.upper)), ("dsm", DSM(obs))):
        tr = simulate_ivp(lambda x, t, m=method: m.modulate(x, so(x), t), x0, 30.0, obs,
                          goal=so.equilibrium, goal_tol=1e-3, rtol=1e-9, atol=1e-12)
        assert tr.status == "converged" and tr.min_h.min() > 0.0
        results[name] = np.abs(tr.xdot[:, 0] - tr.x[:, 1]).max()
    assert results["edsm"] <= 1e-12
    assert results["dsm"] > 0.5  # DSM's modulated velocity cannot be realised (ẋ₁ ≠ x₂)
