"""The shared data of the cbfpy comparison (:func:`edsm_qp.bench.qp.cbf_comparison`,
``benchmarks/bench_cbfpy.py``, ``benchmarks/bench_filter_batch.py``, ``tests/test_qp_core.py``;
numpy only).  Test support, not user API (:mod:`edsm_qp.testing`).

The problem: 2-D single integrator ``ẋ = u``, ``N`` circles ``h_i = |x − c_i|²/R_i² − 1``
(edsm_qp's :class:`~edsm_qp.Sphere`), CBF rows ``∇h_i·u >= −γ h_i`` with ``γ = 1``, box
``|u| <= 2``, ``u_des = −x``.
"""

from __future__ import annotations

import numpy as np

__all__ = ["GAMMA", "OBSTACLE_COUNTS", "U_MAX", "scenes"]

OBSTACLE_COUNTS = (1, 5, 20)
U_MAX = 2.0
GAMMA = 1.0


def scenes(n_states: int = 3000, seed: int = 2026) -> list[dict[str, np.ndarray]]:
    """For each ``N`` in :data:`OBSTACLE_COUNTS`: ``centres (N, 2)``, ``radii (N,)``,
    ``X (n_states, 2)`` states with ``h > 0.05`` for every circle, ``U_des = −X``."""
    out = []
    for N in OBSTACLE_COUNTS:
        rng = np.random.default_rng(seed + N)
        centres = rng.uniform(-3.0, 3.0, (N, 2))
        radii = rng.uniform(0.3, 0.8, N)
        X = np.empty((0, 2))
        while X.shape[0] < n_states:
            cand = rng.uniform(-4.0, 4.0, (4 * n_states, 2))
            h = ((cand[:, None, :] - centres) ** 2).sum(axis=2) / radii**2 - 1.0
            X = np.vstack([X, cand[(h > 0.05).all(axis=1)]])
        X = X[:n_states]
        out.append({"N": np.array(N), "centres": centres, "radii": radii, "X": X, "U_des": -X})
    return out
