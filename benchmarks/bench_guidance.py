"""Guidance benchmark: law latency with 5 obstacles and a whole paper-case1 run (planar, 3-D).

Usage::

    python benchmarks/bench_guidance.py [--quick]

Writes ``benchmarks/results/guidance.json`` (implementation: :mod:`edsm_qp.bench.guidance`).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from edsm_qp.bench.guidance import run


def main() -> None:
    """Run the benchmark and write its JSON result."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer calls and runs")
    parser.add_argument("--out", type=Path,
                        default=Path(__file__).with_name("results") / "guidance.json",
                        help="output JSON file (default: benchmarks/results/guidance.json)")
    args = parser.parse_args()
    result = run(quick=args.quick)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2) + "\n")
    laws = result["law_latency"]
    for name, st in laws.items():
        if "median_us" in st:
            print(f"{name:12s} median {st['median_us']:7.2f} us  p95 {st['p95_us']:7.2f} us")
        else:
            print(f"{name:12s} skipped: {st['skipped']}")
    for name, st in result["paper_case1_run"].items():
        if "wall_median_s" in st:
            print(f"paper-case1 {name:12s} {st['wall_median_s']:.3f} s")
    three = result["three_d"]
    for name, st in three["law_latency"].items():
        if "median_us" in st:
            print(f"3-D {name:12s} median {st['median_us']:7.2f} us  p95 {st['p95_us']:7.2f} us")
    for name, st in three["paper_case1_3d_run"].items():
        if "wall_median_s" in st:
            print(f"paper-case1-3d {name:12s} {st['wall_median_s']:.3f} s "
                  f"(CPU {st['cpu_median_s']:.3f} s)")
    print(f"targets: {result['targets']}; 3-D law met {three['law_met']}, "
          f"run met {three['run_met']}")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
