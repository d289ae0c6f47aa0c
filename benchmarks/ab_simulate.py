"""Before/after timing of the integrators and the single-call hot paths of two checkouts, the
trees alternating in one run (machine noise hits both alike); medians and their ratio.

    python benchmarks/ab_simulate.py BEFORE_DIR AFTER_DIR [ROUNDS] [OUT.json]

Measured in each tree (a fresh interpreter per tree and round): ``simulate_rk4_batch`` of 64
states under EDSM (500 steps), ``simulate_rk4`` of one state under EDSM (500 steps) and of a
linear attractor (5,000 steps), one ``EDSM.modulate`` call and one ``SafetyFilter.filter``
call (the best of several repeats in each process, then the median over rounds: on a loaded
machine the best repeat is the least disturbed); the same with 5 spheres in 2-D (one
``modulate``, one ``filter``, ``filter_batch`` and a batch ``modulate`` of 256 states) and one
``modulate`` / ``filter`` on a mixed set (half-spaces, a rotated ellipsoid: the general
evaluation).  With ``OUT.json`` the medians, ratios and load average are written there too.
Complements ``ab_trees.sh``, whose benchmarks do not run the integrators.
"""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys

CODE = r"""
import json, time
import numpy as np
from edsm_qp import (EDSM, Ellipsoid, HalfSpace, LinearAttractor, SafetyFilter, Sphere,
                     simulate_rk4, simulate_rk4_batch)

obs = [Sphere([2.0, 0.3], 1.0), Sphere([5.0, -0.5], 0.8), Sphere([-1.0, 3.0], 0.7)]
la = LinearAttractor([8.0, 0.0])
e = EDSM(obs)
flt = SafetyFilter(obs, reference=e)
rng = np.random.default_rng(2512)
X0 = np.column_stack([rng.uniform(-4, -2, 64), rng.uniform(-2, 2, 64)])

def field(X, t):
    return e.modulate(X, la(X), t)

def one(x, t):
    return e.modulate(x, la(x), t)

def med(fn, n):
    ts = []
    for _ in range(n):
        t0 = time.perf_counter(); fn(); ts.append(time.perf_counter() - t0)
    return float(np.min(ts))  # best of n: the least disturbed by other load

x, f = np.array([0.4, 0.2]), np.array([1.0, 0.1])
five = [Sphere([2.0, 0.3], 1.0), Sphere([5.0, -0.5], 0.8), Sphere([-1.0, 3.0], 0.7),
        Sphere([3.0, 2.5], 0.6), Sphere([0.5, -2.0], 0.9)]
e5 = EDSM(five)
flt5 = SafetyFilter(five, reference=e5)
X5 = np.column_stack([rng.uniform(-4, 8, 256), rng.uniform(-3, 4, 256)])
F5 = -X5 + np.array([8.0, 0.0])
keep = np.min(np.linalg.norm(X5[:, None] - np.array([o.center for o in five]), axis=2)
              - np.array([o.radius for o in five]), axis=1) > 0.05
X5, F5 = X5[keep], F5[keep]
x5, f5 = np.array([1.2, 1.4]), np.array([1.0, -0.2])
mixed = [HalfSpace([0.0, 1.0], -3.0), HalfSpace([1.0, 1.0], -6.0), Sphere([2.0, 0.3], 1.0),
         Ellipsoid([5.0, -0.5], [1.0, 0.5], rotation=[[0.6, -0.8], [0.8, 0.6]])]
em = EDSM(mixed)
fltm = SafetyFilter(mixed, reference=em)
out = {
    "rk4_batch_64x500_s": med(lambda: simulate_rk4_batch(field, X0, 5.0, 0.01, obstacles=obs), 5),
    "rk4_edsm_500_s": med(lambda: simulate_rk4(one, X0[0], 5.0, 0.01, obstacles=obs), 5),
    "rk4_linear_5000_s": med(lambda: simulate_rk4(la, X0[0], 50.0, 0.01), 5),
    "modulate_one_us": 1e6 * med(lambda: [e.modulate(x, f) for _ in range(200)], 15) / 200,
    "filter_one_us": 1e6 * med(lambda: [flt.filter(x, f) for _ in range(100)], 15) / 100,
    "modulate_5_us": 1e6 * med(lambda: [e5.modulate(x5, f5) for _ in range(200)], 15) / 200,
    "filter_5_us": 1e6 * med(lambda: [flt5.filter(x5, f5) for _ in range(100)], 15) / 100,
    "filter_batch_5x256_us": 1e6 * med(lambda: flt5.filter_batch(X5, F5), 15),
    "modulate_batch_5x256_us": 1e6 * med(lambda: e5.modulate(X5, F5), 15),
    "modulate_mixed_us": 1e6 * med(lambda: [em.modulate(x, f) for _ in range(200)], 15) / 200,
    "filter_mixed_us": 1e6 * med(lambda: [fltm.filter(x, f) for _ in range(100)], 15) / 100,
}
print(json.dumps(out))
"""


def run(tree: str) -> dict[str, float]:
    env = dict(os.environ, PYTHONPATH=tree)
    res = subprocess.run([sys.executable, "-c", CODE], capture_output=True, text=True,
                         cwd=tree, env=env, check=True)
    return json.loads(res.stdout.strip().splitlines()[-1])


def main() -> None:
    before, after = sys.argv[1], sys.argv[2]
    rounds = int(sys.argv[3]) if len(sys.argv) > 3 else 5
    got: dict[str, list[dict[str, float]]] = {"before": [], "after": []}
    for r in range(rounds):
        order = [("before", before), ("after", after)]
        if r % 2:
            order.reverse()
        for tag, tree in order:
            got[tag].append(run(tree))
    load = open("/proc/loadavg").read().split()[0] if os.path.exists("/proc/loadavg") else "?"
    print(f"# {rounds} rounds, trees alternating; medians over rounds; load average at the end "
          f"{load}; ratio = after / before")
    print(f"{'quantity':<24} {'before':>11} {'after':>11} {'ratio':>6}")
    table = {}
    for key in got["before"][0]:
        b = statistics.median(d[key] for d in got["before"])
        a = statistics.median(d[key] for d in got["after"])
        table[key] = {"before": b, "after": a, "ratio": a / b}
        print(f"{key:<24} {b:>11.4g} {a:>11.4g} {a / b:>6.3f}")
    if len(sys.argv) > 4:
        with open(sys.argv[4], "w", encoding="utf-8") as fh:
            json.dump({"before": before, "after": after, "rounds": rounds, "load_average": load,
                       "medians": table, "runs": got}, fh, indent=1)


if __name__ == "__main__":
    main()
