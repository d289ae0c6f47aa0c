"""Impenetrability on seeded random clutter (the issue "Safety in clutter").

1,000 scenes — 250 in each of first order 2-D / 3-D (circles, spheres, rotated ellipsoids,
superquadrics) and second order 2-D / 3-D (double integrator, expanded balls, upper part =
positions, starts from rest) — with 2-6 obstacles, gaps down to 0.2 of the smaller radius, two
starts each, RK4 at dt = 0.01 (``support.clutter_harness``: scenes integrated side by side as
one batch).

What is asserted, per class:

* no trajectory penetrates: the smallest barrier value stays above ``-TOL[order]`` (RK4's own
  error while a trajectory slides along a surface at dt = 0.01; of the runs that dip below
  -1e-6, the ``REFINE`` deepest of each chunk are re-run at dt = 0.002, where the undershoot
  must shrink to a tenth or below 1e-5: what is left is the integrator, not the field), and
  for order 2 no ball is ever touched (distance >= R);
* at least 95 % of the trajectories converge; every other one stopped at a spurious
  equilibrium, certified by :func:`find_spurious_equilibria` (``near=`` the final state).

The same holds for DSM (first order, 120 scenes) and for the QP filters without input limits
(6 scenes per class and method, single-state calls). The paper's rule
(``selection="nearest"``) is shown to fail here.
"""

from __future__ import annotations

import numpy as np
import pytest
from support.clutter_harness import run_stack

from edsm_qp import DSM, EDSM, SafetyFilter, clutter_scene, find_spurious_equilibria, simulate_rk4

#: Tolerated barrier undershoot of RK4 at dt = 0.01 (first order: h of the quadric, second
#: order: the expanded barrier k(d - R - α) + ḋ [m/s]).
TOL = {1: 1e-2, 2: 1e-3}
#: An undershoot below -1e-6 must shrink under step refinement (dt 0.01 -> 0.002) to a tenth
#: or below FINE_TOL: it belongs to the integrator (it converges like dt², the field being
#: only Lipschitz), not to the field.
FINE_TOL = 1e-5
#: Scenes of a chunk re-run at the fine step: the deepest dips (re-running every dip cost
#: twice the coarse runs themselves: 27 of 50 second-order 2-D scenes dip below -1e-6, all
#: within 9e-5; measured).
REFINE = 4
SCENES = 250
CHUNK = 50
#: Scenes integrated side by side per batch (10: larger stacks were slower, measured).
STACK = {1: 10, 2: 10}


def _explained(out, order, dim):
    sc = out.scene
    up = sc.upper
    found = find_spurious_equilibria(sc.system, sc.obstacles, near=out.final, upper=up,
                                     tol=5e-2, h_tol=5e-2)
    return bool(found)


def _check(outs, order, dim, make, *, dt_check=True):
    bad = [o for o in outs if o.min_h < -TOL[order]]
    assert not bad, [(o.seed, o.start, o.min_h) for o in bad]
    if order == 2:
        assert min(o.clearance for o in outs) >= 0.0  # the balls themselves are never touched
    if dt_check:
        deepest = sorted((o for o in outs if o.min_h < -1e-6), key=lambda o: o.min_h)
        dips = sorted({o.seed for o in deepest[:REFINE]})
        if dips:  # the integrator, not the field: a finer step removes the undershoot
            coarse = {(o.seed, o.start): o.min_h for o in outs if o.seed in dips}
            fine = run_stack(make, order, dim, dips, dt=0.002)
            for o in fine:
                before = coarse[(o.seed, o.start)]
                assert o.min_h >= min(-FINE_TOL, 0.1 * before), (o.seed, before, o.min_h)
    return outs


@pytest.mark.slow
@pytest.mark.parametrize("order, dim", [(1, 2), (1, 3), (2, 2), (2, 3)])
@pytest.mark.parametrize("chunk", range(SCENES // CHUNK))
def test_default_edsm_never_enters_and_converges(order, dim, chunk):
    def make(obs, upper):
        return EDSM(obs, upper=upper)

    seeds = list(range(chunk * CHUNK, (chunk + 1) * CHUNK))
    outs = []
    stack = STACK[order]
    for a in range(0, CHUNK, stack):
        outs += run_stack(make, order, dim, seeds[a:a + stack], goal_tol=2e-2,
                          t_final=15.0 if order == 1 else 30.0)
    assert len(outs) >= 2 * CHUNK - 5
    _check(outs, order, dim, make)
    stuck = [o for o in outs if not o.converged]
    assert len(stuck) <= 0.05 * len(outs)
    unexplained = [(o.seed, o.start, np.round(o.final, 3)) for o in stuck
                   if not _explained(o, order, dim)]
    assert not unexplained, unexplained


@pytest.mark.slow
@pytest.mark.parametrize("dim", [2, 3])
def test_dsm_never_enters_first_order(dim):
    # one scene at a time: DSM's weights run over every obstacle (no influence cut-off), so
    # stacked scenes would see each other (slightly) and cost O(N²)
    outs = []
    for seed in range(60):
        outs += run_stack(lambda obs, upper: DSM(obs), 1, dim, [seed], goal_tol=2e-2)
    _check(outs, 1, dim, lambda obs, upper: DSM(obs))


@pytest.mark.slow
@pytest.mark.parametrize("order, dim", [(1, 2), (1, 3), (2, 2)])
@pytest.mark.parametrize("method", ["edsm+qp", "dsm+qp", "cbf-qp"])
def test_qp_filters_without_limits_never_enter(order, dim, method):
    """Single-state filter calls: 6 scenes per class and method."""
    if order == 2 and method == "dsm+qp":
        pytest.skip("DSM modulates the upper part too; its QP variant needs the same rows")

    def run(seed, dt):
        sc = clutter_scene(order, dim, seed, n_starts=1)
        ref = {"edsm+qp": EDSM(sc.obstacles, upper=sc.upper),
               "dsm+qp": DSM(sc.obstacles) if order == 1 else None,
               "cbf-qp": None}[method]
        flt = SafetyFilter(sc.obstacles, upper=sc.upper, reference=ref,
                           rows="cbf" if method == "cbf-qp" else "edsm", gamma=1.0)
        f = sc.system

        def field(x, t):
            return flt.filter(x, f(x), t).velocity

        tr = simulate_rk4(field, sc.x0[0], 10.0 if order == 1 else 25.0, dt,
                          obstacles=sc.obstacles, goal=sc.goal, goal_tol=2e-2)
        return float(tr.min_h.min())

    for seed in range(300, 306):
        worst = run(seed, 0.01)
        assert worst >= -TOL[order], (seed, worst)
        if worst < -1e-6:
            assert run(seed, 0.002) >= min(-FINE_TOL, 0.1 * worst), seed


def test_the_papers_rule_enters_on_the_same_scenes():
    """The paper's rule, same scenes and integrator: second-order 2-D scenes are entered."""
    outs = run_stack(lambda obs, upper: EDSM(obs, upper=upper, selection="nearest"), 2, 2,
                     list(range(20)))
    entered = [o for o in outs if o.min_h < -TOL[2]]
    assert len(entered) >= 3
    assert min(o.min_h for o in entered) < -0.1


def test_stacked_scenes_equal_separate_runs():
    """The harness: scenes side by side give each scene's own trajectory (others are beyond
    influence)."""
    def make(obs, upper):
        return EDSM(obs, upper=upper)

    for order in (1, 2):
        together = run_stack(make, order, 2, [3, 4, 5])
        alone = [o for s in (3, 4, 5) for o in run_stack(make, order, 2, [s])]
        for a, b in zip(together, alone):
            assert a.seed == b.seed and a.converged == b.converged
            assert abs(a.min_h - b.min_h) <= 1e-8 * (1 + abs(b.min_h))
            assert np.abs(a.final - b.final).max() <= 1e-6
