"""The figure data a comparison keeps and draws: seed 0 and the worst seed per (scenario,
method), never more; the worst seed's figure names its seed; equal scales in every 3-D panel
and every top / side view; DS "converged" only without a collision."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from edsm_qp.compare.figure_data import FigureKeeper, keep_figure_traces, worst_key
from edsm_qp.compare.runner import Task, run_task
from edsm_qp.compare.scenarios import ds_scenario_from_dict
from edsm_qp.report.tables import summarize, table_columns

SEED = 445124  # zlib.crc32(b"report") % 10**6: this branch's seed base


def _row(seed: int, method: str = "edsm", **kw: Any) -> dict[str, Any]:
    return {"scenario": "s", "method": method, "seed": seed, "status": "ok", "collisions": 0,
            "min_clearance": 0.5, **kw}


def test_the_keeper_holds_seed_0_and_the_worst_seed_never_more() -> None:
    k = FigureKeeper()
    rows = [_row(0), _row(1, collisions=2, min_clearance=-0.2), _row(2, min_clearance=0.01),
            _row(3, collisions=1, min_clearance=-0.9), _row(4, min_clearance=-1e-4),
            _row(0, "dsm"), _row(1, "dsm")]
    dropped_all: list[int] = []
    for i, r in enumerate(rows):
        dropped_all += k.add(i, r, {"scenario": "s", "method": r["method"], "i": i})
        for meth in ("edsm", "dsm"):
            assert sum(t["method"] == meth for t in k.traces.values()) <= 2
    # seed 1: the most collided trajectories; dsm: seed 0 is its own worst (ties: lower seed)
    assert sorted(k.traces) == [0, 1, 5]
    assert [(t["seed"], t["role"]) for t in k.ordered()] == [
        (0, "first"), (1, "worst"), (0, "first, worst")]
    assert sorted(dropped_all) == [2, 3, 4, 6]
    # a run that stopped is worse than a collision; an error row (no trace) changes nothing
    assert worst_key(_row(5, status="stopped: diverged")) > worst_key(rows[1])
    assert k.add(9, _row(9, status="error: boom"), None) == []


def _circle_scene(y0: float) -> Any:
    """ẋ = -x from (-5, y0) past a circle at (-2.5, 0): through it for small |y0|."""
    return ds_scenario_from_dict({
        "name": "circle", "dim": 2, "t_final": 6.0, "dt": 0.02, "x0": [[-5.0, y0]],
        "system": {"type": "linear", "A": [[-1.0, 0.0], [0.0, -1.0]], "x_star": [0.0, 0.0]},
        "obstacles": [{"type": "sphere", "center": [-2.5, 0.0], "radius": 0.5}],
        "modulation": {"scaling": "power", "rho": 1.0}})


@pytest.fixture(scope="module")
def seeded_runs() -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """'nominal' on two seeds of one scenario: seed 0 misses the circle, seed 1 goes through
    it (two scenes under one name, as a random field's seeds are); 'edsm' avoids it."""
    rows, traces = [], []
    for seed, y0 in ((0, 1.5), (1, 0.2)):
        for method in ("nominal", "edsm"):
            scen = replace(_circle_scene(y0), name="circle")
            row, trace = run_task(Task(len(rows), method, scen, seed, (), True))
            row["seed"] = seed
            assert trace is not None
            rows.append(row)
            traces.append({**trace, "seed": seed})
    return rows, traces


def test_converged_needs_the_goal_without_a_collision(
        seeded_runs: tuple[list[dict[str, Any]], list[dict[str, Any]]]) -> None:
    rows, _ = seeded_runs
    hit = next(r for r in rows if r["method"] == "nominal" and r["seed"] == 1)
    assert hit["collisions"] == 1 and hit["reached"] == 1.0 and hit["converged"] == 0.0
    safe = next(r for r in rows if r["method"] == "edsm" and r["seed"] == 1)
    assert safe["collisions"] == 0 and safe["converged"] == 1.0 == safe["reached"]
    # the per-scenario table shows 'reached' beside 'converged' where they differ
    assert "reached" in [c[0] for c in table_columns("ds", summarize(rows))]
    clean = [r for r in rows if r["method"] == "edsm"]
    assert "reached" not in [c[0] for c in table_columns("ds", summarize(clean))]


def test_the_worst_seed_is_drawn_and_its_figure_names_it(
        seeded_runs: tuple[list[dict[str, Any]], list[dict[str, Any]]], tmp_path: Path,
        monkeypatch: pytest.MonkeyPatch) -> None:
    from matplotlib.figure import Figure

    from edsm_qp.report import run_info, write_report

    rows, traces = seeded_runs
    kept = keep_figure_traces(rows, traces)
    # edsm passes closer to the circle from seed 1's start: its worst seed too
    assert [(t["method"], t["seed"], t["role"]) for t in kept] == [
        ("nominal", 0, "first"), ("edsm", 0, "first"), ("nominal", 1, "worst"),
        ("edsm", 1, "worst")]
    titles: dict[str, list[str]] = {}

    from matplotlib.image import imsave

    def record(fig: Figure, path: Any, **kw: Any) -> None:  # the titles, a tiny PNG
        texts = [ax.get_title() for ax in fig.axes] + [str(fig.get_suptitle())]
        texts += [t.get_text() for ax in fig.axes if ax.get_legend()
                  for t in ax.get_legend().get_texts()]
        titles[Path(path).name] = texts
        imsave(path, np.zeros((2, 2)))

    monkeypatch.setattr(Figure, "savefig", record)
    rep = write_report(rows, traces, tmp_path, run_info(["edsm-qp", "compare"]))
    worst = titles["circle_worst_seed1_trajectories.png"]
    assert "nominal (seed 1) (× collision)" in worst
    assert any("worst seed" in t for t in worst)
    assert "nominal (seed 1)" in titles["circle_worst_seed1_histories.png"]
    assert any("seed 0" in t for t in titles["circle_trajectories.png"])
    md = Path(rep["markdown"]).read_text("utf-8")
    assert "circle_worst_seed1_trajectories.png" in md
    assert "Seed 1 of circle: the methods whose worst run is this seed" in md


def _equal_scales(fig: Any) -> list[str]:
    """The panels of ``fig`` whose axes do not have equal scales (3-D: box vs limits; a top /
    side view: aspect 1)."""
    bad = []
    for ax in fig.axes:
        if hasattr(ax, "get_zlim"):
            spans = np.array([np.ptp(ax.get_xlim()), np.ptp(ax.get_ylim()),
                              np.ptp(ax.get_zlim())])
            box = np.asarray(ax.get_box_aspect(), dtype=float)
            if not np.allclose(box / box.max(), spans / spans.max(), rtol=1e-6):
                bad.append(f"3-D {ax.get_title()!r}: box {box} for spans {spans}")
        elif "view" in ax.get_title() and ax.get_aspect() != 1.0:
            bad.append(f"{ax.get_title()!r}: aspect {ax.get_aspect()}")
    return bad


def _ds3(method: str, seed: int, centre: list[float], rng: np.random.Generator) -> dict:
    T = 50
    x = np.cumsum(rng.normal(size=(T, 3)) * [1.0, 0.3, 0.05], axis=0)
    t = np.linspace(0.0, 5.0, T)
    return {"kind": "ds", "scenario": "r3", "method": method, "seed": seed, "dim": 3,
            "upper": [], "goal": [0.0, 0.0, 0.0], "limits": None,
            "obstacles": [{"type": "sphere", "center": centre, "radius": 0.8}],
            "trajectories": [{"t": t, "x": x, "clearance": np.full(T, 1.0), "t_u": t[:-1],
                              "u": np.ones(T - 1)}]}


def test_every_3d_panel_and_view_has_equal_scales(tmp_path: Path,
                                                  monkeypatch: pytest.MonkeyPatch) -> None:
    from matplotlib.figure import Figure

    from edsm_qp.report.figures_ds import ds_figures
    from edsm_qp.report.figures_fixedwing import fixedwing_figures
    from edsm_qp.report.figures_uav import uav_3d_trajectory_figure

    bad: dict[str, list[str]] = {}
    views: dict[str, int] = {}

    def record(fig: Figure, path: Any, **kw: Any) -> None:
        bad[Path(path).name] = _equal_scales(fig)
        views[Path(path).name] = sum(hasattr(a, "get_zlim") or "view" in a.get_title()
                                     for a in fig.axes)

    monkeypatch.setattr(Figure, "savefig", record)
    rng = np.random.default_rng(SEED + 100)
    shared = [_ds3(m, 0, [2.0, 0.0, 0.0], rng) for m in ("edsm", "dsm")]
    ds_figures(shared, tmp_path / "ds_shared.png", tmp_path / "h1.png")
    worst = [{**_ds3(m, s, [float(s), 1.0, 0.0], rng), "role": "worst"}
             for m, s in (("edsm", 3), ("dsm", 5))]
    ds_figures(worst, tmp_path / "ds_worst.png", tmp_path / "h2.png")
    T = 80
    t = np.linspace(0, 40, T)
    path = np.column_stack([t * 30.0, 50 * np.sin(t / 10), 1000 + 2.0 * t])  # a flat flight
    uav = {"kind": "uav", "scenario": "u3", "method": "pn", "t": t, "uav": path,
           "target": path[::-1] * [1, 1, 1.001], "obstacles_xy": np.repeat(
               path[None, T // 2:T // 2 + 1], T, axis=0).reshape(T, 1, 3) + [0, 40, 0],
           "radii": [20.0], "clearance": np.full(T, 5.0), "overload_g": np.ones(T), "dim": 3}
    uav_3d_trajectory_figure([uav], tmp_path / "uav3d.png")
    fw = {"kind": "fixedwing", "scenario": "fw", "method": "pn", "status": "intercepted",
          "t": t, "p": path, "target": path + [200.0, 0.0, 3.0],
          "obstacles": [{"position": list(path[T // 2] + [0, 60, 0]),
                         "velocity": [0.0, 0.0, 0.0], "radius": 30.0}],
          "clearance": np.full(T, 5.0), "load_factor": np.ones(T), "bank_deg": np.zeros(T),
          "n_limit": 4.0}
    fixedwing_figures([fw], tmp_path / "fw.png", tmp_path / "fw_h.png")
    assert {k: v for k, v in bad.items() if v} == {}
    # the 3-D figures have their 3-D panels and top / side views
    assert views["ds_shared.png"] == 4 and views["ds_worst.png"] == 6
    assert views["uav3d.png"] == 3 and views["fw.png"] == 3
