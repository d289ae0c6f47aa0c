"""The CBF-QP against cbfpy, side by side in one process: ``SafetyFilter`` (compiled exact path,
DAQP, OSQP default, ``filter_batch``) and cbfpy 0.1.0 (JAX; qpax and ElastiQP backends, per call
and ``jax.vmap``) on the same states, in interleaved rounds (implementation:
:func:`edsm_qp.bench.qp.cbf_comparison`).

cbfpy is a benchmark-only dependency (it brings JAX, ~600 MB)::

    pip install -e ".[bench-cbfpy]"
    python benchmarks/bench_cbfpy.py [--quick]

writes ``benchmarks/results/cbf_comparison.json``.  Without cbfpy the edsm_qp rows are still
measured.  The problem: 2-D single integrator ``ẋ = u``, ``N`` circles
``h_i = |x − c_i|²/R_i² − 1`` (edsm_qp's :class:`~edsm_qp.Sphere`), CBF rows
``∇h_i·u >= −γ h_i`` with ``γ = 1``, box ``|u| <= 2``, ``u_des = −x``; states outside every
circle, from ``edsm_qp/testing/cbf_scenes.py``.  cbfpy relaxes both the CBF rows (penalty 1e3)
and the box (1e5); where no relaxation is needed its optimum equals edsm_qp's.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
from pathlib import Path

from edsm_qp.bench.qp import cbf_comparison


def main() -> None:
    """Run and write ``benchmarks/results/cbf_comparison.json``."""
    os.environ.setdefault("XLA_FLAGS", "--xla_cpu_multi_thread_eigen=false")
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer states and rounds")
    parser.add_argument("--out", type=Path,
                        default=Path(__file__).with_name("results") / "cbf_comparison.json")
    args = parser.parse_args()
    result = cbf_comparison(quick=args.quick)
    result["machine"] = {"platform": platform.platform(), "python": platform.python_version(),
                         "cpus": os.cpu_count(),
                         "load_avg_1min": os.getloadavg()[0] if hasattr(os, "getloadavg")
                         else None}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=1) + "\n")
    keys = ("edsm_qp_exact", "edsm_qp_daqp", "edsm_qp_osqp", "cbfpy_elastiqp", "cbfpy_qpax",
            "cvxpy_dpp")
    print(f"{'circles':>7s} " + " ".join(f"{k:>15s}" for k in keys) + "   [median us/call]")
    for row in result["rows"]:
        cells = [f"{row[k]['median_us']:15.1f}" if k in row else f"{'-':>15s}" for k in keys]
        print(f"{row['n_obstacles']:7d} " + " ".join(cells))
    for row in result["rows"]:
        b = row["batch"]
        print(f"{row['n_obstacles']:7d} circles, 10^4 states: "
              + ", ".join(f"{k.removesuffix('_states_per_s')} {v:.3g}/s" for k, v in b.items()
                          if k.endswith("_states_per_s")))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
