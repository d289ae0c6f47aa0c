"""Item 5(d) of issue 23: first order with an upper part.

The first-order feasibility argument (``ẋ = 0`` meets every bound) does not survive an upper
part (``ẋ_U = f_U`` is fixed); what does (MATH §3b): the bounds can be met together wherever
``z_0 = [f_U; 0]`` meets them — in particular for static obstacles whose barrier does not
depend on the upper states (cylinders along them: ``ḣ_i(z_0) = 0 >= β_i``).  The test: 1,000
seeded scenes, ``x = (x_1, x_2, x_3)`` with ``upper = (2,)``, ``f = -diag(a, a, a_U)(x - x*)``,
2-5 rotated elliptic cylinders along ``x_3`` on the way (gaps down to 0.1), one batch per
scale-factor family (``support.row_scenes``): no barrier below -1e-9 beyond RK4's own error
(refined away), the completion never infeasible along the way, >= 95 % converge, the rest
certified spurious equilibria.
"""

from __future__ import annotations

import numpy as np
from support import row_scenes as rs

from edsm_qp import EDSM, LinearAttractor, exponential, find_spurious_equilibria, power

SEED = 923_700  # issue 23, branch "gains"
NMAX, S = 5, 1000
DT, T_FINAL, TOL, FINE_TOL, REFINE = 0.025, 14.0, 2e-2, 1e-6, 4


def _cylinder_scenes(S, seed):
    rng = np.random.default_rng(seed)
    C = np.zeros((S, NMAX, 3))
    C[:, :, 0] = rs.FAR * (1.0 + np.arange(NMAX))
    axes = np.ones((S, NMAX, 3))
    axes[:, :, 2] = np.inf
    Q = np.broadcast_to(np.eye(3), (S, NMAX, 3, 3)).copy()
    X0, goal, rate = np.zeros((S, 3)), np.zeros((S, 3)), np.zeros((S, 3))
    for s in range(S):
        while True:
            u = rng.normal(size=2)
            u /= np.linalg.norm(u)
            start = rng.uniform(4.0, 6.0) * u
            m = int(rng.integers(2, 6))
            placed: list[tuple[np.ndarray, np.ndarray, float]] = []
            for _ in range(200):
                if len(placed) == m:
                    break
                ax = rng.uniform(0.4, 1.2, 2)
                ang = rng.uniform(0, np.pi)
                r = float(ax.max())
                if placed and rng.random() < 0.5:
                    c0, _, r0 = placed[int(rng.integers(len(placed)))]
                    w = rng.normal(size=2)
                    c = c0 + w / np.linalg.norm(w) * (r0 + r + rng.uniform(0.1, 0.5))
                else:
                    c = start * rng.uniform(0.25, 0.75) + rng.normal(size=2) * 0.8
                if np.linalg.norm(c) < r + 0.4 or np.linalg.norm(c - start) < r + 0.4:
                    continue
                if any(np.linalg.norm(c - c2) < r + r2 + 0.1 for c2, _, r2 in placed):
                    continue
                placed.append((c, np.array([ax[0], ax[1], ang]), r))
            if len(placed) >= 2:
                break
        for i, (c, a, _) in enumerate(placed):
            C[s, i, :2] = c
            axes[s, i, :2] = a[:2]
            co, si = np.cos(a[2]), np.sin(a[2])
            Q[s, i, :2, :2] = [[co, -si], [si, co]]
        X0[s] = [start[0], start[1], rng.uniform(-2, 2)]
        goal[s, 2] = rng.uniform(-1, 1)
        a, aU = rng.uniform(0.7, 2.0), rng.uniform(0.3, 3.0)
        rate[s] = [a, a, aU]
    return rs.RowQuadrics(C, axes, Q), X0, goal, rate


def _run(quad, X0, goal, rate, fams, fam_of, dt, only=None, T=None, dips=None):
    final, min_h, conv, _ = rs.run_families(
        quad, X0, goal, lambda Z, sc: -rate[sc] * (Z - goal[sc]), fams, fam_of, (2,), dt,
        T_FINAL if T is None else T, 2e-2, only=only, dips=dips)
    return final, min_h, conv


def test_row_quadrics_equal_the_real_edsm():
    quad, X0, goal, rate = _cylinder_scenes(10, SEED + 1)
    rng = np.random.default_rng(SEED + 2)
    X = X0 * rng.uniform(0.3, 1.0, (10, 1))
    F = -rate * (X - goal)
    tmpl = EDSM(quad.obstacles(0), upper=(2,), scaling=power(1.5))
    Y = rs.modulate(rs.row_settings(tmpl, quad), quad, np.arange(10), X, F)
    for s in range(10):
        e = EDSM(quad.obstacles(s), upper=(2,), scaling=power(1.5))
        np.testing.assert_allclose(Y[s], e.modulate(X[s], F[s]), rtol=1e-9, atol=1e-12)


def test_first_order_with_an_upper_part_never_enters():
    quad, X0, goal, rate = _cylinder_scenes(S, SEED)
    rng = np.random.default_rng(SEED + 3)
    fams = [power(rng.uniform(0.5, 3.0)), exponential(rng.uniform(0.5, 4.0))]
    fam_of = np.arange(S) % 2
    t_dip: dict[int, float] = {}
    final, min_h, conv = _run(quad, X0, goal, rate, fams, fam_of, DT, dips=t_dip)
    assert min_h.min() >= -TOL, min_h.min()
    deepest = np.argsort(min_h)[:REFINE]
    deepest = deepest[min_h[deepest] < -1e-9]
    if deepest.size:  # RK4's error, not the field's: a finer step (to past the dip) removes it
        T = max(t_dip.get(int(s), T_FINAL) for s in deepest) + 0.5
        fine = _run(quad, X0, goal, rate, fams, fam_of, DT / 5, only=deepest, T=T)[1]
        for s in deepest:
            assert fine[s] >= min(-FINE_TOL, 0.1 * min_h[s]), (s, min_h[s], fine[s])
    # the completion is never infeasible (z_0 = [f_U; 0] meets every bound) on the way
    for s in range(0, S, 25):
        e = EDSM(quad.obstacles(s), upper=(2,), scaling=fams[fam_of[s]])
        for x in (X0[s], 0.5 * (X0[s] + final[s])):
            assert not e.diagnostics(x, -rate[s] * (x - goal[s])).infeasible
    stuck = np.flatnonzero(~conv)
    assert len(stuck) <= 0.05 * S, len(stuck)
    for s in stuck:
        system = LinearAttractor(goal[s], -np.diag(rate[s]))
        found = find_spurious_equilibria(system, quad.obstacles(int(s)), near=final[s],
                                         upper=(2,), tol=5e-2, h_tol=5e-2)
        assert found, (int(s), np.round(final[s], 3))
