"""The safe rule's output is continuous in the state (issue 23, item 4): no jump above
1e-6 |f| under bisection along random lines through seeded 2-D clutter (the tail effect used
to switch an obstacle's term to ``f`` where the field starts to leave it: jumps up to
0.99 |f|), first order (circles, rotated ellipsoids, superquadrics) and second order (expanded
balls with gains drawn per ball)."""

from __future__ import annotations

import numpy as np
import pytest

from edsm_qp import EDSM, clutter_scene

SEED = 923_500  # issue 23, branch "gains"
SAMPLES, HALVINGS = 48, 42


def _max_jump(e, oset, A, B, field):
    """Bisect every sampling interval of the lines ``A + s (B - A)`` (``A``, ``B`` ``(L, n)``)
    towards its larger change, all at once; returns the change ``|Δy| / |f|`` left on each
    interval after HALVINGS halvings (a continuous field leaves ~0), over intervals outside
    every obstacle."""
    L, n = A.shape
    s = np.linspace(0.0, 1.0, SAMPLES)
    lo = np.repeat(s[None, :-1], L, axis=0).ravel()
    hi = np.repeat(s[None, 1:], L, axis=0).ravel()
    line = np.repeat(np.arange(L), SAMPLES - 1)
    valid = np.ones(lo.size, dtype=bool)

    def at(u):
        X = A[line] + u[:, None] * (B - A)[line]
        F = field(X)
        return X, F, e.modulate(X, F)

    Xl, _, Yl = at(lo)
    Xh, _, Yh = at(hi)
    valid &= (oset.evaluate_batch(Xl, 0.0)[0].min(axis=1) > 1e-3) & (
        oset.evaluate_batch(Xh, 0.0)[0].min(axis=1) > 1e-3)
    for _ in range(HALVINGS):
        mid = 0.5 * (lo + hi)
        Xm, _, Ym = at(mid)
        valid &= oset.evaluate_batch(Xm, 0.0)[0].min(axis=1) > 1e-3
        left = np.linalg.norm(Ym - Yl, axis=1) >= np.linalg.norm(Yh - Ym, axis=1)
        hi = np.where(left, mid, hi)
        lo = np.where(left, lo, mid)
        Yh = np.where(left[:, None], Ym, Yh)
        Yl = np.where(left[:, None], Yl, Ym)
    X, F, _ = at(0.5 * (lo + hi))
    jump = np.linalg.norm(Yh - Yl, axis=1) / np.maximum(np.linalg.norm(F, axis=1), 1e-300)
    return jump[valid], int(valid.sum())


@pytest.mark.parametrize("order", [1, 2])
def test_no_jump_along_random_lines_through_clutter(order):
    rng = np.random.default_rng(SEED + order)
    worst, checked = 0.0, 0
    for seed in range(SEED, SEED + 12):
        sc = clutter_scene(order, 2, seed, n_starts=1)
        e = EDSM(sc.obstacles, upper=sc.upper)
        oset = e.obstacle_set
        C = np.array([b.center_at(0.0) for b, _ in sc.bodies])
        L = 15  # lines a scene: through a point near an obstacle, random direction
        P = C[rng.integers(len(C), size=L)] + rng.normal(size=(L, 2)) * 1.2
        dirn = rng.normal(size=(L, 2))
        dirn /= np.linalg.norm(dirn, axis=1, keepdims=True)
        if order == 1:
            A, B = P - 3.0 * dirn, P + 3.0 * dirn
        else:  # a line in (p, v): velocities along it too
            V0, V1 = rng.normal(size=(L, 2)), rng.normal(size=(L, 2))
            A, B = np.hstack([P - 3.0 * dirn, V0]), np.hstack([P + 3.0 * dirn, V1])
        jump, k = _max_jump(e, oset, A, B, sc.system)  # the nominal field, batched
        checked += k
        worst = max(worst, float(jump.max(initial=0.0)))
    assert checked >= 12 * 15 * (SAMPLES - 1) * 0.5
    assert worst <= 1e-6, worst
