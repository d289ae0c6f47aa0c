"""Modulation benchmark: one EDSM/DSM call (2-D, 3-D, 6-D) and batch throughput, the vehicle
scene of the safe rule, its cost against the obstacles within / outside influence, and the
multirotor loop's control call against the bare call.

Usage::

    python benchmarks/bench_modulation.py [--quick] [--no-flight]

Writes ``benchmarks/results/modulation.json``: the cases of :mod:`edsm_qp.bench.modulation`
plus (issue 27) ``vehicle`` — one call at 6-D ``[p; v]`` among 12
:class:`~edsm_qp.ExpandedObstacle` balls, ``upper`` = position, equal and unequal gains, the
safe rule beside the paper's rule and DSM (targets: safe rule <= 25 µs median here, <= 12 µs
at 2-D / 5 spheres); ``influence_scaling`` — the safe rule's single call against the number
of obstacles within influence (none outside) and outside it (5 within); ``multirotor_step``
— ``quadrotor-forest`` (method ``edsm``, seed 0): the step the loop calls (nominal field +
modulation) and the bare ``EDSM.modulate`` on the states of one rotorpy flight (target: step
<= 60 µs median, <= 1.3x the bare call).  The machine's load average is recorded.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from edsm_qp import DSM, EDSM, ExpandedObstacle, Sphere
from edsm_qp.bench import format_results
from edsm_qp.bench.modulation import _time_calls, run
from edsm_qp.modulation import safe

TARGET_VEHICLE_US = 25.0
TARGET_2D_US = 12.0
TARGET_STEP_US = 60.0
TARGET_STEP_RATIO = 1.3


def _median_us(fn: Callable[[], Any], calls: int) -> float:
    """Median of ``calls`` timed calls after a warm-up (the loop of the modulation area)."""
    return float(np.median(_time_calls(fn, calls))) * 1e6


def _vehicle(calls: int) -> list[dict[str, Any]]:
    """6-D [p; v], 12 expanded balls, upper = position; the state just outside the nearest
    ball's expanded radius, flying into it (the terms, the blend and the bounds all act)."""
    rng = np.random.default_rng(2712)
    C = rng.normal(size=(12, 3)) * 2.0
    C[0] = [1.0, 0.0, 0.0]
    out = []
    for gains, ks in (("equal", np.full(12, 2.0)), ("unequal", rng.uniform(0.5, 4.0, 12))):
        obs = [ExpandedObstacle(c, 0.4, k=float(k), alpha=0.05) for c, k in zip(C, ks)]
        x = np.array([0.2, 0.05, 0.0, 1.0, 0.1, 0.0])
        f = np.concatenate([x[3:], -(x[:3] - [3.0, 0.0, 0.0]) - x[3:]])
        edsm = EDSM(obs, upper=[0, 1, 2])
        cases: list[tuple[str, Any, np.ndarray, np.ndarray]] = [
            ("edsm", edsm, x, f),
            ("edsm-nearest", EDSM(obs, upper=[0, 1, 2], selection="nearest"), x, f),
            ("dsm", DSM(obs), x, f)]
        for _ in range(2000):  # a state where the blend breaks a bound: the completion runs
            xc = np.concatenate([C[0] + rng.normal(size=3) * 0.4, rng.normal(size=3) * 2.0])
            fc = np.concatenate([xc[3:], -(xc[:3] - [3.0, 0.0, 0.0]) - xc[3:]])
            if safe.reference(edsm._cfg, xc, fc, 0.0)[1].completed:
                cases.append(("edsm completing", edsm, xc, fc))
                break
        for name, m, x, f in cases:
            med = _median_us(lambda m=m, x=x, f=f: m.modulate(x, f, 0.0), calls)
            row = {"name": name, "gains": gains, "dim": 6, "n_obstacles": 12,
                   "upper": 3 if name != "dsm" else 0, "state": "approaching", "median_us": med}
            if name.startswith("edsm "):
                row["name"] = "edsm"
                row["state"] = "completing"
            if isinstance(m, EDSM) and m.selection == "safe":  # what it did (its reference)
                info = safe.reference(m._cfg, x, f, 0.0)[1]
                row.update(within=int(info.influence.sum()), terms=len(info.terms),
                           completed=bool(info.completed), relaxed=len(info.relaxed))
            out.append(row)
    return out


def _influence(calls: int) -> list[dict[str, Any]]:
    """2-D safe rule: N_in spheres around the state (all within influence), N_out far ones
    (h > 1e8: outside influence)."""
    rng = np.random.default_rng(2713)
    x = np.array([0.0, 0.0])
    f = np.array([1.0, 0.2])
    rows = []
    for n_in, n_out in ((1, 0), (2, 0), (5, 0), (10, 0), (20, 0), (40, 0),
                        (5, 10), (5, 40), (5, 160)):
        ang = rng.uniform(0, 2 * np.pi, n_in)
        near = [Sphere([2.0 * np.cos(a) * (1 + i / n_in), 2.0 * np.sin(a) * (1 + i / n_in)],
                       0.3) for i, a in enumerate(ang)]
        far = [Sphere(1e5 * rng.normal(size=2) + 1e5, 1.0) for _ in range(n_out)]
        e = EDSM(near + far)
        st = e._cfg
        h = st.oset.evaluate_one(x, 0.0)[0]
        within = int(np.sum(st.scaling.xi_fn(np.maximum(h, 0.0)) < 1.0 - st.influence_eps))
        med = _median_us(lambda e=e: e.modulate(x, f, 0.0), calls)
        rows.append({"n_within": n_in, "n_outside": n_out, "within_checked": within,
                     "single_median_us": med})
    return rows


def _multirotor(calls: int) -> dict[str, Any]:
    """The control call of the multirotor loop (quadrotor-forest, edsm, seed 0)."""
    from edsm_qp.compare.methods import build_ds_step
    from edsm_qp.compare.multirotor import builtin_multirotor_scenarios
    from edsm_qp.sim import fly

    scen = builtin_multirotor_scenarios()["quadrotor-forest"]
    real = scen.realize(0)
    step = build_ds_step("edsm", scen, real, {})
    mod = next(c.cell_contents for c in step.__closure__ or ()  # the step's modulator
               if isinstance(c.cell_contents, EDSM))
    states: list[tuple[np.ndarray, float]] = []

    def rec(x: np.ndarray, t: float) -> Any:
        states.append((x.copy(), float(t)))
        return step(x, t)

    goal = np.asarray(real.goal, dtype=float)[:3]
    fl = fly(rec, real.x0[0, :3], scen.t_final, dt=scen.dt, substeps=scen.substeps,
             vehicle=scen.vehicle, goal=goal, goal_tol=scen.goal_tol)
    f = real.system
    FX = [np.asarray(f(x, t), dtype=float) for x, t in states]
    reps = max(1, calls // max(len(states), 1))

    def over(fn: Callable[[int], Any]) -> float:
        ts = []
        clock = time.perf_counter
        for _ in range(reps + 1):
            for i in range(len(states)):
                t0 = clock()
                fn(i)
                ts.append(clock() - t0)
        return float(np.median(ts[len(states):] if reps else ts)) * 1e6

    step_us = over(lambda i: step(states[i][0], states[i][1]))
    bare_us = over(lambda i: mod.modulate(states[i][0], FX[i], states[i][1]))
    nominal_us = over(lambda i: f(states[i][0], states[i][1]))
    return {"scenario": "quadrotor-forest", "method": "edsm", "seed": 0,
            "states": len(states), "flight_status": fl.status,
            "loop_t_median_us": float(np.median(fl.compute_s) * 1e6),
            "step_median_us": step_us, "bare_modulate_median_us": bare_us,
            "nominal_median_us": nominal_us, "step_over_bare": step_us / bare_us}


def main() -> None:
    """Run the benchmark and write its JSON result."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer calls (smoke test)")
    parser.add_argument("--no-flight", action="store_true",
                        help="skip the multirotor step (no rotorpy flight)")
    parser.add_argument("--out", type=Path,
                        default=Path(__file__).with_name("results") / "modulation.json",
                        help="output JSON file (default: benchmarks/results/modulation.json)")
    args = parser.parse_args()
    load0 = list(os.getloadavg())
    result = run(quick=args.quick)
    calls = 500 if args.quick else 3000
    result["vehicle"] = _vehicle(calls)
    result["influence_scaling"] = _influence(calls // 3)
    if not args.no_flight:
        result["multirotor_step"] = _multirotor(calls)
    e2 = next(s for s in result["single_call"] if s["name"] == "edsm" and s["dim"] == 2
              and s["n_obstacles"] == 5)
    veh = [v for v in result["vehicle"] if v["name"] == "edsm"]
    tg = result["targets"]
    tg["single_2d_5obs_edsm_median_us_issue27"] = TARGET_2D_US
    tg["single_2d_met_issue27"] = bool(e2["median_us"] <= TARGET_2D_US)
    tg["vehicle_6d_12balls_edsm_median_us"] = TARGET_VEHICLE_US
    tg["vehicle_met"] = bool(all(v["median_us"] <= TARGET_VEHICLE_US for v in veh))
    if "multirotor_step" in result:
        ms = result["multirotor_step"]
        tg["multirotor_step_median_us"] = TARGET_STEP_US
        tg["multirotor_step_met"] = bool(ms["step_median_us"] <= TARGET_STEP_US)
        tg["multirotor_step_over_bare"] = TARGET_STEP_RATIO
        tg["multirotor_step_ratio_met"] = bool(ms["step_over_bare"] <= TARGET_STEP_RATIO)
    result["machine"]["loadavg_start"] = load0
    result["machine"]["loadavg_end"] = list(os.getloadavg())
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2) + "\n")
    print(format_results(result))
    for b in result["batch"]:
        print(f"batch {b['name']}: {b['states_per_s']:.3g} states/s (K = {b['K']})")
    for v in result["vehicle"]:
        print(f"vehicle 6-D/12 balls {v['gains']:8s} {v['name']:13s} {v['state']:12s} "
              f"{v['median_us']:8.1f} us")
    for r in result["influence_scaling"]:
        print(f"influence: {r['n_within']:3d} within, {r['n_outside']:4d} outside "
              f"{r['single_median_us']:8.1f} us")
    if "multirotor_step" in result:
        ms = result["multirotor_step"]
        print(f"multirotor step {ms['step_median_us']:.1f} us, bare "
              f"{ms['bare_modulate_median_us']:.1f} us, nominal "
              f"{ms['nominal_median_us']:.1f} us (ratio {ms['step_over_bare']:.2f}); "
              f"loop t_median {ms['loop_t_median_us']:.1f} us")
    print(f"load average {load0} -> {result['machine']['loadavg_end']}")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
