"""Benchmark of the safe multi-obstacle guidance law (issue #24): one call with 10 obstacles.

Usage::

    python benchmarks/bench_guidance_safe.py [--quick]

Times one law call (median of many, after a warm-up) of ``"pn+edsm"`` (the safe law) side by
side with ``"pn+edsm-sum"`` (the summed law) and ``"pn"``, with 10 obstacles, planar and 3-D,
on seeded snapshots of a cluttered engagement, and whole engagements of the built-in
``clutter-uav`` / ``clutter-uav-3d`` scenarios (60 s at most, 100 Hz).  The machine load is
recorded with the numbers (the speed target: <= 20 us per call, <= 1 s per engagement).
Writes ``benchmarks/results/guidance_safe.json``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import time
from pathlib import Path

import numpy as np

from edsm_qp.guidance import Snapshot, load_scenario, make_law, simulate


def snapshots(dim: int, n: int = 10, k: int = 64, seed: int = 404_008_500) -> list[Snapshot]:
    """Seeded snapshots: the UAV 100-500 m short of 10 obstacles near its line of sight."""
    rng = np.random.default_rng(seed + dim)
    out = []
    for _ in range(k):
        h = float(rng.uniform(-0.2, 0.2))
        vh = np.array([math.cos(h), math.sin(h), 0.0][:dim])
        op = rng.uniform(100, 500, (n, 1)) * vh + rng.normal(0, 30, (n, dim))
        out.append(Snapshot(0.0, np.zeros(dim), h, 30.0, 700.0 * vh, rng.uniform(-8, 8, dim),
                            op, rng.uniform(-5, 5, (n, dim)), np.zeros((n, dim)), 0.0))
    return out


def time_law(name: str, snaps: list[Snapshot], calls: int) -> dict[str, float]:
    """Median / p95 wall time of one call [us] (one law object per snapshot, warmed up)."""
    laws = [make_law(name, radii=[12.0] * len(s.obstacle_pos)) if name != "pn"
            else make_law(name) for s in snaps]
    for law, s in zip(laws, snaps, strict=True):
        law(s)
    ts = np.empty(calls)
    m = len(snaps)
    pc = time.perf_counter
    for j in range(calls):
        law, s = laws[j % m], snaps[j % m]
        t0 = pc()
        law(s)
        ts[j] = pc() - t0
    return {"median_us": float(np.median(ts) * 1e6), "p95_us": float(np.percentile(ts, 95) * 1e6),
            "calls": calls}


def main() -> None:
    """Run the benchmark and write its JSON result."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer calls and runs")
    parser.add_argument("--out", type=Path,
                        default=Path(__file__).with_name("results") / "guidance_safe.json")
    args = parser.parse_args()
    calls = 3000 if args.quick else 20000
    res: dict[str, object] = {"benchmark": "guidance_safe", "n_obstacles": 10,
                              "quick": args.quick, "load_average_1min": os.getloadavg()[0],
                              "cpus": os.cpu_count()}
    lat: dict[str, dict[str, float]] = {}
    for dim in (2, 3):
        snaps = snapshots(dim)
        for name in ("pn", "pn+edsm-sum", "pn+edsm"):  # side by side, alternating rounds
            lat[f"{dim}d/{name}"] = time_law(name, snaps, calls)
    res["law_latency"] = lat
    runs: dict[str, dict[str, float]] = {}
    for sc in ("clutter-uav", "clutter-uav-3d"):
        scen = load_scenario(sc)
        for name in ("pn+edsm-sum", "pn+edsm"):
            walls = []
            for _ in range(1 if args.quick else 3):
                t0 = time.perf_counter()
                r = simulate(scen, name)
                walls.append(time.perf_counter() - t0)
            runs[f"{sc}/{name}"] = {"wall_median_s": float(np.median(walls)),
                                    "law_median_us": r.metrics.compute_time_median * 1e6,
                                    "flight_time_s": r.metrics.flight_time,
                                    "min_clearance_m": float(np.min(r.metrics.min_clearance))}
    res["engagements"] = runs
    res["targets"] = {"law_median_us": 20.0, "engagement_s": 1.0}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(res, indent=2) + "\n")
    for k, st in lat.items():
        print(f"{k:16s} median {st['median_us']:7.2f} us  p95 {st['p95_us']:7.2f} us")
    for k, st in runs.items():
        print(f"{k:28s} {st['wall_median_s']:.3f} s (law median {st['law_median_us']:.1f} us)")
    print(f"load average {res['load_average_1min']:.1f} on {res['cpus']} cpus; wrote {args.out}")


if __name__ == "__main__":
    main()
