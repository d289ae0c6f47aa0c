"""The ``edsm-qp`` command line.

Subcommands::

    edsm-qp compare   every method on every scenario -> report.md/.html, results.csv/.json
    edsm-qp report    rebuild the report of a compare / sweep directory from its results
    edsm-qp sweep     a parameter grid x seeds for one method on one scenario
    edsm-qp bench     latency benchmarks of the library (table, or JSON with --json)
    edsm-qp scenarios list the built-in scenarios (--show NAME prints one to copy)

Bad arguments or files give exit code 2 and a one-line message; Ctrl-C keeps the rows already
written and ends with one line (exit code 130).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NoReturn

__all__ = ["main"]

PROG = "edsm-qp"


class _Parser(argparse.ArgumentParser):
    """ArgumentParser whose errors are one line (``edsm-qp: error: ...``) and exit code 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see --help)\n")


class _Fail(Exception):
    """A user-facing error: printed as one line, exit code 2."""


#: Sweeps with more runs than this ask for ``--yes`` before they start [runs].
SWEEP_CONFIRM = 2000
#: The most values one ``--param NAME=START:STOP:NUM`` makes [count].
MAX_PARAM_VALUES = 100_000


def _int_at_least(text: str, minimum: int) -> int:
    try:
        v = int(text)
    except ValueError:
        v = minimum - 1
    if v < minimum:
        raise argparse.ArgumentTypeError(
            f"expected a whole number >= {minimum}, got {text!r}"
        ) from None
    return v


def _positive_int(text: str) -> int:
    return _int_at_least(text, 1)


def _nonneg_int(text: str) -> int:
    return _int_at_least(text, 0)


def _positive_float(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number > 0, got {text!r}") from None
    if not v > 0 or v == float("inf"):
        raise argparse.ArgumentTypeError(f"expected a finite number > 0, got {text!r}")
    return v


def parse_param(text: str) -> tuple[str, list[float]]:
    """Parse ``NAME=START:STOP:NUM`` (``NUM`` evenly spaced values) or ``NAME=V1,V2,...``.

    Raises
    ------
    argparse.ArgumentTypeError
        Naming the bad text and the expected forms.
    """
    import numpy as np

    form = "expected NAME=START:STOP:NUM or NAME=V1,V2,..."
    name, sep, spec = text.partition("=")
    name = name.strip()
    if not sep or not name.isidentifier() or not spec:
        raise argparse.ArgumentTypeError(f"bad --param {text!r}: {form}")
    try:
        if ":" in spec:
            parts = spec.split(":")
            if len(parts) != 3:
                raise ValueError
            start, stop, num = float(parts[0]), float(parts[1]), int(parts[2])
            if num < 1:
                raise ValueError
            if num > MAX_PARAM_VALUES:  # before the values are made: 1e8 would not fit
                raise argparse.ArgumentTypeError(
                    f"bad --param {text!r}: NUM must be at most {MAX_PARAM_VALUES:,}")
            values = [float(v) for v in np.linspace(start, stop, num)]
        else:
            values = [float(v) for v in spec.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"bad --param {text!r}: {form}") from None
    if not all(np.isfinite(values)):
        raise argparse.ArgumentTypeError(f"bad --param {text!r}: values must be finite")
    return name, values


def _add_run_options(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--workers", type=_nonneg_int, default=None, metavar="N",
        help="dask LocalCluster worker processes [count]; default: one per CPU when dask is "
        "installed; 0 = run sequentially in this process",
    )
    p.add_argument(
        "--scheduler", default=None, metavar="ADDRESS",
        help="address of an existing dask scheduler, e.g. tcp://host:8786 (overrides --workers)",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--resume", action="store_true",
                   help="carry on an interrupted run in DIR: keep its rows unchanged and run "
                   "only the missing ones (and those that ended in an error); refused, with "
                   "nothing written, when DIR holds the results of a run with other "
                   "scenarios, methods, seeds, --dt, --t-final or --param grid")
    _add_output_options(p)


def _add_output_options(p: argparse.ArgumentParser) -> None:
    g = p.add_mutually_exclusive_group()
    g.add_argument("--quiet", "-q", action="store_true",
                   help="print only the one-line outcome (the files are written as usual)")
    g.add_argument("--json", action="store_true",
                   help="print the summary as JSON on stdout instead of tables")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser (also used to render ``--help``)."""
    parser = _Parser(
        prog=PROG,
        description="EDSM / DSM / QP safety-filter obstacle avoidance: comparisons, sweeps and "
        "benchmarks.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {_version()}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)

    c = sub.add_parser(
        "compare",
        help="run every method on every scenario and write a report",
        description="Run every applicable method on the scenarios (default: all built-ins) "
        "with the same integrator and step, print the verdict (collision-free and convergence "
        "/ interception rates with 95 % intervals over seeds, a ranked recommendation) and a "
        "table per scenario (* best among the collision-free methods, ! collision, violation "
        "or error), and write DIR/report.md, DIR/report.html, DIR/results.csv, "
        "DIR/results.json and DIR/figures/. Times are in seconds [s], compute times in "
        "microseconds [µs], clearances in state units (metres [m] for UAV scenarios).",
    )
    c.add_argument(
        "--scenario", action="append", default=None, metavar="NAME|FILE",
        help="built-in scenario name (see 'edsm-qp scenarios') or a TOML file; repeatable; "
        "default: every built-in except the sweep set-ups tau-sweep and alpha-sweep (run "
        "those with 'edsm-qp sweep')",
    )
    c.add_argument(
        "--method", action="append", default=None, metavar="NAME",
        help="method to run (nominal, dsm, edsm, dsm+qp, edsm+qp, cbf-qp; pn, pn+edsm, "
        "pn+edsm+qp, pn+cbf-qp); repeatable; default: every applicable one",
    )
    c.add_argument(
        "--seeds", type=_positive_int, default=None, metavar="N",
        help="seeds per random-field scenario [count] (seeds 0..N-1; deterministic scenarios "
        "run once); default 2, and 1 for the multirotor (rotorpy) scenarios",
    )
    c.add_argument("--out", default="edsm_qp_report", metavar="DIR",
                   help="output directory [path]; default edsm_qp_report")
    c.add_argument("--t-final", type=_positive_float, default=None, metavar="SECONDS",
                   help="override the horizon of DS scenarios [s]")
    c.add_argument("--dt", type=_positive_float, default=None, metavar="SECONDS",
                   help="override the integration/control step of DS scenarios [s]")
    c.add_argument("--no-figures", action="store_true", help="write the report without figures")
    _add_run_options(c)

    r = sub.add_parser(
        "report",
        help="rebuild the report of a compare or sweep directory",
        description="Rebuild report.md / report.html (or sweep.md / sweep.html) of DIR from its "
        "results.json (or results.csv), e.g. after Ctrl-C stopped a run. Figures are redrawn "
        "from DIR/traces/ when present (seed 0 and the worst seed of each scenario × method "
        "[s, state units]).",
    )
    r.add_argument("dir", metavar="DIR", help="directory of an edsm-qp compare or sweep run")
    r.add_argument("--no-figures", action="store_true", help="write the report without figures")
    _add_output_options(r)

    s = sub.add_parser(
        "sweep",
        help="parameter grid x seeds for one method on one scenario",
        description="Run one method on one scenario over a parameter grid (Cartesian product "
        "of every --param) and seeds; write DIR/sweep.csv, DIR/sweep.json, DIR/sweep.md, "
        "DIR/sweep.html and a line plot (one parameter) or heat map (two). Parameters and "
        "units: UAV laws take what make_law takes, e.g. tau [-] (sensitivity; [s/m] "
        "with xi_form = \"exp\" in the scenario), alpha [m] "
        "(expansion), k [1/s], N [-]; DS methods take rho [-], tau [1/state units], beta [-], "
        "m [-], gamma [1/s].",
    )
    s.add_argument("--scenario", required=True, metavar="NAME|FILE",
                   help="built-in scenario name or TOML file")
    s.add_argument(
        "--param", action="append", required=True, type=parse_param, metavar="NAME=SPEC",
        help="NAME=START:STOP:NUM (NUM evenly spaced values, in the parameter's units) or "
        "NAME=V1,V2,...; repeatable",
    )
    s.add_argument("--method", default=None, metavar="NAME",
                   help="method to sweep; default pn+edsm (UAV) or edsm (DS)")
    s.add_argument("--seeds", type=_positive_int, default=1, metavar="N",
                   help="seeds per grid point for random-field scenarios [count]; default 1")
    s.add_argument("--out", default="edsm_qp_sweep", metavar="DIR",
                   help="output directory [path]; default edsm_qp_sweep")
    s.add_argument("--no-figures", action="store_true", help="write the report without figures")
    s.add_argument("--yes", "-y", action="store_true",
                   help=f"run a sweep of more than {SWEEP_CONFIRM} runs without asking")
    _add_run_options(s)

    b = sub.add_parser(
        "bench",
        help="latency benchmarks (table + JSON)",
        description="Run the library's benchmarks: closed-form modulation call and batch, QP "
        "filter call, guidance law, and the cost vs number of obstacles (1-100) and state "
        "dimension (2-10). Times in microseconds per call [µs]. Writes DIR/bench_<area>.json.",
    )
    b.add_argument("--quick", action="store_true",
                   help="fewer repetitions and sizes: every area in about 30 s [s] (rough "
                   "numbers, for a smoke test)")
    b.add_argument("--list", action="store_true",
                   help="list the benchmark areas (what each times, whether it is available) "
                   "and exit")
    b.add_argument("--area", action="append", default=None, metavar="NAME",
                   help="benchmark area to run (see --list); repeatable; default: all "
                   "available")
    b.add_argument("--out", default="edsm_qp_bench", metavar="DIR",
                   help="output directory for the JSON files [path]; default edsm_qp_bench")
    b.add_argument("--json", action="store_true",
                   help="print the results as JSON on stdout instead of the table")
    b.add_argument("--quiet", "-q", action="store_true", help="print only the written files")
    b.add_argument("--no-figures", action="store_true",
                   help="write bench.md / bench.html without figures")

    sc = sub.add_parser(
        "scenarios",
        help="list the built-in scenarios",
        description="List the built-in scenarios (name, kind, one-line description). DS "
        "scenarios are in state units and seconds [s], UAV scenarios in metres [m] and [s].",
    )
    sc.add_argument("--show", metavar="NAME", default=None,
                    help="print the TOML file of a built-in scenario (and its path) to copy")
    sc.add_argument("--json", action="store_true", help="print the list as JSON")
    return parser


def _version() -> str:
    try:
        from importlib.metadata import version

        return version("edsm_qp")
    except Exception:  # pragma: no cover - not installed
        return "unknown"


# -- subcommands ----------------------------------------------------------------------------
def _resolve(names: Sequence[str]) -> list[Any]:
    from .compare.runner import resolve_scenario

    return [resolve_scenario(n) for n in names]


def _override(scens: list[Any], t_final: float | None, dt: float | None) -> list[Any]:
    from dataclasses import replace

    from ._validate import step_count
    from .compare.scenarios import DSScenario
    from .errors import InputError

    out = []
    for s in scens:
        if isinstance(s, DSScenario) and (t_final is not None or dt is not None):
            tf = t_final if t_final is not None else s.t_final
            step = dt if dt is not None else s.dt
            if step > tf:
                raise _Fail(f"--dt {step} must not exceed the horizon {tf} [s]")
            try:  # 1e-300 or 1e300 is refused here, not as one MemoryError row per run
                step_count(tf, step, f"scenario {s.name}: --t-final / --dt")
            except InputError as exc:
                raise _Fail(str(exc)) from None
            s = replace(s, t_final=tf, dt=step)
        out.append(s)
    return out


def _out_dir(text: str, what: str = "--out") -> Path:
    """``--out`` as a directory: a one-line error if it is empty, names an existing file or
    lies inside one."""
    if not text.strip():
        raise _Fail(f"{what} {text!r} is empty; give a directory ('.' for this one)")
    out = Path(text)
    if out.exists() and not out.is_dir():
        raise _Fail(f"{what} {text!r} is an existing file, not a directory; give a directory")
    for parent in out.absolute().parents:
        if parent.exists():
            if not parent.is_dir():
                raise _Fail(f"{what} {text!r} lies inside {str(parent)!r}, an existing file; "
                            "give a directory")
            break
    return out


def _earlier(tasks: list[Any], out: Path, stem: str, signature: dict[str, Any],
             args: argparse.Namespace) -> tuple[dict[int, dict[str, Any]], dict[int, Any]]:
    """With ``--resume``: the rows of the earlier run in ``out`` (refused, with nothing
    written, when they are of another run) and the traces of its finished rows."""
    from .compare.runner import is_finished, resume_rows
    from .report import load_traces

    if not args.resume:
        return {}, {}
    rows = resume_rows(out, stem, signature, tasks)
    traces = load_traces(out) if rows and not args.no_figures else {}
    by_index = {t.index: t for t in tasks}
    return rows, {i: traces[i] for i in rows if i in traces and is_finished(rows[i])
                  and by_index[i].trace and traces[i]["scenario"] == by_index[i].scenario_name
                  and traces[i]["method"] == by_index[i].method}


def _clear_traces(out: Path, args: argparse.Namespace) -> None:
    """A new run (not ``--resume``) in ``out``: the figure traces of the run it replaces go
    (``report DIR`` would draw them with the new rows)."""
    if not args.resume:
        for p in (out / "traces").glob("*.json"):
            if p.stem.isdigit() and p.is_file():
                p.unlink()


def _run(
    tasks: list[Any], writer: Any, args: argparse.Namespace, desc: str,
    traces: dict[int, Any] | None = None,
    ran: dict[int, tuple[dict[str, Any], Any]] | None = None,
) -> tuple[list, str]:
    """Run the tasks whose rows the writer does not hold finished (rows resumed from DIR,
    with their ``traces``) and are not in ``ran`` (results already computed here); write
    every row; Ctrl-C keeps the rows and ends in one line."""
    from .compare.figure_data import FigureKeeper
    from .compare.runner import is_finished, run_task, task_cost
    from .distributed import run_tasks
    from .report import save_trace

    keeper = FigureKeeper()  # seed 0 and the worst seed per scenario x method, no more
    trace_dir = writer.out / "traces"
    for i, trace in sorted((traces or {}).items()):
        for j in keeper.add(i, writer.rows[i], trace):
            (trace_dir / f"{j}.json").unlink(missing_ok=True)
    done = {i for i, row in writer.rows.items() if is_finished(row)}
    for i, (row, trace) in (ran or {}).items():
        writer.add(i, row)
        keeper.add(i, row, trace)
    todo = [t for t in tasks if t.index not in done and t.index not in (ran or {})]

    def on_result(i: int, result: Any) -> None:
        row, trace = result
        writer.add(todo[i].index, row)
        dropped = keeper.add(todo[i].index, row, trace)
        if trace is not None and todo[i].index not in dropped:
            save_trace(keeper.traces[todo[i].index], trace_dir / f"{todo[i].index}.json")
        for j in dropped:
            if j != todo[i].index:
                (trace_dir / f"{j}.json").unlink(missing_ok=True)

    try:
        _, mode = run_tasks(
            run_task, todo, workers=args.workers, scheduler=args.scheduler,
            on_result=on_result, progress=not args.no_progress and sys.stderr.isatty(),
            desc=desc, cost=task_cost,
        )
    except KeyboardInterrupt:
        writer.finalize()
        print(
            f"{PROG}: interrupted; {len(writer.rows)} of {len(tasks)} rows kept in "
            f"{writer.csv_path} (rebuild the report: {PROG} report {writer.out}; finish: "
            f"--resume)", file=sys.stderr,
        )
        raise SystemExit(130) from None
    if done:
        mode += f", {len(done)} rows resumed"
    return keeper.ordered(), mode


def _finish(writer: Any, meta: dict[str, Any], mode: str,
            t0: float) -> tuple[list[dict[str, Any]], float]:
    """Rows in task order and the wall time [s]; the files rewritten with the execution mode
    and wall time in their run information."""
    rows = writer.finalize()
    wall = time.perf_counter() - t0
    meta.update(execution=mode, wall_time_s=round(wall, 1))
    writer.meta = meta
    writer.finalize()
    return rows, wall


def _outcome(rows: Sequence[dict[str, Any]], mode: str, wall: float, rep: dict[str, Any],
             writer: Any, see: str) -> tuple[int, str, str]:
    """Error count, the one-line outcome (``see`` follows the error count) and the line
    naming the written files."""
    errors = sum(1 for r in rows if r.get("status") != "ok")
    outcome = (f"{len(rows)} runs ({mode}) in {wall:.1f} s"
               + (f", {errors} with errors{see}" if errors else ""))
    files = (f"wrote {writer.out}{os.sep}: {Path(rep['markdown']).name}, "
             f"{Path(rep['html']).name}, {writer.csv_path.name}, {writer.json_path.name}"
             + (", figures/" if rep["figures"] else ""))
    return errors, outcome, files


def _say_done(body: str, outcome: str, note: str | None, files: str) -> int:
    """Print the tables, the outcome, the note (if any) and the written files; exit code 0."""
    print(body)
    print(f"\n{outcome}")
    if note:
        print(f"note: {note}")
    print(files)
    return 0


def _print_json(obj: Any) -> None:
    print(json.dumps(obj, indent=1, default=_json_default))


def cmd_compare(args: argparse.Namespace, argv: Sequence[str]) -> int:
    from .compare.methods import methods_for
    from .compare.runner import (
        ResultWriter,
        compare_tasks,
        default_scenarios,
        run_signature,
        scenario_kind,
    )
    from .report import format_table, run_info, verdict_sections, write_report

    out = _out_dir(args.out)
    scens = _resolve(args.scenario) if args.scenario else default_scenarios()
    scens = _override(scens, args.t_final, args.dt)
    seeds = 2 if args.seeds is None else args.seeds
    tasks = compare_tasks(scens, args.method, seeds=seeds, trace=not args.no_figures,
                          multirotor_seeds=1 if args.seeds is None else args.seeds)
    if not tasks:
        kinds = sorted({scenario_kind(s) for s in scens})
        valid = [m.name for k in kinds for m in methods_for(k)]
        raise _Fail(f"no method given applies to the scenarios; expected some of {valid}")
    signature = run_signature("compare", tasks, seeds=seeds,
                              multirotor_seeds=1 if args.seeds is None else args.seeds,
                              t_final=args.t_final, dt=args.dt)
    earlier, old_traces = _earlier(tasks, out, "results", signature, args)
    meta = run_info(
        [PROG, *argv], seeds=f"0..{seeds - 1} for random fields"
        + ("" if args.seeds is not None else " (0 for multirotor scenarios)") + ", 0 otherwise",
        scenarios=", ".join(dict.fromkeys(t.scenario_name for t in tasks)),
        methods=", ".join(dict.fromkeys(t.method for t in tasks)),
        signature=signature,
    )
    t0 = time.perf_counter()
    writer = ResultWriter(out, meta=meta, rows=earlier)
    _clear_traces(out, args)
    traces, mode = _run(tasks, writer, args, "compare", old_traces)
    rows, wall = _finish(writer, meta, mode, t0)
    rep = write_report(rows, traces, out, meta, figures=not args.no_figures)
    errors, outcome, files = _outcome(rows, mode, wall, rep, writer, " (see the report)")
    if args.json:
        _print_json({"summary": verdict_sections(rows)["data"], "runs": len(rows),
                     "errors": errors, "execution": mode, "wall_time_s": round(wall, 1),
                     "files": [str(rep["markdown"]), str(rep["html"]), str(writer.csv_path),
                               str(writer.json_path)]})
        return 0
    if args.quiet:
        print(f"{outcome}; {files}")
        return 0
    return _say_done(verdict_sections(rows)["text"] + "\n\n" + format_table(rows), outcome,
                     rep["note"], files)


def cmd_report(args: argparse.Namespace, argv: Sequence[str]) -> int:
    from .report import (
        load_results,
        load_traces,
        verdict_sections,
        write_report,
        write_sweep_report,
    )

    d = _out_dir(args.dir, "DIR")
    if not d.is_dir():
        raise _Fail(f"{args.dir!r} is not a directory (give the --out of a compare or sweep run)")
    stem = "sweep" if (d / "sweep.json").is_file() or (d / "sweep.csv").is_file() else "results"
    try:
        meta, rows = load_results(d, stem)
    except FileNotFoundError:
        raise _Fail(f"no results.json / results.csv (or sweep.*) in {args.dir!r}") from None
    if not rows:
        raise _Fail(f"{args.dir!r} holds no finished rows yet")
    if stem == "sweep":
        params = sorted({p for r in rows for p in (r.get("params") or {})})
        rep = write_sweep_report(rows, params, d, meta, figures=not args.no_figures)
    else:
        traces = load_traces(d) if not args.no_figures else {}
        rep = write_report(rows, [traces[i] for i in sorted(traces)], d, meta,
                           figures=not args.no_figures)
    if args.json:
        _print_json({"summary": verdict_sections(rows)["data"] if stem == "results" else None,
                     "runs": len(rows), "files": [str(rep["markdown"]), str(rep["html"])]})
        return 0
    if not args.quiet and stem == "results":
        print(verdict_sections(rows)["text"])
        print()
    print(f"{len(rows)} rows; wrote {rep['markdown']}, {rep['html']}"
          + (f"; note: {rep['note']}" if rep["note"] else ""))
    return 0


def _estimate(tasks: list[Any], args: argparse.Namespace) -> tuple[str, Any]:
    """Rough wall time of ``tasks`` from running the first one here (text), and its result
    (kept: it is not run again)."""
    from .compare.runner import run_task
    from .distributed import dask_available, default_workers

    t0 = time.perf_counter()
    result = run_task(tasks[0])
    one = time.perf_counter() - t0
    workers = 1 if args.workers == 0 or not dask_available() else (
        args.workers or default_workers())
    total = one * len(tasks) / max(1, workers)
    text = f"{total:.0f} s" if total < 120 else (
        f"{total / 60:.0f} min" if total < 7200 else f"{total / 3600:.1f} h")
    return (f"~{text} ({one:.2g} s per run on {workers} worker{'s' if workers != 1 else ''})",
            result)


def cmd_sweep(args: argparse.Namespace, argv: Sequence[str]) -> int:
    from .compare.kinds import get_kind
    from .compare.runner import (
        ResultWriter,
        is_finished,
        run_signature,
        scenario_kind,
        sweep_tasks,
    )
    from .report import run_info, write_sweep_report

    out = _out_dir(args.out)
    scen = _resolve([args.scenario])[0]
    method = args.method or get_kind(scenario_kind(scen)).sweep_method
    grid: dict[str, list[float]] = {}
    for name, values in args.param:
        if name in grid:
            raise _Fail(f"--param {name} given twice")
        grid[name] = values
    n_runs = 1
    for values in grid.values():
        n_runs *= len(values)
    random = getattr(scen, "is_random", False)
    n_runs *= args.seeds if random else 1
    if n_runs > SWEEP_CONFIRM and not args.yes:
        raise _Fail(f"this sweep is {n_runs} runs (more than {SWEEP_CONFIRM}); pass --yes to "
                    "run it, or use fewer values / seeds")
    tasks = sweep_tasks(scen, method, grid, seeds=args.seeds)
    params = sorted(grid)
    signature = run_signature("sweep", tasks, grid=grid, seeds=args.seeds)
    earlier, _ = _earlier(tasks, out, "sweep", signature, args)
    first = None
    if not args.quiet and not args.json and len(tasks) >= 20 and not (
            tasks[0].index in earlier and is_finished(earlier[tasks[0].index])):
        text, first = _estimate(tasks, args)
        print(f"sweep: {len(tasks)} runs, estimated {text}", flush=True)
    meta = run_info([PROG, *argv], seeds=f"0..{args.seeds - 1}", grid=json.dumps(grid),
                    signature=signature)
    writer = ResultWriter(out, extra_columns=[f"param_{p}" for p in params],
                          meta=meta, stem="sweep", rows=earlier)
    t0 = time.perf_counter()
    _, mode = _run(tasks, writer, args, "sweep",
                   ran={tasks[0].index: first} if first is not None else None)
    rows, wall = _finish(writer, meta, mode, t0)
    rep = write_sweep_report(rows, params, out, meta, figures=not args.no_figures)
    errors, outcome, files = _outcome(rows, mode, wall, rep, writer, "")
    if args.json:
        _print_json({"points": rep["points"], "runs": len(rows), "errors": errors,
                     "execution": mode, "wall_time_s": round(wall, 1)})
        return 0
    if args.quiet:
        print(f"{outcome}; {files}")
        return 0
    table = (Path(rep["markdown"]).read_text(encoding="utf-8").split("## Results", 1)[1]
             .split("##", 1)[0].strip())
    return _say_done(table, outcome, rep["note"], files)


def cmd_bench(args: argparse.Namespace, argv: Sequence[str]) -> int:
    from .bench import (
        available_areas,
        bench_info,
        format_results,
        list_areas,
        run_area,
        write_bench_report,
    )

    if args.list:
        import textwrap

        for name, what, here in list_areas():
            print(textwrap.fill(f"{name:<11} {what}" + ("" if here else
                                " (not available here)"), 100, subsequent_indent=" " * 12))
        return 0
    areas = available_areas()
    chosen = args.area or areas
    for a in chosen:
        if a not in areas:
            raise _Fail(f"unknown benchmark area {a!r}; expected one of {', '.join(areas)} "
                        "(see edsm-qp bench --list)")
    out = _out_dir(args.out)
    out.mkdir(parents=True, exist_ok=True)
    failed = []
    results: dict[str, Any] = {}
    say = (lambda *a: None) if (args.json or args.quiet) else print
    for a in chosen:
        t0 = time.perf_counter()
        try:
            result = run_area(a, quick=args.quick)
        except KeyboardInterrupt:
            raise
        except Exception as exc:  # one broken area does not stop the others
            failed.append(a)
            say(f"== {a} FAILED after {time.perf_counter() - t0:.1f} s: "
                f"{type(exc).__name__}: {exc}\n")
            continue
        path = out / f"bench_{a}.json"
        path.write_text(json.dumps(result, indent=1, default=_json_default), encoding="utf-8")
        results[a] = result
        say(f"== {a} ({time.perf_counter() - t0:.1f} s) -> {path}")
        say(format_results(result))
        say()
    meta = bench_info([PROG, *argv], quick=args.quick)
    rep = (write_bench_report(results, out, figures=not args.no_figures, meta=meta)
           if results else None)
    if args.json:
        _print_json(results)
    elif rep is not None:
        print(f"wrote {rep['markdown']}, {rep['html']}"
              + (f"; note: {rep['note']}" if rep["note"] else ""))
    if failed:
        print(f"{PROG}: error: benchmark area(s) failed: {', '.join(failed)}", file=sys.stderr)
        return 1
    return 0


def _json_default(obj: Any) -> Any:
    import numpy as np

    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    return str(obj)


def _builtin_files() -> dict[str, Path]:
    """Built-in scenario name -> its TOML file (the kinds that show their files)."""
    from .compare.kinds import KINDS, resolve

    files: dict[str, Path] = {}
    for kind in KINDS.values():
        if kind.files:
            files.update(resolve(kind.files)())
    return files


def cmd_scenarios(args: argparse.Namespace, argv: Sequence[str]) -> int:
    from .compare.kinds import KINDS, resolve

    if args.show is not None:
        files = _builtin_files()
        if args.show not in files:
            raise _Fail(f"unknown scenario {args.show!r}; expected one of {', '.join(files)}")
        path = files[args.show]
        print(f"# {path}")
        print(f"# copy it, edit it and pass the copy: {PROG} compare --scenario my.toml")
        print(path.read_text(encoding="utf-8").rstrip())
        return 0
    lines = [(name, kind.name, desc) for kind in KINDS.values()
             for name, desc in resolve(kind.listing)()]
    if args.json:
        _print_json([{"name": n, "kind": k, "description": d} for n, k, d in lines])
        return 0
    w = max(len(n) for n, _, _ in lines) if lines else 4
    kw = max(len(k) for _, k, _ in lines) if lines else 3
    for n, k, d in lines:
        print(f"{n.ljust(w)}  {k:<{kw}}  {d}")
    print(f"\n(print one to copy: {PROG} scenarios --show NAME)")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``edsm-qp``; returns the exit code."""
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 2
    commands = {
        "compare": cmd_compare,
        "report": cmd_report,
        "sweep": cmd_sweep,
        "bench": cmd_bench,
        "scenarios": cmd_scenarios,
    }
    from .errors import InputError

    try:
        return commands[args.command](args, argv)
    except (_Fail, InputError, FileNotFoundError, ImportError) as exc:
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        print(f"{PROG}: error: {msg}", file=sys.stderr)
        return 2
    except OSError as exc:  # e.g. --out below a file, no permission, disk full
        where = f": {exc.filename}" if getattr(exc, "filename", None) else ""
        print(f"{PROG}: error: {exc.strerror or exc}{where}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"\n{PROG}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
