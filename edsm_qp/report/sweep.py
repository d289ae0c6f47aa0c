"""Reports of a parameter sweep: per grid point the mean / min / max over seeds, a line plot
with the min–max band over seeds for one parameter, heat maps of the mean and of the spread for
two (``sweep.md``, ``sweep.html``, ``figures/sweep.png``)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..compare.kinds import KINDS
from .documents import Table, write_documents
from .style import DPI, PLOT_HINT, fmt, load_pyplot, plotting_available
from .tables import aggregate

__all__ = ["PARAM_UNITS", "SWEEP_LABELS", "sweep_points", "write_sweep_report"]


#: Metrics whose least value a one-parameter sweep plot marks (lower is better).
_SWEEP_MARK_LEAST = frozenset({"effort", "intercept_time"})
#: Axis labels (with units) of the swept metrics, by scenario kind (from the kinds' records).
SWEEP_LABELS: dict[str, dict[str, str]] = {k.name: k.sweep_labels for k in KINDS.values()
                                           if k.sweep_labels}
#: Units of swept parameters, by scenario kind (from the kinds' records).
PARAM_UNITS: dict[str, dict[str, str]] = {k.name: k.param_units for k in KINDS.values()
                                          if k.param_units}


def _param_label(kind: str, name: str) -> str:
    unit = PARAM_UNITS.get(kind, {}).get(name)
    return f"{name} [{unit}]" if unit else name


def sweep_points(
    rows: Sequence[Mapping[str, Any]], params: Sequence[str], metrics: Sequence[str]
) -> list[dict[str, Any]]:
    """Per grid point: the parameter values and, per metric, mean / min / max over seeds.

    Returns dictionaries ``{"params": {...}, "seeds": n, "errors": k, metric: {"mean", "min",
    "max"}}`` in first-seen grid order.
    """
    groups: dict[tuple[Any, ...], list[Mapping[str, Any]]] = {}
    for r in rows:
        groups.setdefault(tuple((r.get("params") or {}).get(p) for p in params), []).append(r)
    out = []
    for point, rs in groups.items():
        ok = [r for r in rs if r.get("status") == "ok"]
        d: dict[str, Any] = {"params": dict(zip(params, point, strict=True)),
                             "seeds": len(rs), "errors": len(rs) - len(ok)}
        for m in metrics:
            vals = [r.get(m) for r in ok]
            d[m] = {"mean": aggregate(vals, "mean"), "min": aggregate(vals, "min"),
                    "max": aggregate(vals, "max")}
        out.append(d)
    return out


def _sweep_figure(
    rows: Sequence[Mapping[str, Any]], params: Sequence[str], metrics: Sequence[str], path: Path
) -> None:
    plt = load_pyplot()
    kind = str(rows[0].get("kind", "ds")) if rows else "ds"
    points = sweep_points(rows, params, metrics)
    seeds = max((p["seeds"] for p in points), default=1)
    two = len(params) >= 2
    nrow = 2 if two and seeds > 1 else 1
    fig, axes = plt.subplots(nrow, len(metrics), figsize=(4.4 * len(metrics), 3.8 * nrow),
                             squeeze=False)
    labels = SWEEP_LABELS.get(kind, {})
    spread = f"mean over {seeds} seeds" if seeds > 1 else "1 seed (deterministic)"
    for col, key in enumerate(metrics):
        ax = axes[0][col]
        if not two:
            pts = sorted(points, key=lambda p: float(p["params"][params[0]]))
            xs = [float(p["params"][params[0]]) for p in pts]
            mean = np.array([np.nan if p[key]["mean"] is None else p[key]["mean"] for p in pts])
            lo = np.array([np.nan if p[key]["min"] is None else p[key]["min"] for p in pts])
            hi = np.array([np.nan if p[key]["max"] is None else p[key]["max"] for p in pts])
            ax.plot(xs, mean, "o-", label="mean")
            if seeds > 1:
                ax.fill_between(xs, lo, hi, alpha=0.25, label=f"min–max over {seeds} seeds")
            if key in _SWEEP_MARK_LEAST and np.isfinite(mean).any():
                j = int(np.nanargmin(mean))
                ax.plot(xs[j], mean[j], "*", ms=14, color="C3",
                        label=f"least at {params[0]} = {xs[j]:g}")
            if seeds > 1 or key in _SWEEP_MARK_LEAST:
                ax.legend(fontsize=7, loc="best")
            ax.set_xlabel(_param_label(kind, params[0]))
            ax.set_ylabel(labels.get(key, key), fontsize=9)
            ax.set_title(f"{labels.get(key, key).split(' [')[0]} ({spread})", fontsize=9)
        else:
            xs = sorted({float(p["params"][params[0]]) for p in points})
            ys = sorted({float(p["params"][params[1]]) for p in points})
            look = {(float(p["params"][params[0]]), float(p["params"][params[1]])): p[key]
                    for p in points}

            def grid(stat: str, fn: Any = None, xs: list[float] = xs, ys: list[float] = ys,
                     look: dict[Any, Any] = look) -> np.ndarray:
                out = np.full((len(ys), len(xs)), np.nan)
                for i, y in enumerate(ys):
                    for j, x in enumerate(xs):
                        v = look.get((x, y))
                        if v is not None:
                            val = fn(v) if fn else v[stat]
                            out[i, j] = np.nan if val is None else val
                return out

            name = labels.get(key, key)
            im = ax.pcolormesh(xs, ys, grid("mean"), shading="nearest")
            fig.colorbar(im, ax=ax, label=name)
            ax.set_xlabel(_param_label(kind, params[0]))
            ax.set_ylabel(_param_label(kind, params[1]))
            ax.set_title(f"{name.split(' [')[0]} ({spread})", fontsize=9)
            if nrow == 2:
                ax2 = axes[1][col]
                rng = grid("", lambda v: None if v["max"] is None else v["max"] - v["min"])
                im2 = ax2.pcolormesh(xs, ys, rng, shading="nearest", cmap="Greys")
                fig.colorbar(im2, ax=ax2, label="max − min")
                ax2.set_xlabel(_param_label(kind, params[0]))
                ax2.set_ylabel(_param_label(kind, params[1]))
                ax2.set_title(f"{name.split(' [')[0]}: spread over {seeds} seeds", fontsize=9)
    m = rows[0]["method"] if rows else "?"
    sc = rows[0]["scenario"] if rows else "?"
    fig.suptitle(f"sweep of {', '.join(params)} for {m} on {sc}", fontsize=11)
    fig.tight_layout(rect=(0.0, 0.0, 1.0, 1.0 - 0.35 / fig.get_figheight()))
    fig.savefig(path, dpi=DPI)
    plt.close(fig)


def write_sweep_report(
    rows: Sequence[Mapping[str, Any]],
    params: Sequence[str],
    out: str | Path,
    meta: Mapping[str, Any],
    figures: bool = True,
) -> dict[str, Any]:
    """Write ``sweep.md``, ``sweep.html`` and a line plot / heat map of the main metrics.

    Only the first two parameters are plotted (others are averaged over).
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    kind = str(rows[0].get("kind", "ds")) if rows else "ds"
    swept = KINDS[kind].sweep_metrics if kind in KINDS else KINDS["ds"].sweep_metrics
    metrics = [m for m in swept if any(r.get(m) is not None for r in rows)]
    note = None
    figs: dict[str, list[Path]] = {}
    plotted = list(params[:2])
    if figures and rows and plotted and metrics:
        if plotting_available():
            (out / "figures").mkdir(exist_ok=True)
            p = out / "figures" / "sweep.png"
            _sweep_figure(rows, plotted, metrics, p)
            figs = {"sweep": [p]}
        else:
            note = PLOT_HINT
    points = sweep_points(rows, params, metrics)
    seeds = max((p["seeds"] for p in points), default=1)
    short = {"min_clearance": "min clearance", "effort": "effort", "path_length": "path length",
             "collisions": "collisions", "intercept_time": "intercept time [s]",
             "peak_overload_g": "peak overload [g]"}
    header = [_param_label(kind, p) for p in params] + [
        short.get(m, m) + (" (min–max)" if seeds > 1 else "") for m in metrics] + ["seeds"]

    def cell(v: Mapping[str, Any]) -> str:
        if seeds > 1 and v["min"] is not None:
            return f"{fmt(v['mean'])} ({fmt(v['min'])}–{fmt(v['max'])})"
        return fmt(v["mean"])

    cells = [[(c, "") for c in [fmt(pt["params"][p]) for p in params]
              + [cell(pt[m]) for m in metrics] + [str(pt["seeds"])]] for pt in points]
    intro = (
        f"Sweep of {', '.join(params)} for {rows[0]['method'] if rows else '?'} on "
        f"{rows[0]['scenario'] if rows else '?'}: mean over seeds per grid point"
        + (" (min–max over the seeds in brackets)." if seeds > 1 else ".")
    )
    md_path, html_path = write_documents(
        out, "edsm_qp sweep", intro, [("Results", [Table(header, cells)])], figs, meta, "sweep",
        note,
    )
    return {"markdown": md_path, "html": html_path, "figures": figs, "note": note,
            "points": points}
