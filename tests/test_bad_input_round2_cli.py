"""The second bad-input round (issue #25), table-driven: the command line.

Each row is ``(id, argv, content, text)``: ``edsm-qp ARGV`` must exit 2 with exactly one line
on stderr, ``edsm-qp: error: ...`` (``edsm-qp sweep: error: ...`` from argparse) naming the bad
value (``text``), no traceback, nothing written.  ``{file}`` in ``argv`` is a scenario file the
row writes first (its TOML text is ``content``).  The rows run in-process through
:func:`edsm_qp.cli.main` (cheap); a few run as the real subprocess
(``tests/support/cli_harness.py``) to hold the exit code and stderr of the command itself.
The Python API is in ``tests/test_bad_input_round2.py``.
"""

from __future__ import annotations

import re
import warnings
from pathlib import Path

import pytest
from support.cli_harness import TINY, run_cli

from edsm_qp.cli import main

pytestmark = pytest.mark.filterwarnings("error")

_UAV = (Path(__file__).resolve().parents[1] / "edsm_qp" / "guidance" / "scenarios"
        / "paper-case1.toml").read_text(encoding="utf-8")


def _ds_file(**top: str) -> str:
    """TINY with top-level keys replaced (values as TOML text)."""
    lines = TINY.strip().splitlines()
    out = []
    for line in lines:
        key = line.split("=", 1)[0].strip()
        if key in top and not line.startswith(" "):
            out.append(f"{key} = {top.pop(key)}")
        else:
            out.append(line)
    head = [f"{k} = {v}" for k, v in top.items()]  # new keys: before the first table
    first_table = next(i for i, line in enumerate(out) if line.startswith("["))
    return "\n".join(out[:first_table] + head + out[first_table:]) + "\n"


def _with_table(text: str, table: str) -> str:
    return text + "\n" + table + "\n"


def _uav_file(**sim: str) -> str:
    text = _UAV
    for key, value in sim.items():
        lines = []
        for line in text.splitlines():
            if line.split("=", 1)[0].strip() == key and "[simulation]" in text:
                line = f"{key} = {value}"
            lines.append(line)
        text = "\n".join(lines) + "\n"
    return text


# TOML texts of bad DS scenario files, and what the message must name
BAD_DS_FILES: list[tuple[str, str | bytes, str]] = [
    ("goal_tol_negative", _ds_file(goal_tol="-1.0"), "-1.0"),
    ("goal_tol_zero", _ds_file(goal_tol="0.0"), "0.0"),
    ("random_kind_chaos", _with_table(_ds_file(), '[random]\nkind = "chaos"'), "'chaos'"),
    ("expanded_first_order", _with_table(
        _ds_file(), '[[obstacles]]\ntype = "expanded"\ncenter = [3.0, 0.0]\nradius = 0.5'),
     "'expanded'"),
    ("dim_1e7", _with_table(_ds_file(dim="10000000", x0="[]").replace(
        'x_star = [0.0, 0.0]\n', '').replace('center = [-2.0, 0.0]', 'center = [-2.0]'),
        "[random]\nn_starts = 1\nn_obstacles = 0"), "10000000"),
    ("n_obstacles_1e9", _with_table(_ds_file(x0="[]"), "[random]\nn_obstacles = 1000000000"),
     "1000000000"),
    ("n_starts_1e12", _with_table(_ds_file(x0="[]"), "[random]\nn_starts = 1000000000000"),
     "1000000000000"),
    ("clutter_n_starts_1e12", _with_table(_ds_file(x0="[]"),
                                          '[random]\nkind = "clutter"\nn_starts = 10000000000'),
     "10000000000"),
    ("dt_1e-12", _ds_file(dt="1e-12"), "1e-12 s"),
    ("t_final_1e300", _ds_file(t_final="1e300"), "1e+300 s"),
    ("t_final_1e8", _ds_file(t_final="1e8"), "1e+08 s"),
    ("radius_1e-300", _ds_file().replace("radius = 0.5", "radius = 1e-300"), "1e-300"),
    ("radius_1e200", _ds_file().replace("radius = 0.5", "radius = 1e200"), "1e+200"),
    ("modulation_m_float", _with_table(_ds_file(), "[modulation]\nm = 1.5"), "1.5"),
    ("modulation_tail_half", _with_table(_ds_file(), "[modulation]\ntail_effect = 0.5"), "0.5"),
    ("modulation_scaling_int", _with_table(_ds_file(), "[modulation]\nscaling = 1"), "got 1"),
    ("modulation_free_int", _with_table(_ds_file(), "[modulation]\nfree = 1"), "got 1"),
    ("long_integer", _ds_file(dim="9" * 4301), "not valid TOML"),
    ("non_utf8", b'name = "caf\xe9"\ndim = 2\n', "not valid TOML"),
    ("unknown_key", _ds_file(goal_tolerance="0.1"), "'goal_tolerance'"),
]
BAD_UAV_FILES: list[tuple[str, str, str]] = [
    ("t_max_1e300", _uav_file(t_max="1e300"), "1e+300 s"),
    ("control_rate_1e12", _uav_file(control_rate="1e12"), "1e+12 Hz"),
    ("control_rate_1e-9", _uav_file(control_rate="1e-9"), "1e-09 Hz"),
    ("substeps_1e9", _uav_file(substeps="1000000000"), "1000000000"),
    ("t_max_1e6", _uav_file(t_max="1e6"), "1e+06 s"),
]

Row = tuple[str, list[str], str | bytes | None, str]
ROWS: list[Row] = []
for tag, content, text in BAD_DS_FILES:
    ROWS.append((f"compare.ds_file_{tag}", ["compare", "--scenario", "{file}"], content, text))
    ROWS.append((f"sweep.ds_file_{tag}", ["sweep", "--scenario", "{file}", "--param",
                                          "rho=1,2"], content, text))
for tag, content, text in BAD_UAV_FILES:
    ROWS.append((f"compare.uav_file_{tag}", ["compare", "--scenario", "{file}"], content, text))
    ROWS.append((f"sweep.uav_file_{tag}", ["sweep", "--scenario", "{file}", "--param",
                                           "tau=0.5,1"], content, text))
for scen in ("fig5-case1", "random-2d", "{file}"):
    where = "tiny" if scen == "{file}" else scen
    for tag, opts, text in [("dt_1e-300", ["--dt", "1e-300"], "1e-300 s"),
                            ("dt_1e-12", ["--dt", "1e-12"], "1e-12 s"),
                            ("t_final_1e300", ["--t-final", "1e300"], "1e+300 s"),
                            ("t_final_1e8_dt", ["--t-final", "1e8", "--dt", "0.01"],
                             "1e+08 s"),
                            ("t_final_1e300_dt_1e-300",
                             ["--t-final", "1e300", "--dt", "1e-300"], "1e+300 s")]:
        ROWS.append((f"compare.{where}_{tag}", ["compare", "--scenario", scen, *opts],
                     TINY if scen == "{file}" else None, text))
for tag, seeds, text in [("1e8", "100000000", "seeds = 100000000"),
                         ("1e6", "1000000", "seeds = 1000000")]:
    ROWS.append((f"compare.seeds_{tag}", ["compare", "--scenario", "random-2d", "--seeds",
                                          seeds], None, text))
    ROWS.append((f"compare.seeds_all_{tag}", ["compare", "--seeds", seeds], None, text))
SWEEPS: list[tuple[str, str, str | None, tuple[str, ...], str]] = [  # tag, scenario, method
    ("tau_1e8_values", "tau-sweep", None, ("tau=0.1:3:100000000",), "100,000"),
    ("rho_1e6_values", "fig5-case1", None, ("rho=0.1:3:1000000",), "100,000"),
    ("m_1.5_nearest", "fig5-case1", "edsm-nearest", ("m=1.5",), "1.5"),
    ("m_1,1.5_nearest", "fig5-case1", "edsm-nearest", ("m=1,1.5",), "1.5"),
    ("m_on_safe_rule", "fig5-case1", "edsm", ("m=1,2",), "['m']"),
    ("m_on_safe_qp", "fig5-case1", "edsm+qp", ("m=1",), "['m']"),
    ("beta_orthogonal", "fig5-case1", "edsm", ("beta=1,2",), "beta=1.0"),
    ("beta_orthogonal_nearest", "fig5-case3", "edsm-nearest", ("beta=0.5",), "beta=0.5"),
    ("scaling_number", "fig5-case1", "edsm", ("scaling=1",), "1.0"),
    ("free_number", "fig5-case1", "edsm", ("free=1",), "1.0"),
    ("tail_effect_half", "fig5-case1", "dsm", ("tail_effect=0.5",), "0.5"),
    ("tail_effect_two", "fig5-case1", "dsm+qp", ("tail_effect=0,2",), "2.0"),
    ("uav_m_1.5", "paper-case1", "pn+edsm+qp", ("m=1.5",), "1.5"),
    ("grid_too_large", "fig5-case1", None, ("rho=1:2:2000", "tau=1:2:2000", "--yes"),
     "4,000,000 runs"),
    ("seeds_too_many", "random-2d", None, ("rho=1:2:20", "--seeds", "100000", "--yes"),
     "2,000,000 runs"),
]
for tag, scen, method, rest, text in SWEEPS:
    args = ["--scenario", scen, *(["--method", method] if method else [])]
    for item in rest:
        args += [item] if item.startswith("-") or not args or args[-1] == "--seeds" else \
            ["--param", item]
    ROWS.append((f"sweep.{tag}", ["sweep", *args], None, text))
ROWS += [
    ("compare.out_empty", ["compare", "--scenario", "fig5-case1", "--out", ""], None,
     "is empty"),
    ("sweep.out_empty", ["sweep", "--scenario", "fig5-case1", "--param", "rho=1", "--out", ""],
     None, "is empty"),
    ("scenarios.show_unknown", ["scenarios", "--show", "quadrotor-jungle"], None,
     "'quadrotor-jungle'"),
]


def _run(argv: list[str], content: str | bytes | None, tmp: Path,
         capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    if content is not None:
        path = tmp / "scenario.toml"
        if isinstance(content, bytes):
            path.write_bytes(content)
        else:
            path.write_text(content, encoding="utf-8")
        argv = [str(path) if a == "{file}" else a for a in argv]
    if "--out" not in argv and argv[0] in ("compare", "sweep"):
        argv = [*argv, "--out", str(tmp / "out"), "--workers", "0", "--no-figures"]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        try:
            rc = main(argv)
        except SystemExit as exc:  # argparse
            rc = int(exc.code or 0)
    out = capsys.readouterr()
    return rc, out.out, out.err


@pytest.mark.parametrize(("argv", "content", "text"), [r[1:] for r in ROWS],
                         ids=[r[0] for r in ROWS])
def test_bad_command_line_is_one_line_naming_the_value(
    argv: list[str], content: str | bytes | None, text: str, tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    rc, out, err = _run(argv, content, tmp_path, capsys)
    lines = err.strip().splitlines()
    assert rc == 2, (rc, out, err)
    assert len(lines) == 1 and re.match(r"edsm-qp( \w+)?: error: ", lines[0]), err
    assert text in lines[0], lines[0]
    assert "Traceback" not in err + out
    assert not (tmp_path / "out").exists()  # refused before anything was written


def test_table_size_and_names() -> None:
    names = [r[0] for r in ROWS]
    assert len(set(names)) == len(names)
    assert len(ROWS) >= 80


@pytest.mark.parametrize("argv", [
    ["compare", "--scenario", "fig5-case1", "--dt", "1e-300"],
    ["sweep", "--scenario", "tau-sweep", "--param", "tau=0.1:3:100000000"],
    ["compare", "--scenario", "random-2d", "--seeds", "100000000"],
], ids=["dt", "param_values", "seeds"])
def test_the_real_command_exits_2_with_one_line(argv: list[str], tmp_path: Path) -> None:
    res = run_cli(*argv, "--out", str(tmp_path / "out"))
    assert res.returncode == 2, res.stderr
    assert len(res.stderr.strip().splitlines()) == 1 and "Traceback" not in res.stderr
    assert res.stdout == ""


def test_scenarios_show_lists_every_listed_scenario(capsys: pytest.CaptureFixture[str]) -> None:
    """Was: ``scenarios --show quadrotor-forest`` said "unknown scenario" although listed."""
    assert main(["scenarios", "--json"]) == 0
    import json

    names = [e["name"] for e in json.loads(capsys.readouterr().out)]
    assert "quadrotor-forest" in names
    for name in names:
        assert main(["scenarios", "--show", name]) == 0, name
        first = capsys.readouterr().out.splitlines()[0]
        assert first.startswith("# ") and first.endswith(f"{name}.toml"), first
        assert Path(first[2:]).is_file()
