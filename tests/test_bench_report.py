"""``bench.md``: every timed case in a table with a readable name, the area list, and the
machine, versions and commit in "How this was run" (on a fake result: nothing is timed)."""

from __future__ import annotations

from pathlib import Path

import pytest

from edsm_qp.bench import AREAS, list_areas, timed_cases, write_bench_report
from edsm_qp.cli import main


def _case(us: float) -> dict:
    return {"median_us": us, "p95_us": 2 * us, "p99_us": 3 * us, "max_us": 4 * us, "calls": 9}


FAKE = {
    "benchmark": "qp",
    "machine": {"cpu": "x"},
    "cbf_comparison": {"rows": [{"n_obstacles": n, "states": 600, "edsm_qp_exact": _case(n),
                                 "cvxpy_dpp": _case(100.0 * n)} for n in (1, 5, 20)]},
    "results": [{"name": f"{d}d-{k}obs", "n_obstacles": k, "dim": d,
                 "timing": {"edsm_qp": {"whole": _case(10.0 + k)},
                            "qpsolvers": {s: _case(50.0 + k) for s in
                                          ("clarabel", "daqp", "quadprog", "highs", "osqp")}}}
                for d in (2, 6) for k in range(1, 8)],
    "note": "fake",
}


def test_timed_cases_have_readable_names() -> None:
    names = [c[0] for c in timed_cases(FAKE)]
    assert len(names) == 3 * 2 + 14 * 6
    assert "cbf_comparison / n_obstacles=5 states=600 / edsm_qp_exact" in names
    assert "2d-3obs n_obstacles=3 dim=2 / qpsolvers / daqp" in names
    assert not any("rows[" in n or ".timing." in n for n in names)


def test_bench_md_has_every_case_and_how_it_was_run(tmp_path: Path) -> None:
    rep = write_bench_report({"qp": FAKE}, tmp_path, figures=False)
    md = Path(rep["markdown"]).read_text(encoding="utf-8")
    for name, *_ in timed_cases(FAKE):
        assert f"| {name} |" in md, name
    assert "more values" not in md and "in the JSON file" not in md
    how = md.split("## How this was run", 1)[1]
    for key in ("cpu:", "commit:", "versions:", "numpy", "mode: full", "command:"):
        assert key in how, key
    assert "| note | fake |" in md  # the other values are there too


def test_bench_list(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bench", "--list"]) == 0
    out = capsys.readouterr().out
    assert [line.split()[0] for line in out.splitlines() if not line.startswith(" ")] == \
        list(AREAS)
    assert max(len(line) for line in out.splitlines()) <= 100
    assert all(what for _, what, _ in list_areas())
