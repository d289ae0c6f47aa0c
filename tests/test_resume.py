"""``--resume`` never loses a row: a run killed mid-way (SIGKILL) is carried on with every
earlier row kept byte for byte, and a resume with other settings is refused with nothing
written (issue 25)."""

from __future__ import annotations

import csv
import json
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from support.cli_harness import ROOT, TINY, cli_env, run_cli, wait_for_lines

pytestmark = pytest.mark.filterwarnings("error")

#: The tiny scenario run long enough (300 steps a trajectory) that a kill lands mid-run.
SLOW = TINY.replace("t_final = 2.0", "t_final = 6.0").replace("dt = 0.05", "dt = 0.02")
METHODS = ("nominal", "dsm", "edsm")


def _compare_args(scenario: Path, out: Path, *extra: str) -> list[str]:
    args = ["compare", "--scenario", str(scenario)]
    for m in METHODS:
        args += ["--method", m]
    return [*args, "--workers", "0", "--no-figures", "--out", str(out), *extra]


def _snapshot(d: Path) -> dict[str, bytes]:
    """Every file under ``d`` (relative path -> bytes)."""
    return {str(p.relative_to(d)): p.read_bytes() for p in sorted(d.rglob("*")) if p.is_file()}


def _csv_lines(d: Path) -> list[str]:
    return (d / "results.csv").read_text(encoding="utf-8").splitlines()


@pytest.fixture(scope="module")
def killed(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """``(scenario file, DIR)`` of a compare run killed (SIGKILL) after its first row."""
    base = tmp_path_factory.mktemp("killed")
    scen = base / "slow.toml"
    scen.write_text(SLOW, encoding="utf-8")
    out = base / "out"
    proc = subprocess.Popen(
        [sys.executable, "-m", "edsm_qp.cli", *_compare_args(scen, out)],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, cwd=ROOT, env=cli_env(),
    )
    try:
        assert wait_for_lines(out / "results.csv", 2, timeout=120, poll=0.02)
    finally:
        proc.send_signal(signal.SIGKILL)
        _, err = proc.communicate(timeout=60)
    assert proc.returncode == -signal.SIGKILL, err
    return scen, out


def test_a_killed_run_resumes_with_every_earlier_row_intact(
    killed: tuple[Path, Path], tmp_path: Path
) -> None:
    scen, src = killed
    out = tmp_path / "out"
    shutil.copytree(src, out)
    before = json.loads((out / "results.json").read_text(encoding="utf-8"))
    lines_before = _csv_lines(out)
    assert 1 <= len(before["rows"]) < len(METHODS), "the kill did not land mid-run"
    assert len(lines_before) - 1 >= len(before["rows"])  # the CSV is written first
    assert before["meta"]["signature"]["methods"] == list(METHODS)
    res = run_cli(*_compare_args(scen, out, "--resume", "--quiet"))
    assert res.returncode == 0, res.stderr
    assert f"{len(before['rows'])} rows resumed" in res.stdout
    after = json.loads((out / "results.json").read_text(encoding="utf-8"))
    rows = after["rows"]
    assert [r["method"] for r in rows] == list(METHODS)  # each task once, in task order
    assert all(r["status"] == "ok" for r in rows)
    # every earlier row is kept as it was, timing columns included (it was not run again)
    assert rows[:len(before["rows"])] == before["rows"]
    lines = _csv_lines(out)
    assert lines[0] == lines_before[0]
    assert lines[1:len(before["rows"]) + 1] == lines_before[1:len(before["rows"]) + 1]
    with (out / "results.csv").open(encoding="utf-8") as fh:
        assert [r["method"] for r in csv.DictReader(fh)] == list(METHODS)
    # a second resume runs nothing and changes no row
    again = run_cli(*_compare_args(scen, out, "--resume", "--quiet"))
    assert again.returncode == 0, again.stderr
    assert f"{len(METHODS)} rows resumed" in again.stdout
    assert json.loads((out / "results.json").read_text(encoding="utf-8"))["rows"] == rows
    assert not list(out.glob(".*.tmp"))  # no temporary file left behind


def _edited(scen: Path, tmp: Path) -> Path:
    p = tmp / "edited" / scen.name  # the same name, another obstacle
    p.parent.mkdir()
    p.write_text(scen.read_text(encoding="utf-8").replace("radius = 0.5", "radius = 0.6"),
                 encoding="utf-8")
    return p


#: A resume with one setting changed: the arguments (SCEN: the scenario file, OUT: DIR) and
#: the part of the one-line error that names the setting, its old and its new value.
MISMATCHES = {
    "scenario set": (["--scenario", "SCEN", "--scenario", "fig5-case1"],
                     'the scenarios were ["tiny"], now ["tiny", "fig5-case1"]'),
    "methods": (["--scenario", "SCEN", "--method", "nominal", "--method", "edsm"],
                'the methods were ["nominal", "dsm", "edsm"], now ["nominal", "edsm"]'),
    "seeds": (["--scenario", "SCEN", *[a for m in METHODS for a in ("--method", m)],
               "--seeds", "3"], "--seeds was 2, now 3"),
    "dt": (["--scenario", "SCEN", *[a for m in METHODS for a in ("--method", m)],
            "--dt", "0.04"], "--dt was not given, now 0.04"),
    "t-final": (["--scenario", "SCEN", *[a for m in METHODS for a in ("--method", m)],
                 "--t-final", "3"], "--t-final was not given, now 3.0"),
    "edited scenario": (["--scenario", "EDITED", *[a for m in METHODS for a in ("--method", m)]],
                        "scenario 'tiny' has changed since (its file or definition differs)"),
}


@pytest.mark.parametrize("case", list(MISMATCHES))
def test_a_resume_with_other_settings_is_refused_and_writes_nothing(
    case: str, killed: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from edsm_qp.cli import main

    scen, src = killed
    out = tmp_path / "out"
    shutil.copytree(src, out)
    before = _snapshot(out)
    args, message = MISMATCHES[case]
    subs = {"SCEN": str(scen), "EDITED": str(_edited(scen, tmp_path)) if case.startswith(
        "edited") else ""}
    argv = ["compare", *[subs.get(a, a) for a in args], "--workers", "0", "--no-figures",
            "--out", str(out), "--resume"]
    assert main(argv) == 2
    res = capsys.readouterr()
    lines = res.err.strip().splitlines()
    assert len(lines) == 1, res.err
    assert lines[0].startswith(f"edsm-qp: error: cannot --resume: {str(out / 'results.json')!r}"
                               " is from another run: ")
    assert message in lines[0]
    assert res.out == ""
    assert _snapshot(out) == before  # nothing written, nothing removed


def _tiny_argv(tmp: Path, sub: str, *args: str) -> tuple[list[str], Path]:
    """``(argv, DIR)`` of a quiet sequential run of ``sub`` on the tiny scenario."""
    scen = tmp / "tiny.toml"
    scen.write_text(TINY, encoding="utf-8")
    out = tmp / "o"
    return [sub, "--scenario", str(scen), *args, "--workers", "0", "--no-figures", "--quiet",
            "--out", str(out)], out


def test_a_sweep_resume_with_another_grid_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from edsm_qp.cli import main

    base, out = _tiny_argv(tmp_path, "sweep", "--method", "edsm")
    assert main([*base, "--param", "rho=1,2"]) == 0
    capsys.readouterr()
    before = _snapshot(out)
    assert main([*base, "--param", "rho=1,3", "--resume"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and 'the --param grid was {"rho": [1.0, 2.0]}, now {"rho": [1.0, 3.0]}' \
        in err[0], err
    assert _snapshot(out) == before
    assert main([*base, "--param", "rho=1,2", "--resume"]) == 0
    assert "2 rows resumed" in capsys.readouterr().out
    rows = json.loads((out / "sweep.json").read_text(encoding="utf-8"))["rows"]
    assert rows == json.loads(before["sweep.json"])["rows"]


def test_rows_of_another_run_without_a_signature_are_not_overwritten(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A results.json without a run signature (an older edsm-qp) is refused, not replaced."""
    from edsm_qp.cli import main

    argv, out = _tiny_argv(tmp_path, "compare", "--method", "edsm")
    assert main(argv) == 0
    data = json.loads((out / "results.json").read_text(encoding="utf-8"))
    del data["meta"]["signature"]
    (out / "results.json").write_text(json.dumps(data), encoding="utf-8")
    capsys.readouterr()
    before = _snapshot(out)
    assert main([*argv, "--resume"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "records no run signature" in err[0], err
    assert _snapshot(out) == before


def test_an_error_row_is_run_again_in_its_place(tmp_path: Path,
                                                 capsys: pytest.CaptureFixture[str]) -> None:
    from edsm_qp.cli import main

    argv, out = _tiny_argv(tmp_path, "compare", "--method", "nominal", "--method", "edsm")
    assert main(argv) == 0
    data = json.loads((out / "results.json").read_text(encoding="utf-8"))
    good = data["rows"][1]
    data["rows"][1] = dict(good, status="error: MemoryError: (a worker ran out)")
    (out / "results.json").write_text(json.dumps(data), encoding="utf-8")
    assert main([*argv, "--resume"]) == 0
    assert "1 rows resumed" in capsys.readouterr().out
    rows = json.loads((out / "results.json").read_text(encoding="utf-8"))["rows"]
    assert rows[0] == data["rows"][0]
    assert rows[1]["status"] == "ok" and rows[1]["min_clearance"] == good["min_clearance"]


def test_a_new_run_drops_the_traces_of_the_run_it_replaces(tmp_path: Path) -> None:
    from edsm_qp.cli import main

    argv, out = _tiny_argv(tmp_path, "compare", "--method", "edsm")
    (out / "traces").mkdir(parents=True)
    stale = out / "traces" / "0.json"
    stale.write_text('{"kind": "ds", "scenario": "other", "method": "dsm"}', encoding="utf-8")
    keep = out / "traces" / "notes.json"
    keep.write_text("{}", encoding="utf-8")
    assert main(argv) == 0
    assert not stale.exists() and keep.exists()


def test_the_python_api_writes_a_directory_the_cli_resumes(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from edsm_qp.cli import main
    from edsm_qp.compare import run_comparison

    argv, out = _tiny_argv(tmp_path, "compare", "--method", "edsm", "--seeds", "1")
    rows, _ = run_comparison([argv[2]], ["edsm"], seeds=1, out=out)
    assert main([*argv, "--resume"]) == 0
    assert "1 rows resumed" in capsys.readouterr().out
    assert json.loads((out / "results.json").read_text(encoding="utf-8"))["rows"] == rows


def test_the_csv_holds_floats_to_12_significant_figures(tmp_path):
    """results.csv writes a float with 12 significant figures (no 7.5600000000000005), and
    the JSON keeps the exact value."""
    from edsm_qp.compare.results import ResultWriter

    w = ResultWriter(tmp_path, extra_columns=["x"])
    w.add(0, {"scenario": "s", "x": 7.5600000000000005})
    w.finalize()
    with (tmp_path / "results.csv").open(newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert rows[0]["x"] == "7.56"
    assert json.loads((tmp_path / "results.json").read_text())["rows"][0]["x"] == 7.5600000000000005
