"""A real dask cluster on 127.0.0.1: ``dask scheduler`` and two ``dask worker`` processes.

``--scheduler ADDRESS`` gives the rows of a sequential run, and a worker killed (SIGKILL)
mid-sweep loses no row and duplicates none: the scheduler reruns the lost worker's tasks on
the worker that is left.  The cluster is started once per module (bounded waits, stopped in
the fixture's teardown), on port 0 (the scheduler picks a free port and writes its address
to a scheduler file in a temporary directory), so parallel test processes never collide.
"""

from __future__ import annotations

import csv
import json
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import pytest

from edsm_qp.compare import builtin_ds_scenarios, run_task, sweep_tasks, task_rows_equal
from edsm_qp.distributed import dask_available, run_tasks

pytestmark = pytest.mark.skipif(
    not dask_available() or shutil.which("dask") is None,
    reason="dask.distributed (and its `dask` command) not installed: "
    'pip install "edsm_qp[distributed]"',
)

ROOT = Path(__file__).resolve().parents[1]
DASK = shutil.which("dask") or "dask"
START_TIMEOUT = 60.0  # [s] the scheduler up and both workers connected
SWEEP_TIMEOUT = 120.0  # [s] the killed-worker sweep (about 15 s)

# random-2d, shortened to 1.5 s (about 0.1 s a run): seeds change the field
SWEEP_TOML = (ROOT / "edsm_qp" / "scenarios" / "random-2d.toml").read_text(encoding="utf-8")
SWEEP_TOML = SWEEP_TOML.replace('name = "random-2d"', 'name = "random-2d-short"')
SWEEP_TOML = SWEEP_TOML.replace("t_final = 12.0", "t_final = 1.5").replace(
    "dt = 0.02 ", "dt = 0.05 ")


def _env() -> dict[str, str]:
    """The workers unpickle edsm_qp's functions: they must import this checkout."""
    path = os.environ.get("PYTHONPATH", "")
    return dict(os.environ, PYTHONPATH=str(ROOT) + (os.pathsep + path if path else ""))


def _stop(proc: subprocess.Popen[bytes], sig: int = signal.SIGTERM) -> None:
    """Stop a process and its children (its own session): ``sig``, then SIGKILL."""
    if proc.poll() is None:
        try:
            os.killpg(proc.pid, sig)
            proc.wait(timeout=10)
        except (ProcessLookupError, subprocess.TimeoutExpired):
            pass
    if proc.poll() is None:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        proc.wait(timeout=10)


@dataclass
class Cluster:
    """A scheduler and its workers, each a subprocess in its own session."""

    tmp: Path
    address: str = ""
    scheduler: subprocess.Popen[bytes] | None = None
    workers: list[subprocess.Popen[bytes]] = field(default_factory=list)

    def _spawn(self, *args: str, log: str) -> subprocess.Popen[bytes]:
        with (self.tmp / log).open("wb") as fh:
            return subprocess.Popen(
                [DASK, *args], stdout=fh, stderr=subprocess.STDOUT, cwd=self.tmp, env=_env(),
                start_new_session=True,
            )

    def start(self, n_workers: int) -> None:
        sched_file = self.tmp / "scheduler.json"
        self.scheduler = self._spawn(
            "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
            "--scheduler-file", str(sched_file), "--idle-timeout", "600s", log="scheduler.log",
        )
        deadline = time.monotonic() + START_TIMEOUT
        while not self.address:
            if self.scheduler.poll() is not None or time.monotonic() > deadline:
                pytest.fail(f"dask scheduler did not start:\n{self.log('scheduler.log')}")
            try:
                self.address = json.loads(sched_file.read_text(encoding="utf-8"))["address"]
            except (OSError, ValueError, KeyError):
                time.sleep(0.1)
        assert self.address.startswith("tcp://127.0.0.1:"), self.address
        for _ in range(n_workers):
            self.add_worker()
        self.wait_for(n_workers, deadline)

    def add_worker(self) -> None:
        k = len(self.workers)
        self.workers.append(self._spawn(
            "worker", self.address, "--host", "127.0.0.1", "--nthreads", "1", "--nworkers", "1",
            "--no-dashboard", "--name", f"w{k}", "--local-directory", str(self.tmp / f"w{k}"),
            "--death-timeout", "60s", log=f"worker{k}.log",
        ))

    def alive(self) -> list[int]:
        return [k for k, p in enumerate(self.workers) if p.poll() is None]

    def names(self) -> dict[str, str]:
        """Worker name -> address, as the scheduler sees them."""
        from distributed import Client

        with Client(self.address, timeout="10s") as client:
            info = client.scheduler_info(n_workers=-1)["workers"]
        return {str(w["name"]): addr for addr, w in info.items()}

    def processing(self) -> dict[str, int]:
        """Worker name -> tasks it is processing."""
        from distributed import Client

        with Client(self.address, timeout="10s") as client:
            info = client.scheduler_info(n_workers=-1)["workers"]
            busy = client.processing()
        return {str(w["name"]): len(busy.get(addr, ())) for addr, w in info.items()}

    def wait_for(self, n: int, deadline: float) -> None:
        """Until the scheduler reports ``n`` workers (bounded by ``deadline``)."""
        while True:
            try:
                names = self.names()
                if len(names) == n:
                    return
            except OSError:
                pass
            if time.monotonic() > deadline:
                logs = "\n".join(self.log(f"worker{k}.log") for k in range(len(self.workers)))
                pytest.fail(f"{len(self.alive())} worker processes, scheduler did not report "
                            f"{n} workers within {START_TIMEOUT} s:\n{logs}")
            time.sleep(0.2)

    def kill_worker(self, k: int) -> None:
        """SIGKILL worker ``k`` (its nanny and its worker process, no clean shutdown)."""
        _stop(self.workers[k], signal.SIGKILL)

    def log(self, name: str) -> str:
        try:
            return (self.tmp / name).read_text(encoding="utf-8", errors="replace")[-3000:]
        except OSError:
            return ""

    def stop(self) -> None:
        for p in self.workers:
            _stop(p)
        if self.scheduler is not None:
            _stop(self.scheduler)


@pytest.fixture(scope="module")
def cluster(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Cluster]:
    c = Cluster(tmp_path_factory.mktemp("dask"))
    try:
        c.start(2)
        yield c
    finally:
        c.stop()


@pytest.fixture
def two_workers(cluster: Cluster) -> Cluster:
    """The cluster with two live workers (a test that killed one gets a new one)."""
    while len(cluster.alive()) < 2:
        cluster.add_worker()
    cluster.wait_for(2, time.monotonic() + START_TIMEOUT)
    return cluster


def _sweep(out: Path, scen: Path, *run: str) -> list[dict[str, Any]]:
    res = subprocess.run(
        [sys.executable, "-m", "edsm_qp.cli", "sweep", "--scenario", str(scen),
         "--method", "edsm", "--param", "rho=0.5:2:8", "--seeds", "3", "--no-figures",
         "--quiet", "--no-progress", "--out", str(out), *run],
        capture_output=True, text=True, timeout=120, cwd=ROOT, env=_env(),
    )
    assert res.returncode == 0, res.stderr
    with (out / "sweep.csv").open(encoding="utf-8") as fh:
        assert len(list(csv.DictReader(fh))) == 24
    data = json.loads((out / "sweep.json").read_text(encoding="utf-8"))
    assert data["meta"]["execution"].startswith(
        "scheduler:" if "--scheduler" in run else "sequential"), data["meta"]["execution"]
    return list(data["rows"])


def test_sweep_on_a_scheduler_gives_the_sequential_rows(
    two_workers: Cluster, tmp_path: Path
) -> None:
    scen = tmp_path / "random-2d-short.toml"
    scen.write_text(SWEEP_TOML, encoding="utf-8")
    seq = _sweep(tmp_path / "seq", scen, "--workers", "0")
    dist = _sweep(tmp_path / "dist", scen, "--scheduler", two_workers.address)
    assert all(r["status"] == "ok" for r in seq)
    points = [(r["params"]["rho"], r["seed"]) for r in dist]
    assert len(set(points)) == 24  # 8 values x 3 seeds, each once
    assert len({r["min_clearance"] for r in seq}) > 3  # the grid and the seeds change the runs
    assert task_rows_equal(seq, dist)


def test_a_worker_killed_mid_sweep_loses_no_row(two_workers: Cluster) -> None:
    scen = replace(builtin_ds_scenarios()["random-2d"], t_final=4.0, dt=0.02)  # ~0.6 s a run
    tasks = sweep_tasks(scen, "edsm", {"rho": [0.7, 1.0, 1.4, 2.0]}, seeds=4)
    victim = "w0" if "w0" in two_workers.names() else sorted(two_workers.names())[0]
    k_victim = int(victim[1:])
    delivered: list[int] = []
    killed: dict[str, int] = {}

    def on_result(i: int, result: object) -> None:
        delivered.append(i)
        if len(delivered) == 3 and not killed:  # both workers busy, most tasks still to run
            killed["in_flight"] = two_workers.processing().get(victim, 0)
            two_workers.kill_worker(k_victim)
            killed["at"] = len(delivered)

    got: dict[str, Any] = {}

    def sweep() -> None:
        try:
            got["out"] = run_tasks(run_task, tasks, scheduler=two_workers.address,
                                   on_result=on_result)
        except BaseException as exc:  # re-raised below, in the test's thread
            got["error"] = exc

    t0 = time.monotonic()
    runner = threading.Thread(target=sweep, daemon=True)  # bounded: a hang fails, not blocks
    runner.start()
    runner.join(timeout=SWEEP_TIMEOUT)
    wall = time.monotonic() - t0
    assert not runner.is_alive(), f"sweep not done after {SWEEP_TIMEOUT} s: {delivered}"
    if "error" in got:
        raise AssertionError(f"the sweep failed after the kill: {got['error']!r}")
    dist, mode = got["out"]
    assert mode == f"scheduler:{two_workers.address}"
    assert killed.get("in_flight", 0) >= 1, (killed, wall)  # it died with a task in hand
    assert two_workers.workers[k_victim].poll() is not None
    assert sorted(delivered) == list(range(len(tasks)))  # none lost, none twice
    seq, _ = run_tasks(run_task, tasks, workers=0)
    rows_s, rows_d = [r for r, _ in seq], [r for r, _ in dist]
    assert all(r["status"] == "ok" for r in rows_s)
    assert task_rows_equal(rows_s, rows_d)
