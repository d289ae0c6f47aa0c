"""Closed-loop overhead: the bare method call against the runner's step, in one run.

For each case (a built-in scenario and a method of ``edsm-qp compare``) the benchmark runs the
comparison's task (:func:`edsm_qp.compare.runner.run_task`, seed 0, with the figure trace the
default comparison keeps) and, interleaved with it, the *bare* calls: the method's step (DS and
multirotor: ``step(x, t)`` of :func:`~edsm_qp.compare.methods.build_ds_step`; UAV: the guidance
law on its snapshot) replayed in a tight loop over the very states the run called it on (a
fresh step per trajectory, as the runner builds one).  Medians over the repetitions:

* ``bare_us``: the bare calls' time / calls [µs];
* ``step_us``: the task's wall time / calls [µs] (everything the runner does per call: the
  integration, the recording, the metrics, the trace);
* ``ratio`` = ``step_us / bare_us`` (issue 27's target: <= 1.30);
* for the UAV and multirotor loops also ``plant_us``: the simulation of the vehicle itself per
  call (the UAV's kinematics substeps; rotorpy's ``SE3Control.update`` + ``Multirotor.step``),
  and ``bookkeeping_ratio`` = ``(step_us - plant_us) / bare_us``: what the runner adds besides
  the call and the plant it simulates.

Usage::

    python benchmarks/bench_loops.py [--quick] [--reps N]

Writes ``benchmarks/results/loops.json`` (with the load average before and after).  Only
side-by-side ratios are meaningful on a loaded machine.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

import edsm_qp.compare.multirotor as mr_mod
import edsm_qp.compare.runner as runner_mod
import edsm_qp.guidance as guidance_mod
from edsm_qp.compare.runner import compare_tasks, resolve_scenario, run_task

#: (scenario, method) per runner kind; the rotorpy cases are skipped without rotorpy.
CASES = [
    ("fig5-case1", "edsm"),
    ("fig5-case2", "edsm-nearest"),
    ("clutter-2d", "edsm"),
    ("clutter-2nd-order", "edsm+qp"),
    ("clutter-zoh", "edsm"),
    ("paper-case1", "pn+edsm"),
    ("clutter-uav-3d", "pn+edsm+qp"),
    ("quadrotor-forest", "edsm"),
]


class _Capture:
    """Patches a builder (``module.attr``) so every step / law it builds records its inputs."""

    def __init__(self, module: Any, attr: str, kind: str) -> None:
        self.module, self.attr, self.kind = module, attr, kind
        self.original = getattr(module, attr)
        self.runs: list[tuple[tuple[Any, ...], dict[str, Any], list[tuple[Any, ...]]]] = []

    def __enter__(self) -> _Capture:
        def build(*args: Any, **kw: Any) -> Any:
            inner = self.original(*args, **kw)
            calls: list[tuple[Any, ...]] = []
            self.runs.append((args, kw, calls))
            if self.kind == "law":
                class Law:  # the law's attributes (reset, parameters) stay reachable
                    def __getattr__(self, name: str) -> Any:
                        return getattr(inner, name)

                    def __call__(self, snap: Any) -> Any:
                        calls.append((snap,))
                        return inner(snap)

                return Law()

            def step(x: np.ndarray, t: float = 0.0) -> Any:
                calls.append((np.array(x, dtype=float), float(t)))
                return inner(x, t)

            return step

        setattr(self.module, self.attr, build)
        return self

    def __exit__(self, *exc: Any) -> None:
        setattr(self.module, self.attr, self.original)

    def bare(self) -> Callable[[], float]:
        """A function timing the bare calls over the recorded inputs (fresh builds)."""
        runs = self.runs

        def go() -> float:
            total = 0.0
            for args, kw, calls in runs:
                fn = self.original(*args, **kw)
                if hasattr(fn, "reset"):
                    fn.reset()
                t0 = time.perf_counter()
                for c in calls:
                    fn(*c)
                total += time.perf_counter() - t0
            return total

        return go


class _PlantTimer:
    """Times the plant of a loop: rotorpy's controller and vehicle, or the UAV kinematics."""

    def __init__(self) -> None:
        self.seconds = 0.0
        self._undo: list[Callable[[], None]] = []

    def wrap(self, obj: Any, name: str) -> None:
        original = getattr(obj, name)
        timer = self

        def timed(*a: Any, **k: Any) -> Any:
            t0 = time.perf_counter()
            try:
                return original(*a, **k)
            finally:
                timer.seconds += time.perf_counter() - t0

        setattr(obj, name, timed)
        self._undo.append(lambda: setattr(obj, name, original))

    def restore(self) -> None:
        for u in reversed(self._undo):
            u()
        self._undo.clear()


def _plant_timer(kind: str) -> _PlantTimer | None:
    pt = _PlantTimer()
    if kind == "multirotor":
        from rotorpy.controllers.quadrotor_control import SE3Control
        from rotorpy.vehicles.multirotor import Multirotor

        pt.wrap(Multirotor, "step")
        pt.wrap(SE3Control, "update")
        return pt
    if kind == "uav":
        for cls in {type(m) for m in _motions()}:
            pt.wrap(cls, "deriv")
        return pt
    return None


def _motions() -> list[Any]:
    from edsm_qp.guidance import load_scenario
    from edsm_qp.guidance.motion import motion_for

    return [motion_for(load_scenario(n)) for n in ("paper-case1", "paper-case1-3d")]


def _case(scenario: str, method: str, reps: int) -> dict[str, Any]:
    ref = resolve_scenario(scenario)
    task = compare_tasks([ref], [method], seeds=1, trace=True, multirotor_seeds=1)[0]
    kind = runner_mod.scenario_kind(ref)
    if kind == "ds":
        cap = _Capture(runner_mod, "build_ds_step", "step")
    elif kind == "multirotor":
        cap = _Capture(mr_mod, "build_ds_step", "step")
    else:
        cap = _Capture(guidance_mod, "make_law", "law")
    with cap:
        row, _ = run_task(task)  # warm-up and the recorded inputs
    if row["status"] != "ok":
        raise RuntimeError(f"{scenario} / {method}: {row['status']}")
    calls = sum(len(c) for _, _, c in cap.runs)
    bare = cap.bare()
    steps, bares, plants = [], [], []
    for _ in range(reps):  # alternate the two, medians
        pt = _plant_timer(kind)
        t0 = time.perf_counter()
        run_task(task)
        steps.append(time.perf_counter() - t0)
        if pt is not None:
            plants.append(pt.seconds)
            pt.restore()
        bares.append(bare())
    step_us = float(np.median(steps)) / calls * 1e6
    bare_us = float(np.median(bares)) / calls * 1e6
    out: dict[str, Any] = {
        "scenario": scenario, "method": method, "kind": kind, "calls": calls, "reps": reps,
        "bare_us": bare_us, "step_us": step_us, "ratio": step_us / bare_us,
    }
    if plants:
        plant_us = float(np.median(plants)) / calls * 1e6
        out["plant_us"] = plant_us
        out["bookkeeping_ratio"] = (step_us - plant_us) / bare_us
    return out


def run(quick: bool = False, reps: int | None = None) -> dict[str, Any]:
    """Every case of :data:`CASES` (those whose scenario kind is available)."""
    from edsm_qp.sim import rotorpy_available

    reps = reps or (3 if quick else 7)
    load0 = os.getloadavg()
    rows = []
    for scenario, method in CASES:
        if scenario.startswith("quadrotor") and not rotorpy_available():
            continue
        rows.append(_case(scenario, method, reps))
    return {
        "benchmark": "loops",
        "target": "ratio <= 1.30 (issue 27, item 2)",
        "machine": platform.machine(), "cpus": os.cpu_count(),
        "load_average_before": [round(x, 2) for x in load0],
        "load_average_after": [round(x, 2) for x in os.getloadavg()],
        "rows": rows,
    }


def main() -> None:
    """Run the benchmark, print the table and write its JSON result."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repetitions")
    parser.add_argument("--reps", type=int, default=None, help="repetitions per case")
    parser.add_argument("--out", type=Path,
                        default=Path(__file__).with_name("results") / "loops.json")
    args = parser.parse_args()
    res = run(args.quick, args.reps)
    args.out.write_text(json.dumps(res, indent=2) + "\n")
    print(f"load average {res['load_average_before']} -> {res['load_average_after']}")
    for r in res["rows"]:
        extra = (f"  plant {r['plant_us']:8.1f} us  bookkeeping ratio "
                 f"{r['bookkeeping_ratio']:.2f}" if "plant_us" in r else "")
        print(f"{r['scenario']:18s} {r['method']:12s} bare {r['bare_us']:8.1f} us  "
              f"step {r['step_us']:8.1f} us  ratio {r['ratio']:.2f}{extra}")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
