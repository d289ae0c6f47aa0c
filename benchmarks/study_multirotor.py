"""The seeded multirotor study of issue 29: 60 seeds per built-in, and the wind x noise grid.

Usage::

    nice python benchmarks/study_multirotor.py [--out /tmp/wind_study] [--seeds 60]
        [--phase built-ins|grid|others|dsm] ... [--collect-only]

Every flight is run by the library's own ``edsm-qp compare`` (:func:`edsm_qp.cli.main`),
sequentially (``--workers 0``: one core), with ``--resume`` into one directory per
(scenario, method) under ``--out``, so an interrupted study carries on where it stopped and
nothing is flown twice.  The phases, in the order they run (a phase not asked for is not flown,
its finished rows are still collected):

``built-ins``
    ``edsm`` and ``edsm+qp`` on the four multirotor built-ins (``quadrotor-forest``,
    ``quadrotor-moving``, ``quadrotor-forest-wind``, ``quadrotor-moving-noisy``), seeds
    ``0..N-1``.  Claim (issue 29): 0 collisions and >= 95 % reaching the goal.
``grid``
    where a method stops being safe: ``quadrotor-forest`` under a Dryden crosswind of bound
    ``W`` [m/s] (:data:`GRID_WINDS`: mean ``W/3`` across the path, gusts covering the rest at
    3 σ, :func:`grid_wind`) x position noise ``σ_p`` [m] (:data:`GRID_SIGMAS`,
    ``σ_v = 2.5 σ_p``), :data:`GRID_SEEDS` seeds per cell, ``edsm`` with ``[barrier] margin = 0``
    (the ideal-model inflation), ``margin = "auto"`` (the derived margin, MATH §4.1) and
    ``margin = 0.09`` (the lag-only margin of the undisturbed cell, held fixed: what wind and
    noise cost when the margin does not grow with them; flown on the wider grid
    :data:`GRID_WIDER`, up to 6 m/s and 8 cm).  The scenario files are written to
    ``OUT/grid/*.toml``.
``others``
    ``nominal`` on the four built-ins, seeds ``0..N-1`` (shown colliding).
``crosswind``
    the steady-crosswind bias and the integral action of :mod:`edsm_qp.sim.nominal`:
    ``quadrotor-forest`` in a constant crosswind of :data:`CROSS_WINDS` [m/s], ``edsm`` with
    ``[system] ki = 0`` (none) and ``ki =`` :data:`CROSS_KI` [1/s³], :data:`CROSS_SEEDS` seeds.
``dsm``
    ``dsm`` on the four built-ins, seeds ``0..N-1`` (shown colliding).

Then (always) the finished rows are collected into ``benchmarks/results/multirotor_study.json``
(rows and the per-(scenario, method) table) and ``benchmarks/results/multirotor_study.md``
(with the crosswind table), and the grid into ``benchmarks/results/multirotor_grid.json`` /
``multirotor_grid.md`` with the heat map ``multirotor_grid.png`` drawn by
:mod:`edsm_qp.report.disturbances` (cells by the grid's wind bound and σ_p; the ``margin = 0``
flights as ``"edsm (α = 0)"``).
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import math
import os
import re
import sys
import time
from pathlib import Path
from typing import Any

from edsm_qp.cli import main as edsm_qp_main
from edsm_qp.compare.multirotor import multirotor_files

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "results"

BUILTINS = ("quadrotor-forest", "quadrotor-moving", "quadrotor-forest-wind",
            "quadrotor-moving-noisy")
PHASES = ("built-ins", "grid", "others", "crosswind", "dsm")
#: Wind bounds of the grid [m/s] (mean + 3 σ of the Dryden gust over the flight).
GRID_WINDS = (0.0, 1.5, 3.0)
#: Position noise of the grid [m] (velocity noise 2.5 times it [m/s]).
GRID_SIGMAS = (0.0, 0.02, 0.04)
GRID_SEEDS = 5
#: ``"0"``: the ideal-model inflation; ``"auto"``: the derived margin of each cell; a number:
#: that margin [m] in every cell (0.09 m: the derived margin of the undisturbed cell, lag only).
GRID_MARGINS = ("0", "auto", "0.09")
#: Margins flown on a wider grid (winds, σ_p): where the fixed margin stops being safe.
GRID_WIDER = {"0.09": ((0.0, 1.5, 3.0, 6.0), (0.0, 0.02, 0.04, 0.08))}
GRID_BASE = "quadrotor-forest"
GRID_METHOD = "edsm"
#: Constant crosswinds [m/s] and the integral gain [1/s³] of the crosswind phase.
CROSS_WINDS = (1.5, 3.0)
CROSS_KI = 1.0
CROSS_SEEDS = 10


def grid_wind(bound: float, duration: float = 10.0, dt: float = 0.01) -> dict[str, Any] | None:
    """The ``[wind]`` table of bound ``bound`` [m/s]: a Dryden gust with mean ``bound/3``
    across the path (``+y``) and intensity scaled so that ``3 |std|`` after ``duration`` is
    ``2 bound / 3`` (:func:`edsm_qp.sim.disturbances.dryden_std`); ``None`` for no wind."""
    if bound <= 0:
        return None
    from edsm_qp.sim.disturbances import dryden_std

    shape = (1.0, 1.0, 0.5)
    unit = math.sqrt(sum(float(s) ** 2 for s in dryden_std(shape, 2.0, dt, duration)))
    c = (2.0 * bound / 3.0) / (3.0 * unit)
    return {"model": "dryden", "mean": [0.0, bound / 3.0, 0.0],
            "sigma": [round(c * s, 4) for s in shape], "altitude": 2.0}


def _toml_list(v: list[float]) -> str:
    return "[" + ", ".join(f"{x:g}" for x in v) + "]"


def grid_scenarios(out: Path) -> list[tuple[Path, dict[str, Any]]]:
    """Write the grid's scenario files to ``out/grid/`` and return ``(path, cell)`` pairs."""
    base = multirotor_files()[GRID_BASE].read_text(encoding="utf-8")
    (out / "grid").mkdir(parents=True, exist_ok=True)
    made = []
    for margin in GRID_MARGINS:
        winds, sigmas = GRID_WIDER.get(margin, (GRID_WINDS, GRID_SIGMAS))
        for w in winds:
            for s in sigmas:
                name = f"forest-grid-w{w:g}-s{s:g}-m{margin}"
                text = re.sub(r'(?m)^name = ".*"$', f'name = "{name}"', base)
                text = re.sub(r'(?m)^description = ".*"$',
                              f'description = "{GRID_BASE}, wind bound {w:g} m/s, noise '
                              f'{s:g} m, margin {margin} (study grid)"', text)
                text = re.sub(r"(?m)^margin = \S+", "margin = " + (
                    '"auto"' if margin == "auto" else margin), text)
                wind = grid_wind(w)
                if wind is not None:
                    text += (f'\n[wind]\nmodel = "dryden"\nmean = {_toml_list(wind["mean"])}\n'
                             f'sigma = {_toml_list(wind["sigma"])}\naltitude = 2.0\n')
                if s > 0:
                    text += f"\n[sensor]\nsigma_p = {s:g}\nsigma_v = {2.5 * s:g}\n"
                path = out / "grid" / f"{name}.toml"
                path.write_text(text, encoding="utf-8")
                made.append((path, {"wind": w, "sigma_p": s, "margin": margin,
                                    "wind_spec": wind}))
    return made


def crosswind_scenarios(out: Path) -> list[tuple[Path, dict[str, Any]]]:
    """Write the crosswind phase's scenario files to ``out/crosswind/``; ``(path, cell)``."""
    base = multirotor_files()[GRID_BASE].read_text(encoding="utf-8")
    (out / "crosswind").mkdir(parents=True, exist_ok=True)
    made = []
    for w in CROSS_WINDS:
        for ki in (0.0, CROSS_KI):
            name = f"forest-crosswind-w{w:g}-ki{ki:g}"
            text = re.sub(r'(?m)^name = ".*"$', f'name = "{name}"', base)
            text = re.sub(r'(?m)^description = ".*"$',
                          f'description = "{GRID_BASE} in a constant {w:g} m/s crosswind, '
                          f'ki {ki:g} (study)"', text)
            if ki > 0:
                text = re.sub(r"(?m)^(kd = \S+.*)$", rf"\1\nki = {ki:g}", text, count=1)
            text += f'\n[wind]\nmodel = "constant"\nmean = [0, {w:g}, 0]\n'
            path = out / "crosswind" / f"{name}.toml"
            path.write_text(text, encoding="utf-8")
            made.append((path, {"wind": w, "ki": ki}))
    return made


def run(scenario: str, method: str, seeds: int, out: Path) -> float:
    """One ``edsm-qp compare`` of ``method`` on ``scenario`` (resumed); its wall time [s]."""
    t0 = time.perf_counter()
    argv = ["compare", "--scenario", scenario, "--method", method, "--seeds", str(seeds),
            "--workers", "0", "--resume", "--no-figures", "--no-progress", "--quiet",
            "--out", str(out)]
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        rc = edsm_qp_main(argv)
    wall = time.perf_counter() - t0
    print(f"[{time.strftime('%H:%M:%S')}] {scenario} {method}: rc {rc}, {wall:.0f} s; "
          f"{buf.getvalue().strip()}", flush=True)
    if rc != 0:
        raise SystemExit(f"edsm-qp compare failed ({rc}) for {scenario} / {method}")
    return wall


def _rows(d: Path) -> list[dict[str, Any]]:
    f = d / "results.json"
    if not f.exists():
        return []
    return list(json.loads(f.read_text(encoding="utf-8"))["rows"])


def _num(v: Any) -> float | None:
    return float(v) if isinstance(v, (int, float)) and math.isfinite(float(v)) else None


def summarize(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Flights, errors, collisions (flights with one), reached, worst clearance [m],
    the margin α [m] and the median wall time per flight [s]."""
    ok = [r for r in rows if str(r.get("status", "ok")) == "ok"]
    clear = [c for c in (_num(r.get("min_clearance")) for r in ok) if c is not None]
    reached = sum(1 for r in ok if r.get("converged") in (True, 1, "True", "true"))
    margins = sorted({round(m, 4) for m in (_num(r.get("margin")) for r in ok) if m is not None})
    walls = sorted(w for w in (_num(r.get("wall_s")) for r in ok) if w is not None)
    return {"flights": len(rows), "errors": len(rows) - len(ok),
            "collisions": sum(1 for r in ok if (r.get("collisions") or 0) > 0),
            "reached": reached, "reached_pct": round(100.0 * reached / len(ok), 1) if ok else None,
            "worst_clearance_m": round(min(clear), 4) if clear else None,
            "margin_m": margins, "wall_median_s": walls[len(walls) // 2] if walls else None}


def collect(out: Path, seeds: int) -> None:
    """Write the study and grid tables from the finished rows under ``out``."""
    from edsm_qp.report.disturbances import disturbance_cells, disturbance_heatmap

    table, all_rows = [], []
    for scen in BUILTINS:
        for method in ("nominal", "dsm", "edsm", "edsm+qp"):
            rows = _rows(out / scen / method)
            if rows:
                table.append({"scenario": scen, "method": method, **summarize(rows)})
                all_rows += rows
    meta = {"command": f"nice python benchmarks/study_multirotor.py --out {out} --seeds {seeds}",
            "seeds": f"0..{seeds - 1}", "written": time.strftime("%Y-%m-%d %H:%M UTC",
                                                                  time.gmtime()),
            "note": "one worker (--workers 0), nice; a collision stops the flight, so a "
                    "negative worst clearance is the depth at first contact (one period)",
            "load_average_at_collection": [round(x, 2) for x in os.getloadavg()]}
    keep = ("scenario", "method", "seed", "status", "collisions", "converged", "min_clearance",
            "margin", "wind_max", "noise_p", "time_to_goal", "wall_s", "final_error")
    RESULTS.mkdir(exist_ok=True)
    lines = [f"# Multirotor study (issue 29): seeds {meta['seeds']} per built-in", "",
             f"`{meta['command']}`, {meta['written']}. Collisions: flights that entered an "
             "obstacle (true geometry); reached: came within goal_tol of the goal before "
             "t_final; worst clearance: the smallest true clearance over the flights [m] "
             "(negative = inside; a collision stops the flight, so it is the depth at first "
             "contact).",
             "", "| scenario | method | flights | collisions | reached | worst clearance [m] "
             "| margin α [m] |", "|---|---|---|---|---|---|---|"]
    for t in table:
        lines.append(f"| {t['scenario']} | {t['method']} | {t['flights']} | {t['collisions']} "
                     f"| {t['reached']} ({t['reached_pct']} %) | {t['worst_clearance_m']} | "
                     f"{', '.join(f'{m:g}' for m in t['margin_m'])} |")
    cross = []
    for path, cell in crosswind_scenarios(out):
        rows = _rows(out / "crosswind" / path.stem / GRID_METHOD)
        if rows:
            cross.append({"scenario": path.stem, **cell, "method": GRID_METHOD,
                          **summarize(rows)})
    if cross:
        lines += ["", f"## Steady crosswind: {GRID_BASE}, {GRID_METHOD}, integral action "
                  "(edsm_qp.sim.nominal)", "",
                  "| crosswind [m/s] | ki [1/s³] | flights | collisions | reached | worst "
                  "clearance [m] |", "|---|---|---|---|---|---|"]
        for t in cross:
            lines.append(f"| {t['wind']:g} | {t['ki']:g} | {t['flights']} | {t['collisions']} "
                         f"| {t['reached']} ({t['reached_pct']} %) | {t['worst_clearance_m']} |")
    (RESULTS / "multirotor_study.json").write_text(json.dumps(
        {"meta": meta, "table": table, "crosswind": cross,
         "rows": [{k: r.get(k) for k in keep} for r in all_rows]}, indent=1) + "\n",
        encoding="utf-8")
    (RESULTS / "multirotor_study.md").write_text("\n".join(lines) + "\n", encoding="utf-8")

    grid_rows = []
    for path, cell in grid_scenarios(out):
        fixed = cell["margin"] not in ("0", "auto")
        for r in _rows(out / "grid" / path.stem / GRID_METHOD):
            grid_rows.append({**{k: r.get(k) for k in keep}, "kind": "multirotor",
                              **({"method": f"{r['method']} (α = {cell['margin']} fixed)"}
                                 if fixed else {}),
                              "grid_wind": cell["wind"], "grid_sigma_p": cell["sigma_p"],
                              "grid_margin": cell["margin"]})
    if not grid_rows:
        return
    cells = disturbance_cells(grid_rows, wind="grid_wind")
    (RESULTS / "multirotor_grid.json").write_text(json.dumps(
        {"meta": {**meta, "base": GRID_BASE, "method": GRID_METHOD, "winds": GRID_WINDS,
                  "sigmas_p": GRID_SIGMAS, "seeds_per_cell": GRID_SEEDS,
                  "margins": GRID_MARGINS, "wind": {f"{w:g}": grid_wind(w) for w in GRID_WINDS}},
         "cells": [{"method": k[0], "wind_level": k[1], "sigma_p": k[2], **v}
                   for k, v in sorted(cells.items())],
         "rows": grid_rows}, indent=1) + "\n", encoding="utf-8")
    glines = [f"# Where {GRID_METHOD} stops being safe: {GRID_BASE} x wind x noise", "",
              f"`{meta['command']}`, {meta['written']}; {GRID_SEEDS} seeds per cell; wind = "
              "the Dryden crosswind's bound (mean + 3 std) [m/s]; σ_v = 2.5 σ_p; "
              "\"(α = 0)\": margin = 0 (the ideal-model inflation); \"(α = 0.09 fixed)\": the "
              "undisturbed cell's derived margin in every cell; else the derived margin.",
              "", "| method | wind bound [m/s] | σ_p [m] | flights | collisions | worst "
              "clearance [m] | margin α [m] |", "|---|---|---|---|---|---|---|"]
    for (m, w, s), c in sorted(cells.items()):
        lo, hi = c["margin"]
        glines.append(f"| {m} | {w:g} | {s:g} | {c['flights']} | {c['collisions']} | "
                      f"{c['worst']:.4f} | {lo:.3f}{'' if hi == lo else f'–{hi:.3f}'} |")
    (RESULTS / "multirotor_grid.md").write_text("\n".join(glines) + "\n", encoding="utf-8")
    try:
        disturbance_heatmap(cells, RESULTS / "multirotor_grid.png",
                            wind_label="wind bound (mean + 3 std) [m/s]")
    except ImportError:
        pass


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", default="/tmp/wind_study", help="run directory (outside the repo)")
    p.add_argument("--seeds", type=int, default=60, help="seeds per built-in [count]")
    p.add_argument("--phase", action="append", choices=PHASES, default=None,
                   help="phase to fly (repeatable; default: all, in order)")
    p.add_argument("--collect-only", action="store_true", help="fly nothing, write the tables")
    args = p.parse_args(argv)
    out = Path(args.out)
    phases = () if args.collect_only else tuple(args.phase or PHASES)
    for phase in PHASES:
        if phase not in phases:
            continue
        if phase == "grid":
            for path, _ in grid_scenarios(out):
                run(str(path), GRID_METHOD, GRID_SEEDS, out / "grid" / path.stem / GRID_METHOD)
                collect(out, args.seeds)
            continue
        if phase == "crosswind":
            for path, _ in crosswind_scenarios(out):
                run(str(path), GRID_METHOD, CROSS_SEEDS,
                    out / "crosswind" / path.stem / GRID_METHOD)
                collect(out, args.seeds)
            continue
        methods = {"built-ins": ("edsm", "edsm+qp"), "others": ("nominal",),
                   "dsm": ("dsm",)}[phase]
        for method in methods:
            for scen in BUILTINS:
                run(scen, method, args.seeds, out / scen / method)
                collect(out, args.seeds)
    collect(out, args.seeds)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
