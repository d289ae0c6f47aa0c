"""Side-by-side timing of the safe rule's call in two checkouts (issue 23: unequal gains and
the tail blend must cost at most 1.3x; issue 27: the compiled single-state kernel).

Usage::

    python benchmarks/bench_safe_ab.py BEFORE_DIR AFTER_DIR [--rounds 5] [--loop] [--out FILE]

Each round runs a fresh worker process per tree (the trees alternating, so machine load hits
both alike); a worker times ``EDSM.modulate`` on one state — 2-D among 5 spheres, 6-D among 12
static expanded balls with equal gains and with unequal gains, 6-D in the quadrotor-forest scene
(balls and columns) — and on a batch of 256 states,
and prints the median microseconds per call as JSON (``--loop``: and the ``t_median_us`` of the
quadrotor-forest loop's control call, ``edsm-qp compare``).  The driver writes the medians over
the rounds, the after/before ratios and the load average.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

WORKER = r'''
import json, time
import numpy as np
from edsm_qp import EDSM, ExpandedObstacle, Sphere

def med(fn, reps):
    ts = []
    for _ in range(reps):
        t = time.perf_counter(); fn(); ts.append(time.perf_counter() - t)
    return float(np.median(ts)) * 1e6

rng = np.random.default_rng(7)
out = {}
obs2 = [Sphere([2.0, 0.0], 1.0), Sphere([0.0, 2.5], 1.0), Sphere([-2.0, -1.0], 0.7),
        Sphere([1.0, -2.2], 0.8), Sphere([-1.5, 2.0], 0.6)]
e2 = EDSM(obs2)
X2 = rng.normal(size=(64, 2)) * 1.8
X2 = X2[np.array([min(o.h(x) for o in obs2) > 0.05 for x in X2])]
F2 = -X2 + rng.normal(size=X2.shape) * 0.5
C = rng.normal(size=(12, 3)) * 3.0
for name, ks in (("6d_12_balls_equal_k", [1.0] * 12),
                 ("6d_12_balls_unequal_k", list(rng.uniform(0.5, 4.0, 12)))):
    obs = [ExpandedObstacle(c, 0.6, k=k, alpha=0.1) for c, k in zip(C, ks)]
    e6 = EDSM(obs, upper=[0, 1, 2])
    P = rng.normal(size=(256, 3)) * 3.0
    V = rng.normal(size=(256, 3))
    X6 = np.hstack([P, V])
    X6 = X6[np.array([min(o.h(x) for o in obs) > 0.05 for x in X6])]
    F6 = np.hstack([X6[:, 3:], -X6[:, :3] - X6[:, 3:]])
    out[name] = med(lambda: [e6.modulate(x, f) for x, f in zip(X6[:32], F6[:32])], 30) / 32
    out[name + "_batch256"] = med(lambda: e6.modulate(X6, F6), 30)
# the quadrotor-forest scene (seed 0): 3-D balls and (x, y) columns, states along the path
from edsm_qp.compare.multirotor import builtin_multirotor_scenarios
real = builtin_multirotor_scenarios()["quadrotor-forest"].realize(0)
ef = EDSM(real.obstacles, upper=list(real.upper))
rf = np.random.default_rng(11)
s = np.linspace(0.0, 1.0, 64)[:, None]
Pf = np.array([-2.5, 0.0, 1.0]) * (1 - s) + np.array([2.5, 0.0, 1.0]) * s
Pf = Pf + rf.normal(size=Pf.shape) * 0.3
Vf = np.array([1.0, 0.0, 0.0]) + rf.normal(size=Pf.shape) * 0.5
Xf = np.hstack([Pf, Vf])
Ff = np.array([real.system(x, 0.0) for x in Xf])
out["6d_quadrotor_forest"] = med(lambda: [ef.modulate(x, f) for x, f in zip(Xf[:32], Ff[:32])],
                                 30) / 32
out["2d_5_spheres"] = med(lambda: [e2.modulate(x, f) for x, f in zip(X2[:32], F2[:32])],
                          30) / 32
X2b = np.repeat(X2, 8, axis=0)[:256]
F2b = np.repeat(F2, 8, axis=0)[:256]
out["2d_5_spheres_batch256"] = med(lambda: e2.modulate(X2b, F2b), 30)
print(json.dumps(out))
'''


def _worker(tree: str) -> dict[str, float]:
    env = dict(os.environ, PYTHONPATH=tree)
    res = subprocess.run([sys.executable, "-c", WORKER], cwd=tree, env=env, check=True,
                         capture_output=True, text=True)
    return json.loads(res.stdout.strip().splitlines()[-1])


def _loop_call(tree: str, out: Path) -> float:
    """``t_median_us`` of ``edsm-qp compare --scenario quadrotor-forest --method edsm --seeds 1
    --workers 0 --no-figures`` run in ``tree``: the multirotor loop's control call."""
    env = dict(os.environ, PYTHONPATH=tree)
    subprocess.run([sys.executable, "-m", "edsm_qp.cli", "compare", "--scenario",
                    "quadrotor-forest", "--method", "edsm", "--seeds", "1", "--workers", "0",
                    "--no-figures", "--out", str(out)], cwd=tree, env=env, check=True,
                   capture_output=True, text=True)
    rows = json.loads((out / "results.json").read_text())["rows"]
    return float(rows[0]["t_median_us"])


def main() -> None:
    """Run the rounds and write the medians and ratios."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("before")
    ap.add_argument("after")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--out", type=Path,
                    default=Path(__file__).with_name("results") / "safe_gains_ab.json")
    ap.add_argument("--loop", action="store_true",
                    help="also time the quadrotor-forest loop's control call (edsm-qp compare)")
    a = ap.parse_args()
    load0 = list(os.getloadavg())
    runs: dict[str, list[dict[str, float]]] = {"before": [], "after": []}
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(a.rounds):
            for side, tree in (("before", a.before), ("after", a.after)):
                r = _worker(tree)
                if a.loop:
                    r["loop_quadrotor_forest_t_median"] = _loop_call(
                        tree, Path(tmp) / f"{side}{i}")
                runs[side].append(r)

    def med(xs: list[float]) -> float:
        s = sorted(xs)
        return s[len(s) // 2]

    table = {}
    for k in runs["before"][0]:
        b = med([r[k] for r in runs["before"]])
        f = med([r[k] for r in runs["after"]])
        table[k] = {"before_us": round(b, 2), "after_us": round(f, 2), "ratio": round(f / b, 3)}
        print(f"{k:32s} before {b:9.1f} us  after {f:9.1f} us  ratio {f / b:.3f}")
    a.out.parent.mkdir(parents=True, exist_ok=True)
    load = {"start": load0, "end": list(os.getloadavg())}
    print(f"load average {load['start']} -> {load['end']}")
    a.out.write_text(json.dumps({"rounds": a.rounds, "before": a.before, "after": a.after,
                                 "loadavg": load, "cases": table, "runs": runs},
                                indent=2) + "\n")
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
