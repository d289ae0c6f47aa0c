"""The CBF-QP filter never leaves a set of half-spaces, on 1,000 seeded random scenes (the
half-space rows are evaluated in C on the default path).

The argument.  For a half-space ``h(x) = n̂·x − b`` (``|n̂| = 1``) and a single integrator
``ẋ = u`` held over a step (zero-order hold, as a control loop applies it), ``h`` is linear, so

    h(x + dt u) = h(x) + dt n̂·u  >=  h(x) − dt γ h(x) = (1 − γ dt) h(x)

whenever the row ``n̂·u >= −γ h(x)`` holds.  With ``h >= 0`` at the start and ``γ dt <= 1``
no ``h`` can cross zero.  The rows can always all hold: ``u = 0`` meets every one where every
``h >= 0``, and it is inside the box.  So the filter must answer ``"solved"`` (no slack) on every
call, and then ``min h`` stays ``>= 0`` up to the solve's accuracy: the compiled exact solve is
exact to round-off (``min h >= -1e-12``); OSQP's polished answer meets the rows to ~1e-11 here
(``"solved"`` promises ``slack_tol · σ``, 1e-5 relative; the test holds it to 1e-9).

What the test tries in order to break it: clutter (3–5 half-spaces), narrow slabs (two
opposite half-spaces 0.02–0.5 apart), starts on a boundary (``h = 0``), goals outside the safe
set (the nominal input pushes into the walls), 2-D and 3-D, the OSQP default and ``solver="exact"``.
"""

from __future__ import annotations

import numpy as np
import pytest

from edsm_qp.obstacles import HalfSpace
from edsm_qp.qp import SafetyFilter

GAMMA, DT, STEPS, U_MAX = 1.0, 0.02, 60, 2.0
SCENES = 500  # per dimension: 1,000 in all


def scene(rng, dim):
    """Half-spaces that all contain the start ``x0``; some through it (h = 0), a slab."""
    x0 = rng.uniform(-1.0, 1.0, dim)
    normals, offsets = [], []
    for _ in range(int(rng.integers(1, 4))):
        n = rng.normal(size=dim)
        n /= np.linalg.norm(n)
        d = 0.0 if rng.random() < 0.3 else float(rng.exponential(0.3))
        normals.append(n)
        offsets.append(float(n @ x0) - d)
    n = rng.normal(size=dim)
    n /= np.linalg.norm(n)
    gap = float(rng.uniform(0.02, 0.5))
    d1 = float(rng.uniform(0.0, gap))
    normals += [n, -n]
    offsets += [float(n @ x0) - d1, float(-n @ x0) - (gap - d1)]
    goal = x0 + rng.normal(0.0, 2.0, dim)  # usually outside the safe set
    return [HalfSpace(nv, o) for nv, o in zip(normals, offsets)], x0, goal


@pytest.mark.parametrize("solver", ["osqp", "exact"])
@pytest.mark.parametrize("dim", [2, 3])
def test_the_cbf_filter_never_leaves_the_halfspaces(dim, solver):
    rng = np.random.default_rng(1000 * dim + (solver == "exact"))
    worst, pushed = np.inf, 0
    for _ in range(SCENES):
        obs, x, goal = scene(rng, dim)
        N = np.array([o.normal for o in obs])
        b = np.array([o.offset for o in obs])
        flt = SafetyFilter(obs, input_limits=(-U_MAX, U_MAX), rows="cbf", gamma=GAMMA,
                           solver=solver)
        assert flt._fused
        for _ in range(STEPS):
            u_nom = 3.0 * (goal - x)
            res = flt.filter(x, u_nom)
            assert res.status == "solved" and not res.violated.any(), res.status
            assert np.all(np.abs(res.velocity) <= U_MAX)
            pushed += int(np.abs(res.velocity - u_nom).max() > 1e-6)
            x = x + DT * res.velocity
            h = N @ x - b
            worst = min(worst, float(h.min()))
    assert worst >= (-1e-12 if solver == "exact" else -1e-9), worst
    # the filter had work to do: most calls changed the nominal input
    assert pushed > 0.5 * SCENES * STEPS, pushed
