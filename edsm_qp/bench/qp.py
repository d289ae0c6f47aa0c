"""Benchmark of the QP safety filter (script: ``benchmarks/bench_qp.py``).

For two scenes — 2-D first-order system with 5 obstacles, 6-D first-order system with 10
obstacles, both with an EDSM reference, ``"edsm"`` rows and a binding input box — the states of
one closed-loop run are recorded and replayed, in order, through

* ``edsm_qp`` — :class:`~edsm_qp.qp.SafetyFilter` (OSQP core): whole call, its QP part
  (``FilterResult.solve_time``: everything except the reference, so input checks, obstacle
  evaluation, rows, OSQP, post-processing) and the reference part; the obstacle evaluation
  inside the QP part is also timed alone; ``edsm_qp_shortcut`` — the same with
  ``feasible_shortcut=True`` (no solve where the clipped reference is already feasible);
* ``bare_osqp`` — ``osqp.OSQP.update(q, l, u, Ax)`` + ``solve()`` (public API) on exactly the
  vectors the filter sends, with the same settings (``bare_osqp_ext``: the same through OSQP's
  extension object, as the filter does);
* ``cvxpy`` — the cvxpy DPP filter as a user writes it (the reference and rows, then one solve
  of the compiled Parameter problem with Clarabel, every call: no shortcut); its accuracy
  figure (``max_dev_from_cvxpy``) uses ``SafetyFilter(solver="cvxpy")``, the same normalised
  QP; ``cvxpy_rebuilt`` — a cvxpy filter written the direct way,
  the Problem built and solved every call (on a fifth of the calls);
* every installed qpsolvers backend (whole call; the problem is rebuilt each call).

Methods are run in interleaved rounds over the same sequence so that machine load affects
them alike.  Times are per call in microseconds.  ``settings_sweep`` measures the OSQP defaults
(eps, polishing, adaptive-rho interval, Ruiz scaling): per-call time of update+solve and the
largest deviation from tight Clarabel solutions.
"""

from __future__ import annotations

import os
import platform
import time
from typing import Any

import numpy as np

from edsm_qp.errors import EDSMError

__all__ = ["cbf_comparison", "run"]

Step = tuple[np.ndarray, np.ndarray, float]  # (x, f(x), t) of one recorded call

QP_RATIO_TARGET = 1.5
CVXPY_SPEEDUP_TARGET = 25.0
RATE_TARGET_KHZ = 10.0
QPSOLVERS = ("clarabel", "daqp", "quadprog", "highs", "osqp")


def _stats(t: np.ndarray) -> dict[str, float]:
    us = np.asarray(t) * 1e6
    return {
        "median_us": float(np.median(us)),
        "p95_us": float(np.percentile(us, 95)),
        "p99_us": float(np.percentile(us, 99)),
        "max_us": float(us.max()),
        "calls": int(us.size),
    }


def _scene(name: str) -> dict[str, Any]:
    from edsm_qp import EDSM, Sphere
    from edsm_qp.systems import LinearAttractor

    if name == "2d-5obs":
        n, x0 = 2, np.array([-6.0, 0.4])
        centres = [[-4.8, 0.45], [-3.4, 0.15], [-2.1, 0.25], [-1.0, 0.0], [-4.0, -0.9]]
        radii = [0.45, 0.5, 0.4, 0.35, 0.5]
        obs = [Sphere(c, r) for c, r in zip(centres, radii, strict=True)]
        lim = 1.5
    elif name == "6d-10obs":
        n = 6
        rng = np.random.default_rng(6)
        x0 = np.full(n, -3.0)
        obs = []
        for k in range(10):  # spheres near the straight path from x0 to the origin
            c = x0 * (0.15 + 0.08 * k) + rng.uniform(-0.5, 0.5, n)
            obs.append(Sphere(c, float(rng.uniform(0.3, 0.6))))
        lim = 2.0
    else:  # pragma: no cover - internal names only
        raise ValueError(name)
    return {
        "name": name, "dim": n, "x0": x0, "obstacles": obs, "limit": lim,
        "system": LinearAttractor(np.zeros(n), A=-1.0),
        "reference": lambda: EDSM(obs),
    }


def _filter(sc: dict[str, Any], solver: str = "osqp", **kw: Any) -> Any:
    from edsm_qp.qp import SafetyFilter

    lim = sc["limit"]
    return SafetyFilter(sc["obstacles"], input_limits=(-lim, lim), reference=sc["reference"](),
                        rows="edsm", gamma=1.0, solver=solver, **kw)


def _record(sc: dict[str, Any], steps: int, dt: float = 0.01) -> list[Step]:
    """States of one closed-loop run (explicit Euler at the control rate)."""
    flt = _filter(sc)
    f = sc["system"]
    x = sc["x0"].astype(float).copy()
    out = []
    for k in range(steps):
        fx = f(x)
        out.append((x.copy(), fx, k * dt))
        x = x + dt * flt.filter(x, fx, k * dt).velocity
    return out


def _bare_data(sc: dict[str, Any], seq: list[Step]) -> list[tuple[Any, ...] | None]:
    """The exact ``q, l, u, Ax`` the filter's OSQP core is sent, per recorded call: the
    normalised QP (:func:`~edsm_qp.qp.normalise`); None for the calls the filter answers
    without a solve (the clipped reference is feasible)."""
    from edsm_qp.qp import normalise
    from edsm_qp.qp.projection import slack_linear_weight

    flt = _filter(sc)
    core = flt.backend
    out: list[tuple[Any, ...] | None] = []
    for x, fx, t in seq:
        d = normalise(flt.problem_data(x, fx, t))
        if not d.scale > 0:
            out.append(None)
            continue
        np.multiply(core._negw, d.r, out=core._qz)
        np.maximum(d.zl, -core._inf, out=core._lz)
        np.minimum(d.zu, core._inf, out=core._uz)
        np.maximum(d.b, -core._inf, out=core._lb)
        core._GT[:] = d.G.T
        if core.spec.slack_linear and core.spec.n_rows:  # the per-call exact-penalty weight
            core._qs[:] = slack_linear_weight(core.spec, d.r, core._lz, core._uz)
        out.append((core._q.copy(), core._l.copy(), core._u.copy(), core._Ax.copy()))
    return out


def _time_filter(flt: Any, seq: list[Step]) -> tuple[np.ndarray, ...]:
    n = len(seq)
    whole, qp, its = np.empty(n), np.empty(n), np.empty(n)
    zs = np.empty((n, seq[0][0].size))
    ok = 0
    clock = time.perf_counter
    for i, (x, fx, t) in enumerate(seq):
        t0 = clock()
        res = flt.filter(x, fx, t)
        whole[i] = clock() - t0
        qp[i] = res.solve_time
        its[i] = res.iterations
        zs[i] = res.velocity
        ok += res.solved
    return whole, qp, its, zs, np.array([ok])


def _time_obstacles(flt: Any, seq: list[Step]) -> np.ndarray:
    """The obstacle evaluation inside the QP part (``h``, normals, ``∂h/∂t`` of every obstacle),
    the same call the filter makes."""
    out = np.empty(len(seq))
    clock = time.perf_counter
    oset = flt._oset
    for i, (x, _, t) in enumerate(seq):
        t0 = clock()
        oset.evaluate_one(x, t)
        out[i] = clock() - t0
    return out


def _time_bare(
    solver: Any, data: list[tuple[Any, ...] | None], ext: bool
) -> tuple[np.ndarray, ...]:
    """Bare OSQP ``update`` + ``solve`` on the calls the filter sends to OSQP (the others are
    left out)."""
    todo = [d for d in data if d is not None]
    n = len(todo)
    out, its = np.empty(n), np.empty(n)
    clock = time.perf_counter
    low = solver._solver
    for i, (q, l, u, Ax) in enumerate(todo):
        if ext:
            t0 = clock()
            low.update_data_vec(q=q, l=l, u=u)
            low.update_data_mat(P_x=None, P_i=None, A_x=Ax, A_i=None)
            low.solve()
            out[i] = clock() - t0
            its[i] = low.info.iter
        else:
            t0 = clock()
            solver.update(q=q, l=l, u=u, Ax=Ax)
            res = solver.solve(raise_error=False)
            out[i] = clock() - t0
            its[i] = res.info.iter
    return out, its


def _time_cvxpy_dpp(flt: Any, seq: list[Step]) -> tuple[np.ndarray, np.ndarray]:
    """The cvxpy DPP filter as a user writes it: every call the reference and rows
    (``problem_data``, the same work as the filter's) and one solve of the compiled
    Parameter problem (:class:`~edsm_qp.qp.CvxpyFilter`, Clarabel) — no shortcut, no
    normalisation.  Returns times and solutions."""
    from edsm_qp.qp import CvxpyFilter

    cvx = CvxpyFilter(flt.spec)
    out = np.empty(len(seq))
    zs = np.empty((len(seq), flt.dim))
    clock = time.perf_counter
    for i, (x, fx, t) in enumerate(seq):
        t0 = clock()
        d = flt.problem_data(x, fx, t)
        raw = cvx.solve(d.r, d.zl, d.zu, d.G, d.b)
        out[i] = clock() - t0
        zs[i] = raw.z if raw.z is not None else np.nan
    return out, zs


def _time_cvxpy_rebuilt(flt: Any, seq: list[Step]) -> np.ndarray:
    """A cvxpy filter written the direct way: the Problem is built and solved every call (no
    Parameters); the reference and rows are computed as by the filter."""
    import cvxpy as cp

    spec = flt.spec
    fixed, free = list(spec.fixed), list(spec.free)
    out = np.empty(len(seq))
    clock = time.perf_counter
    for i, (x, fx, t) in enumerate(seq):
        t0 = clock()
        d = flt.problem_data(x, fx, t)
        z = cp.Variable(spec.nz)
        s = cp.Variable(spec.n_rows)
        cost = (0.5 * cp.sum_squares(cp.multiply(np.sqrt(spec.w), z - d.r))
                + 0.5 * spec.slack_weight * cp.sum_squares(s) + spec.slack_linear * cp.sum(s))
        cons = [d.G @ z + s >= np.maximum(d.b, -1e9), s >= 0]
        if free:
            lo, hi = np.maximum(d.zl[free], -1e9), np.minimum(d.zu[free], 1e9)
            cons += [z[free] >= lo, z[free] <= hi]
        if fixed:
            cons.append(z[fixed] == d.zl[fixed])
        cp.Problem(cp.Minimize(cost), cons).solve(solver="CLARABEL")
        out[i] = clock() - t0
    return out


def _osqp(spec: Any, **settings: Any) -> Any:
    import osqp

    from edsm_qp.qp.core import osqp_problem, resolve_settings

    P, q, A, l, u = osqp_problem(spec)
    s = osqp.OSQP()
    s.setup(P, q, A, l, u, **resolve_settings(spec, settings))
    return s


def _case(sc: dict[str, Any], steps: int, rounds: int) -> dict[str, Any]:
    import qpsolvers

    seq = _record(sc, steps)
    data = _bare_data(sc, seq)
    ours = _filter(sc)
    shortcut = _filter(sc, feasible_shortcut=True)
    cvx = _filter(sc, solver="cvxpy")
    others: dict[str, Any] = {}
    for name in QPSOLVERS:
        if name not in qpsolvers.available_solvers:
            continue
        others[name] = _filter(sc, solver=f"qpsolvers:{name}")  # "osqp" through qpsolvers too
    bare_pub = _osqp(ours.spec)
    bare_ext = _osqp(ours.spec)
    acc: dict[str, list[np.ndarray]] = {}

    def add(key: str, arr: np.ndarray) -> None:
        acc.setdefault(key, []).append(arr)

    z_ref = None
    for rnd in range(rounds):
        whole, qp, its, zs, ok = _time_filter(ours, seq)
        add("edsm_qp.whole", whole)
        add("edsm_qp.qp_part", qp)
        solved_calls = np.array([dd is not None for dd in data])
        add("edsm_qp.qp_part_osqp_calls", qp[solved_calls])
        add("edsm_qp.reference_part", whole - qp)
        add("edsm_qp.iterations", its)
        add("edsm_qp.obstacle_evaluation", _time_obstacles(ours, seq))
        sw, sqp, sits, szs, _ = _time_filter(shortcut, seq)
        add("edsm_qp_shortcut.whole", sw)
        add("edsm_qp_shortcut.qp_part", sqp)
        if rnd == 0:
            acc["edsm_qp_shortcut.max_dev"] = [np.array([np.abs(szs - zs).max()])]
            acc["edsm_qp_shortcut.skipped"] = [np.array([np.mean(sits == 0)])]
        t, it = _time_bare(bare_pub, data, ext=False)
        add("bare_osqp", t)
        add("bare_osqp.iterations", it)
        t, _ = _time_bare(bare_ext, data, ext=True)
        add("bare_osqp_ext", t)
        if rnd == 0:
            add("cvxpy_rebuilt", _time_cvxpy_rebuilt(ours, seq[: max(20, len(seq) // 5)]))
            _, _, _, cz, cok = _time_filter(cvx, seq)  # the same (normalised) QP, for accuracy
            cw, _ = _time_cvxpy_dpp(ours, seq)  # the plain DPP filter, for speed
            add("cvxpy", cw)
            z_ref = cz
            add("cvxpy.solved", cok)
            acc["edsm_qp.max_dev_from_cvxpy"] = [np.array([np.abs(zs - cz).max()])]
            acc["edsm_qp.solved"] = [ok]
            for name, flt in others.items():
                w, _, _, oz, ook = _time_filter(flt, seq)
                add(f"qpsolvers.{name}", w)
                acc[f"qpsolvers.{name}.max_dev_from_cvxpy"] = [np.array([np.abs(oz - cz).max()])]
                acc[f"qpsolvers.{name}.solved"] = [ook]
    if z_ref is None:  # the timing rounds above always run at least once
        raise EDSMError(f"scene {sc['name']!r}: no reference solution was recorded")
    cat = {k: np.concatenate(v) for k, v in acc.items()}
    out: dict[str, Any] = {"name": sc["name"], "dim": sc["dim"],
                           "n_obstacles": len(sc["obstacles"]), "calls_per_round": len(seq),
                           "rounds": rounds}
    timing = {}
    for key in ("edsm_qp.whole", "edsm_qp.qp_part", "edsm_qp.qp_part_osqp_calls",
                "edsm_qp.reference_part",
                "edsm_qp.obstacle_evaluation", "edsm_qp_shortcut.whole",
                "edsm_qp_shortcut.qp_part", "bare_osqp",
                "bare_osqp_ext", "cvxpy", "cvxpy_rebuilt", *(f"qpsolvers.{n}" for n in others)):
        timing[key] = _stats(cat[key])
    out["timing"] = timing
    probe = _filter(sc)
    active = np.array([bool(probe.filter(x, fx, t).active.any()) for x, fx, t in seq])
    med = {k: v["median_us"] for k, v in timing.items()}
    out["iterations_median"] = float(np.median(cat["edsm_qp.iterations"]))
    out["bare_iterations_median"] = float(np.median(cat["bare_osqp.iterations"]))
    out["fraction_of_calls_with_active_rows"] = float(active.mean())
    out["edsm_qp_solved"] = int(cat["edsm_qp.solved"][0])
    out["edsm_qp_max_dev_from_cvxpy"] = float(cat["edsm_qp.max_dev_from_cvxpy"][0])
    out["qpsolvers_max_dev_from_cvxpy"] = {
        n: float(cat[f"qpsolvers.{n}.max_dev_from_cvxpy"][0]) for n in others
    }
    out["shortcut_fraction_of_calls_without_solve"] = float(cat["edsm_qp_shortcut.skipped"][0])
    out["shortcut_max_dev_from_edsm_qp"] = float(cat["edsm_qp_shortcut.max_dev"][0])
    out["fraction_of_calls_sent_to_osqp"] = float(np.mean([dd is not None for dd in data]))
    out["ratios"] = {
        # both over the calls the filter sends to OSQP (the others need no solve)
        "qp_part_over_bare_osqp": med["edsm_qp.qp_part_osqp_calls"] / med["bare_osqp"],
        "qp_part_over_bare_osqp_ext": med["edsm_qp.qp_part_osqp_calls"] / med["bare_osqp_ext"],
        "qp_part_without_obstacle_evaluation_over_bare_osqp": (
            med["edsm_qp.qp_part_osqp_calls"] - med["edsm_qp.obstacle_evaluation"])
        / med["bare_osqp"],
        "cvxpy_over_whole_call": med["cvxpy"] / med["edsm_qp.whole"],
        "cvxpy_rebuilt_over_whole_call": med["cvxpy_rebuilt"] / med["edsm_qp.whole"],
        "whole_call_rate_khz": 1e3 / med["edsm_qp.whole"],
        "cvxpy_over_shortcut_whole_call": med["cvxpy"] / med["edsm_qp_shortcut.whole"],
    }
    return out


def _sweep(cases: list[dict[str, Any]], steps: int) -> list[dict[str, Any]]:
    """OSQP settings vs accuracy (against tight Clarabel) and time on the recorded sequences
    plus random projection instances (binding box, unreachable rows)."""
    from edsm_qp.qp import CvxpyFilter, OSQPCore, ProjectionSpec

    sets = []
    for sc in cases:
        seq = _record(sc, steps)
        flt = _filter(sc)
        cvx = CvxpyFilter(flt.spec)
        inst = []
        for x, fx, t in seq:
            d = flt.problem_data(x, fx, t)
            inst.append(((d.r, d.zl, d.zu, d.G, d.b), cvx.solve(d.r, d.zl, d.zu, d.G, d.b).z))
        sets.append((sc["name"], flt.spec, inst))
    rng = np.random.default_rng(4)
    for sw, lin in ((1e2, 1e2), (1e4, 0.0)):
        inst = []
        spec = ProjectionSpec(4, 6, (1.0,) * 4, sw, lin, (0,))
        cvx = CvxpyFilter(spec)
        for _ in range(steps // 2):
            r = 2.0 * rng.standard_normal(4)
            zl, zu = -rng.uniform(0.2, 1.5, 4), rng.uniform(0.2, 1.5, 4)
            zl[0] = zu[0] = rng.uniform(-1, 1)
            G = rng.standard_normal((6, 4))
            G /= np.linalg.norm(G, axis=1, keepdims=True)
            b = G @ r + rng.uniform(-1.0, 2.5, 6)
            inst.append(((r, zl, zu, G, b), cvx.solve(r, zl, zu, G, b).z))
        sets.append((f"random-4x6-slack{sw:g}/{lin:g}", spec, inst))
    rows = []
    for eps in (1e-4, 1e-5, 1e-6):
        for polish in (True, False):
            for interval in (0, 25):
                for scaling in (0, 10):
                    cfg: dict[str, Any] = {"eps_abs": eps, "eps_rel": eps, "polishing": polish,
                           "adaptive_rho_interval": interval, "scaling": scaling}
                    row: dict[str, Any] = {"settings": cfg}
                    for name, spec, inst in sets:
                        core = OSQPCore(spec, refine=False, restart=False, **cfg)
                        ts, its, errs, fails = [], [], [], 0
                        for data, zref in inst:
                            t0 = time.perf_counter()
                            raw = core.solve(*data)
                            ts.append(time.perf_counter() - t0)
                            its.append(raw.iterations)
                            if not raw.ok or raw.z is None:
                                fails += 1
                            else:
                                errs.append(float(np.abs(raw.z - zref).max()))
                        e = np.array(errs) if errs else np.array([np.inf])
                        row[name] = {
                            "median_us": float(np.median(ts) * 1e6),
                            "p99_us": float(np.percentile(ts, 99) * 1e6),
                            "iterations_median": float(np.median(its)),
                            "failures": fails,
                            "max_err": float(e.max()),
                            "frac_err_above_1e-5": float(np.mean(e > 1e-5)),
                        }
                    rows.append(row)
    return rows


def _pct(a: Any) -> dict[str, float]:
    """:func:`edsm_qp.bench.machine.percentiles` with ``p99.9_over_p50`` and the count ``n``."""
    from edsm_qp.bench.machine import percentiles

    q = percentiles(a)
    if not q:
        return {}
    p50 = q["p50"]
    return {**q, "p99.9_over_p50": q["p99.9"] / p50 if p50 > 0 else float("inf"),
            "n": int(np.size(a))}


def _fuzz(quick: bool) -> dict[str, Any]:
    """Iteration and latency percentiles of :class:`SafetyFilter` on the seeded fuzz of
    :mod:`edsm_qp.testing.qp_fuzz` (the one ``tests/test_qp_fuzz.py`` checks), by obstacle
    count, for the default filter, with ``time_limit`` and for the compiled exact path
    (``solver="exact"``).

    The default and the exact path run every call three times (three passes over fresh
    filters); ``latency_min_of_3_us`` is each call's minimum, its cost on a quiet machine.
    ``machine_noise`` holds the two probes of :mod:`edsm_qp.bench.machine`: the stalls of this
    machine and the single-pass p99.9 ÷ p50 of a fixed piece of work at the default's median,
    the floor that the machine alone puts under a single-pass tail ratio."""
    from collections import Counter

    from edsm_qp.bench.machine import clock_stalls, constant_work
    from edsm_qp.testing.qp_fuzz import build_filter, fuzz_cases

    cases = fuzz_cases(80 if quick else 5000, seed=13)
    stalls = clock_stalls(0.2 if quick else 2.0)
    out: dict[str, Any] = {"cases": len(cases), "calls": 4 * len(cases),
                           "note": "per call; latency = FilterResult.total_time [us], "
                                   "qp = FilterResult.solve_time without obstacle evaluation "
                                   "not separated (the fuzz's half-spaces are evaluated one "
                                   "by one by ObstacleSet)"}
    configs: tuple[tuple[str, dict[str, Any]], ...] = (
        ("default", {}), ("time_limit_1ms", {"time_limit": 1e-3}), ("exact", {"solver": "exact"}))

    def one_pass(kw: dict[str, Any], counts: Counter[str]) -> dict[str, dict[str, list[float]]]:
        """Every fuzz call once, on fresh filters: iterations, latency and QP part by group."""
        rows: dict[str, dict[str, list[float]]] = {}
        for case in cases:
            flt = build_filter(case, **kw)
            group = "lt8_obstacles" if case.n_obstacles < 8 else "ge50_obstacles"
            g = rows.setdefault(group, {"it": [], "lat": [], "qp": []})
            for x, f, _ in case.calls:
                res = flt.filter(x, f)
                counts[f"{res.status}/{res.solver}"] += 1
                g["it"].append(res.iterations)
                g["lat"].append(res.total_time * 1e6)
                g["qp"].append(res.solve_time * 1e6)
        return rows

    for label, kw in configs:
        counts: Counter[str] = Counter()
        rows = one_pass(kw, counts)
        out[label] = {
            "status_solver_counts": dict(counts),
            **{grp: {"iterations": _pct(v["it"]), "latency_us": _pct(v["lat"]),
                     "qp_part_us": _pct(v["qp"])} for grp, v in rows.items()},
        }
        if label in ("default", "exact"):
            # the same calls twice more: the solvers are deterministic, so each call's minimum
            # over the three passes is its cost without the shared machine's interruptions
            best = {grp: np.asarray(v["lat"]) for grp, v in rows.items()}
            same = dict.fromkeys(rows, True)
            for _ in range(2):
                for grp, v in one_pass(kw, Counter()).items():
                    best[grp] = np.minimum(best[grp], v["lat"])
                    same[grp] &= v["it"] == rows[grp]["it"]
            for grp, low in best.items():
                out[label][grp]["latency_min_of_3_us"] = _pct(low)
                # the premise of the minimum: every call did the same work in every pass
                out[label][grp]["same_iterations_in_every_pass"] = bool(same[grp])
    # the machine's own floor for the tail ratio (edsm_qp.bench.machine): a fixed piece of work
    # at the default's median, as many calls as the group has
    out["machine_noise"] = {
        "clock_stalls": stalls,
        "constant_work": {
            grp: constant_work(v["latency_min_of_3_us"]["p50"], v["latency_min_of_3_us"]["n"])
            for grp, v in out["default"].items() if isinstance(v, dict) and "iterations" in v
        },
    }
    out["summary"] = fuzz_summary(out)
    return out


def fuzz_summary(fuzz: dict[str, Any]) -> dict[str, str]:
    """One line of percentiles per configuration, group and quantity of :func:`_fuzz`."""
    summary = {}
    for label in ("default", "time_limit_1ms", "exact"):
        if label not in fuzz:
            continue
        for grp in ("lt8_obstacles", "ge50_obstacles"):
            for what in ("iterations", "latency_us", "latency_min_of_3_us"):
                q = fuzz.get(label, {}).get(grp, {}).get(what)
                if q:
                    ratio = "" if what == "iterations" else (
                        f" (p99.9/p50 {q['p99.9_over_p50']:.2f})")
                    summary[f"{label}.{grp}.{what}"] = (
                        f"p50 {q['p50']:.4g} / p99 {q['p99']:.4g} / p99.9 {q['p99.9']:.4g} / "
                        f"max {q['max']:.4g}{ratio}")
    noise = fuzz.get("machine_noise", {})
    st = noise.get("clock_stalls")
    if st:
        size = st["size_us"]
        summary["noise.clock_stalls"] = (
            f"{st['per_second']:.0f} per s over {st['threshold_us']:g} us"
            + (f", p50 {size['p50']:.0f} / p90 {size['p90']:.0f} / max {size['max']:.0f} us"
               if size else ""))
    for grp, c in noise.get("constant_work", {}).items():
        q = c["latency_us"]
        summary[f"noise.constant_work.{grp}"] = (
            f"p50 {q['p50']:.4g} / p99 {q['p99']:.4g} / p99.9 {q['p99.9']:.4g} us "
            f"(p99.9/p50 {c['p99.9_over_p50']:.2f}: fixed work, no tail of its own)")
    return summary


def _cbfpy_filters(sc: dict[str, Any]) -> dict[str, tuple[Any, Any]] | None:
    """cbfpy 0.1.0's safety filter of the shared CBF-QP, jitted (``{backend: (step, vmap)}``
    for qpax at its default tolerance 1e-3 and ElastiQP at 1e-6), or None where cbfpy is not
    installed (``pip install -e ".[bench-cbfpy]"``, which brings JAX)."""
    os.environ.setdefault("JAX_ENABLE_X64", "True")
    os.environ.setdefault("JAX_PLATFORMS", "cpu")
    try:
        import jax
        import jax.numpy as jnp
        from cbfpy import CBF, CBFConfig
    except ImportError:
        return None
    from edsm_qp.testing.cbf_scenes import GAMMA, U_MAX

    jax.config.update("jax_enable_x64", True)
    centres, radii = jnp.asarray(sc["centres"]), jnp.asarray(sc["radii"])
    out = {}
    for backend, tol in (("qpax", 1e-3), ("elastiqp", 1e-6)):

        class Config(CBFConfig):  # type: ignore[misc]
            def __init__(self, backend: str = backend, tol: float = tol) -> None:
                super().__init__(n=2, m=2, u_min=-U_MAX * np.ones(2), u_max=U_MAX * np.ones(2),
                                 backend=backend, solver_tol=tol)

            def f(self, z: Any, *a: Any, **k: Any) -> Any:
                return jnp.zeros(2)

            def g(self, z: Any, *a: Any, **k: Any) -> Any:
                return jnp.eye(2)

            def h_1(self, z: Any, *a: Any, **k: Any) -> Any:
                return ((z - centres) ** 2).sum(axis=1) / radii**2 - 1.0

            def alpha(self, h: Any) -> Any:
                return GAMMA * h

        cbf = CBF.from_config(Config())
        step = jax.jit(cbf.safety_filter)
        vstep = jax.jit(jax.vmap(cbf.safety_filter))
        out[backend] = (lambda x, u, step=step: np.asarray(step(x, u)),
                        lambda X, U, vstep=vstep: np.asarray(vstep(jnp.asarray(X),
                                                                   jnp.asarray(U))))
    return out


def cbf_comparison(quick: bool = False) -> dict[str, Any]:
    """The CBF-QP of cbfpy's comparison (2-D single integrator, circles, |u| <= 2, γ = 1,
    ``u_des = −x``; ``edsm_qp/testing/cbf_scenes.py``), every method in the same process on the
    same states, in interleaved rounds: ``SafetyFilter`` with the compiled exact path
    (``solver="exact"``), with DAQP (``"daqp"``, the Python reference of the call) and with
    the OSQP default; bare ``daqp.solve`` on the normalised data; the cvxpy DPP filter;
    ``filter_batch`` and a loop of ``filter``; and cbfpy 0.1.0 (JAX, qpax and ElastiQP
    backends, per call and ``jax.vmap``) where it is installed."""
    import daqp

    from edsm_qp import Sphere
    from edsm_qp.qp import SafetyFilter, normalise
    from edsm_qp.testing.cbf_scenes import GAMMA, U_MAX, scenes

    n_states = 120 if quick else 3000
    rounds = 2 if quick else 4
    data = scenes(n_states)
    rows = []
    clock = time.perf_counter
    cbfpy_version = None
    for sc in data:
        N = int(sc["N"])
        obs = [Sphere(c, float(r)) for c, r in zip(sc["centres"], sc["radii"])]
        X, U = sc["X"], sc["U_des"]

        def make(solver: str, obs: list[Any] = obs) -> Any:
            return SafetyFilter(obs, input_limits=(-U_MAX, U_MAX), rows="cbf", gamma=GAMMA,
                                solver=solver)

        filters = {"edsm_qp_exact": make("exact"), "edsm_qp_daqp": make("daqp"),
                   "edsm_qp_osqp": make("osqp")}
        calls: dict[str, Any] = {k: (lambda x, u, f=f: f.filter(x, u))
                                 for k, f in filters.items()}
        cb = _cbfpy_filters(sc)
        if cb is not None:
            import cbfpy

            cbfpy_version = getattr(cbfpy, "__version__", "0.1.0")
            calls.update({f"cbfpy_{k}": v[0] for k, v in cb.items()})
        times: dict[str, list[np.ndarray]] = {name: [] for name in calls}
        outs: dict[str, np.ndarray] = {}
        solvers: dict[str, dict[str, int]] = {}
        for fn in calls.values():  # warm up (jit compilation, OSQP's warm start)
            for i in range(min(200, len(X))):
                fn(X[i], U[i])
        for _ in range(rounds):
            for name, fn in calls.items():
                tcall = np.empty(len(X))
                z = np.empty((len(X), 2))
                counts: dict[str, int] = {}
                for i in range(len(X)):
                    t0 = clock()
                    res = fn(X[i], U[i])
                    tcall[i] = clock() - t0
                    if name.startswith("edsm_qp"):
                        z[i] = res.velocity
                        key = f"{res.status}/{res.solver}"
                        counts[key] = counts.get(key, 0) + 1
                    else:
                        z[i] = res
                times[name].append(tcall)
                outs[name] = z
                if counts:
                    solvers[name] = counts
        row: dict[str, Any] = {"n_obstacles": N, "states": len(X), "rounds": rounds}
        for name, tlist in times.items():
            t = np.concatenate(tlist)
            entry: dict[str, Any] = {**_stats(t), "p99.9_us": float(np.percentile(t * 1e6, 99.9))}
            if name in solvers:
                entry["status_solver_counts"] = solvers[name]
            if name != "edsm_qp_daqp":
                dev = np.abs(outs[name] - outs["edsm_qp_daqp"]).max(axis=1)
                entry["max_dev_from_edsm_qp_daqp"] = float(dev.max())
                entry["states_dev_above_1e-4"] = int((dev > 1e-4).sum())
            row[name] = entry
        seq = [(X[i], U[i], 0.0) for i in range(min(len(X), 300))]
        tc, _ = _time_cvxpy_dpp(make("osqp"), seq)
        row["cvxpy_dpp"] = _stats(tc)
        # bare daqp.solve on the normalised data the filter hands DAQP (the solver's floor)
        flt = filters["edsm_qp_daqp"]
        core = flt.backend
        probs = []
        for i in range(len(X)):
            nd = normalise(flt.problem_data(X[i], U[i]))
            if nd.scale > 0:
                core.solve(nd.r, nd.zl, nd.zu, nd.G, nd.b)  # fills core's arrays
                probs.append((core._H.copy(), core._f.copy(), core._A.copy(), core._bu.copy(),
                              core._bl.copy(), core._sense.copy()))
        tb = np.empty(len(probs))
        for i, (H, f, A, bu, bl, sense) in enumerate(probs):
            t0 = clock()
            daqp.solve(H, f, A, bu, bl, sense, primal_tol=1e-10)
            tb[i] = clock() - t0
        row["bare_daqp_solve"] = _stats(tb) if len(tb) else {}
        # batch: filter_batch (the compiled path), its numpy reference, a loop of filter, vmap
        K = 600 if quick else 10_000
        reps = int(np.ceil(K / len(X)))
        XB, UB = np.tile(X, (reps, 1))[:K], np.tile(U, (reps, 1))[:K]
        flt = make("osqp")
        flt.filter_batch(XB[:100], UB[:100])
        ref = make("osqp")
        ref._batch_workspace = lambda: None  # type: ignore[method-assign]
        batch_fns: dict[str, Any] = {"filter_batch": flt.filter_batch,
                                     "filter_batch_numpy": ref.filter_batch}
        if cb is not None:
            for name, (_, vstep) in cb.items():
                vstep(XB, UB)  # compile
                batch_fns[f"cbfpy_{name}_vmap"] = vstep
        tbatch: dict[str, list[float]] = {name: [] for name in batch_fns}
        for _ in range(2 if quick else 5):
            for name, bfn in batch_fns.items():
                t0 = clock()
                bfn(XB, UB)
                tbatch[name].append(clock() - t0)
        bres = flt.filter_batch(XB, UB)
        nloop = min(K, 3000)
        t0 = clock()
        for k in range(nloop):
            flt.filter(XB[k], UB[k])
        tloop = clock() - t0
        row["batch"] = {
            "states": K,
            **{f"{k}_states_per_s": float(K / np.median(v)) for k, v in tbatch.items()},
            "loop_of_filter_states_per_s": float(nloop / tloop),
            "solver_counts": {str(k): int(v) for k, v in zip(*np.unique(bres.solver,
                                                                         return_counts=True))},
            "max_dev_vs_daqp_calls": float(np.abs(bres.value[: len(X)]
                                                  - outs["edsm_qp_daqp"][: min(K, len(X))]).max()),
        }
        med = {k: v["median_us"] for k, v in row.items() if isinstance(v, dict)
               and "median_us" in v}
        ratios = {"osqp_over_exact": med["edsm_qp_osqp"] / med["edsm_qp_exact"],
                  "daqp_over_exact": med["edsm_qp_daqp"] / med["edsm_qp_exact"],
                  "cvxpy_dpp_over_exact": med["cvxpy_dpp"] / med["edsm_qp_exact"],
                  "cvxpy_dpp_over_osqp": med["cvxpy_dpp"] / med["edsm_qp_osqp"]}
        if "cbfpy_elastiqp" in med:
            ratios["exact_over_cbfpy_elastiqp"] = med["edsm_qp_exact"] / med["cbfpy_elastiqp"]
            ratios["osqp_over_cbfpy_elastiqp"] = med["edsm_qp_osqp"] / med["cbfpy_elastiqp"]
            ratios["filter_batch_over_cbfpy_vmap"] = (
                row["batch"]["filter_batch_states_per_s"]
                / row["batch"]["cbfpy_elastiqp_vmap_states_per_s"])
        row["ratios"] = ratios
        rows.append(row)
        print(f"cbf {N:3d} circles: exact {med['edsm_qp_exact']:.1f} µs, daqp "
              f"{med['edsm_qp_daqp']:.1f}, osqp {med['edsm_qp_osqp']:.1f}"
              + (f", cbfpy+elastiqp {med['cbfpy_elastiqp']:.1f}" if "cbfpy_elastiqp" in med
                 else "")
              + f"; filter_batch {row['batch']['filter_batch_states_per_s']:.3g} states/s",
              flush=True)
    return {"problem": "2-D single integrator, circles, |u| <= 2, gamma = 1, u_des = -x "
                       "(edsm_qp/testing/cbf_scenes.py)",
            "cbfpy": cbfpy_version or "not installed: pip install -e \".[bench-cbfpy]\"",
            "rows": rows}


def run(quick: bool = False) -> dict[str, Any]:
    """Run the QP filter benchmark; JSON-ready result (times in µs per call)."""
    import osqp

    steps = 80 if quick else 600
    rounds = 1 if quick else 5
    cases = [_scene("2d-5obs"), _scene("6d-10obs")]
    results = [_case(sc, steps, rounds) for sc in cases]
    two = results[0]["ratios"]
    targets = {
        "qp_part_le_1.5x_bare_osqp": {
            r["name"]: r["ratios"]["qp_part_over_bare_osqp"] <= QP_RATIO_TARGET for r in results
        },
        "whole_call_ge_25x_faster_than_cvxpy_dpp": {
            r["name"]: r["ratios"]["cvxpy_over_whole_call"] >= CVXPY_SPEEDUP_TARGET
            for r in results
        },
        "whole_call_ge_25x_faster_than_cvxpy_rebuilt": {
            r["name"]: r["ratios"]["cvxpy_rebuilt_over_whole_call"] >= CVXPY_SPEEDUP_TARGET
            for r in results
        },
        "2d_5obs_ge_10khz": two["whole_call_rate_khz"] >= RATE_TARGET_KHZ,
    }
    fuzz = _fuzz(quick)
    cbf = cbf_comparison(quick)
    d = fuzz["default"]
    targets["fuzz_no_fallback"] = all(
        k.split("/")[0] in ("solved", "solved_with_slack") for k in d["status_solver_counts"])
    for label in ("default", "exact"):
        targets[f"fuzz_{label}_latency_p99.9_le_5x_median"] = {
            g: fuzz[label][g]["latency_us"]["p99.9_over_p50"] <= 5.0
            for g in ("lt8_obstacles", "ge50_obstacles") if g in fuzz[label]}
    for label in ("default", "exact"):
        targets[f"fuzz_{label}_latency_min_of_3_p99.9_le_5x_median"] = {
            g: fuzz[label][g]["latency_min_of_3_us"]["p99.9_over_p50"] <= 5.0
            and fuzz[label][g]["same_iterations_in_every_pass"]
            for g in ("lt8_obstacles", "ge50_obstacles") if g in fuzz[label]}
    for row in cbf["rows"]:
        r = row["ratios"]
        key = f"cbf_{row['n_obstacles']}obs"
        if "exact_over_cbfpy_elastiqp" in r:
            targets[f"{key}_exact_le_cbfpy_elastiqp"] = r["exact_over_cbfpy_elastiqp"] <= 1.0
            targets[f"{key}_osqp_le_2.5x_cbfpy_elastiqp"] = r["osqp_over_cbfpy_elastiqp"] <= 2.5
        targets[f"{key}_osqp_le_2.5x_exact"] = r["osqp_over_exact"] <= 2.5
        targets[f"{key}_exact_ge_25x_faster_than_cvxpy"] = r["cvxpy_dpp_over_exact"] >= 25.0
        targets[f"{key}_osqp_ge_25x_faster_than_cvxpy"] = r["cvxpy_dpp_over_osqp"] >= 25.0
        if row["n_obstacles"] == 5:
            targets["filter_batch_2d_5obs_ge_3e5_states_per_s"] = (
                row["batch"]["filter_batch_states_per_s"] >= 3e5)
    return {
        "benchmark": "qp",
        "quick": quick,
        "note": "timings on a shared machine (2 cores, other jobs running): see load_avg_1min",
        "fuzz_summary": fuzz["summary"],
        "fuzz": fuzz,
        "cbf_comparison": cbf,
        "machine": {"platform": platform.platform(), "python": platform.python_version(),
                    "cpus": os.cpu_count(), "osqp": osqp.__version__,
                    "load_avg_1min": os.getloadavg()[0] if hasattr(os, "getloadavg") else None},
        "results": results,
        "targets": targets,
        "settings_sweep": _sweep(cases, 15 if quick else 300),
    }
