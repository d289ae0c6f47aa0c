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
<= 60 µs median, <= 1.3x the bare call); ``steps`` -- the step functions of the DS runner
(:func:`~edsm_qp.compare.methods.build_ds_step`, method ``edsm``, on a first-order and a
second-order scenario) and of the UAV loop (:func:`edsm_qp.guidance.simulate`: snapshot, law,
command, finiteness check) against their bare call (``EDSM.modulate`` / the law on a ready
snapshot), on the states of one closed loop each, interleaved in one run; ``before`` times
the DS step with the nominal's checked path (``_checked``, what ``__call__`` was before the
fast path of :mod:`edsm_qp.systems`).  Target: step <= 1.3x the bare call.  The machine's
load average is recorded.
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
    checked = getattr(f, "_checked", f)
    med = _interleaved({  # interleaved: the ratios are side by side under the same load
        "step": lambda i: step(states[i][0], states[i][1]),
        "bare": lambda i: mod.modulate(states[i][0], FX[i], states[i][1]),
        "nominal": lambda i: f(states[i][0], states[i][1]),
        "nominal_checked": lambda i: checked(states[i][0]),
        "step_before": lambda i: mod.modulate(states[i][0], checked(states[i][0]),
                                              states[i][1]),
    }, len(states), max(1, calls // max(len(states), 1)))
    step_us, bare_us, nominal_us = med["step"], med["bare"], med["nominal"]
    return {"scenario": "quadrotor-forest", "method": "edsm", "seed": 0,
            "states": len(states), "flight_status": fl.status,
            "loop_t_median_us": float(np.median(fl.compute_s) * 1e6),
            "step_median_us": step_us, "bare_modulate_median_us": bare_us,
            "nominal_median_us": nominal_us,
            "nominal_checked_median_us": med["nominal_checked"],
            "step_before_median_us": med["step_before"],
            "step_over_bare": step_us / bare_us,
            "step_before_over_bare": med["step_before"] / bare_us}


def _interleaved(fns: dict[str, Callable[[int], Any]], n: int, reps: int) -> dict[str, float]:
    """Median [µs] of each ``fns[k](i)`` over states ``i < n``, the functions interleaved
    state by state (a load change hits all alike); the first pass is a warm-up."""
    clock = time.perf_counter
    ts: dict[str, list[float]] = {k: [] for k in fns}
    for r in range(reps + 1):
        for i in range(n):
            for k, fn in fns.items():
                t0 = clock()
                fn(i)
                dt = clock() - t0
                if r:
                    ts[k].append(dt)
    return {k: float(np.median(v)) * 1e6 for k, v in ts.items()}


def _ds_step(name: str, calls: int) -> dict[str, Any]:
    """The DS runner's step (method ``edsm``) against the bare ``EDSM.modulate``, on the
    states of one Euler run of the step itself (trajectory 0, seed 0)."""
    from edsm_qp.compare.methods import build_ds_step
    from edsm_qp.compare.scenarios import builtin_ds_scenarios

    scen = builtin_ds_scenarios()[name]
    real = scen.realize(0)
    step = build_ds_step("edsm", scen, real, {})
    mod = next(c.cell_contents for c in step.__closure__ or ()
               if isinstance(c.cell_contents, EDSM))
    f = real.system
    x = np.array(real.x0[0], dtype=float)
    X, T = [], []
    n_steps = min(int(round(scen.t_final / scen.dt)), 400)
    for k in range(n_steps):  # the states the loop visits (explicit Euler, enough here)
        t = k * scen.dt
        X.append(x.copy())
        T.append(t)
        x = x + scen.dt * step(x, t)[0]
    F = [np.asarray(f(xk, tk), dtype=float) for xk, tk in zip(X, T)]
    checked = getattr(f, "_checked", f)
    L = [xk.tolist() for xk in X]
    med = _interleaved({
        "array_floor": lambda i: np.array(L[i]),  # the least a Python nominal can cost
        "step": lambda i: step(X[i], T[i]),
        "bare": lambda i: mod.modulate(X[i], F[i], T[i]),
        "nominal": lambda i: f(X[i], T[i]),
        "nominal_checked": lambda i: checked(X[i]),
        "step_before": lambda i: mod.modulate(X[i], checked(X[i]), T[i]),
    }, len(X), max(1, calls // len(X)))
    return {"runner": "ds", "scenario": name, "method": "edsm", "seed": 0,
            "system": type(f).__name__, "dim": int(x.shape[0]),
            "n_obstacles": len(real.obstacles), "states": len(X),
            "step_median_us": med["step"], "bare_median_us": med["bare"],
            "nominal_median_us": med["nominal"],
            "nominal_checked_median_us": med["nominal_checked"],
            "array_from_list_median_us": med["array_floor"],
            "step_before_median_us": med["step_before"],
            "step_over_bare": med["step"] / med["bare"],
            "step_before_over_bare": med["step_before"] / med["bare"]}


def _ds_steps(calls: int) -> list[dict[str, Any]]:
    """The DS rows of ``steps``: a first-order and two second-order scenarios."""
    return [_ds_step(n, calls) for n in ("fig5-case1", "fig6-double-integrator",
                                         "clutter-2nd-order")]


def _uav_step(name: str, method: str, calls: int) -> dict[str, Any]:
    """One control step of the UAV loop of :func:`edsm_qp.guidance.simulate` (snapshot of the
    state, the law, the command and its finiteness check) against the bare law on a ready
    snapshot, on the states of one flight; beside them the step and the snapshot through the
    validating :meth:`~edsm_qp.guidance.motion.Motion.reference_snapshot` (``*_before``)."""
    import edsm_qp.guidance.simulation as gsim
    from edsm_qp.guidance import load_scenario, make_law, simulate

    scen = load_scenario(name)
    law = make_law(method, scen)
    states: list[tuple[float, np.ndarray]] = []
    motions: list[Any] = []
    orig = gsim.motion_for

    def recording(sc: Any, orig: Any = orig, states: Any = states,
                  motions: Any = motions) -> Any:
        mo = orig(sc)
        snap = mo.snapshot

        def rec(t: float, S: np.ndarray) -> Any:
            states.append((t, S.copy()))
            return snap(t, S)

        mo.snapshot = rec
        motions.append(mo)
        return mo

    gsim.motion_for = recording  # type: ignore[assignment]  # record the loop's states
    try:
        simulate(scen, law)
    finally:
        gsim.motion_for = orig  # type: ignore[assignment]
    mo = motions[0]
    del mo.snapshot
    states = states[:400]
    snaps = [mo.snapshot(t, S) for t, S in states]

    def step(i: int, mo: Any = mo, law: Any = law) -> Any:
        t, S = states[i]
        a = mo.command(law(mo.snapshot(t, S)))
        return a if mo.finite(a) else None

    def step_before(i: int, mo: Any = mo, law: Any = law) -> Any:
        # the step through the validating reference snapshot (the step before the fast path)
        t, S = states[i]
        a = mo.command(law(mo.reference_snapshot(t, S)))
        return a if mo.finite(a) else None

    med = _interleaved({"step": step, "bare": lambda i, law=law: law(snaps[i]),
                        "snapshot": lambda i, mo=mo: mo.snapshot(*states[i]),
                        "step_before": step_before,
                        "snapshot_before": lambda i, mo=mo: mo.reference_snapshot(*states[i])},
                       len(states), max(1, calls // len(states)))
    return {"runner": "uav", "scenario": name, "method": method,
            "dim": 3 if name.endswith("3d") else 2, "states": len(states),
            "step_median_us": med["step"], "bare_median_us": med["bare"],
            "snapshot_median_us": med["snapshot"],
            "step_before_median_us": med["step_before"],
            "snapshot_before_median_us": med["snapshot_before"],
            "step_over_bare": med["step"] / med["bare"],
            "step_before_over_bare": med["step_before"] / med["bare"]}


def _uav_steps(calls: int) -> list[dict[str, Any]]:
    """The UAV rows of ``steps``: the EDSM law in 2-D and 3-D, PN alone in 2-D."""
    return [_uav_step(n, m, calls) for n, m in (("paper-case1", "pn+edsm"),
                                                ("paper-case1-3d", "pn+edsm"),
                                                ("paper-case1", "pn"))]


def main() -> None:
    """Run the benchmark and write its JSON result."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer calls (smoke test)")
    parser.add_argument("--no-flight", action="store_true",
                        help="skip the multirotor step (no rotorpy flight)")
    parser.add_argument("--steps-only", action="store_true",
                        help="only the runners' steps (DS, UAV, multirotor); print, write nothing")
    parser.add_argument("--out", type=Path,
                        default=Path(__file__).with_name("results") / "modulation.json",
                        help="output JSON file (default: benchmarks/results/modulation.json)")
    args = parser.parse_args()
    load0 = list(os.getloadavg())
    calls = 500 if args.quick else 3000
    if args.steps_only:
        steps = _ds_steps(calls) + _uav_steps(calls)
        for r in steps:
            print(json.dumps(r))
        if not args.no_flight:
            print(json.dumps(_multirotor(calls)))
        print(f"load average {load0} -> {list(os.getloadavg())}")
        return
    result = run(quick=args.quick)
    result["vehicle"] = _vehicle(calls)
    result["influence_scaling"] = _influence(calls // 3)
    if not args.no_flight:
        result["multirotor_step"] = _multirotor(calls)
    result["steps"] = _ds_steps(calls) + _uav_steps(calls)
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
    tg["steps_over_bare"] = TARGET_STEP_RATIO
    tg["steps_ratio_met"] = {f"{r['runner']}:{r['scenario']}:{r['method']}":
                             bool(r["step_over_bare"] <= TARGET_STEP_RATIO)
                             for r in result["steps"]}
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
    for r in result["steps"]:
        before = (f", before {r['step_before_median_us']:.1f} us "
                  f"({r['step_before_over_bare']:.2f}x)" if "step_before_median_us" in r else "")
        print(f"step {r['runner']} {r['scenario']:24s} {r['method']:8s} step "
              f"{r['step_median_us']:6.1f} us, bare {r['bare_median_us']:6.1f} us "
              f"({r['step_over_bare']:.2f}x){before}")
    print(f"load average {load0} -> {result['machine']['loadavg_end']}")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
