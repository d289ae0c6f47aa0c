"""Modulation benchmark: one EDSM/DSM call (2-D, 3-D, 6-D) and batch throughput.

Usage::

    python benchmarks/bench_modulation.py [--quick]

Writes ``benchmarks/results/modulation.json`` (implementation: :mod:`edsm_qp.bench.modulation`).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from edsm_qp.bench import format_results
from edsm_qp.bench.modulation import run


def main() -> None:
    """Run the benchmark and write its JSON result."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer calls (smoke test)")
    parser.add_argument("--out", type=Path,
                        default=Path(__file__).with_name("results") / "modulation.json",
                        help="output JSON file (default: benchmarks/results/modulation.json)")
    args = parser.parse_args()
    result = run(quick=args.quick)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2) + "\n")
    print(format_results(result))
    for b in result["batch"]:
        print(f"batch {b['name']}: {b['states_per_s']:.3g} states/s (K = {b['K']})")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
