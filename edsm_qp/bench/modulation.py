"""Benchmark of the closed-form modulation: one call and batches.

Cases (seeded scenes, the state a little outside the nearest obstacle and heading into it so
that the modulation does its full work):

* one :meth:`EDSM.modulate <edsm_qp.EDSM.modulate>` / :meth:`DSM.modulate
  <edsm_qp.DSM.modulate>` call — 2-D with 1 and 5 obstacles, 3-D with 5, 6-D with 5 (EDSM
  with and without an upper part);
* batch throughput — states per second for ``K = 10⁴`` states, 2-D, 5 obstacles.

Targets (this project's): one 2-D 5-obstacle EDSM call ≤ 25 µs median; batch ≥ 2·10⁶ state
evaluations per second.
"""

from __future__ import annotations

import os
import platform
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from .. import DSM, EDSM, Sphere, __version__

__all__ = ["run"]

TARGET_SINGLE_US = 25.0
TARGET_BATCH_PER_S = 2e6


def _stats(samples: list[float]) -> dict[str, float]:
    a = np.asarray(samples) * 1e6
    return {
        "median_us": float(np.median(a)),
        "p95_us": float(np.percentile(a, 95)),
        "max_us": float(a.max()),
        "calls": int(a.size),
    }


def _scene(n: int, N: int, seed: int) -> tuple[list[Sphere], np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    obs = [Sphere([2.0] + [0.0] * (n - 1), 1.0)]
    half = 6.0 * max(1.0, (N / 5.0) ** (1.0 / n))  # room for N spheres 2.5 apart
    while len(obs) < N:
        c = rng.uniform(-half, half, n)
        if all(np.linalg.norm(c - o.center) > 2.5 for o in obs) and np.linalg.norm(c) > 2.0:
            obs.append(Sphere(c, float(rng.uniform(0.5, 1.0))))
    x = np.zeros(n)
    x[0] = 0.6
    x[1] = 0.2
    f = np.zeros(n)
    f[0] = 1.0
    return obs, x, f


def _time_calls(fn: Callable[[], Any], calls: int) -> list[float]:
    for _ in range(min(200, calls)):
        fn()
    out = []
    clock = time.perf_counter
    for _ in range(calls):
        t0 = clock()
        fn()
        out.append(clock() - t0)
    return out


def run(quick: bool = False) -> dict[str, Any]:
    """Run the modulation benchmark.

    Parameters
    ----------
    quick
        Fewer calls (a smoke test; numbers noisier).

    Returns
    -------
    dict
        JSON-ready: per-case latency statistics [µs], batch throughput [states/s], targets and
        whether they were met, machine information.
    """
    calls = 500 if quick else 3000
    single: list[dict[str, Any]] = []
    cases = [(2, 1, ()), (2, 5, ()), (3, 5, ()), (6, 5, ()), (6, 5, (0, 1, 2))]
    for n, N, upper in cases:
        obs, x, f = _scene(n, N, seed=n * 100 + N)
        for name, method in (("edsm", EDSM(obs, upper=upper)),
                             ("edsm-nearest", EDSM(obs, upper=upper, selection="nearest")),
                             ("dsm", DSM(obs))):
            if name == "dsm" and upper:
                continue
            def call(m: EDSM | DSM = method, x: np.ndarray = x, f: np.ndarray = f) -> None:
                m.modulate(x, f, 0.0)

            st = _stats(_time_calls(call, calls))
            label = name if not upper else f"{name} upper={len(upper)}"
            single.append({"name": label, "dim": n, "n_obstacles": N, **st})
    obs, _, _ = _scene(2, 5, seed=205)
    rng = np.random.default_rng(7)
    K = 10_000
    X = rng.uniform(-7, 7, (K, 2))
    F = -X + rng.normal(size=(K, 2))
    batch: list[dict[str, Any]] = []
    reps = 5 if quick else 30
    for name, method in (("edsm", EDSM(obs)), ("edsm-nearest", EDSM(obs, selection="nearest")),
                         ("dsm", DSM(obs))):
        def call_batch(m: EDSM | DSM = method) -> None:
            m.modulate(X, F, 0.0)

        samples = _time_calls(call_batch, reps)
        med = float(np.median(samples))
        batch.append({"name": name, "dim": 2, "n_obstacles": 5, "K": K,
                      "median_ms": med * 1e3, "states_per_s": K / med})
    # cost against the number of obstacles (2-D, default safe rule): single call and batch
    scaling: list[dict[str, Any]] = []
    for N in (1, 2, 5, 10, 20, 50):
        obs_n, x, f = _scene(2, N, seed=900 + N)
        e = EDSM(obs_n)

        def call_n(m: EDSM = e, x: np.ndarray = x, f: np.ndarray = f) -> None:
            m.modulate(x, f, 0.0)

        st = _stats(_time_calls(call_n, calls // 3))
        Xn = rng.uniform(-7, 7, (2000, 2))
        Fn = -Xn

        def call_nb(m: EDSM = e, X: np.ndarray = Xn, F: np.ndarray = Fn) -> None:
            m.modulate(X, F, 0.0)

        med = float(np.median(_time_calls(call_nb, max(reps // 3, 3))))
        scaling.append({"n_obstacles": N, "single_median_us": st["median_us"],
                        "batch_us_per_state": med / 2000 * 1e6})
    e2 = next(s for s in single if s["name"] == "edsm" and s["dim"] == 2
              and s["n_obstacles"] == 5)
    b2 = next(b for b in batch if b["name"] == "edsm")
    return {
        "area": "modulation",
        "single_call": single,
        "batch": batch,
        "obstacle_scaling": scaling,
        "targets": {
            "single_2d_5obs_edsm_median_us": TARGET_SINGLE_US,
            "single_met": bool(e2["median_us"] <= TARGET_SINGLE_US),
            "batch_states_per_s": TARGET_BATCH_PER_S,
            "batch_met": bool(b2["states_per_s"] >= TARGET_BATCH_PER_S),
        },
        "machine": {
            "python": platform.python_version(),
            "numpy": np.__version__,
            "edsm_qp": __version__,
            "cpus": os.cpu_count(),
            "platform": platform.platform(),
            "loadavg": list(os.getloadavg()) if hasattr(os, "getloadavg") else None,
        },
    }
