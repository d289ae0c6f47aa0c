"""Golden outputs of the guidance laws and of ``simulate``, for ``tests/test_paths_guidance.py``.

:func:`compute` uses only the public API that existed before the laws became one kernel for
d = 2 and 3 (issue #22), so that the committed file ``tests/data/guidance_golden.npz`` was made
by the code before that change::

    PYTHONPATH=<checkout before the change> python tests/support/guidance_golden.py \
        tests/data/guidance_golden.npz

(no independent computation can reproduce closed-loop trajectories to the last bit; the file
holds the old code's numbers, and the test asks the new code for the same ones).
"""

from __future__ import annotations

import math
import sys

import numpy as np

from edsm_qp.guidance import Snapshot, load_scenario, make_law, simulate

#: every law name, the closed forms compared bitwise, the QP laws to the solver's round-off
LAWS = ("pn", "tpn", "pn+edsm", "tpn+edsm", "pn+edsm+qp", "pn+cbf-qp")
#: law parameter sets covering the kernel's branches (m-selection, side rules, forms, g_min)
CONFIGS = (
    {}, {"m": 1}, {"side": "left"}, {"side": "right"}, {"n_max": math.inf, "alpha": 3.0},
    {"xi_form": "exp", "tau": 0.3}, {"xi_form": "exp-speed", "tau": 1.4}, {"g_min": 0.5},
)
RADII = [10.0, 5.0, 20.0, 8.0, 12.0]
#: short closed-loop runs: (scenario, law, t_max [s])
RUNS = (("paper-case1", "pn+edsm", 3.0), ("paper-case2", "tpn+edsm", 3.0),
        ("paper-case1-3d", "pn+edsm", 3.0), ("paper-case2-3d", "pn", 2.0))
#: the file's keys keep the names the laws had when it was made: the summed law, then
#: ``"pn+edsm"``, is ``"pn+edsm-sum"`` since the safe law became the default (issue #24); the
#: numbers are unchanged
NAMES = {"pn+edsm": "pn+edsm-sum", "tpn+edsm": "tpn+edsm-sum"}


def snapshots(dim: int, k: int = 28, n: int = 5) -> list[Snapshot]:
    """Seeded snapshots; every 7th has an obstacle dead ahead (``g = 0``) and one coincident
    with the UAV (the head-on and zero-distance branches)."""
    rng = np.random.default_rng(100 + dim)
    out = []
    for j in range(k):
        p = rng.uniform(-50, 50, dim)
        h = float(rng.uniform(-math.pi, math.pi))
        v = float(rng.uniform(15, 40))
        tp, tv = rng.uniform(100, 500, dim), rng.uniform(-8, 8, dim)
        op, ov = rng.uniform(-80, 150, (n, dim)), rng.uniform(-6, 6, (n, dim))
        oa = rng.uniform(-1, 1, (n, dim))
        fp = float(rng.uniform(-1.0, 1.0)) if dim == 3 and j % 3 else 0.0
        if j % 7 == 0:
            vh = np.array([math.cos(h), math.sin(h), 0.0][:dim])
            op[0] = p + 40.0 * vh
            op[1] = p
            fp = 0.0
        out.append(Snapshot(0.0, p, h, v, tp, tv, op, ov, oa, fp))
    return out


def compute() -> dict[str, np.ndarray]:
    """Commands of every law and configuration on the snapshots, and the short runs."""
    out: dict[str, np.ndarray] = {}
    for dim in (2, 3):
        snaps = snapshots(dim)
        for law in LAWS:
            for ci, kw in enumerate(CONFIGS):
                if "qp" in law and kw.get("n_max") == math.inf:
                    continue
                if law in ("pn", "tpn"):
                    fn = make_law(law, **{k: v for k, v in kw.items() if k == "n_max"})
                else:
                    fn = make_law(NAMES.get(law, law), radii=RADII, **kw)
                out[f"snap/{dim}/{law}/{ci}"] = np.array(
                    [np.asarray(fn(s), float).reshape(-1) for s in snaps])
    for name, law, t_max in RUNS:
        res = simulate(load_scenario(name).with_simulation(t_max=t_max), NAMES.get(law, law))
        for field in ("t", "uav", "accel"):
            out[f"run/{name}/{law}/{field}"] = np.asarray(getattr(res, field))
    return out


if __name__ == "__main__":
    np.savez_compressed(sys.argv[1], **compute())
