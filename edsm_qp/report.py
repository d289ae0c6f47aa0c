"""Reports of a comparison or a sweep: Markdown, self-contained HTML, PNG figures.

:func:`write_report` turns the tidy rows (and the traces of seed 0) of a comparison into

* ``report.md`` — summary tables (best method per metric and scenario in bold), timing table,
  figures linked from ``figures/``, and a "how this was run" block (versions, command, seeds);
* ``report.html`` — the same, self-contained: figures embedded as base64 PNGs, best values
  highlighted;
* ``figures/*.png`` — per scenario: trajectories with the obstacles drawn, and clearance and
  input (DS) / overload (UAV) histories.

:func:`write_sweep_report` does the same for a parameter sweep (line plots for one parameter,
heat maps for two).  Figures need matplotlib (the ``plot`` extra); without it the reports are
written without figures and :data:`PLOT_HINT` says what to install.  matplotlib is imported only
inside the plotting functions (never by ``import edsm_qp``), with the non-interactive Agg
backend.
"""

from __future__ import annotations

import base64
import html
import math
import platform
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .compare.metrics import HIGHER_IS_BETTER, LOWER_IS_BETTER

__all__ = [
    "PLOT_HINT",
    "format_table",
    "plotting_available",
    "run_info",
    "summarize",
    "write_report",
    "write_sweep_report",
]

PLOT_HINT = 'figures need matplotlib: pip install "edsm_qp[plot]"'

#: Summary columns of DS and UAV scenarios: (row key, header, aggregation).
DS_SUMMARY: tuple[tuple[str, str, str], ...] = (
    ("collisions", "collisions", "sum"),
    ("collision_free", "collision-free [-]", "mean"),
    ("min_clearance", "min clearance", "min"),
    ("upper_violation", "upper viol. [1/s]", "max"),
    ("limit_violation", "limit use [-]", "max"),
    ("converged", "converged [-]", "mean"),
    ("effort", "effort", "mean"),
    ("path_length", "path length", "mean"),
    ("t_median_us", "t median [µs]", "median"),
    ("t_p95_us", "t p95 [µs]", "max"),
    ("solver_failures", "QP failures", "sum"),
    ("max_slack", "max slack", "max"),
)
UAV_SUMMARY: tuple[tuple[str, str, str], ...] = (
    ("collisions", "collisions", "sum"),
    ("min_clearance", "min clearance [m]", "min"),
    ("intercepted", "intercepted", "mean"),
    ("intercept_time", "intercept time [s]", "mean"),
    ("miss_distance", "miss [m]", "max"),
    ("peak_overload_g", "peak overload [g]", "max"),
    ("effort", "effort [m²/s³]", "mean"),
    ("t_median_us", "t median [µs]", "median"),
    ("t_p95_us", "t p95 [µs]", "max"),
    ("solver_failures", "QP failures", "sum"),
    ("max_slack", "max slack", "max"),
)


def _summary_columns(kind: str) -> tuple[tuple[str, str, str], ...]:
    """Summary columns of a scenario kind (multirotor: :mod:`edsm_qp.compare.multirotor`)."""
    if kind == "multirotor":
        from .compare.multirotor import MULTIROTOR_SUMMARY

        return MULTIROTOR_SUMMARY
    return DS_SUMMARY if kind == "ds" else UAV_SUMMARY


#: Columns left out of the terminal table (they stay in the reports and the files).
TERMINAL_SKIP: frozenset[str] = frozenset({"path_length", "max_slack", "upper_violation_int"})
TIMING: tuple[tuple[str, str, str], ...] = (
    ("calls", "calls", "sum"),
    ("t_median_us", "median [µs]", "median"),
    ("t_p95_us", "p95 [µs]", "max"),
    ("t_max_us", "max [µs]", "max"),
)


# -- tables -----------------------------------------------------------------------------------
def _agg(values: list[Any], how: str) -> Any:
    vals = [float(v) for v in values if v is not None and math.isfinite(float(v))]
    if not vals:
        return None
    if how == "sum":
        return float(np.sum(vals))
    if how == "min":
        return float(np.min(vals))
    if how == "max":
        return float(np.max(vals))
    if how == "median":
        return float(np.median(vals))
    return float(np.mean(vals))


def summarize(
    rows: Sequence[Mapping[str, Any]], columns: Sequence[tuple[str, str, str]] | None = None
) -> list[dict[str, Any]]:
    """Aggregate rows per (scenario, method) over seeds, in first-seen order.

    Each summary row has ``scenario``, ``method``, ``kind``, ``runs``, ``errors`` and one value
    per column key (aggregated by its rule: sum / min / max / mean / median).
    """
    groups: dict[tuple[str, str], list[Mapping[str, Any]]] = {}
    for r in rows:
        groups.setdefault((str(r["scenario"]), str(r["method"])), []).append(r)
    out = []
    for (scen, meth), rs in groups.items():
        kind = str(rs[0].get("kind", "ds"))
        cols = columns if columns is not None else _summary_columns(kind)
        ok = [r for r in rs if str(r.get("status", "ok")) == "ok"]
        s: dict[str, Any] = {
            "scenario": scen,
            "method": meth,
            "kind": kind,
            "runs": len(rs),
            "errors": len(rs) - len(ok),
        }
        for key, _, how in cols:
            s[key] = _agg([r.get(key) for r in ok], how)
        out.append(s)
    return out


def _fmt(v: Any) -> str:
    if v is None:
        return "–"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    x = float(v)
    if x == 0:
        return "0"
    if x.is_integer() and abs(x) < 1e9:
        return str(int(x))
    if abs(x) >= 1e4 or abs(x) < 1e-3:
        return f"{x:.2e}"
    return f"{x:.3g}" if abs(x) < 100 else f"{x:.1f}"


#: Absolute tolerance under which two summary values count as a tie (per metric).
_TIE_TOL: dict[str, float] = {"max_slack": 1e-6, "upper_violation": 1e-9, "limit_violation": 1e-9}


def _best(summary: Sequence[Mapping[str, Any]], key: str) -> set[int]:
    """Indices of the best summary rows for ``key`` (ties included)."""
    vals = [(i, float(s[key])) for i, s in enumerate(summary) if s.get(key) is not None]
    if len(vals) < 2:
        return set()
    if key in HIGHER_IS_BETTER:
        target = max(v for _, v in vals)
    elif key in LOWER_IS_BETTER:
        target = min(v for _, v in vals)
    else:
        return set()
    tol = _TIE_TOL.get(key, 0.0) + 1e-9 * abs(target)
    best = {i for i, v in vals if abs(v - target) <= tol}
    return set() if len(best) == len(vals) else best


def _table_cells(
    summary: Sequence[Mapping[str, Any]], cols: Sequence[tuple[str, str, str]]
) -> tuple[list[str], list[list[tuple[str, bool]]]]:
    """Header and cells ``(text, is_best)``; best is decided within each scenario."""
    header = ["scenario", "method"] + [h for _, h, _ in cols]
    best: dict[tuple[int, str], bool] = {}
    by_scen: dict[str, list[int]] = {}
    for i, s in enumerate(summary):
        by_scen.setdefault(str(s["scenario"]), []).append(i)
    for idx in by_scen.values():
        sub = [summary[i] for i in idx]
        for key, _, _ in cols:
            for j in _best(sub, key):
                best[(idx[j], key)] = True
    cells = []
    for i, s in enumerate(summary):
        method = str(s["method"]) + (f" ({s['errors']} errors)" if s.get("errors") else "")
        row = [(str(s["scenario"]), False), (method, False)]
        row += [(_fmt(s.get(key)), best.get((i, key), False)) for key, _, _ in cols]
        cells.append(row)
    return header, cells


def format_table(
    rows: Sequence[Mapping[str, Any]], kind: str | None = None, full: bool = False
) -> str:
    """Plain-text summary table (one line per scenario × method) for the terminal.

    Parameters
    ----------
    rows
        Tidy result rows.
    kind
        ``"ds"``, ``"uav"`` or ``"multirotor"`` to restrict; ``None`` prints every group.
    full
        Every summary column; default leaves out :data:`TERMINAL_SKIP`.
    """
    parts = []
    for k in ("ds", "uav", "multirotor"):
        all_cols = _summary_columns(k)
        if kind not in (None, k):
            continue
        cols = all_cols if full else tuple(c for c in all_cols if c[0] not in TERMINAL_SKIP)
        sub = [r for r in rows if r.get("kind", "ds") == k]
        if not sub:
            continue
        summary = summarize(sub, cols)
        header, cells = _table_cells(summary, cols)
        text = [[c + ("*" if b else "") for c, b in row] for row in cells]
        w = [max(len(h), *(len(r[j]) for r in text)) for j, h in enumerate(header)]
        lines = ["  ".join(h.ljust(w[j]) for j, h in enumerate(header))]
        lines.append("  ".join("-" * x for x in w))
        prev = None
        for r in text:
            scen = r[0] if r[0] != prev else ""
            prev = r[0]
            lines.append("  ".join((scen if j == 0 else c).ljust(w[j]) for j, c in enumerate(r)))
        parts.append("\n".join(lines))
    if parts:
        parts.append("(* = best in its scenario)")
    return "\n\n".join(parts)


def _md_table(summary: Sequence[Mapping[str, Any]], cols: Sequence[tuple[str, str, str]]) -> str:
    header, cells = _table_cells(summary, cols)
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for row in cells:
        lines.append("| " + " | ".join(f"**{c}**" if b else c for c, b in row) + " |")
    return "\n".join(lines)


def _html_table(summary: Sequence[Mapping[str, Any]], cols: Sequence[tuple[str, str, str]]) -> str:
    header, cells = _table_cells(summary, cols)
    out = ["<table>", "<tr>" + "".join(f"<th>{html.escape(h)}</th>" for h in header) + "</tr>"]
    for row in cells:
        tds = "".join(
            f'<td class="best">{html.escape(c)}</td>' if b else f"<td>{html.escape(c)}</td>"
            for c, b in row
        )
        out.append(f"<tr>{tds}</tr>")
    out.append("</table>")
    return "\n".join(out)


# -- run information -----------------------------------------------------------------------
def run_info(command: Sequence[str] | None = None, **extra: Any) -> dict[str, Any]:
    """Versions, platform and command line of this run (the "how this was run" block)."""
    import importlib.metadata as md

    versions = {"python": platform.python_version()}
    for pkg in ("edsm_qp", "numpy", "scipy", "osqp", "dask", "distributed", "matplotlib"):
        try:
            versions[pkg] = md.version(pkg)
        except md.PackageNotFoundError:
            versions[pkg] = "not installed"
    info: dict[str, Any] = {
        "command": " ".join(command if command is not None else sys.argv),
        "platform": platform.platform(),
        "machine": platform.machine(),
        "versions": versions,
    }
    info.update(extra)
    return info


def _how_md(meta: Mapping[str, Any]) -> str:
    lines = ["```text"]
    for key, value in meta.items():
        if key == "versions":
            value = ", ".join(f"{k} {v}" for k, v in value.items())
        lines.append(f"{key}: {value}")
    lines.append("```")
    return "\n".join(lines)


# -- figures ---------------------------------------------------------------------------------
def plotting_available() -> bool:
    """True when matplotlib can be imported."""
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        return False
    return True


def _plt() -> Any:
    try:
        import matplotlib
    except ImportError:
        raise ImportError(PLOT_HINT) from None
    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


_COLORS = {
    "nominal": "#7f7f7f",
    "dsm": "#d62728",
    "edsm": "#1f77b4",
    "edsm-nearest": "#17becf",
    "dsm+qp": "#ff7f0e",
    "edsm+qp": "#2ca02c",
    "cbf-qp": "#9467bd",
    "pn": "#7f7f7f",
    "pn+edsm": "#1f77b4",
    "pn+edsm+qp": "#2ca02c",
    "pn+cbf-qp": "#9467bd",
}


def _draw_obstacles_2d(ax: Any, specs: Sequence[Mapping[str, Any]], lims: np.ndarray) -> None:
    from .compare.scenarios import _build_obstacle

    if not specs:
        return
    obstacles = [_build_obstacle(s, 2, "plot") for s in specs]
    gx = np.linspace(lims[0, 0], lims[0, 1], 300)
    gy = np.linspace(lims[1, 0], lims[1, 1], 300)
    XX, YY = np.meshgrid(gx, gy)
    P = np.column_stack([XX.ravel(), YY.ravel()])
    for obs in obstacles:
        h = np.asarray(obs.evaluate(P, 0.0)[0]).reshape(XX.shape)
        ax.contourf(XX, YY, h, levels=[-np.inf, 0.0], colors=["#bbbbbb"], alpha=0.8)
        ax.contour(XX, YY, h, levels=[0.0], colors=["k"], linewidths=0.8)


def _draw_obstacles_3d(ax: Any, specs: Sequence[Mapping[str, Any]]) -> None:
    u, v = np.mgrid[0 : 2 * np.pi : 24j, 0 : np.pi : 12j]
    for s in specs:
        if s["type"] == "sphere":
            axes = np.full(3, float(s["radius"]))
        elif s["type"] == "ellipsoid":
            axes = np.broadcast_to(np.asarray(s.get("axes", 1.0), dtype=float), (3,))
        else:
            continue
        c = np.asarray(s["center"], dtype=float)
        pts = np.stack([np.cos(u) * np.sin(v), np.sin(u) * np.sin(v), np.cos(v)], axis=-1) * axes
        if s.get("rotation") is not None:
            pts = pts @ np.asarray(s["rotation"], dtype=float).T
        ax.plot_wireframe(
            pts[..., 0] + c[0], pts[..., 1] + c[1], pts[..., 2] + c[2], color="0.5",
            linewidth=0.4,
        )


def _ds_trajectory_figure(traces: Sequence[Mapping[str, Any]], path: Path) -> None:
    plt = _plt()
    dim = int(traces[0]["dim"])
    n = len(traces)
    ncol = min(3, n)
    nrow = int(math.ceil(n / ncol))
    proj = {"projection": "3d"} if dim == 3 else {}
    fig = plt.figure(figsize=(4.2 * ncol, 4.0 * nrow))
    allx = np.vstack([tr["x"] for t in traces for tr in t["trajectories"]])
    specs = traces[0]["obstacles"]
    if dim == 2:
        pts = [allx[:, :2]]
        for s in specs:
            if "center" in s:
                r = float(s.get("radius", np.max(np.asarray(s.get("axes", 1.0), dtype=float))))
                c = np.asarray(s["center"], dtype=float)
                pts.append(np.array([c - r, c + r]))
        P = np.vstack(pts)
        lo, hi = P.min(axis=0), P.max(axis=0)
        pad = 0.08 * (hi - lo).max()
        lims = np.column_stack([lo - pad, hi + pad])
    for k, tr in enumerate(traces):
        ax = fig.add_subplot(nrow, ncol, k + 1, **proj)
        color = _COLORS.get(str(tr["method"]), "C0")
        if dim == 2:
            _draw_obstacles_2d(ax, specs, lims)
        elif dim == 3:
            _draw_obstacles_3d(ax, specs)
        for traj in tr["trajectories"]:
            x = np.asarray(traj["x"])
            if dim == 3:
                ax.plot(x[:, 0], x[:, 1], x[:, 2], color=color, lw=1.2)
                ax.scatter(*x[0, :3], color="k", s=8)
            else:
                ax.plot(x[:, 0], x[:, 1], color=color, lw=1.2)
                ax.plot(x[0, 0], x[0, 1], "k.", ms=5)
        goal = tr.get("goal")
        if goal is not None and dim in (2, 3):
            if dim == 3:
                ax.scatter(*np.asarray(goal)[:3], marker="*", color="k", s=60)
            else:
                ax.plot(goal[0], goal[1], "k*", ms=10)
        if dim == 2:
            ax.set_xlim(*lims[0])
            ax.set_ylim(*lims[1])
            ax.set_aspect("equal")
        labels = ("x1", "x2", "x3")
        ax.set_xlabel(labels[0])
        ax.set_ylabel(labels[1])
        ax.set_title(str(tr["method"]))
    fig.suptitle(f"{traces[0]['scenario']}: trajectories (obstacles in grey)")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def _uav_trajectory_figure(traces: Sequence[Mapping[str, Any]], path: Path) -> None:
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7.5, 5.5))
    first = traces[0]
    obs = np.asarray(first["obstacles_xy"])
    radii = first.get("radii") or [0.0] * (obs.shape[1] if obs.ndim == 3 else 0)
    if obs.ndim == 3:
        for j in range(obs.shape[1]):
            ax.plot(obs[:, j, 0], obs[:, j, 1], color="0.6", lw=0.8, ls="--")
            for k in (0, -1):
                ax.add_patch(plt.Circle(obs[k, j], radii[j], color="0.7", alpha=0.5 if k else 0.25))
    tgt = np.asarray(first["target"])
    ax.plot(tgt[:, 0], tgt[:, 1], "k:", lw=1.2, label="target")
    for tr in traces:
        u = np.asarray(tr["uav"])
        ax.plot(u[:, 0], u[:, 1], color=_COLORS.get(str(tr["method"]), None), lw=1.4,
                label=str(tr["method"]))
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.legend(fontsize=8)
    ax.set_title(f"{first['scenario']}: UAV paths (obstacles at start and end, grey)")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def _uav_3d_trajectory_figure(traces: Sequence[Mapping[str, Any]], path: Path) -> None:
    """3-D guidance scenarios: the paths in 3-D, a top view (x-y) and a side view (x-z).

    Obstacles: their centre tracks (grey dashed) and their safety spheres at the start (light)
    and at the end (darker), as wireframes in 3-D and as circles in the two views.
    """
    plt = _plt()
    fig = plt.figure(figsize=(15, 4.8))
    ax3 = fig.add_subplot(1, 3, 1, projection="3d")
    top = fig.add_subplot(1, 3, 2)
    side = fig.add_subplot(1, 3, 3)
    first = traces[0]
    obs = np.asarray(first["obstacles_xy"])
    radii = first.get("radii") or [0.0] * (obs.shape[1] if obs.ndim == 3 else 0)
    u, v = np.mgrid[0 : 2 * np.pi : 16j, 0 : np.pi : 9j]
    sphere = np.stack([np.cos(u) * np.sin(v), np.sin(u) * np.sin(v), np.cos(v)], axis=-1)
    if obs.ndim == 3 and obs.shape[-1] == 3:
        for j in range(obs.shape[1]):
            c = obs[:, j]
            ax3.plot(c[:, 0], c[:, 1], c[:, 2], color="0.6", lw=0.8, ls="--")
            top.plot(c[:, 0], c[:, 1], color="0.6", lw=0.8, ls="--")
            side.plot(c[:, 0], c[:, 2], color="0.6", lw=0.8, ls="--")
            for k, alpha in ((0, 0.25), (-1, 0.5)):
                pts = sphere * radii[j] + c[k]
                ax3.plot_wireframe(pts[..., 0], pts[..., 1], pts[..., 2], color="0.6",
                                   linewidth=0.3, alpha=alpha + 0.2)
                top.add_patch(plt.Circle((c[k, 0], c[k, 1]), radii[j], color="0.7",
                                         alpha=alpha))
                side.add_patch(plt.Circle((c[k, 0], c[k, 2]), radii[j], color="0.7",
                                          alpha=alpha))
    tgt = np.asarray(first["target"])
    ax3.plot(tgt[:, 0], tgt[:, 1], tgt[:, 2], "k:", lw=1.2, label="target")
    top.plot(tgt[:, 0], tgt[:, 1], "k:", lw=1.2, label="target")
    side.plot(tgt[:, 0], tgt[:, 2], "k:", lw=1.2, label="target")
    for tr in traces:
        p = np.asarray(tr["uav"])
        col = _COLORS.get(str(tr["method"]), None)
        ax3.plot(p[:, 0], p[:, 1], p[:, 2], color=col, lw=1.4, label=str(tr["method"]))
        top.plot(p[:, 0], p[:, 1], color=col, lw=1.4, label=str(tr["method"]))
        side.plot(p[:, 0], p[:, 2], color=col, lw=1.4, label=str(tr["method"]))
    ax3.set_xlabel("x [m]")
    ax3.set_ylabel("y [m]")
    ax3.set_zlabel("z [m]")
    ax3.set_title("3-D")
    for ax, ylab, title in ((top, "y [m]", "top view (x-y)"), (side, "z [m]", "side view (x-z)")):
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
        ax.set_ylabel(ylab)
        ax.set_title(title)
    top.legend(fontsize=7)
    fig.suptitle(f"{first['scenario']}: UAV paths (obstacle spheres at start and end, grey)")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def _history_figure(traces: Sequence[Mapping[str, Any]], path: Path) -> None:
    plt = _plt()
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 3.8))
    for tr in traces:
        color = _COLORS.get(str(tr["method"]), None)
        if tr["kind"] == "ds":
            trajs = tr["trajectories"]
            t = np.asarray(trajs[0]["t"])
            c = np.min(np.vstack([np.asarray(x["clearance"])[: len(t)] for x in trajs]), axis=0)
            tu = np.asarray(trajs[0]["t_u"])
            u = np.max(np.vstack([np.asarray(x["u"])[: len(tu)] for x in trajs]), axis=0)
        else:
            t, c = np.asarray(tr["t"]), np.asarray(tr["clearance"])
            tu, u = t, np.asarray(tr["overload_g"])
        a1.plot(t, c, color=color, lw=1.2, label=str(tr["method"]))
        a2.plot(tu, u, color=color, lw=1.2, label=str(tr["method"]))
    a1.axhline(0.0, color="k", lw=0.8)
    limits = traces[0].get("limits")
    if traces[0]["kind"] == "ds" and limits is not None:
        a2.axhline(max(abs(float(limits[0])), abs(float(limits[1]))), color="k", lw=0.8,
                   ls="--", label="limit")
    a1.set_xlabel("t [s]")
    a2.set_xlabel("t [s]")
    uav = traces[0]["kind"] == "uav"
    a1.set_ylabel("min clearance [m]" if uav else "min clearance (worst start)")
    a2.set_ylabel("|a| [g]" if uav else "|u| (worst start)")
    a1.set_title("clearance to the nearest obstacle")
    a2.set_title("overload" if uav else "input (lower part of x' or x')")
    lo, hi = a1.get_ylim()
    if hi > 20 * max(abs(lo), 1e-3) and hi > 5:
        a1.set_ylim(lo, min(hi, max(5 * abs(lo), 5.0)))
    a1.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def _slug(name: str) -> str:
    return "".join(ch if ch.isalnum() or ch in "-_" else "_" for ch in name)


def make_figures(traces: Sequence[Mapping[str, Any]], fig_dir: Path) -> dict[str, list[Path]]:
    """Write the per-scenario figures; return ``{scenario: [paths]}``."""
    fig_dir.mkdir(parents=True, exist_ok=True)
    by_scen: dict[str, list[Mapping[str, Any]]] = {}
    for tr in traces:
        by_scen.setdefault(str(tr["scenario"]), []).append(tr)
    out: dict[str, list[Path]] = {}
    for scen, trs in by_scen.items():
        p1 = fig_dir / f"{_slug(scen)}_trajectories.png"
        p2 = fig_dir / f"{_slug(scen)}_histories.png"
        if trs[0]["kind"] == "multirotor":
            from .compare.multirotor import multirotor_figures

            multirotor_figures(trs, p1, p2)
        elif trs[0]["kind"] == "ds":
            _ds_trajectory_figure(trs, p1)
            _history_figure(trs, p2)
        elif trs[0].get("dim") == 3:
            _uav_3d_trajectory_figure(trs, p1)
            _history_figure(trs, p2)
        else:
            _uav_trajectory_figure(trs, p1)
            _history_figure(trs, p2)
        out[scen] = [p1, p2]
    return out


# -- documents ------------------------------------------------------------------------------
_CSS = """
body{font-family:system-ui,sans-serif;max-width:1200px;margin:2em auto;padding:0 1em;color:#222}
table{border-collapse:collapse;margin:1em 0;font-size:13px}
th,td{border:1px solid #ccc;padding:3px 7px;text-align:right}
th{background:#f0f0f0} td:first-child,td:nth-child(2){text-align:left}
td.best{background:#d8f5d0;font-weight:bold}
pre{background:#f6f6f6;padding:0.8em;overflow-x:auto}
img{max-width:100%;border:1px solid #eee}
"""


def _embed(path: Path) -> str:
    data = base64.b64encode(path.read_bytes()).decode("ascii")
    return f'<img alt="{html.escape(path.stem)}" src="data:image/png;base64,{data}">'


def _documents(
    out: Path,
    title: str,
    intro: str,
    sections: Sequence[tuple[str, str, str]],
    figures: Mapping[str, Sequence[Path]],
    meta: Mapping[str, Any],
    stem: str,
    note: str | None,
) -> tuple[Path, Path]:
    """Assemble Markdown and HTML from (heading, markdown body, html body) sections."""
    md = [f"# {title}", "", intro, ""]
    hb = [f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{html.escape(title)}</title>",
          f"<style>{_CSS}</style></head><body>", f"<h1>{html.escape(title)}</h1>",
          f"<p>{html.escape(intro)}</p>"]
    if note:
        md += [f"> {note}", ""]
        hb.append(f"<p><em>{html.escape(note)}</em></p>")
    for heading, mbody, hbody in sections:
        md += [f"## {heading}", "", mbody, ""]
        hb += [f"<h2>{html.escape(heading)}</h2>", hbody]
    if figures:
        md += ["## Figures", ""]
        hb.append("<h2>Figures</h2>")
        for scen, paths in figures.items():
            md += [f"### {scen}", ""]
            hb.append(f"<h3>{html.escape(scen)}</h3>")
            for p in paths:
                md += [f"![{p.stem}]({p.relative_to(out).as_posix()})", ""]
                hb.append(_embed(p))
    md += ["## How this was run", "", _how_md(meta), ""]
    hb += ["<h2>How this was run</h2>",
           "<pre>" + html.escape(_how_md(meta).strip("`").replace("text\n", "", 1)) + "</pre>",
           "</body></html>"]
    md_path = out / f"{stem}.md"
    html_path = out / f"{stem}.html"
    md_path.write_text("\n".join(md), encoding="utf-8")
    html_path.write_text("\n".join(hb), encoding="utf-8")
    return md_path, html_path


def write_report(
    rows: Sequence[Mapping[str, Any]],
    traces: Sequence[Mapping[str, Any]],
    out: str | Path,
    meta: Mapping[str, Any],
    figures: bool = True,
) -> dict[str, Any]:
    """Write ``report.md``, ``report.html`` and ``figures/`` for a comparison.

    Parameters
    ----------
    rows
        Tidy result rows (one per method × scenario × seed).
    traces
        Traces returned with the rows of seed 0 (for the figures).
    out
        Output directory.
    meta
        The "how this was run" information (:func:`run_info` plus seeds, workers, ...).
    figures
        Draw figures (needs matplotlib; skipped with a note when it is missing).

    Returns
    -------
    dict
        ``{"markdown": path, "html": path, "figures": {scenario: [paths]}, "note": str|None}``.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    note = None
    figs: dict[str, list[Path]] = {}
    if figures and traces:
        if plotting_available():
            figs = make_figures(traces, out / "figures")
        else:
            note = PLOT_HINT
    sections = []
    for kind, cols, heading in (
        ("ds", DS_SUMMARY, "Dynamical-system scenarios"),
        ("uav", UAV_SUMMARY, "UAV guidance scenarios"),
        ("multirotor", _summary_columns("multirotor"), "Multirotor scenarios (rotorpy)"),
    ):
        sub = [r for r in rows if r.get("kind") == kind]
        if sub:
            summary = summarize(sub, cols)
            sections.append((heading, _md_table(summary, cols), _html_table(summary, cols)))
    if rows:
        timing = summarize(rows, TIMING)
        sections.append(
            ("Compute time per call", _md_table(timing, TIMING), _html_table(timing, TIMING))
        )
    errors = [r for r in rows if str(r.get("status", "ok")) != "ok"]
    if errors:
        body = "\n".join(
            f"* {r['scenario']} / {r['method']} / seed {r['seed']}: {r['status']}" for r in errors
        )
        sections.append(("Errors", body, "<ul>" + "".join(
            f"<li>{html.escape(str(r['scenario']))} / {html.escape(str(r['method']))} / seed "
            f"{r['seed']}: {html.escape(str(r['status']))}</li>" for r in errors) + "</ul>"))
    intro = (
        "Every method on every scenario with the same integrator and step; one row per "
        "method × scenario × seed in results.csv / results.json. Bold (highlighted): best "
        "value of a metric within its scenario. Clearance: distance to the surface for "
        "circles/spheres [state units, m], barrier value h for other shapes. DS scenarios "
        "named after the paper's figures are set up in their spirit (the paper's tables "
        "are lost)."
    )
    md_path, html_path = _documents(
        out, "edsm_qp comparison", intro, sections, figs, meta, "report", note
    )
    return {"markdown": md_path, "html": html_path, "figures": figs, "note": note}


#: Metrics whose least value a one-parameter sweep plot marks (lower is better).
_SWEEP_MARK_LEAST = frozenset({"effort", "intercept_time"})


def _sweep_figure(
    rows: Sequence[Mapping[str, Any]], params: Sequence[str], metrics: Sequence[str], path: Path
) -> None:
    plt = _plt()
    fig, axes = plt.subplots(1, len(metrics), figsize=(4.2 * len(metrics), 3.6), squeeze=False)
    ok = [r for r in rows if r.get("status") == "ok"]

    def mean_at(key: str, point: tuple[float, ...]) -> float:
        vals = [
            float(r[key]) for r in ok
            if r.get(key) is not None and tuple(r["params"][p] for p in params) == point
        ]
        return float(np.mean(vals)) if vals else float("nan")

    axes_values = [sorted({float(r["params"][p]) for r in ok}) for p in params]
    labels = {k: lab for k, lab, _ in (*DS_SUMMARY, *UAV_SUMMARY)}
    for ax, key in zip(axes[0], metrics, strict=False):
        if len(params) == 1:
            xs = axes_values[0]
            vals = np.array([mean_at(key, (x,)) for x in xs])
            ax.plot(xs, vals, "o-")
            if key in _SWEEP_MARK_LEAST and np.isfinite(vals).any():
                j = int(np.nanargmin(vals))
                ax.plot(xs[j], vals[j], "*", ms=14, color="C3",
                        label=f"least at {params[0]} = {xs[j]:g}")
                ax.legend(fontsize=8, loc="best")
            ax.set_xlabel(params[0])
        else:
            xs, ys = axes_values[0], axes_values[1]
            Z = np.array([[mean_at(key, (x, y)) for x in xs] for y in ys])
            im = ax.pcolormesh(xs, ys, Z, shading="nearest")
            fig.colorbar(im, ax=ax)
            ax.set_xlabel(params[0])
            ax.set_ylabel(params[1])
        ax.set_title(labels.get(key, key))
    fig.tight_layout()
    fig.savefig(path, dpi=90)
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
    metrics = (
        ["min_clearance", "effort", "intercept_time", "peak_overload_g"]
        if kind == "uav"
        else ["min_clearance", "effort", "path_length", "collisions"]
    )
    metrics = [m for m in metrics if any(r.get(m) is not None for r in rows)]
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
    cols = [(f"param_{p}", p, "mean") for p in params] + [(m, m, "mean") for m in metrics]
    header = [h for _, h, _ in cols] + ["seeds"]
    groups: dict[tuple[Any, ...], list[Mapping[str, Any]]] = {}
    for r in rows:
        groups.setdefault(tuple(r["params"].get(p) for p in params), []).append(r)
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    hrows = ["<table><tr>" + "".join(f"<th>{html.escape(h)}</th>" for h in header) + "</tr>"]
    for point, rs in groups.items():
        ok = [r for r in rs if r.get("status") == "ok"]
        vals = [_fmt(v) for v in point] + [
            _fmt(_agg([r.get(m) for r in ok], "mean")) for m in metrics
        ] + [str(len(rs))]
        lines.append("| " + " | ".join(vals) + " |")
        hrows.append("<tr>" + "".join(f"<td>{html.escape(v)}</td>" for v in vals) + "</tr>")
    hrows.append("</table>")
    intro = (
        f"Sweep of {', '.join(params)} for {rows[0]['method'] if rows else '?'} on "
        f"{rows[0]['scenario'] if rows else '?'}: mean over seeds per grid point."
    )
    md_path, html_path = _documents(
        out, "edsm_qp sweep", intro, [("Results", "\n".join(lines), "\n".join(hrows))], figs,
        meta, "sweep", note,
    )
    return {"markdown": md_path, "html": html_path, "figures": figs, "note": note}
