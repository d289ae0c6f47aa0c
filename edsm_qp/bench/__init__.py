"""Benchmarks of the library, run by ``edsm-qp bench``.

Each area is a module ``edsm_qp.bench.<area>`` with ``run(quick: bool = False) -> dict``
returning JSON-ready results.  The registry imports an area only when it is run (a missing
optional dependency then only disables that area):

* ``modulation`` — closed-form DSM / EDSM call and batch;
* ``qp`` — the QP safety filter call, OSQP vs the other solvers;
* ``guidance`` — the UAV guidance laws and a whole engagement;
* ``scaling`` — one modulation / filter call vs number of obstacles (1–100) and state
  dimension (2–10).

Timing numbers are per call in microseconds [µs]; no timing is asserted by the unit tests.
"""

from __future__ import annotations

import contextlib
import importlib
import importlib.util
import os
import sys
import warnings
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

__all__ = ["AREAS", "AREA_INFO", "available_areas", "bench_info", "format_results",
           "list_areas", "run_area", "timed_cases", "write_bench_report"]

#: Known benchmark areas, in the order ``edsm-qp bench`` runs them.
AREAS: tuple[str, ...] = ("modulation", "qp", "guidance", "scaling")
#: What each area times (``edsm-qp bench --list``).
AREA_INFO: dict[str, str] = {
    "modulation": "closed-form DSM / EDSM: one call and a batch, 1-5 obstacles, dimension 2-6",
    "qp": "the QP safety filter call, its solvers side by side, a seeded fuzz and the "
          "comparison with other CBF-QP implementations",
    "guidance": "the UAV guidance laws per call and a whole engagement (2-D and 3-D)",
    "scaling": "one modulation / filter call against the number of obstacles (1-100) and "
               "the state dimension (2-10)",
}


def list_areas() -> list[tuple[str, str, bool]]:
    """``(area, what it times, available here)`` of every known area."""
    have = set(available_areas())
    return [(a, AREA_INFO.get(a, ""), a in have) for a in AREAS]


def available_areas() -> list[str]:
    """The areas whose module exists in this installation."""
    return [a for a in AREAS if importlib.util.find_spec(f"{__name__}.{a}") is not None]


def run_area(name: str, quick: bool = False) -> dict[str, Any]:
    """Import ``edsm_qp.bench.<name>`` and return its ``run(quick)`` result.

    Raises
    ------
    InputError
        For an unknown or missing area (the message lists the available ones).
    """
    from ..errors import InputError

    if name not in available_areas():
        raise InputError(
            f"unknown benchmark area {name!r}; expected one of {', '.join(available_areas())}"
        )
    with _silenced():
        module = importlib.import_module(f"{__name__}.{name}")
        result = module.run(quick=quick)
    if not isinstance(result, dict):
        raise InputError(f"benchmark area {name!r} returned {type(result).__name__}, not a dict")
    return result


@contextlib.contextmanager
def _silenced() -> Iterator[None]:
    """Third-party banners (HiGHS' copyright line is printed by C code on file descriptor 1)
    and warnings do not reach the terminal while a benchmark runs."""
    sys.stdout.flush()
    try:
        fd = sys.stdout.fileno()
    except (AttributeError, OSError, ValueError):  # a captured stdout: nothing to redirect
        fd = None
    saved = os.dup(fd) if fd is not None else None
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        if fd is not None:
            os.dup2(devnull, fd)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            yield
    finally:
        sys.stdout.flush()
        if fd is not None and saved is not None:
            os.dup2(saved, fd)
            os.close(saved)
        os.close(devnull)


#: Keys that name a list item in the table (left out of its value listing).
_LABEL_KEYS = ("name", "case", "method", "label", "n_obstacles", "dim", "solver", "law")
#: Path parts that carry no meaning for a reader.
_SILENT = ("timing", "results", "rows")


def _label(item: Mapping[str, Any], i: int) -> str:
    """A readable name of a list item: its name / case / method / label with its size keys,
    else its scalar settings (``n_obstacles=1 states=3000``), else ``#i``."""
    for key in _LABEL_KEYS[:4]:
        if key in item:
            parts = [str(item[key])]
            for extra in _LABEL_KEYS[4:]:
                if extra in item:
                    parts.append(f"{extra}={item[extra]}")
            return " ".join(parts)
    scal = [f"{k}={v}" for k, v in item.items()
            if isinstance(v, (int, str, bool)) and not isinstance(v, float)][:3]
    settings = item.get("settings")
    if isinstance(settings, Mapping):
        scal += [f"{k}={v}" for k, v in settings.items()][:5]
    return " ".join(scal) if scal else f"#{i}"


def _timed(result: Mapping[str, Any]) -> list[tuple[str, Any, Any, Any]]:
    """``(label, median, p95, max)`` of every nested dictionary holding ``median_us``; the
    label is the readable path (``2d-5obs n_obstacles=5 dim=2 / qpsolvers / daqp``)."""
    timed: list[tuple[str, Any, Any, Any]] = []

    def join(prefix: str, part: str) -> str:
        if part in _SILENT:
            return prefix
        return f"{prefix} / {part}" if prefix else part

    def walk(prefix: str, obj: Any, skip: tuple[str, ...] = ()) -> None:
        if isinstance(obj, Mapping):
            if "median_us" in obj:
                timed.append((prefix or "call", obj.get("median_us"), obj.get("p95_us"),
                              obj.get("max_us")))
                return
            for k, v in obj.items():
                if k in ("machine", "platform", "environment") or k in skip:
                    continue
                walk(join(prefix, str(k)), v)
        elif isinstance(obj, (list, tuple)) and obj and all(isinstance(x, Mapping) for x in obj):
            for i, x in enumerate(obj):
                walk(join(prefix, _label(x, i)), x, _LABEL_KEYS)

    walk("", result)
    return timed


def timed_cases(result: Mapping[str, Any]) -> list[tuple[str, Any, Any, Any]]:
    """Every timed case of a benchmark result: ``(readable name, median, p95, max)`` [µs]."""
    return _timed(result)


def _values(result: Mapping[str, Any]) -> list[tuple[str, Any]]:
    """The other scalar values of a result (not the timed cases, not the machine), with
    their readable paths."""
    out: list[tuple[str, Any]] = []

    def walk(prefix: str, obj: Any) -> None:
        if isinstance(obj, Mapping):
            if "median_us" in obj:
                return
            for k, v in obj.items():
                if k in ("machine", "platform", "environment", "fuzz_summary"):
                    continue
                walk(f"{prefix} / {k}" if prefix else str(k), v)
        elif isinstance(obj, (list, tuple)):
            if obj and all(isinstance(x, Mapping) for x in obj):
                for i, x in enumerate(obj):
                    walk(f"{prefix} / {_label(x, i)}", x)
            elif obj:
                out.append((prefix, ", ".join(str(x) for x in obj)))
        else:
            out.append((prefix, obj))

    walk("", result)
    return out


def _scalars(result: Mapping[str, Any]) -> int:
    n = 0

    def walk(obj: Any) -> None:
        nonlocal n
        if isinstance(obj, Mapping):
            for v in obj.values():
                walk(v)
        elif isinstance(obj, (list, tuple)):
            for v in obj:
                walk(v)
        else:
            n += 1

    walk(result)
    return n


def format_results(result: Mapping[str, Any], max_rows: int = 40, width: int = 100) -> str:
    """Compact plain-text table of a benchmark result (at most ``width`` columns).

    Every nested dictionary holding ``median_us`` becomes one line (median, p95, max [µs]),
    at most ``max_rows`` of them; the other values stay in the JSON file (the last line says
    how many).
    """
    timed = _timed(result)

    def fmt(v: Any) -> str:
        if v is None:
            return "–"
        if isinstance(v, float):
            return f"{v:.4g}"
        return str(v)

    lines: list[str] = []
    if timed:
        w = min(width - 38, max(len("case"), *(len(t[0]) for t in timed)))
        lines.append(f"{'case'.ljust(w)}  {'median [µs]':>12}  {'p95 [µs]':>10}  {'max [µs]':>10}")
        lines.append("-" * (w + 38))
        for name, med, p95, mx in timed[:max_rows]:
            name = _short(name, w)
            lines.append(f"{name.ljust(w)}  {fmt(med):>12}  {fmt(p95):>10}  {fmt(mx):>10}")
        if len(timed) > max_rows:
            lines.append(f"... {len(timed) - max_rows} more timed cases in the JSON file")
    summary = result.get("fuzz_summary")
    rest = _scalars(result) - 3 * len(timed)
    if summary:  # the QP area's fuzz: one line of percentiles per configuration and group
        fuzz = result.get("fuzz", {})
        lines.append("")
        lines.append(f"fuzz ({fuzz.get('calls', '?')} seeded calls; latency [µs] per call, "
                     "min_of_3 = each call's minimum over three passes):")
        for key, text in summary.items():
            line = f"  {key}: {text}"
            if len(line) > width:
                lines.append(f"  {key}:")
                line = f"      {text}"
            lines.append(line)
        rest -= len(summary)
    if rest > 0:
        lines.append(f"({rest} more values, machine information included, in the JSON file)")
    return "\n".join(lines)


def bench_info(command: list[str] | None = None, quick: bool = False) -> dict[str, Any]:
    """The "how this was run" block of a benchmark report: command, versions, platform, CPU
    (model and count), the git commit of the checkout (when it is one) and the mode."""
    import subprocess

    from ..report.files import run_info

    cpu = ""
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            cpu = next((line.split(":", 1)[1].strip() for line in fh
                        if line.startswith("model name")), "")
    except OSError:
        pass
    import platform

    cpu = cpu or platform.processor() or "unknown"
    commit = "not a git checkout"
    try:
        res = subprocess.run(["git", "rev-parse", "--short=12", "HEAD"], capture_output=True,
                             text=True, timeout=5, cwd=Path(__file__).resolve().parent)
        if res.returncode == 0 and res.stdout.strip():
            dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"],
                                   capture_output=True, text=True, timeout=5,
                                   cwd=Path(__file__).resolve().parent).stdout.strip()
            commit = res.stdout.strip() + (" (with local changes)" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        pass
    return run_info(command, cpu=f"{cpu} × {os.cpu_count()}", commit=commit,
                    mode="quick (fewer repetitions: rough numbers)" if quick else "full")


def _area_blocks(res: Mapping[str, Any]) -> list[Any]:
    """Every timed case as a table row (all of them), the fuzz summary, the other values."""
    from ..report.documents import ItemList, Paragraph, Table
    from ..report.style import fmt

    blocks: list[Any] = []
    timed = _timed(res)
    if timed:
        blocks.append(Table(["case", "median [µs]", "p95 [µs]", "max [µs]"],
                            [[(name, ""), (fmt(med), ""), (fmt(p95), ""), (fmt(mx), "")]
                             for name, med, p95, mx in timed]))
    summary = res.get("fuzz_summary")
    if summary:
        blocks.append(Paragraph("Fuzz (latency [µs] per call, min_of_3 = each call's minimum "
                                "over three passes):"))
        blocks.append(ItemList([f"{k}: {v}" for k, v in summary.items()]))
    values = _values(res)
    if values:
        blocks.append(Paragraph("Other values of this area:", "note"))
        blocks.append(Table(["value", ""], [[(k, ""), (fmt(v) if isinstance(v, (int, float))
                                                      and not isinstance(v, bool) else str(v),
                                                      "")] for k, v in values]))
    return blocks


def write_bench_report(results: Mapping[str, Mapping[str, Any]], out: str | Path,
                       figures: bool = True, meta: Mapping[str, Any] | None = None
                       ) -> dict[str, Any]:
    """Write ``bench.md`` / ``bench.html`` with every result and the figures.

    Every timed case is a row of its area's table (nothing is left to the JSON file), then
    the area's other values; figures (matplotlib; skipped with a note without it): cost per
    call against the number of obstacles and against the state dimension (``scaling``), and
    the per-case latency (median, p95 and max per call [µs]) of every area.

    Parameters
    ----------
    results
        Area name -> the result of :func:`run_area`.
    out
        Output directory.
    figures
        Draw the figures.
    meta
        The "how this was run" block (default :func:`bench_info`).

    Returns
    -------
    dict
        ``{"markdown": path, "html": path, "figures": [paths], "note": str | None}``.
    """
    from ..report.documents import Image, Paragraph, write_documents
    from ..report.style import PLOT_HINT, plotting_available

    out = Path(out)
    figs: dict[str, list[Path]] = {}
    note = None
    if not figures:
        pass
    elif plotting_available():
        (out / "figures").mkdir(parents=True, exist_ok=True)
        for area, res in results.items():
            figs[area] = []
            if area == "scaling":
                p = out / "figures" / "bench_scaling.png"
                _scaling_figure(res, p)
                figs[area].append(p)
            if _timed(res):
                p = out / "figures" / f"bench_{area}_latency.png"
                _latency_figure(area, res, p)
                figs[area].append(p)
    else:
        note = PLOT_HINT
    sections = []
    for area, res in results.items():
        blocks = [Paragraph(AREA_INFO.get(area, ""), "note"), *_area_blocks(res)]
        for p in figs.get(area, []):
            cap = ("Cost per call against the number of obstacles and the state dimension "
                   "(median; band to p95)." if p.stem == "bench_scaling" else
                   f"{area}: latency per case (tick: median, bar: to p95, line: to max), the "
                   "first 30 cases of the table.")
            blocks.append(Image(p, p.relative_to(out).as_posix(), cap))
        sections.append((area, blocks))
    md, hp = write_documents(out, "edsm_qp benchmarks", "Per-call compute times [µs] on this "
                             "machine (they depend on the machine and its load).", sections,
                             {}, dict(meta) if meta is not None else bench_info(),
                             "bench", note)
    return {"markdown": md, "html": hp, "figures": [p for v in figs.values() for p in v],
            "note": note}


def _scaling_figure(result: Mapping[str, Any], path: Path) -> None:
    from ..report.style import load_pyplot

    plt = load_pyplot()
    rows = [r for r in result.get("results", []) if isinstance(r, Mapping)]
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4))
    for ax, sweep, x in ((a1, "obstacles", "n_obstacles"), (a2, "dim", "dim")):
        sub = [r for r in rows if r.get("sweep") == sweep]
        for method in dict.fromkeys(str(r.get("method")) for r in sub):
            rs = sorted((r for r in sub if str(r.get("method")) == method), key=lambda r: r[x])
            xs = [r[x] for r in rs]
            med = [r.get("median_us") for r in rs]
            p95 = [r.get("p95_us") if r.get("p95_us") is not None else r.get("median_us")
                   for r in rs]
            line = ax.plot(xs, med, "o-", label=f"{method} (median; band to p95)")[0]
            ax.fill_between(xs, med, p95, color=line.get_color(), alpha=0.2)
        ax.set_yscale("log")
        ax.set_ylabel("time per call [µs]")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    a1.set_xlabel("number of obstacles [-] (state dimension 3)")
    a2.set_xlabel("state dimension [-] (10 obstacles)")
    a1.set_title("cost against number of obstacles", fontsize=10)
    a2.set_title("cost against state dimension", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=150)
    plt.close(fig)


def _short(name: str, n: int = 48) -> str:
    """``name`` in at most ``n`` characters, keeping its end (the solver / case)."""
    return name if len(name) <= n else "…" + name[-(n - 1):]


def _latency_figure(area: str, result: Mapping[str, Any], path: Path) -> None:
    from ..report.style import load_pyplot

    plt = load_pyplot()
    timed = _timed(result)[:30]
    fig, ax = plt.subplots(figsize=(10, 0.3 * len(timed) + 1.4))
    ys = range(len(timed))
    for y, (_, med, p95, mx) in zip(ys, timed, strict=True):
        hi = mx if mx is not None else p95 if p95 is not None else med
        ax.plot([med, hi], [y, y], color="0.6", lw=1)
        if p95 is not None:
            ax.plot([med, p95], [y, y], color="C0", lw=4, solid_capstyle="butt")
        ax.plot([med], [y], "k|", ms=10)
    ax.set_yticks(list(ys))
    ax.set_yticklabels([_short(t[0]) for t in timed], fontsize=7)
    ax.invert_yaxis()
    ax.set_xscale("log")
    ax.set_xlabel("time per call [µs] (tick: median, bar: to p95, line: to max)")
    ax.set_title(f"{area}: latency per case", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=150, bbox_inches="tight")
    plt.close(fig)
