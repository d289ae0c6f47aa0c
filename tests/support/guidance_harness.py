"""The Γ-invariance study shared by the planar and the 3-D guidance tests."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from edsm_qp.guidance import simulate


def gamma_invariance(make_scene: Callable[[np.random.Generator], Any], seed: int,
                     n_runs: int) -> tuple[int, float, list[Any]]:
    """Fly ``pn+edsm`` on ``n_runs`` random single-obstacle scenes that start with ``Γ >= 0``
    (the invariant is only claimed where it holds at the start), asserting ``Γ >= -1e-3`` and
    a clearance above ``-1e-3`` on each; returns how many pressed against the surface (Γ fell
    below half its start), the smallest Γ and the results."""
    rng = np.random.default_rng(seed)
    acted, worst, results = 0, math.inf, []
    while len(results) < n_runs:
        sc = make_scene(rng)
        res = simulate(sc, "pn+edsm")
        gam = res.gamma()[:, 0]
        if gam[0] < 0.0:
            continue
        worst = min(worst, float(gam.min()))
        acted += int(gam.min() < 0.5 * gam[0])
        assert gam.min() >= -1e-3, (sc.to_dict(), float(gam.min()))
        assert np.all(res.metrics.min_clearance > -1e-3)
        results.append(res)
    return acted, worst, results
