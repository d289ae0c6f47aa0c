"""QP safety-filter benchmark: OSQP core vs bare OSQP, cvxpy and the qpsolvers backends.

Usage::

    python benchmarks/bench_qp.py [--quick]

Writes ``benchmarks/results/qp.json`` (implementation: :mod:`edsm_qp.bench.qp`).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from edsm_qp.bench.qp import run


def main() -> None:
    """Run the benchmark and write its JSON result."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer calls and rounds")
    parser.add_argument("--out", type=Path,
                        default=Path(__file__).with_name("results") / "qp.json",
                        help="output JSON file (default: benchmarks/results/qp.json)")
    args = parser.parse_args()
    result = run(quick=args.quick)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2) + "\n")
    for case in result["results"]:
        print(f"== {case['name']} ({case['calls_per_round']} calls x {case['rounds']} rounds)")
        for name, st in case["timing"].items():
            print(f"  {name:26s} median {st['median_us']:9.1f} us  p99 {st['p99_us']:9.1f} us")
        print("  ratios:", {k: round(v, 2) for k, v in case["ratios"].items()})
    print("targets:", result["targets"])
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
