"""The limit-aware filter call (``SafetyFilter(..., limit_aware=True)``: braking barriers) side by
side with the plain one (the ExpandedObstacle barriers), same obstacles, limits, states.

Two set-ups (issue 23): a planar double integrator (state 4) among 5 expanded balls and a
spatial one (state 6, "6-D") among 12; ``input_limits = (−2, 2)``; ``rows="edsm"`` with the EDSM
reference and ``rows="cbf"`` with the nominal; solvers ``osqp`` (default) and ``exact``.  Each
call is timed on the same 200 seeded states (positions among the balls, velocities up to
2 m/s, nominal PD); the two filters alternate in rounds, and the figure is the median over
rounds of the mean call time of a round.  Ratio = limit-aware / plain (target <= 1.3).

Run: ``python benchmarks/bench_limits.py --out benchmarks/results/limits.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np

from edsm_qp import EDSM, ExpandedObstacle, SafetyFilter, SecondOrderSystem


def _setup(d: int, N: int, seed: int) -> tuple[list[ExpandedObstacle], np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    obs = [ExpandedObstacle(rng.uniform(-3, 3, d), rng.uniform(0.3, 0.8),
                            k=rng.uniform(0.5, 2.0), alpha=rng.uniform(0.0, 0.2), dim=2 * d)
           for _ in range(N)]
    f = SecondOrderSystem(d, kp=1.0, kd=1.5, goal=np.zeros(d))
    X = []
    while len(X) < 200:
        x = np.concatenate([rng.uniform(-4, 4, d), rng.normal(size=d) * rng.uniform(0, 2)])
        h = np.array([o.h(x) for o in obs])
        d_true = np.array([np.linalg.norm(x[:d] - o.center) - o.radius - o.alpha for o in obs])
        if d_true.min() > 0.05 and h.min() > 0.0:
            X.append(x)
    Xa = np.array(X)
    return obs, Xa, f(Xa)


def _time(flt: SafetyFilter, X: np.ndarray, F: np.ndarray) -> float:
    t0 = time.perf_counter()
    for x, f in zip(X, F):
        flt.filter(x, f)
    return (time.perf_counter() - t0) / X.shape[0]


def run(rounds: int) -> dict[str, object]:
    rows: list[dict[str, object]] = []
    for d, N in ((2, 5), (3, 12)):
        obs, X, F = _setup(d, N, 23 * d + N)
        for kind in ("edsm", "cbf"):
            for solver in ("osqp", "exact"):
                ref = EDSM(obs, upper=range(d)) if kind == "edsm" else None
                pair = [SafetyFilter(obs, upper=range(d), input_limits=(-2.0, 2.0),
                                     reference=ref, rows=kind, solver=solver, limit_aware=aw)
                        for aw in (False, True)]
                for flt in pair:  # warm up
                    _time(flt, X[:50], F[:50])
                ts: list[list[float]] = [[], []]
                for _ in range(rounds):
                    for i, flt in enumerate(pair):
                        ts[i].append(_time(flt, X, F))
                plain, aware = (float(np.median(t)) for t in ts)
                viable = np.mean([pair[1].filter(x, f).viable for x, f in zip(X, F)])
                rows.append({"state_dim": 2 * d, "balls": N, "rows": kind, "solver": solver,
                             "plain_us": plain * 1e6, "limit_aware_us": aware * 1e6,
                             "ratio": aware / plain, "viable_fraction": float(viable)})
                print(f"state {2 * d} / {N:2d} balls  {kind:4s} {solver:5s}  plain "
                      f"{plain * 1e6:7.1f} us  limit-aware {aware * 1e6:7.1f} us  ratio "
                      f"{aware / plain:.3f}  (viable {viable:.0%})")
    return {"benchmark": "limits", "rounds": rounds, "cpus": os.cpu_count(),
            "load": os.getloadavg()[0], "rows": rows}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=15)
    ap.add_argument("--out", default=None)
    args = ap.parse_args()
    out = run(args.rounds)
    if args.out:
        with open(args.out, "w") as fh:
            json.dump(out, fh, indent=1)


if __name__ == "__main__":
    main()
