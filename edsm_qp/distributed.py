"""Running many independent tasks: dask.distributed when installed, sequentially otherwise.

Sweeps and Monte Carlo comparisons are embarrassingly parallel.  :func:`run_tasks` runs a list
of picklable tasks through

* an in-process :class:`dask.distributed.LocalCluster` (worker processes, one thread each),
  sized to the machine by default or to ``workers``;
* an existing cluster at ``scheduler`` (``"tcp://host:8786"``);
* or a plain loop (``workers=0``, or when dask is not installed — the ``distributed`` extra,
  ``pip install "edsm_qp[distributed]"``).

Results come back in task order whichever way they ran, and each task is deterministic (its
seed is part of the task), so the rows are the same.  ``on_result`` is called as each task
finishes (in completion order) — that is how results are written incrementally; a
``KeyboardInterrupt`` cancels what is left and propagates after the finished results were
delivered.

Worker processes are started with the ``spawn`` method, so a script that calls
:func:`run_tasks` (or :func:`edsm_qp.compare.run_comparison`) with workers must guard its entry
point with ``if __name__ == "__main__":`` (the ``edsm-qp`` command does).
"""

from __future__ import annotations

import contextlib
import logging
import os
import signal
import warnings
from collections.abc import Callable, Iterator, Sequence
from typing import Any, TypeVar

__all__ = ["dask_available", "default_workers", "run_tasks"]

T = TypeVar("T")
R = TypeVar("R")


def dask_available() -> bool:
    """True when ``dask.distributed`` can be imported."""
    try:
        import distributed  # noqa: F401
    except ImportError:
        return False
    return True


def default_workers() -> int:
    """Worker processes for a LocalCluster: the CPUs this process may use (at least 1)."""
    try:
        n = len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not on Linux
        n = os.cpu_count() or 1
    return max(1, n)


def _progress(total: int, enabled: bool, desc: str) -> Any:
    if not enabled:
        return None
    try:
        from tqdm import tqdm
    except ImportError:
        return None
    return tqdm(total=total, desc=desc, unit="run", leave=False, dynamic_ncols=True)


def run_tasks(
    fn: Callable[[T], R],
    tasks: Sequence[T],
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    on_result: Callable[[int, R], None] | None = None,
    progress: bool = False,
    desc: str = "runs",
    cost: Callable[[T], float] | None = None,
) -> tuple[list[R], str]:
    """Run ``fn`` on every task and return the results in task order.

    Parameters
    ----------
    fn
        A module-level (picklable) function of one task.
    tasks
        The tasks (picklable).
    workers
        Worker processes of a new LocalCluster; ``None`` = :func:`default_workers`; ``0`` =
        run sequentially in this process.  Ignored when ``scheduler`` is given.
    scheduler
        Address of an existing dask scheduler.
    on_result
        Called with ``(task_position, result)`` as each task finishes.
    progress
        Show a tqdm progress bar (if tqdm is installed).
    desc
        Progress-bar label.
    cost
        An estimate of a task's run time (any unit; only the order matters): on dask the
        tasks start in decreasing order of it (the longest first, so no long run comes last
        and leaves the other workers idle at the end); the results keep the task order.
        Default: the task order.  The sequential loop always runs in task order.

    Returns
    -------
    results, mode
        Results in task order, and how they were run: ``"sequential"``,
        ``"local-cluster:<N>"`` or ``"scheduler:<address>"``.

    Raises
    ------
    InputError
        ``workers < 0``, or a scheduler given but dask is not installed.
    """
    from .errors import InputError

    if workers is not None and workers < 0:
        raise InputError(f"workers must be >= 0 (0 = sequential), got {workers}")
    use_dask = scheduler is not None or workers != 0
    if use_dask and not dask_available():
        if scheduler is not None:
            raise InputError(
                f"--scheduler {scheduler!r} needs dask.distributed: "
                'pip install "edsm_qp[distributed]"'
            )
        use_dask = False
    if not tasks:
        return [], "sequential"
    if not use_dask or (scheduler is None and len(tasks) == 1):
        return _run_sequential(fn, tasks, on_result, progress, desc), "sequential"
    return _run_dask(fn, tasks, workers, scheduler, on_result, progress, desc, cost)


def _run_sequential(
    fn: Callable[[T], R],
    tasks: Sequence[T],
    on_result: Callable[[int, R], None] | None,
    progress: bool,
    desc: str,
) -> list[R]:
    bar = _progress(len(tasks), progress, desc)
    out: list[R] = []
    try:
        for i, task in enumerate(tasks):
            r = fn(task)
            out.append(r)
            if on_result is not None:
                on_result(i, r)
            if bar is not None:
                bar.update(1)
    finally:
        if bar is not None:
            bar.close()
    return out


def _run_dask(
    fn: Callable[[T], R],
    tasks: Sequence[T],
    workers: int | None,
    scheduler: str | None,
    on_result: Callable[[int, R], None] | None,
    progress: bool,
    desc: str,
    cost: Callable[[T], float] | None = None,
) -> tuple[list[R], str]:
    from distributed import Client, LocalCluster, as_completed

    cluster = None
    if scheduler is not None:
        try:
            client = Client(scheduler, timeout="10s")
        except (OSError, TimeoutError, ValueError) as exc:
            from .errors import InputError

            raise InputError(
                f"cannot reach the dask scheduler {scheduler!r}: {type(exc).__name__}: {exc}"
            ) from None
        mode = f"scheduler:{scheduler}"
    else:
        n = min(workers or default_workers(), len(tasks))
        with _workers_ignore_sigint(), _quiet_start():
            cluster = LocalCluster(
                n_workers=n,
                threads_per_worker=1,
                processes=True,
                dashboard_address=None,
                silence_logs=logging.CRITICAL,
            )
            client = Client(cluster)
        mode = f"local-cluster:{n}"
    bar = _progress(len(tasks), progress, desc)
    results: dict[int, R] = {}
    futures = []
    try:
        order = _start_order(tasks, cost)
        # one future per task; a higher priority starts first (dask runs the highest first)
        futures = [client.submit(fn, tasks[i], pure=False, priority=len(order) - rank)
                   for rank, i in enumerate(order)]
        position = {f.key: i for f, i in zip(futures, order, strict=True)}
        for fut in as_completed(futures):
            i = position[fut.key]
            r = fut.result()
            fut.release()  # the result is here: a worker lost later need not recompute it
            results[i] = r
            if on_result is not None:
                on_result(i, r)
            if bar is not None:
                bar.update(1)
    except KeyboardInterrupt:
        # a second Ctrl-C while shutting down would print dask's tracebacks: ignore it
        previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
        try:
            with _quiet_start():
                for f in futures:
                    if not f.done():
                        f.cancel()
                _close(client, cluster)
        finally:
            signal.signal(signal.SIGINT, previous)
        raise
    finally:
        if bar is not None:
            bar.close()
    _close(client, cluster)
    return [results[i] for i in range(len(tasks))], mode


def _start_order(tasks: Sequence[T], cost: Callable[[T], float] | None) -> list[int]:
    """Task positions in the order they start: decreasing ``cost`` (ties: task order)."""
    if cost is None:
        return list(range(len(tasks)))
    est = [float(cost(t)) for t in tasks]
    return sorted(range(len(tasks)), key=lambda i: (-est[i], i))


def _close(client: Any, cluster: Any) -> None:
    """Close the client and the cluster (idempotent), without dask's shutdown chatter."""
    with _quiet_start():
        try:
            client.close()
        finally:
            if cluster is not None:
                cluster.close()


@contextlib.contextmanager
def _workers_ignore_sigint() -> Iterator[None]:
    """Start worker processes with SIGINT ignored (inherited through spawn).

    Ctrl-C in a terminal reaches every process of the foreground group; the workers would
    each print a KeyboardInterrupt traceback.  Only this process reacts to it (it cancels the
    tasks and shuts the cluster down).
    """
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


@contextlib.contextmanager
def _quiet_start() -> Iterator[None]:
    """No dask warnings (e.g. "Port 8787 is already in use") or log lines on the terminal."""
    loggers = [logging.getLogger(n) for n in ("distributed", "tornado", "asyncio")]
    levels = [lg.level for lg in loggers]
    for lg in loggers:
        lg.setLevel(logging.CRITICAL + 1)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            yield
    finally:
        for lg, lv in zip(loggers, levels, strict=True):
            lg.setLevel(lv)
