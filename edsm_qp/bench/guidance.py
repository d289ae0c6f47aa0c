"""Benchmark of the UAV guidance laws (script: ``benchmarks/bench_guidance.py``).

Measures

* the latency of one guidance-law evaluation with 5 obstacles (target: <= 20 us median for the
  closed-form EDSM law; the paper ran its law at 100 Hz), on snapshots taken along a
  ``paper-case1`` run so that obstacles are really active, for every law name;
* the vectorised (numpy) engagement kinematics on the same snapshots, for comparison with the
  laws' scalar hot path;
* the wall time of a whole ``paper-case1`` run at 100 Hz control (target: <= 1 s);
* the same in 3-D (``three_d``): one law call with 5 moving spheres on snapshots along a
  ``paper-case1-3d`` run (target: <= 20 us median for the closed-form EDSM law) and a worst
  case with all five spheres ahead and acting, and the wall time of a whole ``paper-case1-3d``
  run at 100 Hz (target: <= 1 s).
"""

from __future__ import annotations

import os
import platform
import statistics
import time
from typing import Any

import numpy as np

from edsm_qp.errors import EDSMError

from ..guidance import LAW_NAMES, Snapshot, engagement, load_scenario, make_law, simulate

__all__ = ["run"]

LAW_TARGET_S = 20e-6
RUN_TARGET_S = 1.0


def _snapshots_3d(n: int) -> list[Snapshot]:
    """Snapshots along the pn+edsm trajectory of paper-case1-3d (spheres moving in 3-D)."""
    sc = load_scenario("paper-case1-3d")
    res = simulate(sc, "pn+edsm")
    spd = np.array([o.speed for o in sc.obstacles])
    wz = np.array([o.vertical_speed for o in sc.obstacles])
    idx = np.linspace(0, res.t.shape[0] - 2, n).astype(int)
    out = []
    fp, tfp = res.flight_path, res.target_flight_path
    if fp is None or tfp is None:  # simulate records them for every 3-D run
        raise EDSMError("the 3-D run recorded no flight-path angles")
    for i in idx:
        h = res.obstacle_heading[i]
        ov = np.stack((spd * np.cos(h), spd * np.sin(h), wz), axis=-1)
        th, tg = res.target_heading[i], tfp[i]
        out.append(Snapshot(
            t=float(res.t[i]), uav_pos=res.uav[i].copy(), heading=float(res.heading[i]),
            speed=sc.uav.speed, target_pos=res.target[i].copy(),
            target_vel=sc.target.speed * np.array([np.cos(tg) * np.cos(th),
                                                   np.cos(tg) * np.sin(th), np.sin(tg)]),
            obstacle_pos=res.obstacles[i].copy(), obstacle_vel=ov,
            obstacle_acc=np.zeros_like(ov), flight_path=float(fp[i]),
        ))
    return out


def _time_runs(sc: Any, quick: bool) -> dict[str, Any]:
    """Whole engagements of ``sc`` at 100 Hz per law: wall and CPU time (medians of 5 runs)
    and the run's outcome; with ``quick`` one run of ``pn+edsm`` only (the law the run-time
    target is about: ``edsm-qp bench --quick`` has to stay within 30 s)."""
    runs: dict[str, Any] = {}
    for name in ("pn+edsm",) if quick else ("pn", "pn+edsm", "pn+edsm+qp", "pn+cbf-qp"):
        walls: list[float] = []
        cpus: list[float] = []
        res = None
        for _ in range(1 if quick else 5):
            try:
                t0 = time.perf_counter()
                c0 = time.process_time()
                res = simulate(sc, name)
                cpus.append(time.process_time() - c0)
                walls.append(time.perf_counter() - t0)
            except ImportError as exc:
                runs[name] = {"skipped": repr(exc)}
                break
        if walls and res is not None:
            m = res.metrics
            runs[name] = {
                "wall_median_s": statistics.median(walls), "wall_min_s": min(walls),
                "cpu_median_s": statistics.median(cpus),
                "runs": len(walls), "control_steps": m.law_calls,
                "intercepted": m.intercepted, "min_clearance_m": float(m.min_clearance.min()),
                "peak_overload_g": m.peak_overload_g,
            }
    return runs


def _three_d(quick: bool, calls: int) -> dict[str, Any]:
    """The 3-D part of :func:`run`."""
    sc = load_scenario("paper-case1-3d")
    snaps = _snapshots_3d(100 if quick else 400)
    laws: dict[str, Any] = {}
    for name in ("pn", "pn+edsm", "pn+edsm+qp", "pn+cbf-qp"):
        try:
            law = make_law(name, sc)
        except ImportError as exc:
            laws[name] = {"skipped": repr(exc)}
            continue
        for s in snaps[:50]:
            law(s)
        st = _stats(_per_call(law, snaps, calls // (10 if "qp" in name else 1)))
        st["batched_mean_us"] = _batched(law, snaps, 3 if quick else 15) * 1e6
        laws[name] = st
    ahead = np.array([[60.0, 8.0, 3.0], [80.0, -9.0, -4.0], [100.0, 5.0, 12.0],
                      [120.0, -14.0, 2.0], [140.0, 3.0, -5.0]])
    worst = [Snapshot(t=0.0, uav_pos=np.array([0.0, float(dy), float(dz)]), heading=0.0,
                      speed=30.0, target_pos=np.array([600.0, 50.0, 60.0]),
                      target_vel=np.array([0.0, 8.0, 1.0]), obstacle_pos=ahead,
                      obstacle_vel=np.zeros((5, 3)), obstacle_acc=np.zeros((5, 3)),
                      flight_path=0.05)
             for dy, dz in zip(np.linspace(-2.0, 2.0, 20), np.linspace(1.0, -1.0, 20),
                               strict=True)]
    law = make_law("pn+edsm", sc)
    _, _, rows_w = law.obstacle_rows(worst[0])  # type: ignore[attr-defined]
    n_active = len(law.active(rows_w, 30.0))  # type: ignore[attr-defined]
    st = _stats(_per_call(law, worst, calls))
    st["batched_mean_us"] = _batched(law, worst, 3 if quick else 15) * 1e6
    st["active_obstacles"] = n_active
    laws["pn+edsm (5 active)"] = st
    runs = _time_runs(sc, quick)
    edsm = laws.get("pn+edsm", {})
    return {
        "scenario": "paper-case1-3d",
        "law_latency": laws,
        "paper_case1_3d_run": runs,
        "law_met": bool(edsm.get("median_us", np.inf) <= LAW_TARGET_S * 1e6),
        "worst_law_met": bool(laws["pn+edsm (5 active)"]["median_us"] <= LAW_TARGET_S * 1e6),
        "run_met": bool(runs.get("pn+edsm", {}).get("wall_median_s", np.inf) <= RUN_TARGET_S),
        # CPU time of the process: the same target, less sensitive to a shared machine's load
        "run_cpu_met": bool(runs.get("pn+edsm", {}).get("cpu_median_s", np.inf)
                            <= RUN_TARGET_S),
    }


def _snapshots(n: int) -> list[Snapshot]:
    """Snapshots along the pn+edsm trajectory of paper-case1 (every obstacle moving)."""
    sc = load_scenario("paper-case1")
    res = simulate(sc, "pn+edsm")
    spd = np.array([o.speed for o in sc.obstacles])
    idx = np.linspace(0, res.t.shape[0] - 2, n).astype(int)
    out = []
    for i in idx:
        h = res.obstacle_heading[i]
        ov = np.stack((spd * np.cos(h), spd * np.sin(h)), axis=-1)
        th = res.target_heading[i]
        out.append(Snapshot(
            t=float(res.t[i]), uav_pos=res.uav[i].copy(), heading=float(res.heading[i]),
            speed=sc.uav.speed, target_pos=res.target[i].copy(),
            target_vel=sc.target.speed * np.array([np.cos(th), np.sin(th)]),
            obstacle_pos=res.obstacles[i].copy(), obstacle_vel=ov,
            obstacle_acc=np.zeros_like(ov),
        ))
    return out


def _per_call(fn: Any, snaps: list[Snapshot], calls: int) -> np.ndarray:
    """Wall time [s] of ``calls`` single calls, cycling through the snapshots."""
    n = len(snaps)
    out = np.empty(calls)
    clock = time.perf_counter
    for j in range(calls):
        s = snaps[j % n]
        t0 = clock()
        fn(s)
        out[j] = clock() - t0
    return out


def _batched(fn: Any, snaps: list[Snapshot], repeats: int) -> float:
    """Median over ``repeats`` of the mean time [s] of one call in a loop over all snapshots."""
    clock = time.perf_counter
    res = []
    for _ in range(repeats):
        t0 = clock()
        for s in snaps:
            fn(s)
        res.append((clock() - t0) / len(snaps))
    return statistics.median(res)


def _stats(x: np.ndarray) -> dict[str, float]:
    return {"median_us": float(np.median(x) * 1e6), "p95_us": float(np.percentile(x, 95) * 1e6),
            "max_us": float(np.max(x) * 1e6), "calls": int(x.size)}


def run(quick: bool = False) -> dict[str, Any]:
    """Run the guidance benchmark.

    Parameters
    ----------
    quick : bool
        Fewer calls and runs (a smoke test; the numbers are noisier).

    Returns
    -------
    dict
        JSON-ready results: per-law latency statistics [us], the numpy engagement latency [us],
        paper-case1 run wall times [s], targets and whether they were met, and the machine.
    """
    sc = load_scenario("paper-case1")
    snaps = _snapshots(60 if quick else 400)
    calls = 300 if quick else 20000
    empty = _per_call(lambda s: None, snaps, calls)
    laws: dict[str, Any] = {}
    for name in LAW_NAMES:
        try:
            law = make_law(name, sc)
        except ImportError as exc:  # the QP laws need edsm_qp.qp / osqp
            laws[name] = {"skipped": repr(exc)}
            continue
        for s in snaps[:50]:  # warm up (and warm-start the QP)
            law(s)
        st = _stats(_per_call(law, snaps, calls // (10 if "qp" in name else 1)))
        st["batched_mean_us"] = _batched(law, snaps, 3 if quick else 15) * 1e6
        laws[name] = st

    # worst case for the closed form: all five obstacles ahead and approaching (all active)
    ahead = np.array([[60.0, 8.0], [80.0, -9.0], [100.0, 12.0], [120.0, -14.0], [140.0, 5.0]])
    worst = [Snapshot(t=0.0, uav_pos=np.array([0.0, float(dy)]), heading=0.0, speed=30.0,
                      target_pos=np.array([600.0, 50.0]), target_vel=np.array([0.0, 8.0]),
                      obstacle_pos=ahead, obstacle_vel=np.zeros((5, 2)),
                      obstacle_acc=np.zeros((5, 2))) for dy in np.linspace(-2.0, 2.0, 20)]
    law = make_law("pn+edsm", sc)
    st = _stats(_per_call(law, worst, calls))
    st["batched_mean_us"] = _batched(law, worst, 3 if quick else 15) * 1e6
    laws["pn+edsm (5 active)"] = st

    def numpy_engagement(s: Snapshot) -> None:
        engagement(s.uav_pos, s.heading, s.speed, s.target_pos, s.target_vel,
                   s.obstacle_pos, s.obstacle_vel, s.obstacle_acc)

    eng = _stats(_per_call(numpy_engagement, snaps, calls // 4))

    runs = _time_runs(sc, quick)
    edsm = laws.get("pn+edsm", {})
    run_edsm = runs.get("pn+edsm", {})
    return {
        "benchmark": "guidance",
        "scenario": "paper-case1",
        "n_obstacles": len(sc.obstacles),
        "quick": quick,
        "timer_overhead_us": float(np.median(empty) * 1e6),
        "law_latency": laws,
        "numpy_engagement_latency": eng,
        "paper_case1_run": runs,
        "three_d": _three_d(quick, calls),
        "targets": {
            "law_median_us": LAW_TARGET_S * 1e6,
            "run_wall_s": RUN_TARGET_S,
            "law_met": bool(edsm.get("median_us", np.inf) <= LAW_TARGET_S * 1e6),
            "run_met": bool(run_edsm.get("wall_median_s", np.inf) <= RUN_TARGET_S),
        },
        "machine": {
            "python": platform.python_version(), "numpy": np.__version__,
            "platform": platform.platform(), "cpu_count": os.cpu_count(),
            "load_average": list(os.getloadavg()) if hasattr(os, "getloadavg") else None,
        },
    }
