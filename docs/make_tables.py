"""Rebuild the comparison tables of ``docs/choosing.rst`` from an ``edsm-qp compare`` run.

    python docs/make_tables.py                         # run `edsm-qp compare` now, then build
    python docs/make_tables.py edsm_qp_report/results.json   # build from an earlier run

Writes ``docs/generated/compare.rst``: where and how the numbers were made, a per-method summary
over the DS scenarios, the full DS and UAV tables (best value per scenario in bold, the same
aggregation as the CLI's table) and reST substitutions (``|dsm-upper-viol|``, …) that the
prose of ``choosing.rst`` uses, so the page's sentences follow the numbers. (The README's
short results table is written by hand from these numbers.)
"""

from __future__ import annotations

import argparse
import datetime as _dt
import json
import os
import platform
import subprocess
import sys
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "docs" / "generated" / "compare.rst"

#: Per-method summary over every DS scenario: (key, header, aggregation).
METHOD_SUMMARY = (
    ("collisions", "collisions", "sum"),
    ("n_traj", "trajectories", "sum"),
    ("min_clearance", "worst min clearance", "min"),
    ("upper_violation", "worst upper viol. [1/s]", "max"),
    ("limit_violation", "worst limit use [-]", "max"),
    ("solver_failures", "QP failures", "sum"),
    ("t_median_us", "t median [µs]", "median"),
)


def machine_description() -> str:
    """CPU model and core count of *this* machine (where the tables are built)."""
    model = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text(encoding="utf-8").splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{model}, {os.cpu_count()} cores, {platform.system()}"


def run_compare(out: Path) -> Path:
    """Run ``edsm-qp compare --no-figures --out out`` with this checkout and return its JSON."""
    path = os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])
    env = dict(os.environ, PYTHONPATH=path)
    cmd = [sys.executable, "-m", "edsm_qp.cli", "compare", "--no-figures", "--no-progress",
           "--out", str(out)]
    subprocess.run(cmd, cwd=ROOT, env=env, check=True)
    return out / "results.json"


def _list_table(header: Sequence[str], cells: Sequence[Sequence[tuple[str, bool]]],
                widths: str | None = None) -> list[str]:
    lines = [".. list-table::", "   :header-rows: 1", "   :class: compare-table"]
    if widths:
        lines.append(f"   :widths: {widths}")
    lines.append("")
    for row in [[(h, False) for h in header], *cells]:
        for j, (text, best) in enumerate(row):
            t = text.replace("*", r"\*").replace("|", r"\|") if text else "\\ "
            lead = "   * - " if j == 0 else "     - "
            lines.append(lead + (f"**{t}**" if best and text else t))
    lines.append("")
    return lines


def _verdict_tables(rows: Sequence[Mapping[str, Any]]) -> list[str]:
    """The report's summary (collision-free and success rates with 95 % intervals, ranked)."""
    from edsm_qp.report import KINDS, method_verdicts, recommendation, verdict_cells

    out: list[str] = []
    for kind, spec in KINDS.items():
        verdicts = method_verdicts(rows, kind)
        if not verdicts:
            continue
        label = spec.success[1] if spec.success else None
        title = f"Summary: {spec.heading}"
        out += [title, "~" * len(title), ""]
        header, cells = verdict_cells(verdicts, label)
        out += _list_table(header, [[(c + (" ✗" if m == "bad" else ""), False) for c, m in row]
                                    for row in cells])
        out += [line.replace("*", "") for line in
                recommendation(verdicts, label)]
        out.append("")
    return out


def _scenario_tables(rows: Sequence[Mapping[str, Any]], kind: str) -> list[str]:
    from edsm_qp.report import DS_SUMMARY, TERMINAL_SKIP, UAV_SUMMARY, summarize

    cols = tuple(c for c in (DS_SUMMARY if kind == "ds" else UAV_SUMMARY)
                 if c[0] not in TERMINAL_SKIP)
    sub = [r for r in rows if r.get("kind", "ds") == kind]
    if not sub:
        return []
    from edsm_qp.report import table_marks

    header, marks = table_marks(summarize(sub, cols), cols)
    prev = None
    shown = []
    for row in marks:
        scen = row[0][0]
        shown.append([("" if scen == prev else scen, False),
                      *((c + (" ✗" if m == "bad" else ""), m == "best") for c, m in row[1:])])
        prev = scen
    return _list_table(header, shown)


def method_summary(rows: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """One line per DS method, aggregated over every DS scenario and seed."""
    from edsm_qp.report import summarize

    ds = [dict(r, scenario="all") for r in rows if r.get("kind", "ds") == "ds"]
    return summarize(ds, METHOD_SUMMARY)


def _num(v: Any) -> str:
    from edsm_qp.report import fmt

    return fmt(v)


def substitutions(rows: Sequence[Mapping[str, Any]]) -> dict[str, str]:
    """The numbers the prose of ``choosing.rst`` quotes, by substitution name."""
    from edsm_qp.report import summarize

    subs: dict[str, str] = {}
    for s in method_summary(rows):
        m = str(s["method"]).replace("+", "-")
        subs[f"{m}-collisions"] = _num(s["collisions"])
        subs[f"{m}-trajectories"] = _num(s["n_traj"])
        subs[f"{m}-min-clearance"] = _num(s["min_clearance"])
        subs[f"{m}-upper-viol"] = _num(s["upper_violation"])
        subs[f"{m}-limit-use"] = _num(s["limit_violation"])
        subs[f"{m}-t-median"] = _num(s["t_median_us"])
    uav = [r for r in rows if r.get("kind") == "uav"]
    cols = (("collisions", "", "sum"), ("min_clearance", "", "min"),
            ("peak_overload_g", "", "max"), ("intercept_time", "", "mean"),
            ("t_median_us", "", "median"))
    for s in summarize([dict(r, scenario="all") for r in uav], cols):
        m = str(s["method"]).replace("+", "-")
        subs[f"{m}-collisions"] = _num(s["collisions"])
        subs[f"{m}-min-clearance"] = _num(s["min_clearance"])
        subs[f"{m}-peak-g"] = _num(s["peak_overload_g"])
        subs[f"{m}-t-median"] = _num(s["t_median_us"])
    return subs


def render(data: Mapping[str, Any], machine: str, source: str) -> str:
    """The reST text of ``docs/generated/compare.rst`` for a loaded ``results.json``."""
    rows = data["rows"]
    meta = data.get("meta", {})
    versions = ", ".join(f"{k} {v}" for k, v in meta.get("versions", {}).items())
    today = _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d")
    out = [
        ".. This file is generated by docs/make_tables.py; do not edit it by hand.",
        "",
        f".. |compare-runs| replace:: {len(rows)}",
        f".. |compare-wall| replace:: {meta.get('wall_time_s', '?')} s",
        f".. |compare-machine| replace:: {machine}",
        "",
    ]
    out += [f".. |{k}| replace:: {v}" for k, v in sorted(substitutions(rows).items())]
    out += [
        "",
        ".. end of substitutions",
        "",
        f"Made on {today} from ``{source}``: command ``{meta.get('command', 'edsm-qp compare')}``, "
        f"{len(rows)} runs in {meta.get('wall_time_s', '?')} s ({meta.get('execution', '?')}) "
        f"on {machine}; {versions}. Seeds: {meta.get('seeds', '?')}. Compute times depend on "
        "the machine and its load; the other columns do not.",
        "",
        "Per DS method, over every DS scenario and seed",
        "~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~",
        "",
    ]
    summary = method_summary(rows)
    cells = [[(str(s["method"]), False)] + [(_num(s[k]), False) for k, _, _ in METHOD_SUMMARY]
             for s in summary]
    out += _list_table(["method"] + [h for _, h, _ in METHOD_SUMMARY], cells)
    out += _verdict_tables(rows)
    out += ["DS scenarios", "~~~~~~~~~~~~", ""]
    out += _scenario_tables(rows, "ds")
    out += ["UAV scenarios", "~~~~~~~~~~~~~", ""]
    out += _scenario_tables(rows, "uav")
    out += ["Bold: the best value in its scenario among the collision-free methods (ties "
            "included); ✗: a collision, a violation or an error; – : not applicable.", ""]
    return "\n".join(out)


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("results", nargs="?", help="results.json of an edsm-qp compare run; "
                   "default: run edsm-qp compare now")
    p.add_argument("--machine", default=None, help="machine description; default: this one")
    p.add_argument("--out", default=str(OUT), help=f"output file; default {OUT}")
    args = p.parse_args(argv)
    sys.path.insert(0, str(ROOT))
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(args.results) if args.results else run_compare(Path(tmp) / "report")
        data = json.loads(path.read_text(encoding="utf-8"))
        source = path.name
    text = render(data, args.machine or machine_description(), source)
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(text, encoding="utf-8")
    print("wrote", args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
