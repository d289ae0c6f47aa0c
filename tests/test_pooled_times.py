"""The p95 / p99 of the pooled calls: per-call time histograms in the rows (results.json only),
percentiles exact to one bin against numpy on the concatenated samples, and the labelled
fallback for rows written before the histogram."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from edsm_qp.compare.metrics import (
    HIST_EDGES_S,
    HIST_KEY,
    HIST_RATIO,
    pooled_percentile,
    timing_histogram,
    timing_stats,
)
from edsm_qp.compare.results import ResultWriter, read_results, task_rows_equal
from edsm_qp.errors import InputError
from edsm_qp.report import format_table, method_verdicts, summarize
from edsm_qp.report.tables import pooled_times

SEED = 445124  # zlib.crc32(b"report") % 10**6: this branch's seed base


def _row(seconds: np.ndarray, seed: int, method: str = "edsm", **kw: Any) -> dict[str, Any]:
    row = {"kind": "ds", "scenario": "s", "method": method, "seed": seed, "params": {},
           "status": "ok", "n_traj": 1, "collisions": 0, "collision_free": 1.0,
           "min_clearance": 0.1, "calls": int(seconds.size), **timing_stats(seconds)}
    row.update(kw)
    return row


def _runs(seed: int) -> list[np.ndarray]:
    """Runs of different sizes and speeds, one with 4 ms clock stalls [s]."""
    rng = np.random.default_rng(seed)
    runs = [rng.lognormal(np.log(mu), 0.4, size=n)
            for mu, n in ((40e-6, 4000), (90e-6, 2500), (55e-6, 700))]
    runs[1][rng.choice(runs[1].size, 60, replace=False)] = 4e-3
    return runs


@pytest.mark.parametrize("k", range(4))
def test_pooled_p99_of_the_rows_is_numpys_within_one_bin(k: int) -> None:
    runs = _runs(SEED + k)
    rows = [_row(r, i) for i, r in enumerate(runs)]
    pooled = np.concatenate(runs) * 1e6
    s = summarize(rows)[0]
    v = method_verdicts(rows, "ds")[0]
    assert s["t_pooled"] and v["t_pooled"]
    for q, got in ((95, s["t_p95_us"]), (99, s["t_p99_us"]), (99, v["t_p99_us"])):
        want = float(np.percentile(pooled, q))
        # the value returned is the upper edge of its bin: numpy's percentile is in that bin
        # (or, when the two samples it interpolates straddle an edge, in the bin below)
        k_got = int(np.argmin(np.abs(HIST_EDGES_S * 1e6 - got))) - 1
        k_want = int(np.searchsorted(HIST_EDGES_S * 1e6, want, side="right")) - 1
        assert want <= got and k_got - k_want in (0, 1), (q, got, want)
        assert got <= want * HIST_RATIO ** 2
    # not the old aggregates: the median of per-run p99s and the largest per-run p99
    per_run = [r["t_p99_us"] for r in rows]
    assert abs(s["t_p99_us"] - float(np.median(per_run))) > HIST_RATIO * 1e-3
    assert s["t_p99_us"] < max(per_run)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.lists(st.floats(2e-7, 0.5), min_size=1, max_size=40), min_size=1,
                max_size=5), st.floats(0.0, 100.0))
def test_the_pooled_percentile_is_the_bin_holding_numpys_upper_sample(
        runs: list[list[float]], q: float) -> None:
    s = np.sort(np.concatenate([np.asarray(r) for r in runs]))
    got = pooled_percentile([timing_histogram(np.asarray(r)) for r in runs], q)
    upper = s[int(np.ceil(q / 100 * (s.size - 1) - 1e-9))] * 1e6
    assert got is not None
    assert got / HIST_RATIO * (1 - 1e-12) <= upper < got * (1 + 1e-12)
    assert float(np.percentile(s * 1e6, q)) <= got * (1 + 1e-12)  # an upper bound


def test_the_histogram_is_compact_and_counts_every_call() -> None:
    t = np.array([1e-9, 1e-7, 3e-5, 3e-5, 2.0])  # below and above the grid: its end bins
    h = timing_histogram(t)
    assert sum(h["counts"]) == t.size and h["start"] == 0
    assert len(h["counts"]) == HIST_EDGES_S.size - 1  # the last bin holds the 2 s call
    mid = timing_histogram(np.full(10, 3e-5))
    assert mid["counts"] == [10] and HIST_EDGES_S[mid["start"]] <= 3e-5 \
        < HIST_EDGES_S[mid["start"] + 1]
    assert timing_stats(np.zeros(0))[HIST_KEY] is None


def test_rows_without_a_histogram_fall_back_with_a_label(tmp_path: Path) -> None:
    runs = _runs(SEED + 10)
    old = [{k: v for k, v in _row(r, i).items() if k != HIST_KEY} for i, r in enumerate(runs)]
    p = pooled_times(old)
    assert not p["t_pooled"] and p["t_p99_us"] == max(r["t_p99_us"] for r in old)
    text = format_table(old)
    assert "≤ = the largest per-run p99" in text and "≤" in text.split("(* = best")[0]
    assert max(map(len, text.splitlines())) <= 100
    # an older results.json (no histogram) still loads; one with a broken histogram does not
    (tmp_path / "results.json").write_text(json.dumps({"meta": {}, "rows": old}), "utf-8")
    assert len(read_results(tmp_path)[1]) == 3
    bad = [{**old[0], HIST_KEY: {"start": 5, "counts": [1, -2]}}]
    (tmp_path / "results.json").write_text(json.dumps({"meta": {}, "rows": bad}), "utf-8")
    with pytest.raises(InputError, match="time histogram"):
        read_results(tmp_path)
    # a single run: its own percentiles, exact
    one = pooled_times([_row(runs[0], 0)])
    assert one["t_pooled"] and one["t_p99_us"] == pytest.approx(
        np.percentile(runs[0] * 1e6, 99))


def test_the_histogram_is_in_the_json_not_the_csv_and_is_timing(tmp_path: Path) -> None:
    runs = _runs(SEED + 20)
    w = ResultWriter(tmp_path)
    for i, r in enumerate(runs):
        w.add(i, _row(r, i))
    rows = w.finalize()
    assert HIST_KEY not in (tmp_path / "results.csv").read_text("utf-8").splitlines()[0]
    back = read_results(tmp_path)[1]
    assert back[0][HIST_KEY] == rows[0][HIST_KEY]
    other = [_row(r * 1.5, i) for i, r in enumerate(runs)]  # another machine: other times
    assert task_rows_equal(rows, [{**o, "t_median_us": r["t_median_us"]} | {
        k: r[k] for k in ("t_p95_us", "t_p99_us", "t_max_us")} for o, r in
        zip(other, rows, strict=True)])


def test_the_latency_figure_pools_the_histograms() -> None:
    from edsm_qp.report.figures_timing import pooled_counts

    runs = _runs(SEED + 30)
    rows = [_row(r, i) for i, r in enumerate(runs)]
    counts = pooled_counts(rows)
    assert counts is not None and int(counts.sum()) == sum(r.size for r in runs)
    assert pooled_counts([*rows, {**rows[0], HIST_KEY: None}]) is None  # an old row: per run
