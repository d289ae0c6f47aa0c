"""How quiet the benchmark machine is: two probes that time no library code.

A latency tail target such as "p99.9 ≤ 5× median" is a property of the code only on a quiet
machine.  On a shared or virtual machine the thread is now and then stopped or slowed for tens
to hundreds of microseconds (the host, interrupts, another tenant), and any call that overlaps
such a stall is slow however little work it did.  These probes measure that, so the
benchmark's tail figures can be read against the machine's own floor:

* :func:`clock_stalls` — a busy loop reads the clock and records every gap longer than a
  threshold: the stalls a call can run into (how often, how long);
* :func:`constant_work` — the same fixed piece of pure-Python work timed again and again: its
  p99.9 ÷ p50 is the tail ratio the machine alone gives a workload with no tail of its own, at
  a chosen median.

Both take the clock as an argument (tests pass a scripted one).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np

from edsm_qp.errors import InputError

__all__ = ["clock_stalls", "constant_work"]

Clock = Callable[[], int]  # nanoseconds, monotonic


def percentiles(a: Any) -> dict[str, float]:
    """``p50, p90, p99, p99.9, max`` of the values ``a`` (empty dict for no values); the
    benchmarks' percentile summary."""
    a = np.asarray(a, dtype=float)
    if a.size == 0:
        return {}
    p50, p90, p99, p999 = np.percentile(a, [50, 90, 99, 99.9])
    return {"p50": float(p50), "p90": float(p90), "p99": float(p99), "p99.9": float(p999),
            "max": float(a.max())}


def clock_stalls(
    seconds: float = 2.0, threshold_us: float = 20.0, clock: Clock = time.perf_counter_ns
) -> dict[str, Any]:
    """Read ``clock`` in a busy loop for ``seconds``; every gap between two consecutive reads
    longer than ``threshold_us`` is a stall.

    Returns
    -------
    dict
        ``per_second`` (stalls per second of the probe), ``size_us`` (p50 / p90 / p99 / p99.9
        / max of the stall lengths, µs; empty without stalls), ``interval_ms_p50`` (median time
        between the starts of consecutive stalls, ms; None with fewer than two),
        ``lost_fraction`` (share of the probe's time spent in stalls), ``seconds``,
        ``threshold_us``.
    """
    limit = int(threshold_us * 1e3)
    start = last = clock()
    end = start + int(seconds * 1e9)
    gaps: list[int] = []
    at: list[int] = []
    while last < end:
        now = clock()
        if now - last > limit:
            gaps.append(now - last)
            at.append(last)
        last = now
    span = max(last - start, 1)
    g = np.asarray(gaps, dtype=float) / 1e3
    return {
        "seconds": span / 1e9,
        "threshold_us": float(threshold_us),
        "per_second": len(gaps) / (span / 1e9),
        "size_us": percentiles(g),
        "interval_ms_p50": float(np.median(np.diff(at))) / 1e6 if len(at) > 1 else None,
        "lost_fraction": float(g.sum() * 1e3 / span),
    }


def _work(n: int) -> int:
    s = 0
    for i in range(n):
        s += i
    return s


def constant_work(
    median_us: float, calls: int, clock: Clock = time.perf_counter_ns
) -> dict[str, Any]:
    """Time ``calls`` runs of one fixed piece of work whose median takes about ``median_us``.

    The work (a pure-Python loop of a calibrated length) is the same every time, so whatever
    spread its times show comes from the machine.

    Raises
    ------
    InputError
        ``median_us`` not finite and positive, or ``calls < 1``.

    Returns
    -------
    dict
        ``latency_us`` (p50 / p90 / p99 / p99.9 / max), ``p99.9_over_p50`` (the machine's tail
        ratio at this median), ``loop_length``, ``calls``.
    """
    if not median_us > 0 or not np.isfinite(median_us) or calls < 1:
        raise InputError(f"constant_work needs a finite median_us > 0 [us] and calls >= 1, "
                         f"got median_us={median_us!r}, calls={calls!r}")
    n = 256
    for _ in range(3):  # calibrate the loop length on medians of short runs
        t = np.empty(21)
        for k in range(t.size):
            t0 = clock()
            _work(n)
            t[k] = clock() - t0
        n = max(1, int(n * median_us * 1e3 / max(float(np.median(t)), 1.0)))
    lat = np.empty(calls)
    for k in range(calls):
        t0 = clock()
        _work(n)
        lat[k] = (clock() - t0) / 1e3
    q = percentiles(lat)
    return {"latency_us": q, "p99.9_over_p50": q["p99.9"] / q["p50"] if q["p50"] > 0 else None,
            "loop_length": n, "calls": int(calls)}
