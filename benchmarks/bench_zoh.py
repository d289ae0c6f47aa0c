"""Zero-order hold benchmark: one safe-rule call with ``sample_time`` against the continuous
rule, side by side (alternating, medians), 2-D / 5 obstacles and 6-D / 12 expanded balls;
and the QP filter (``rows="edsm"``) with and without ``sample_time`` for information.

Usage::

    python benchmarks/bench_zoh.py [--quick]

Writes ``benchmarks/results/zoh.json``.  Target (issue 23): ratio <= 1.3 for the EDSM call.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from edsm_qp import EDSM, Ellipsoid, ExpandedObstacle, SafetyFilter, Sphere


def _scenes():
    rng = np.random.default_rng(8_023_912)
    obs2 = [Sphere([1.5, 0.3], 0.6), Sphere([-1.0, 1.8], 0.5),
            Ellipsoid([0.2, -1.6], [0.5, 0.3], rotation=[[0.8, -0.6], [0.6, 0.8]]),
            Ellipsoid([-1.8, -0.4], [0.3, 0.4], exponents=2), Sphere([2.5, -1.5], 0.4)]
    X2 = rng.uniform(-3.0, 3.0, (200, 2))
    X2 = X2[[min(float(o.h(x)) for o in obs2) > 0.05 for x in X2]][:64]
    F2 = -X2 + rng.normal(size=X2.shape) * 0.3
    balls = [ExpandedObstacle(rng.uniform(-3, 3, 3), 0.4, k=float(rng.uniform(0.5, 2)),
                              alpha=0.1) for _ in range(12)]
    X6 = np.hstack([rng.uniform(-3.0, 3.0, (400, 3)), rng.normal(size=(400, 3))])
    X6 = X6[[min(float(b.h(x)) for b in balls) > 0.05 for x in X6]][:64]
    F6 = np.hstack([X6[:, 3:], -X6[:, :3] - 1.5 * X6[:, 3:]])
    return [("2d_5_obstacles", obs2, (), X2, F2), ("6d_12_expanded", balls, (0, 1, 2), X6, F6)]


def _time(fn, X, F, reps):
    out = []
    for _ in range(reps):
        t0 = time.perf_counter()
        for x, f in zip(X, F):
            fn(x, f, 0.0)
        out.append((time.perf_counter() - t0) / len(X))
    return out


def run(quick: bool = False) -> dict:
    reps = 5 if quick else 31
    rows = []
    for name, obs, upper, X, F in _scenes():
        for what in ("edsm", "filter"):
            if what == "edsm":
                a = EDSM(obs, upper=upper).modulate
                b = EDSM(obs, upper=upper, sample_time=0.05).modulate
            else:
                a = SafetyFilter(obs, upper=upper, reference=EDSM(obs, upper=upper)).filter
                b = SafetyFilter(obs, upper=upper, reference=EDSM(obs, upper=upper),
                                 sample_time=0.05).filter
            ta, tb = [], []
            for _ in range(reps):  # alternate the two, one pass over the states each
                ta += _time(a, X, F, 1)
                tb += _time(b, X, F, 1)
            ma, mb = float(np.median(ta)), float(np.median(tb))
            rows.append({"case": name, "call": what, "continuous_us": ma * 1e6,
                         "sample_time_us": mb * 1e6, "ratio": mb / ma, "states": len(X),
                         "reps": reps})
    return {"benchmark": "zoh", "rows": rows}


def main() -> None:
    """Run the benchmark and write its JSON result."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repetitions")
    parser.add_argument("--out", type=Path,
                        default=Path(__file__).with_name("results") / "zoh.json")
    args = parser.parse_args()
    res = run(args.quick)
    args.out.write_text(json.dumps(res, indent=2) + "\n")
    for r in res["rows"]:
        print(f"{r['case']:16s} {r['call']:6s} continuous {r['continuous_us']:7.1f} us  "
              f"sample_time {r['sample_time_us']:7.1f} us  ratio {r['ratio']:.2f}")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
