"""The machine-noise probes of the benchmarks (edsm_qp.bench.machine), on scripted clocks:
known stalls in, the same stalls out; the constant-work probe's calibration and percentiles."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from edsm_qp.bench.machine import clock_stalls, constant_work
from edsm_qp.errors import InputError


def scripted(times_ns):
    it = iter(times_ns)
    return lambda: next(it)


def test_clock_stalls_finds_the_scripted_gaps():
    # reads every 1 µs, with gaps of 50, 150 and 30 µs (one below a 40 µs threshold) inside
    # 1 ms, and reads beyond the end
    t, times = 0, [0]
    gaps = {100: 50_000, 300: 150_000, 500: 30_000}
    for k in range(1, 2000):
        t += gaps.get(k, 1_000)
        times.append(t)
    out = clock_stalls(seconds=1e-3, threshold_us=40.0, clock=scripted(times))
    assert out["size_us"]["max"] == pytest.approx(150.0)
    assert out["size_us"]["p50"] == pytest.approx(100.0)  # median of 50 and 150
    assert out["per_second"] == pytest.approx(2 / out["seconds"])
    # the stalls start at the reads before them: 99 µs and 99 + 50 + 199 µs
    assert out["interval_ms_p50"] == pytest.approx(0.249)
    assert out["lost_fraction"] == pytest.approx(200e3 / (out["seconds"] * 1e9))
    assert out["seconds"] >= 1e-3


def test_clock_stalls_without_stalls():
    out = clock_stalls(seconds=1e-4, threshold_us=20.0,
                       clock=scripted(itertools.count(0, 500)))
    assert out["per_second"] == 0.0 and out["size_us"] == {} and out["interval_ms_p50"] is None
    assert out["lost_fraction"] == 0.0


def test_constant_work_percentiles_of_the_timed_calls():
    # a clock that advances 10 µs per read: every timed call (two reads) takes 10 µs, except
    # that the reads of the last of 1000 calls are 1 ms apart
    reads = itertools.count(0, 10_000)
    calls = 1000
    n_reads = {"k": 0}
    calib = 3 * 21 * 2  # reads of the calibration

    def clock():
        n_reads["k"] += 1
        v = next(reads)
        return v + (1_000_000 if n_reads["k"] == calib + 2 * calls else 0)

    out = constant_work(10.0, calls, clock=clock)
    q = out["latency_us"]
    assert q["p50"] == pytest.approx(10.0) and q["p99"] == pytest.approx(10.0)
    assert q["max"] == pytest.approx(1010.0)
    assert out["calls"] == calls
    assert out["p99.9_over_p50"] == pytest.approx(q["p99.9"] / 10.0)


def test_constant_work_calibrates_the_loop_length():
    # real clock: the loop length scales with the asked median (timing only through a ratio
    # of loop lengths, which is a count, with a wide margin)
    short = constant_work(20.0, 5)["loop_length"]
    long = constant_work(200.0, 5)["loop_length"]
    assert 3.0 < long / short < 30.0


@pytest.mark.parametrize("median, calls",
                         [(0.0, 10), (-1.0, 10), (np.nan, 10), (np.inf, 10), (10.0, 0)])
def test_constant_work_rejects_bad_arguments(median, calls):
    with pytest.raises(InputError, match="median_us > 0"):
        constant_work(median, calls)


def test_the_qp_bench_table_prints_the_fuzz_percentiles_and_the_machine_floor():
    from edsm_qp.bench import format_results
    from edsm_qp.bench.qp import fuzz_summary

    q = {"p50": 60.0, "p99": 250.0, "p99.9": 330.0, "max": 600.0, "p99.9_over_p50": 5.5}
    fuzz = {
        "calls": 20000,
        "default": {"lt8_obstacles": {"iterations": {**q, "p50": 50.0}, "latency_us": q,
                                      "latency_min_of_3_us": {**q, "p99.9": 210.0,
                                                              "p99.9_over_p50": 3.5}}},
        "machine_noise": {
            "clock_stalls": {"per_second": 300.0, "threshold_us": 20.0,
                             "size_us": {"p50": 30.0, "p90": 150.0, "max": 900.0}},
            "constant_work": {"lt8_obstacles": {"latency_us": {**q, "p99.9": 180.0},
                                                "p99.9_over_p50": 3.0}},
        },
    }
    text = format_results({"fuzz": fuzz, "fuzz_summary": fuzz_summary(fuzz)})
    lines = text.splitlines()
    assert max(map(len, lines)) <= 100
    assert "20000 seeded calls" in text
    joined = " ".join(line.strip() for line in lines)
    assert "default.lt8_obstacles.latency_us: p50 60 / p99 250 / p99.9 330 / max 600 " \
           "(p99.9/p50 5.50)" in joined
    assert "latency_min_of_3_us: p50 60 / p99 250 / p99.9 210 / max 600 (p99.9/p50 3.50)" \
        in joined
    assert "noise.clock_stalls: 300 per s over 20 us, p50 30 / p90 150 / max 900 us" in joined
    assert "(p99.9/p50 3.00: fixed work, no tail of its own)" in joined
