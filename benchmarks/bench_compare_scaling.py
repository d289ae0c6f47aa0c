"""The default ``edsm-qp compare`` sequential against 2 dask workers, in one run.

Runs ``edsm-qp compare --workers 0`` and ``edsm-qp compare --workers 2`` (figures included,
each in a fresh output directory) one after the other, ``--pairs`` times, and records the wall
time of each command (start-up and figures included), the load average before and after each,
the speed-up, and whether the two runs' rows agree in every non-timing column.

Task granularity: one task per (scenario, method, seed) as ``compare`` builds them; the
longest is about 2 % of the total, and the dask runner starts them longest first
(:func:`edsm_qp.compare.runner.task_cost`) so no long run is left for the end.

Usage::

    python benchmarks/bench_compare_scaling.py [--pairs N] [--out FILE]

Writes ``benchmarks/results/compare_scaling.json``.  On a loaded machine the ratio says little:
the load average is recorded with every number.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from edsm_qp.compare.runner import read_results, task_rows_equal


def _one(workers: int, out: Path) -> dict:
    load0 = os.getloadavg()
    t0 = time.perf_counter()
    proc = subprocess.run(
        [sys.executable, "-m", "edsm_qp.cli", "compare", "--workers", str(workers), "--out",
         str(out), "--no-progress", "--quiet"],
        capture_output=True, text=True, check=False,
    )
    wall = time.perf_counter() - t0
    return {
        "workers": workers, "wall_s": round(wall, 1), "returncode": proc.returncode,
        "outcome": proc.stdout.strip().splitlines()[-1:] or proc.stderr.strip()[-300:],
        "load_average_before": [round(x, 2) for x in load0],
        "load_average_after": [round(x, 2) for x in os.getloadavg()],
    }


def main() -> None:
    """Run the pairs, print them and write the JSON result."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pairs", type=int, default=1, help="sequential/dask pairs")
    parser.add_argument("--out", type=Path,
                        default=Path(__file__).with_name("results") / "compare_scaling.json")
    parser.add_argument("--keep", type=Path, default=None,
                        help="also write the first sequential run's rows to this JSON file")
    args = parser.parse_args()
    pairs = []
    rows_w0: list = []
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(args.pairs):
            a = _one(0, Path(tmp) / f"w0_{k}")
            b = _one(2, Path(tmp) / f"w2_{k}")
            _, rows_a = read_results(Path(tmp) / f"w0_{k}")
            _, rows_b = read_results(Path(tmp) / f"w2_{k}")
            if args.keep:
                rows_w0.extend(rows_a)
            pairs.append({"sequential": a, "dask_2": b, "speedup": round(a["wall_s"] /
                                                                         b["wall_s"], 2),
                          "runs": len(rows_a), "rows_equal": task_rows_equal(rows_a, rows_b)})
            print(f"pair {k}: --workers 0 {a['wall_s']} s (load {a['load_average_before'][0]}"
                  f" -> {a['load_average_after'][0]}), --workers 2 {b['wall_s']} s (load "
                  f"{b['load_average_before'][0]} -> {b['load_average_after'][0]}), speed-up "
                  f"{pairs[-1]['speedup']}, rows equal {pairs[-1]['rows_equal']}", flush=True)
    res = {"benchmark": "compare_scaling", "cpus": os.cpu_count(),
           "target": ">= 1.8x on 2 workers (issue 27, item 3)", "pairs": pairs}
    args.out.write_text(json.dumps(res, indent=2) + "\n")
    if args.keep:
        args.keep.write_text(json.dumps(rows_w0[: pairs[0]["runs"]]) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
