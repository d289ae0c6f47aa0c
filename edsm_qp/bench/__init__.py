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

__all__ = ["AREAS", "available_areas", "format_results", "run_area", "write_bench_report"]

#: Known benchmark areas, in the order ``edsm-qp bench`` runs them.
AREAS: tuple[str, ...] = ("modulation", "qp", "guidance", "scaling")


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


def _label(item: Mapping[str, Any], i: int) -> str:
    for key in _LABEL_KEYS[:4]:
        if key in item:
            parts = [str(item[key])]
            for extra in _LABEL_KEYS[4:]:
                if extra in item:
                    parts.append(f"{extra}={item[extra]}")
            return " ".join(parts)
    return str(i)


def _timed(result: Mapping[str, Any]) -> list[tuple[str, Any, Any, Any]]:
    """``(label, median, p95, max)`` of every nested dictionary holding ``median_us``."""
    timed: list[tuple[str, Any, Any, Any]] = []

    def walk(prefix: str, obj: Any, skip: tuple[str, ...] = ()) -> None:
        if isinstance(obj, Mapping):
            if "median_us" in obj:
                timed.append((prefix, obj.get("median_us"), obj.get("p95_us"), obj.get("max_us")))
                return
            for k, v in obj.items():
                if k in ("machine", "platform", "environment") or k in skip:
                    continue
                walk(f"{prefix}.{k}" if prefix else str(k), v)
        elif isinstance(obj, (list, tuple)) and obj and all(isinstance(x, Mapping) for x in obj):
            for i, x in enumerate(obj):
                label = _label(x, i)
                walk(f"{prefix}[{label}]" if prefix != "results" else label, x, _LABEL_KEYS)

    walk("", result)
    return timed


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
            name = name if len(name) <= w else name[: w - 1] + "…"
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


def write_bench_report(results: Mapping[str, Mapping[str, Any]], out: str | Path,
                       figures: bool = True) -> dict[str, Any]:
    """Write ``bench.md`` / ``bench.html`` with the figures of the benchmark results.

    Figures (matplotlib; skipped with a note without it): cost per call against the number of
    obstacles and against the state dimension (``scaling`` area), and the per-case latency
    (median, p95 and max per call [µs]) of every area.

    Parameters
    ----------
    results
        Area name -> the result of :func:`run_area`.
    out
        Output directory.
    figures
        Draw the figures.

    Returns
    -------
    dict
        ``{"markdown": path, "html": path, "figures": [paths], "note": str | None}``.
    """
    from ..report.documents import Code, write_documents
    from ..report.style import PLOT_HINT, plotting_available

    out = Path(out)
    figs: list[Path] = []
    note = None
    if not figures:
        pass
    elif plotting_available():
        (out / "figures").mkdir(parents=True, exist_ok=True)
        if "scaling" in results:
            p = out / "figures" / "bench_scaling.png"
            _scaling_figure(results["scaling"], p)
            figs.append(p)
        for area, res in results.items():
            if _timed(res):
                p = out / "figures" / f"bench_{area}_latency.png"
                _latency_figure(area, res, p)
                figs.append(p)
    else:
        note = PLOT_HINT
    sections = []
    for area, res in results.items():
        text = format_results(res)
        sections.append((area, [Code(text)]))
    md, hp = write_documents(out, "edsm_qp benchmarks", "Per-call compute times [µs] on this "
                        "machine (they depend on the machine and its load).", sections,
                        {"figures": figs} if figs else {}, {"areas": ", ".join(results)},
                        "bench", note)
    return {"markdown": md, "html": hp, "figures": figs, "note": note}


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
    fig.savefig(path, dpi=90)
    plt.close(fig)


def _latency_figure(area: str, result: Mapping[str, Any], path: Path) -> None:
    from ..report.style import load_pyplot

    plt = load_pyplot()
    timed = _timed(result)[:30]
    fig, ax = plt.subplots(figsize=(9, 0.3 * len(timed) + 1.4))
    ys = range(len(timed))
    for y, (_, med, p95, mx) in zip(ys, timed, strict=True):
        hi = mx if mx is not None else p95 if p95 is not None else med
        ax.plot([med, hi], [y, y], color="0.6", lw=1)
        if p95 is not None:
            ax.plot([med, p95], [y, y], color="C0", lw=4, solid_capstyle="butt")
        ax.plot([med], [y], "k|", ms=10)
    ax.set_yticks(list(ys))
    ax.set_yticklabels([t[0][:45] for t in timed], fontsize=7)
    ax.invert_yaxis()
    ax.set_xscale("log")
    ax.set_xlabel("time per call [µs] (tick: median, bar: to p95, line: to max)")
    ax.set_title(f"{area}: latency per case", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
