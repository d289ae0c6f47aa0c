"""Test support shared by the EDSM property tests (not a test module): the random draws that
complete a scene — nominal velocity, scale factors, free vectors and time — in one place."""

from __future__ import annotations

from typing import Any

import numpy as np

from edsm_qp import exponential, power


def draw_field(
    rng: np.random.Generator, n: int, moving: bool
) -> tuple[np.ndarray, Any, Any, float]:
    """``(f, scaling, free, t)``: ``f ~ N(0, 4 I)``, ``power`` or ``exponential`` scale factors,
    orthogonal (60 %) or biased free vectors, ``t ∈ [0, 2]`` s for moving obstacles."""
    f = rng.normal(size=n) * 2
    scaling = power(float(rng.uniform(0.5, 3))) if rng.random() < 0.5 else exponential(
        float(rng.uniform(0.2, 2)))
    free = "orthogonal" if rng.random() < 0.6 else ("biased", float(rng.uniform(-2, 2)))
    t = float(rng.uniform(0, 2)) if moving else 0.0
    return f, scaling, free, t
