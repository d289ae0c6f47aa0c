"""``SafetyFilter.filter_batch`` on the cbfpy comparison scenes (2-D single integrator, box
``|u| <= 2``, 1 and 5 circles, 10^4 states): the compiled path (one C loop over the states,
:mod:`edsm_qp.qp.exact`) against its numpy reference (the path without the extension), and the
numpy reference's two batch solvers side by side on the same normalised QPs: the enumeration of
every working set (:func:`~edsm_qp.qp.batch.solve_batch_enum`, then the loop for what it
leaves) against the active-set loop alone (:func:`~edsm_qp.qp.batch.solve_batch_rows`).
Medians of 7 runs.

Run: ``python benchmarks/bench_filter_batch.py --out benchmarks/results/filter_batch.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np

from edsm_qp import SafetyFilter, Sphere
from edsm_qp.qp import normalise
from edsm_qp.qp.batch import solve_batch_enum, solve_batch_rows
from edsm_qp.testing.cbf_scenes import GAMMA, U_MAX, scenes


def _median(fn, reps: int = 7) -> float:
    ts = []
    for _ in range(reps):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts))


def _scene(sc: dict[str, np.ndarray], K: int = 10_000) -> dict[str, float]:
    obs = [Sphere(c, float(r)) for c, r in zip(sc["centres"], sc["radii"])]
    lim = (-U_MAX * np.ones(2), U_MAX * np.ones(2))
    flt = SafetyFilter(obs, rows="cbf", gamma=GAMMA, input_limits=lim)
    X = np.tile(sc["X"], (4, 1))[:K]
    U = -X
    flt.filter_batch(X[:100], U[:100])
    t_batch = _median(lambda: flt.filter_batch(X, U))
    ref = SafetyFilter(obs, rows="cbf", gamma=GAMMA, input_limits=lim)
    ref._batch_workspace = lambda: None  # the path without the extension
    t_numpy = _median(lambda: ref.filter_batch(X, U))
    solvers = dict(zip(*np.unique(flt.filter_batch(X, U).solver, return_counts=True)))
    nds = [normalise(flt.problem_data(x, u)) for x, u in zip(X, U)]
    nds = [d for d in nds if d.scale > 0]
    data = [np.array([getattr(d, a) for d in nds]) for a in ("r", "zl", "zu", "G", "b")]

    def enum_then_loop() -> None:
        _, ok = solve_batch_enum(flt.spec, *data)
        rest = np.flatnonzero(~ok)
        if rest.size:
            solve_batch_rows(flt.spec, *(a[rest] for a in data))

    t_enum = _median(enum_then_loop)
    t_loop = _median(lambda: solve_batch_rows(flt.spec, *data))
    print(f"{len(obs)} obstacles: filter_batch {K / t_batch:.3g} states/s (numpy reference "
          f"{K / t_numpy:.3g}; {solvers}); "
          f"{len(nds)} QPs: enumeration {1e3 * t_enum:.1f} ms, loop only "
          f"{1e3 * t_loop:.1f} ms ({t_loop / t_enum:.1f}x)")
    return {"obstacles": len(obs), "states": K, "states_solved": len(nds),
            "filter_batch_states_per_s": K / t_batch,
            "filter_batch_numpy_states_per_s": K / t_numpy,
            "solver_counts": {str(k): int(v) for k, v in solvers.items()},
            "solver_enum_then_loop_ms": 1e3 * t_enum, "solver_loop_only_ms": 1e3 * t_loop,
            "speed_up": t_loop / t_enum}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default=None, help="JSON file to write")
    args = ap.parse_args()
    rows = [_scene(sc) for sc in scenes(3000)[:2]]
    if args.out:
        out = {"benchmark": "filter_batch", "results": rows,
               "target_2d_5obs_ge_3e5_states_per_s": rows[-1]["filter_batch_states_per_s"] >= 3e5,
               "machine": {"cpus": os.cpu_count(), "load_avg_1min": os.getloadavg()[0]}}
        with open(args.out, "w", encoding="utf-8") as fh:
            json.dump(out, fh, indent=1)
        print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
