"""The CBF-QP of ``edsm_qp.bench.qp``'s cbfpy comparison, solved by cbfpy (JAX).

cbfpy 0.1.0 needs JAX, which is not a dependency of edsm_qp: run this script in its own
environment and the QP benchmark reads its result::

    python -m venv /tmp/cbfpy-env
    /tmp/cbfpy-env/bin/pip install "cbfpy==0.1.0" "elastiqp==0.2.0"   # ElastiQP backend
    /tmp/cbfpy-env/bin/python benchmarks/bench_cbfpy.py [--quick]

writes ``benchmarks/results/cbfpy.json``; then ``python benchmarks/bench_qp.py`` puts it beside
the edsm_qp numbers for the same states.  The problem: 2-D single integrator ``ẋ = u``, ``N``
circles ``h_i = |x − c_i|²/R_i² − 1`` (edsm_qp's :class:`Sphere`), CBF rows
``∇h_i·u >= −γ h_i`` with ``γ = 1``, box ``|u| <= 2``, ``u_des = −x``; the states (outside
every circle) and circles come from ``edsm_qp/bench/cbf_scenes.py`` (numpy only, loaded by
path), so both sides use exactly the same data.  cbfpy relaxes both the CBF rows (penalty
1e3) and the box (1e5); where no relaxation is needed its optimum equals edsm_qp's.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path
from typing import Any

import numpy as np


def _shared() -> Any:
    """``edsm_qp/bench/cbf_scenes.py`` loaded by path (edsm_qp itself is not importable here)."""
    import importlib.util

    path = Path(__file__).resolve().parents[1] / "edsm_qp" / "bench" / "cbf_scenes.py"
    spec = importlib.util.spec_from_file_location("cbf_scenes", path)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _stats(t: np.ndarray) -> dict[str, float]:
    us = np.asarray(t) * 1e6
    return {"median_us": float(np.median(us)), "p99_us": float(np.percentile(us, 99)),
            "p99.9_us": float(np.percentile(us, 99.9)), "max_us": float(us.max()),
            "calls": int(us.size)}


def _config(base: Any, jnp: Any, centres: Any, radii: Any, backend: str, tol: float,
            u_max: float, gamma: float) -> Any:
    """A cbfpy ``CBFConfig`` for the shared problem."""

    class Config(base):  # type: ignore[misc, valid-type]
        def __init__(self) -> None:
            super().__init__(n=2, m=2, u_min=-u_max * np.ones(2), u_max=u_max * np.ones(2),
                             backend=backend, solver_tol=tol)

        def f(self, z: Any, *a: Any, **k: Any) -> Any:
            return jnp.zeros(2)

        def g(self, z: Any, *a: Any, **k: Any) -> Any:
            return jnp.eye(2)

        def h_1(self, z: Any, *a: Any, **k: Any) -> Any:
            return ((z - centres) ** 2).sum(axis=1) / radii**2 - 1.0

        def alpha(self, h: Any) -> Any:
            return gamma * h

    return Config()


def run(quick: bool = False) -> dict[str, Any]:
    """Time cbfpy's safety filter (qpax and ElastiQP backends) on the shared scenes."""
    os.environ.setdefault("JAX_ENABLE_X64", "True")
    os.environ.setdefault("JAX_PLATFORMS", "cpu")
    os.environ.setdefault("XLA_FLAGS", "--xla_cpu_multi_thread_eigen=false")
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    import cbfpy
    import jax
    import jax.numpy as jnp
    from cbfpy import CBF, CBFConfig

    n_states = 600 if quick else 3000
    warm = 100 if quick else 300
    batch = 2000 if quick else 10_000
    shared = _shared()
    U_MAX, GAMMA = shared.U_MAX, shared.GAMMA
    data = shared.scenes(n_states)
    results = []
    for sc in data:
        centres = jnp.asarray(sc["centres"])
        radii = jnp.asarray(sc["radii"])
        for backend, tol in (("qpax", 1e-3), ("elastiqp", 1e-6)):
            config = _config(CBFConfig, jnp, centres, radii, backend, tol, U_MAX, GAMMA)
            cbf = CBF.from_config(config)
            step = jax.jit(cbf.safety_filter)
            X, U = sc["X"], sc["U_des"]
            for k in range(warm):
                np.asarray(step(X[k % len(X)], U[k % len(X)]))
            ts = np.empty(len(X))
            outs = np.empty_like(X)
            clock = time.perf_counter
            for k in range(len(X)):
                t0 = clock()
                u = np.asarray(step(X[k], U[k]))
                ts[k] = clock() - t0
                outs[k] = u
            vstep = jax.jit(jax.vmap(cbf.safety_filter))
            reps = int(np.ceil(batch / len(X)))
            XB = jnp.asarray(np.tile(X, (reps, 1))[:batch])
            UB = jnp.asarray(np.tile(U, (reps, 1))[:batch])
            np.asarray(vstep(XB, UB))
            tb = []
            for _ in range(3 if quick else 5):
                t0 = clock()
                np.asarray(vstep(XB, UB))
                tb.append(clock() - t0)
            results.append({
                "n_obstacles": int(sc["N"]), "backend": backend, "solver_tol": tol,
                "per_call": _stats(ts),
                "vmap_states": batch, "vmap_states_per_s": float(batch / np.median(tb)),
                "outputs_first_500": outs[:500].tolist(),
            })
            print(f"N={int(sc['N']):3d} {backend:9s} median {np.median(ts) * 1e6:8.1f} us  "
                  f"vmap {batch / np.median(tb):10.0f} states/s")
    return {
        "benchmark": "cbfpy",
        "quick": quick,
        "n_states": n_states,
        "machine": {"platform": platform.platform(), "python": platform.python_version(),
                    "cpus": os.cpu_count(), "jax": jax.__version__,
                    "cbfpy": getattr(cbfpy, "__version__", "0.1.0"),
                    "load_avg_1min": os.getloadavg()[0] if hasattr(os, "getloadavg") else None},
        "problem": "2-D single integrator, circles, |u| <= 2, gamma = 1, u_des = -x",
        "results": results,
    }


def main() -> None:
    """Run and write ``benchmarks/results/cbfpy.json``."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer calls")
    parser.add_argument("--out", type=Path,
                        default=Path(__file__).with_name("results") / "cbfpy.json")
    args = parser.parse_args()
    result = run(quick=args.quick)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=1) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
