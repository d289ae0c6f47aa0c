"""Test support shared by the command-line tests (not a test module): the tiny scenario, the
``edsm-qp`` subprocess and what the interrupt / kill tests need to stop a run mid-way
(``test_cli.py``, ``test_resume.py``, ``test_report_input.py``)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

TINY = """
name = "tiny"
description = "one circle in front of a 2-D attractor"
dim = 2
t_final = 2.0
dt = 0.05
x0 = [[-4.0, 0.3], [-4.0, -0.6]]

[system]
type = "linear"
x_star = [0.0, 0.0]

[[obstacles]]
type = "sphere"
center = [-2.0, 0.0]
radius = 0.5
"""


def cli_env() -> dict[str, str]:
    """The environment of an ``edsm-qp`` subprocess: this checkout first on PYTHONPATH."""
    return dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))


def run_cli(*args: str, timeout: float = 120.0) -> subprocess.CompletedProcess[str]:
    """``python -m edsm_qp.cli ARGS`` run to its end (output captured as text)."""
    return subprocess.run(
        [sys.executable, "-m", "edsm_qp.cli", *args],
        capture_output=True, text=True, timeout=timeout, cwd=ROOT, env=cli_env(),
    )


def default_sigint() -> None:
    """In the child before exec: SIGINT back to its default, as in a terminal.  A test run
    started as a background job of a non-interactive shell (``cmd &``) ignores SIGINT, and
    the child would inherit that and never see the Ctrl-C these tests send."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def wait_for_lines(path: Path, lines: int, timeout: float, poll: float = 0.2) -> bool:
    """Wait until the text file ``path`` has at least ``lines`` lines (a results CSV: the
    header and ``lines - 1`` rows); False when ``timeout`` [s] passed first."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if path.is_file() and len(path.read_text(encoding="utf-8").splitlines()) >= lines:
            return True
        time.sleep(poll)
    return False
