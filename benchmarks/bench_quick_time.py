"""Wall and CPU time of ``edsm-qp bench --quick`` (target: <= 30 s on the 2-core CI machine),
optionally side by side with another source tree (e.g. ``main``), interleaved, with the load
average beside every number.

    python benchmarks/bench_quick_time.py                      # this tree, 1 run
    python benchmarks/bench_quick_time.py --baseline /work/main --repeat 2

Writes ``benchmarks/results/bench_quick_time.json``.  The CPU time (user + system of the
child) is the number to compare across machines and loads; the wall time is the target's.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "benchmarks" / "results" / "bench_quick_time.json"
TARGET_S = 30.0


def one_run(tree: Path) -> dict[str, float]:
    """``edsm-qp bench --quick`` with ``tree`` on PYTHONPATH: wall and CPU [s], load before."""
    env = {**os.environ, "PYTHONPATH": str(tree)}
    load = os.getloadavg()[0]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as out:
        # cwd: a directory with no edsm_qp in it (python -m puts the cwd first on sys.path)
        res = subprocess.run([sys.executable, "-m", "edsm_qp.cli", "bench", "--quick", "--out",
                              out], env=env, capture_output=True, text=True, check=False,
                             cwd=out)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return {"wall_s": round(wall, 2), "cpu_s": round(cpu, 2), "load_1min_before": load,
            "load_1min_after": os.getloadavg()[0], "exit_code": res.returncode}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--baseline", type=Path, default=None, help="another source tree")
    ap.add_argument("--repeat", type=int, default=1)
    args = ap.parse_args()
    trees = {"this": ROOT} | ({"baseline": args.baseline} if args.baseline else {})
    runs: dict[str, list[dict[str, float]]] = {k: [] for k in trees}
    for _ in range(args.repeat):
        for name, tree in trees.items():  # interleaved: the same load for both
            runs[name].append(one_run(tree))
            print(name, runs[name][-1], flush=True)
    out = {"command": "edsm-qp bench --quick", "target_wall_s": TARGET_S,
           "cpu_count": os.cpu_count(), "trees": {k: str(v) for k, v in trees.items()},
           "runs": runs,
           "median": {k: {m: statistics.median(r[m] for r in v) for m in ("wall_s", "cpu_s")}
                      for k, v in runs.items()}}
    if args.baseline:
        out["ratio_this_over_baseline"] = {
            m: round(out["median"]["this"][m] / out["median"]["baseline"][m], 3)
            for m in ("wall_s", "cpu_s")}
    OUT.write_text(json.dumps(out, indent=1) + "\n", encoding="utf-8")
    print(json.dumps(out["median"]), out.get("ratio_this_over_baseline", ""))


if __name__ == "__main__":
    main()
