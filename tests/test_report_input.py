"""``edsm-qp report DIR`` and ``--resume`` validate what they read: each broken results, sweep
or trace file gives the library's own error naming the file and what was expected, in one line
on the command line (exit code 2, no traceback), and ``--resume`` writes nothing (issue 25)."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from support.cli_harness import TINY, run_cli

from edsm_qp.compare.metrics import COLUMNS
from edsm_qp.compare.runner import ResultWriter, compare_tasks, resume_rows, run_signature
from edsm_qp.errors import InputError
from edsm_qp.report import load_results, load_traces

pytestmark = pytest.mark.filterwarnings("error")

ROW: dict[str, Any] = dict.fromkeys(COLUMNS) | {
    "kind": "ds", "scenario": "tiny", "method": "edsm", "seed": 0, "params": {}, "status": "ok",
    "n_traj": 2, "collisions": 0, "collision_free": 1.0, "min_clearance": 0.25,
    "clearance_measure": "distance", "converged": 1.0, "final_error": 0.01, "effort": 1.5,
    "path_length": 4.2, "calls": 160, "t_median_us": 30.0, "wall_s": 0.1,
}


def _results(rows: list[Any] | Any = None, meta: Any = None, **extra: Any) -> bytes:
    data: dict[str, Any] = {"meta": {} if meta is None else meta, "columns": list(COLUMNS),
                            "rows": [ROW] if rows is None else rows}
    data.update(extra)
    return json.dumps(data).encode()


def _row(**change: Any) -> dict[str, Any]:
    return dict(ROW) | change


def _without(key: str) -> dict[str, Any]:
    return {k: v for k, v in ROW.items() if k != key}


def _csv(header: str, *lines: str) -> bytes:
    return ("\n".join([header, *lines]) + "\n").encode()


HEADER = ",".join(COLUMNS)
_CELLS = {c: "" for c in COLUMNS} | {"kind": "ds", "scenario": "tiny", "method": "edsm",
                                     "seed": "0", "params": "{}", "status": "ok",
                                     "min_clearance": "0.25", "collisions": "0"}


def _line(**change: str) -> str:
    return ",".join((_CELLS | change)[c] for c in COLUMNS)


_SWEEP_ROW = _row(params={"rho": 1.0}, param_rho=1.0)

#: name -> (file under DIR, its bytes, a fragment of the message after the file's name).
CASES: dict[str, tuple[str, bytes, str]] = {
    # results.json (13 + more)
    "json corrupt": ("results.json", b'{"meta": {}, "rows": [', "is not valid JSON (Expecting"),
    "json not UTF-8": ("results.json", b'{"rows": ["\xff\xfe"]}', "is not UTF-8 text (byte 0xff"),
    "json a list": ("results.json", b"[1, 2]", "holds a list; expected the results of edsm-qp"),
    "json NaN": ("results.json", _results().replace(b"0.25", b"NaN"),
                 "holds NaN where a finite number or null belongs"),
    "json Infinity": ("results.json", _results().replace(b"0.25", b"-Infinity"),
                      "holds -Infinity where"),
    "json 1e999": ("results.json", _results().replace(b"0.25", b"1e999"),
                   "holds inf at top level.rows[0].min_clearance"),
    "json 5000 digits": ("results.json", _results().replace(b"0.25", b"1" * 5000),
                         "is not valid JSON (Exceeds the limit (4300 digits)"),
    "json int beyond floats": ("results.json", _results().replace(b"0.25", b"1" + b"0" * 400),
                               "'min_clearance' is 1000"),
    "json empty": ("results.json", b"", "is empty"),
    "json blank": ("results.json", b"  \n", "is empty"),
    "json no rows": ("results.json", b'{"meta": {}}', "has no 'rows'"),
    "json rows an object": ("results.json", b'{"meta": {}, "rows": {}}',
                            "'rows' is an object; expected a list of rows"),
    "json meta a list": ("results.json", _results(meta=[1]), "'meta' is a list; expected an obj"),
    "json row a number": ("results.json", _results(rows=[ROW, 7]), "rows[1] is a number"),
    "json row missing keys": ("results.json", _results(rows=[_without("seed")]),
                              "rows[0] has no 'seed'; expected every row to hold kind, scenario"),
    "json seed text": ("results.json", _results(rows=[_row(seed="x")]),
                       "rows[0]: 'seed' is 'x'; expected a whole number for 'seed'"),
    "json seed a boolean": ("results.json", _results(rows=[_row(seed=True)]),
                            "rows[0]: 'seed' is True"),
    "json scenario a number": ("results.json", _results(rows=[_row(scenario=3)]),
                               "'scenario' is 3; expected text for 'scenario'"),
    "json metric text": ("results.json", _results(rows=[_row(min_clearance="far")]),
                         "'min_clearance' is 'far'; expected a finite number or null"),
    "json metric a list": ("results.json", _results(rows=[_row(collisions=[1])]),
                           "'collisions' is [1]; expected a finite number or null"),
    "json unknown kind": ("results.json", _results(rows=[_row(kind="warp")]),
                          "'kind' is 'warp'; expected one of 'ds', 'uav'"),
    "json params a list": ("results.json", _results(rows=[_row(params=[1])]),
                           "'params' is [1]; expected an object (a mapping)"),
    "json param a list": ("results.json", _results(rows=[_row(params={"rho": [1]})]),
                          "parameter 'rho' is [1]"),
    # results.csv (no results.json)
    "csv not UTF-8": ("results.csv", b"kind,scenario\n\xff\n", "is not UTF-8 text"),
    "csv bad header": ("results.csv", _csv("a,b,c", "1,2,3"),
                       "has no column(s) kind, scenario, method, seed, params, status in its "
                       "header ('a,b,c')"),
    "csv repeated column": ("results.csv", _csv(HEADER + ",seed", _line() + ",0"),
                            "repeats a column"),
    "csv empty": ("results.csv", b"", "is empty"),
    "csv NaN": ("results.csv", _csv(HEADER, _line(min_clearance="nan")),
                "line 2: 'min_clearance' is 'nan'; expected a finite number or nothing"),
    "csv text in a number column": ("results.csv", _csv(HEADER, _line(collisions="many")),
                                    "line 2: 'collisions' is 'many'; expected a number"),
    "csv seed text": ("results.csv", _csv(HEADER, _line(seed="zero")), "'seed' is 'zero'"),
    "csv short line": ("results.csv", _csv(HEADER, "ds,tiny"), "line 2 has 2 fields"),
    "csv params not JSON": ("results.csv", _csv(HEADER, _line(params='"{x"')),
                            "'params' is '{x'; expected a JSON object"),
    "csv unknown kind": ("results.csv", _csv(HEADER, _line(kind="warp")), "'kind' is 'warp'"),
    # sweep.json / sweep.csv
    "sweep corrupt": ("sweep.json", b"{{", "is not valid JSON"),
    "sweep a list": ("sweep.json", b"[]", "holds a list"),
    "sweep NaN": ("sweep.json", _results(rows=[_SWEEP_ROW]).replace(b"0.25", b"NaN"),
                  "holds NaN"),
    "sweep params differ": ("sweep.json", _results(rows=[_SWEEP_ROW, _row(params={"tau": 1.0})]),
                            "row 1 sweeps {'tau': 1.0}; expected every row of a sweep to give a "
                            "number for each of ['rho']"),
    "sweep param text": ("sweep.json", _results(rows=[_row(params={"rho": "high"})]),
                         "row 0 sweeps {'rho': 'high'}"),
    "sweep csv bad header": ("sweep.csv", _csv("x,y", "1,2"), "has no column(s) kind"),
    # traces (results.json valid)
    "trace corrupt": ("traces/0.json", b'{"kind": "ds", "t": [0.0, 0.', "is not valid JSON"),
    "trace a list": ("traces/0.json", b"[1, 2]", "is not a figure trace; expected a figure trace"),
    "trace NaN": ("traces/0.json", b'{"kind": "ds", "scenario": "s", "method": "m", "t": [NaN]}',
                  "holds NaN"),
    "trace not UTF-8": ("traces/0.json", b'{"kind": "\xc3"}', "is not UTF-8 text"),
}


def _make(d: Path, case: str) -> Path:
    """DIR of ``case``: the broken file (a valid results.json beside a broken trace)."""
    name, data, _ = CASES[case]
    path = d / name
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(data)
    if name.startswith("traces/"):
        (d / "results.json").write_bytes(_results())
    return path


def _load(d: Path, case: str) -> Any:
    name = CASES[case][0]
    if name.startswith("traces/"):
        return load_traces(d)
    return load_results(d, name.split(".")[0])


def test_there_are_at_least_13_report_cases() -> None:
    assert len(CASES) >= 13 + 6


@pytest.mark.parametrize("case", list(CASES))
def test_the_python_api_names_the_file(case: str, tmp_path: Path) -> None:
    path = _make(tmp_path, case)
    with pytest.raises(InputError) as err:
        _load(tmp_path, case)
    msg = str(err.value)
    assert "\n" not in msg
    assert msg.startswith(repr(str(path))), msg
    assert CASES[case][2] in msg, msg
    assert "; expected " in msg


@pytest.mark.parametrize("case", list(CASES))
def test_the_cli_report_says_it_in_one_line(
    case: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from edsm_qp.cli import main

    path = _make(tmp_path, case)
    before = path.read_bytes()
    assert main(["report", str(tmp_path)]) == 2
    res = capsys.readouterr()
    lines = res.err.strip().splitlines()
    assert len(lines) == 1, res.err
    assert lines[0].startswith(f"edsm-qp: error: {str(path)!r} ") and CASES[case][2] in lines[0]
    assert res.out == "" and "Traceback" not in res.err
    assert path.read_bytes() == before
    assert not (tmp_path / "report.md").exists()


@pytest.mark.parametrize("case", ["json not UTF-8", "csv NaN", "sweep a list"])
def test_the_cli_report_in_a_subprocess_has_no_traceback(case: str, tmp_path: Path) -> None:
    path = _make(tmp_path, case)
    res = run_cli("report", str(tmp_path))
    assert res.returncode == 2
    assert res.stderr.strip().splitlines() == [res.stderr.strip()]
    assert str(path) in res.stderr and CASES[case][2] in res.stderr
    assert "Traceback" not in res.stderr


def test_a_valid_directory_still_reports(tmp_path: Path) -> None:
    ResultWriter(tmp_path, rows={0: ROW}).finalize()
    meta, rows = load_results(tmp_path)
    assert rows == [ROW] and meta == {}
    (tmp_path / "results.json").unlink()  # the CSV alone reads back the same row
    assert load_results(tmp_path)[1] == [ROW]
    res = run_cli("report", str(tmp_path), "--quiet", "--no-figures")
    assert res.returncode == 0, res.stderr
    assert res.stdout.startswith("1 rows; wrote ")


def _tiny_tasks(tmp: Path) -> tuple[Path, list[Any], dict[str, Any]]:
    from edsm_qp.compare import resolve_scenario

    scen = tmp / "tiny.toml"
    scen.write_text(TINY, encoding="utf-8")
    tasks = compare_tasks([resolve_scenario(str(scen))], ["edsm"], seeds=2, trace=False)
    sig = run_signature("compare", tasks, seeds=2, multirotor_seeds=1, t_final=None, dt=None)
    return scen, tasks, sig


#: --resume on a broken DIR: name -> (file, its bytes or a function of the run signature
#: giving them, a fragment of the one-line error).
RESUME_CASES: dict[str, tuple[str, bytes | Callable[[dict[str, Any]], bytes], str]] = {
    "corrupt JSON": ("results.json", CASES["json corrupt"][1], "is not valid JSON"),
    "not UTF-8": ("results.json", CASES["json not UTF-8"][1], "is not UTF-8 text"),
    "a list": ("results.json", CASES["json a list"][1], "holds a list"),
    "NaN": ("results.json", lambda sig: _results(meta={"signature": sig}).replace(
        b"0.25", b"NaN"), "holds NaN"),
    "empty": ("results.json", b"", "is empty"),
    "row missing keys": ("results.json", lambda sig: _results(
        rows=[_without("status")], meta={"signature": sig}), "rows[0] has no 'status'"),
    "meta a list": ("results.json", CASES["json meta a list"][1], "'meta' is a list"),
    "signature text": ("results.json", _results(meta={"signature": "x"}),
                       "records no run signature"),
    "a CSV without its JSON": ("results.csv", _csv(HEADER, _line()),
                               "has no results.json beside it"),
    "a row of another task": ("results.json", lambda sig: _results(
        rows=[_row(method="dsm")], meta={"signature": sig}),
        "rows[0] (tiny, dsm, seed 0) is not a task of this run"),
    "a repeated row": ("results.json", lambda sig: _results(rows=[ROW, ROW],
                                                            meta={"signature": sig}),
                       "rows[1] (tiny, edsm, seed 0) repeats a task"),
}


@pytest.mark.parametrize("case", list(RESUME_CASES))
def test_resume_on_a_broken_directory_writes_nothing(
    case: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from edsm_qp.cli import main

    scen, tasks, sig = _tiny_tasks(tmp_path)
    name, data, fragment = RESUME_CASES[case]
    out = tmp_path / "out"
    out.mkdir()
    path = out / name
    path.write_bytes(data(sig) if callable(data) else data)
    before = path.read_bytes()
    with pytest.raises(InputError) as err:
        resume_rows(out, "results", sig, tasks)
    assert fragment in str(err.value) and str(path) in str(err.value)
    argv = ["compare", "--scenario", str(scen), "--method", "edsm", "--workers", "0",
            "--no-figures", "--out", str(out), "--resume"]
    assert main(argv) == 2
    res = capsys.readouterr()
    lines = res.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("edsm-qp: error: "), res.err
    assert fragment in lines[0] and str(path) in lines[0]
    assert res.out == ""
    assert sorted(p.name for p in out.iterdir()) == [name]  # nothing written
    assert path.read_bytes() == before


@pytest.mark.parametrize(
    ("out", "message"),
    [
        ("", "--out '' is empty; give a directory ('.' for this one)"),
        ("  ", "--out '  ' is empty"),
        ("FILE/sub", "lies inside 'FILE', an existing file; give a directory"),
        ("FILE/a/b", "lies inside 'FILE', an existing file"),
        ("FILE", "--out 'FILE' is an existing file, not a directory"),
    ],
)
def test_out_must_name_a_directory(
    out: str, message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    from edsm_qp.cli import main

    (tmp_path / "FILE").write_text("x", encoding="utf-8")
    before = sorted(p.name for p in tmp_path.iterdir())
    path = out.replace("FILE", str(tmp_path / "FILE"))
    message = message.replace("FILE", str(tmp_path / "FILE"))
    monkeypatch.chdir(tmp_path)
    for sub in (["compare", "--scenario", "fig5-case1"],
                ["sweep", "--scenario", "fig5-case1", "--param", "rho=1,2"]):
        assert main([*sub, "--workers", "0", "--out", path]) == 2
        res = capsys.readouterr()
        assert res.out == ""
        lines = res.err.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("edsm-qp: error: --out ") and \
            message in lines[0], res.err
    assert main(["report", path]) == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == before  # nothing written in cwd
