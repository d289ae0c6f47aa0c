r"""Cost of one call vs problem size: number of obstacles (1–100) and state dimension (2–10).

For each size, seeded random spheres (radius 0.5) and the linear attractor
:math:`\dot x = -x`; query states are drawn near a random sphere (``h`` in [0.05, 3]) and
outside every other;
each method is called once per query state and every call is timed with
:func:`time.perf_counter` (after a warm-up).  Methods:

* ``dsm`` — :meth:`edsm_qp.DSM.modulate` (single state);
* ``edsm`` — :meth:`edsm_qp.EDSM.modulate` (single state);
* ``edsm-batch`` — :meth:`edsm_qp.EDSM.modulate` on all query states at once, reported per
  state;
* ``edsm+qp`` — :meth:`edsm_qp.qp.SafetyFilter.filter` with the EDSM reference and rows;
* ``cbf-qp`` — the same filter with the nominal reference and CBF rows.

Sweeps: obstacles ``N`` in 1, 2, 5, 10, 20, 50, 100 at dimension 3; dimension ``n`` in
2, 3, 4, 6, 8, 10 with 10 obstacles.  Results per call in microseconds [µs].
"""

from __future__ import annotations

import os
import platform
import time
from collections.abc import Callable
from typing import Any

import numpy as np

__all__ = ["run"]

N_OBSTACLES = (1, 2, 5, 10, 20, 50, 100)
DIMS = (2, 3, 4, 6, 8, 10)
RADIUS = 0.5


def _scene(n: int, N: int, K: int, seed: int) -> tuple[list[Any], np.ndarray]:
    """``N`` spheres in a box of volume proportional to ``N`` and ``K`` query states."""
    from ..obstacles import Sphere, evaluate_obstacles

    rng = np.random.default_rng(seed)
    side = max(3.0, 2.0 * RADIUS * (2.0 * N) ** (1.0 / n))
    centres = rng.uniform(-side / 2, side / 2, size=(N, n)) + 4.0
    obstacles = [Sphere(c, RADIUS) for c in centres]
    X = np.empty((0, n))
    while X.shape[0] < K:
        # near a random sphere: h = |x - c|^2 / R^2 - 1 drawn in [0.05, 3]
        j = rng.integers(0, N, size=2 * K)
        d = rng.normal(size=(2 * K, n))
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        h = rng.uniform(0.05, 3.0, size=(2 * K, 1))
        cand = centres[j] + RADIUS * np.sqrt(1.0 + h) * d
        H, _, _ = evaluate_obstacles(obstacles, cand, 0.0)
        H = np.asarray(H).reshape(cand.shape[0], N)
        X = np.vstack([X, cand[H.min(axis=1) > 0.05]])
    return obstacles, X[:K]


def _time_calls(fn: Callable[[np.ndarray], Any], X: np.ndarray, warm: int) -> np.ndarray:
    for k in range(min(warm, X.shape[0])):
        fn(X[k])
    out = np.empty(X.shape[0])
    clock = time.perf_counter
    for k in range(X.shape[0]):
        x = X[k]
        t0 = clock()
        fn(x)
        out[k] = clock() - t0
    return out


def _stats(seconds: np.ndarray) -> dict[str, float]:
    us = np.asarray(seconds) * 1e6
    return {
        "median_us": float(np.median(us)),
        "p95_us": float(np.percentile(us, 95)),
        "max_us": float(np.max(us)),
        "calls": int(us.size),
    }


def _case(n: int, N: int, K: int, seed: int) -> dict[str, Any]:
    from .. import DSM, EDSM
    from ..qp import SafetyFilter

    obstacles, X = _scene(n, N, K, seed)
    edsm = EDSM(obstacles)
    dsm = DSM(obstacles)
    out: dict[str, Any] = {}
    out["dsm"] = _stats(_time_calls(lambda x: dsm.modulate(x, -x, 0.0), X, 10))
    out["edsm"] = _stats(_time_calls(lambda x: edsm.modulate(x, -x, 0.0), X, 10))
    reps = []
    for _ in range(5):
        t0 = time.perf_counter()
        edsm.modulate(X, -X, 0.0)
        reps.append((time.perf_counter() - t0) / X.shape[0])
    out["edsm-batch"] = {"median_us": float(np.median(reps) * 1e6), "p95_us": None,
                         "max_us": float(np.max(reps) * 1e6), "calls": int(X.shape[0])}
    qp_e = SafetyFilter(obstacles, reference=EDSM(obstacles), rows="edsm")
    qp_c = SafetyFilter(obstacles, rows="cbf")
    out["edsm+qp"] = _stats(_time_calls(lambda x: qp_e.filter(x, -x, 0.0), X, 10))
    out["cbf-qp"] = _stats(_time_calls(lambda x: qp_c.filter(x, -x, 0.0), X, 10))
    return out


def run(quick: bool = False) -> dict[str, Any]:
    """Run the scaling benchmark.

    Parameters
    ----------
    quick
        60 query states per size and a reduced grid (N in 1, 10, 100; n in 2, 6, 10) instead
        of 400 states on the full grid.

    Returns
    -------
    dict
        ``{"area": "scaling", "unit": "us per call", "results": [...], "machine": {...}}``;
        each result has ``sweep`` (``"obstacles"`` or ``"dim"``), ``method``,
        ``n_obstacles``, ``dim`` and ``median_us`` / ``p95_us`` / ``max_us`` / ``calls``.
    """
    K = 60 if quick else 400
    counts = (1, 10, 100) if quick else N_OBSTACLES
    dims = (2, 6, 10) if quick else DIMS
    results: list[dict[str, Any]] = []
    for i, N in enumerate(counts):
        for method, st in _case(3, N, K, seed=100 + i).items():
            results.append({"sweep": "obstacles", "method": method, "n_obstacles": N, "dim": 3,
                            **st})
    for i, n in enumerate(dims):
        for method, st in _case(n, 10, K, seed=200 + i).items():
            results.append({"sweep": "dim", "method": method, "n_obstacles": 10, "dim": n,
                            **st})
    return {
        "area": "scaling",
        "unit": "us per call",
        "quick": quick,
        "query_states": K,
        "results": results,
        "machine": {
            "python": platform.python_version(),
            "numpy": np.__version__,
            "cpu_count": os.cpu_count(),
            "platform": platform.platform(),
        },
    }
