"""A/B of the single-state paths of the paper's rule and DSM (issue #25, branch 'scale').

2-D, 5 spheres, 64 states all within influence; prints microseconds per call (best of 5 x 20
loops, median of 3) of ``paper.one``, ``DSM._one``, ``ObstacleSet.evaluate_one`` (unchanged:
the control for the machine's noise) and the public ``modulate`` of both.  Run it alternately
against two trees and compare the ratios pair by pair:

    for i in 1 2 3 4 5 6; do
      PYTHONPATH=/work/wt/int nice python benchmarks/ab_scale_paper_dsm.py int
      PYTHONPATH=/work/wt/scale nice python benchmarks/ab_scale_paper_dsm.py scale
    done
"""

from __future__ import annotations

import statistics
import sys
import timeit

import numpy as np

from edsm_qp import DSM, EDSM, Sphere
from edsm_qp.modulation import paper

rng = np.random.default_rng(7)
C = rng.uniform(-4, 4, (5, 2))
R = rng.uniform(0.3, 0.8, 5)
obs = [Sphere(c, r) for c, r in zip(C, R)]
e = EDSM(obs, selection="nearest")
d = DSM(obs)
X = rng.uniform(-5, 5, (4000, 2))
dist = np.linalg.norm(X[:, None] - C, axis=2) / R
X = X[np.all(dist > 1.05, axis=1) & (dist.min(axis=1) < 1.6)][:64]
F = rng.normal(size=X.shape)
xs, fs = list(X), list(F)
st = e._cfg


def _loop(fn):  # type: ignore[no-untyped-def]
    def run() -> None:
        for x, f in zip(xs, fs):
            fn(x, f)
    return run


CASES = {
    "paper.one": _loop(lambda x, f: paper.one(st, x, f, 0.0)),
    "dsm._one": _loop(lambda x, f: d._one(x, f, 0.0)),
    "evaluate_one": _loop(lambda x, f: st.oset.evaluate_one(x, 0.0)),
    "nearest.modulate": _loop(e.modulate),
    "dsm.modulate": _loop(d.modulate),
}
out = {}
for name, fn in CASES.items():
    out[name] = statistics.median(
        min(timeit.repeat(fn, number=20, repeat=5)) / (20 * len(xs)) * 1e6 for _ in range(3))
print(sys.argv[1] if len(sys.argv) > 1 else "tree",
      " ".join(f"{k}={v:.2f}us" for k, v in out.items()))
