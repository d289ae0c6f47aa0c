"""The ``edsm-qp`` command line, run through a subprocess on tiny scenarios."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from support.cli_harness import ROOT, TINY, default_sigint, run_cli, wait_for_lines


def _env_without(module: str, tmp_path: Path) -> dict[str, str]:
    """An environment in which importing ``module`` raises ImportError (a fake package first
    on PYTHONPATH)."""
    fake = tmp_path / "fake"
    (fake / module).mkdir(parents=True)
    (fake / module / "__init__.py").write_text(f"raise ImportError('no {module}')\n")
    return dict(os.environ, PYTHONPATH=f"{fake}{os.pathsep}{ROOT}")


@pytest.fixture(scope="module")
def tiny(tmp_path_factory: pytest.TempPathFactory) -> Path:
    p = tmp_path_factory.mktemp("scen") / "tiny.toml"
    p.write_text(TINY, encoding="utf-8")
    return p


@pytest.fixture(scope="module")
def compared(tiny: Path, tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, str]:
    out = tmp_path_factory.mktemp("compare")
    res = run_cli(
        "compare", "--scenario", str(tiny), "--scenario", "paper-case1",
        "--method", "nominal", "--method", "edsm", "--method", "edsm+qp",
        "--method", "pn", "--method", "pn+edsm", "--workers", "0", "--out", str(out),
    )
    assert res.returncode == 0, res.stderr
    return out, res.stdout


def test_compare_writes_every_file(compared: tuple[Path, str]) -> None:
    out, _ = compared
    for name in ("report.md", "report.html", "results.csv", "results.json"):
        assert (out / name).is_file(), name
    figs = sorted(p.name for p in (out / "figures").glob("*.png"))
    assert figs == ["latency.png", "paper-case1_histories.png", "paper-case1_trajectories.png",
                    "tiny_histories.png", "tiny_trajectories.png"]


def test_compare_tables_have_a_row_for_every_method(compared: tuple[Path, str]) -> None:
    out, stdout = compared
    runs = [("tiny", m) for m in ("nominal", "edsm", "edsm+qp")]
    runs += [("paper-case1", m) for m in ("pn", "pn+edsm")]
    with (out / "results.csv").open(encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    assert [(r["scenario"], r["method"]) for r in rows] == runs
    assert all(r["status"] == "ok" for r in rows)
    data = json.loads((out / "results.json").read_text(encoding="utf-8"))
    assert [(r["scenario"], r["method"]) for r in data["rows"]] == runs
    assert "compare" in data["meta"]["command"]
    md = (out / "report.md").read_text(encoding="utf-8")
    html = (out / "report.html").read_text(encoding="utf-8")
    for scen, method in runs:  # one table per scenario, method first
        table = md.split(f"### {scen}\n", 1)[1].split("\n### ", 1)[0]
        assert f"\n| {method} |" in table
        assert f"<tr><td>{method}</td>" in html or f'<tr class="bad"><td>{method}</td>' in html
    assert html.count("data:image/png;base64,") == 5  # self-contained
    assert "How this was run" in md and "numpy" in md
    assert "figures/tiny_trajectories.png" in md
    # the printed summary table names every method; nominal collides in 'tiny'
    for _, method in runs:
        assert method in stdout
    nominal = next(r for r in rows if r["method"] == "nominal")
    edsm = next(r for r in rows if r["method"] == "edsm")
    assert int(nominal["collisions"]) == 2 and int(edsm["collisions"]) == 0


def test_sweep_subcommand(tiny: Path, tmp_path: Path) -> None:
    res = run_cli("sweep", "--scenario", str(tiny), "--param", "rho=0.5:2:2",
                  "--param", "gamma=1,2", "--method", "edsm+qp", "--workers", "0",
                  "--out", str(tmp_path))
    assert res.returncode == 0, res.stderr
    with (tmp_path / "sweep.csv").open(encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    assert [(float(r["param_gamma"]), float(r["param_rho"])) for r in rows] == [
        (1.0, 0.5), (1.0, 2.0), (2.0, 0.5), (2.0, 2.0)
    ]
    assert (tmp_path / "figures" / "sweep.png").is_file()
    md = (tmp_path / "sweep.md").read_text(encoding="utf-8")
    assert md.count("\n| 1 | 0.5 |") + md.count("\n| 1 | 2 |") == 2
    assert "4 runs" in res.stdout


def test_scenarios_subcommand_lists_builtins() -> None:
    res = run_cli("scenarios")
    assert res.returncode == 0, res.stderr
    names = [line.split()[0] for line in res.stdout.splitlines() if line.strip()]
    for n in ("fig5-case1", "fig5-case2", "fig5-case3", "fig6-double-integrator", "random-2d",
              "random-3d", "paper-case1", "paper-case2", "alpha-sweep", "tau-sweep"):
        assert n in names


def test_bench_subcommand(tmp_path: Path) -> None:
    res = run_cli("bench", "--quick", "--area", "scaling", "--out", str(tmp_path))
    assert res.returncode == 0, res.stderr
    data = json.loads((tmp_path / "bench_scaling.json").read_text(encoding="utf-8"))
    sizes = {(r["n_obstacles"], r["dim"]) for r in data["results"]}
    assert (100, 3) in sizes and (10, 10) in sizes and (1, 3) in sizes
    assert all(r["median_us"] > 0 for r in data["results"])
    assert "edsm n_obstacles=100 dim=3" in res.stdout
    # a compact table: no dotted keys, at most 100 columns; figures in the bench report
    assert max(len(line) for line in res.stdout.splitlines() if not line.startswith(
        ("== ", "wrote "))) <= 100
    assert not any(line.startswith("machine.") for line in res.stdout.splitlines())
    assert (tmp_path / "bench.html").is_file()
    assert (tmp_path / "figures" / "bench_scaling.png").is_file()


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["compare", "--seeds", "0"], "--seeds"),
        (["compare", "--scenario", "nope"], "unknown scenario 'nope'"),
        (["compare", "--scenario", "missing.toml"], "not found"),
        (["compare", "--method", "apf"], "unknown method 'apf'"),
        (["compare", "--dt", "-1"], "--dt"),
        (["sweep", "--scenario", "tau-sweep", "--param", "tau=1:2"], "NAME=START:STOP:NUM"),
        (["sweep", "--scenario", "tau-sweep", "--param", "beta=1,2"], "beta"),
        (["sweep", "--param", "tau=1,2"], "--scenario"),
        (["bench", "--area", "nope"], "unknown benchmark area 'nope'"),
        (["frobnicate"], "invalid choice"),
    ],
)
def test_bad_arguments_exit_nonzero_with_one_line(args: list[str], message: str) -> None:
    res = run_cli(*args)
    assert res.returncode == 2
    lines = [line for line in res.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, res.stderr
    assert lines[0].startswith("edsm-qp") and message in lines[0]


def test_bad_toml_file(tmp_path: Path) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "bad"\ndim = 2\n[system]\ntype = "linear"\n', encoding="utf-8")
    res = run_cli("compare", "--scenario", str(bad), "--out", str(tmp_path / "o"))
    assert res.returncode == 2
    assert "t_final" in res.stderr and len(res.stderr.strip().splitlines()) == 1


@pytest.mark.parametrize("sub", ["compare", "sweep", "bench", "scenarios"])
def test_help_states_units(sub: str) -> None:
    res = run_cli(sub, "--help")
    assert res.returncode == 0
    assert "[s]" in res.stdout or "[µs]" in res.stdout or "[m]" in res.stdout


def test_interrupt_keeps_finished_rows(tiny: Path, tmp_path: Path) -> None:
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.Popen(
        # 100 seeds (600 runs): long enough that the signal lands mid-run on a fast machine
        [sys.executable, "-m", "edsm_qp.cli", "compare", "--scenario", "random-2d",
         "--seeds", "100", "--workers", "0", "--no-figures", "--out", str(tmp_path)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT, env=env,
        preexec_fn=default_sigint,
    )
    csv_path = tmp_path / "results.csv"
    wait_for_lines(csv_path, 3, timeout=120)  # generous: CI machines are shared
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=180)
    assert proc.returncode == 130
    assert "interrupted" in err
    with csv_path.open(encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    assert 2 <= len(rows) < 600
    assert all(r["status"] == "ok" for r in rows)
    data = json.loads((tmp_path / "results.json").read_text(encoding="utf-8"))
    assert len(data["rows"]) == len(rows)


def test_missing_matplotlib_names_the_extra(tiny: Path, tmp_path: Path) -> None:
    env = _env_without("matplotlib", tmp_path)
    res = subprocess.run(
        [sys.executable, "-m", "edsm_qp.cli", "compare", "--scenario", str(tiny), "--method",
         "edsm", "--workers", "0", "--out", str(tmp_path / "o")],
        capture_output=True, text=True, timeout=120, cwd=ROOT, env=env,
    )
    assert res.returncode == 0, res.stderr
    assert 'pip install "edsm_qp[plot]"' in res.stdout
    md = (tmp_path / "o" / "report.md").read_text(encoding="utf-8")
    assert "### tiny\n" in md and "\n| edsm |" in md and 'pip install "edsm_qp[plot]"' in md
    assert not (tmp_path / "o" / "figures").exists()


def test_bench_reports_a_failing_area_and_runs_the_rest(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    import edsm_qp.bench as bench
    from edsm_qp.cli import main

    def fake_run(name: str, quick: bool = False) -> dict:
        if name == "broken":
            raise RuntimeError("boom")
        return {"results": [{"name": "call", "median_us": 1.5, "p95_us": 2.0, "max_us": 3.0}]}

    monkeypatch.setattr(bench, "available_areas", lambda: ["broken", "fine"])
    monkeypatch.setattr(bench, "run_area", fake_run)
    assert main(["bench", "--no-figures", "--out", str(tmp_path)]) == 1
    out, err = capsys.readouterr()
    assert "broken FAILED" in out and "RuntimeError: boom" in out
    assert "call" in out and "1.5" in out
    assert "broken" in err
    assert json.loads((tmp_path / "bench_fine.json").read_text())["results"][0]["max_us"] == 3.0
    assert not (tmp_path / "bench_broken.json").exists()


def test_without_dask_runs_sequentially(tiny: Path, tmp_path: Path) -> None:
    env = _env_without("distributed", tmp_path)
    res = subprocess.run(
        [sys.executable, "-m", "edsm_qp.cli", "compare", "--scenario", str(tiny), "--method",
         "nominal", "--method", "edsm", "--workers", "2", "--no-figures", "--out",
         str(tmp_path / "o")],
        capture_output=True, text=True, timeout=120, cwd=ROOT, env=env,
    )
    assert res.returncode == 0, res.stderr
    assert "2 runs (sequential)" in res.stdout
    meta = json.loads((tmp_path / "o" / "results.json").read_text(encoding="utf-8"))["meta"]
    assert meta["execution"] == "sequential"


def test_bad_scenario_values_and_sweep_values_exit_2(tmp_path: Path) -> None:
    base = (
        'name = "t"\ndim = 2\nt_final = 1.0\nx0 = [[-5.0, 0.0]]\n[system]\ntype = "linear"\n'
        'A = [[-1.0, 0.0], [0.0, -1.0]]\nx_star = [0.0, 0.0]\n[[obstacles]]\ntype = "sphere"\n'
        'center = [-2.0, 0.0]\nradius = 0.5\n'
    )
    cases = {
        "rho": base + "[modulation]\nrho = -1\n",
        "gamma": base + "[filter]\ngamma = nan\n",
        "x0[0]": base.replace("[[-5.0, 0.0]]", "[[-2.0, 0.0]]"),
    }
    for field_name, text in cases.items():
        f = tmp_path / f"bad_{field_name[:3]}.toml"
        f.write_text(text, encoding="utf-8")
        out = str(tmp_path / "o")
        res = run_cli("compare", "--scenario", str(f), "--workers", "0", "--out", out)
        assert res.returncode == 2 and field_name in res.stderr, res.stderr
        assert len(res.stderr.strip().splitlines()) == 1
    for args, text in (
        (("--scenario", "fig5-case1", "--param", "gamma=0.5,1"), "no parameter"),
        (("--scenario", "fig5-case1", "--param", "rho=-1,1"), "rho=-1"),
        (("--scenario", "tau-sweep", "--param", "tau=-1,1"), "tau=-1"),
    ):
        res = run_cli("sweep", *args, "--workers", "0", "--out", str(tmp_path / "s"))
        assert res.returncode == 2 and text in res.stderr, res.stderr


# -- issue 8: reports that decide, a CLI without rough edges ------------------------------------
def test_report_opens_with_a_verdict(compared: tuple[Path, str]) -> None:
    out, stdout = compared
    md = (out / "report.md").read_text(encoding="utf-8")
    html = (out / "report.html").read_text(encoding="utf-8")
    assert md.index("## Summary") < md.index("## Dynamical-system scenarios: per scenario")
    summary = md.split("## Summary", 1)[1].split("\n## ", 1)[0]
    assert "collision-free [%, 95 % CI]" in summary and "Recommendation" in summary
    rec = [line for line in summary.splitlines() if line[:2] in ("1.", "2.", "3.", "4.")]
    # nominal collides twice in 'tiny' (of 2 trajectories): ranked last, not trusted
    ds_rec = rec[:3]
    assert ds_rec[-1].startswith("3. nominal") and "do not trust" in ds_rec[-1]
    assert "collides in 2 of 2 trajectories (100 %)" in ds_rec[-1]
    # 'tiny' stops at t = 2 s before any trajectory reaches the goal: collision-free, but not
    # trusted (trust needs the task done in every run)
    assert ds_rec[0].startswith("1. edsm") and "**trust**" not in ds_rec[0]
    assert "does not finish the task**: converged in 0 of 2 trajectories (0 %)" in ds_rec[0]
    # a collision is red, and a colliding method never gets the "best" mark
    assert '<td class="bad">2 ✗</td>' in html
    tiny = html.split('<h3 id="tiny">', 1)[1]
    nominal_row = next(line for line in tiny.splitlines() if "<td>nominal</td>" in line)
    assert 'class="best"' not in nominal_row and nominal_row.startswith('<tr class="bad">')
    assert "**-0.35**" not in md and "-0.35 ✗" in md
    # timing: median and p99 only (max stays in the CSV)
    assert "max [µs]" not in md and "p99 [µs]" in md
    assert "t_max_us" in (out / "results.csv").read_text(encoding="utf-8").splitlines()[0]
    # figures say which seed they show
    assert "the figures show seed 0" in md
    # the terminal starts with the verdict and fits 100 columns
    assert stdout.startswith("Summary, Dynamical-system scenarios")
    assert max(len(line) for line in stdout.splitlines() if not line.startswith("wrote ")) <= 100


@pytest.mark.parametrize(
    ("patch", "key"),
    [
        ("[modulation]\nroh = 2.0\n", "'roh' in [modulation] (did you mean 'rho'?)"),
        ("[filter]\ninput_limit = [-1.0, 1.0]\n", "'input_limit' in [filter]"),
        ("[filtre]\ngamma = 1.0\n", "unknown table 'filtre' in the top level"),
        ('[[obstacles]]\ntype = "sphere"\ncentre = [3.0, 3.0]\nradius = 0.5\n', "'centre'"),
    ],
)
def test_unknown_scenario_keys_are_errors(
    tmp_path: Path, patch: str, key: str, capsys: pytest.CaptureFixture[str]
) -> None:
    from edsm_qp.cli import main

    f = tmp_path / "typo.toml"
    f.write_text(TINY + patch, encoding="utf-8")
    assert main(["compare", "--scenario", str(f), "--workers", "0", "--out",
                 str(tmp_path / "o")]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1, lines
    assert key in lines[0] and str(f) in lines[0] and "allowed:" in lines[0]
    assert not (tmp_path / "o").exists()


def test_bad_value_errors_name_the_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from edsm_qp.cli import main

    f = tmp_path / "big.toml"
    f.write_text(TINY.replace("radius = 0.5", 'radius = "big"'), encoding="utf-8")
    assert main(["compare", "--scenario", str(f), "--workers", "0", "--out",
                 str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert str(f) in err and "'big'" in err and len(err.strip().splitlines()) == 1


def test_scenarios_show_prints_a_file_to_copy(tmp_path: Path) -> None:
    from edsm_qp.compare import load_ds_scenario

    res = run_cli("scenarios", "--show", "fig6-double-integrator")
    assert res.returncode == 0, res.stderr
    first = res.stdout.splitlines()[0]
    assert first.startswith("# ") and first.endswith("fig6-double-integrator.toml")
    assert Path(first[2:]).is_file()
    copy = tmp_path / "mine.toml"
    copy.write_text(res.stdout, encoding="utf-8")
    assert load_ds_scenario(copy).name == "fig6-double-integrator"
    bad = run_cli("scenarios", "--show", "nope")
    assert bad.returncode == 2 and "unknown scenario 'nope'" in bad.stderr


def test_out_naming_a_file_is_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from edsm_qp.cli import main

    f = tmp_path / "taken"
    f.write_text("x", encoding="utf-8")
    for sub in (["compare", "--scenario", "fig5-case1"], ["sweep", "--scenario", "fig5-case1",
                                                         "--param", "rho=1,2"]):
        assert main([*sub, "--workers", "0", "--out", str(f)]) == 2
        res = capsys.readouterr()
        assert res.out == ""
        assert res.err.strip().splitlines() == [
            f"edsm-qp: error: --out {str(f)!r} is an existing file, not a directory; give a "
            "directory"]


def test_report_rebuilds_and_resume_skips_finished_rows(
    compared: tuple[Path, str], tmp_path: Path, tiny: Path
) -> None:
    import shutil

    out = tmp_path / "copy"
    shutil.copytree(compared[0], out)
    (out / "report.md").unlink()
    (out / "report.html").unlink()
    res = run_cli("report", str(out), "--quiet")
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip().splitlines() == [
        f"5 rows; wrote {out / 'report.md'}, {out / 'report.html'}"]
    md = (out / "report.md").read_text(encoding="utf-8")
    assert "## Summary" in md and "### tiny\n" in md and "\n| edsm+qp |" in md
    assert "figures/tiny_trajectories.png" in md  # redrawn from DIR/traces
    # the same run with --resume runs nothing and keeps every row
    res = run_cli(
        "compare", "--scenario", str(tiny), "--scenario", "paper-case1",
        "--method", "nominal", "--method", "edsm", "--method", "edsm+qp",
        "--method", "pn", "--method", "pn+edsm", "--workers", "0", "--out", str(out),
        "--resume", "--json", "--no-figures",
    )
    assert res.returncode == 0, res.stderr
    data = json.loads(res.stdout)
    assert data["runs"] == 5 and "5 rows resumed" in data["execution"]
    assert [m["method"] for m in data["summary"]["ds"]["methods"]] == ["nominal", "edsm",
                                                                       "edsm+qp"]
    nominal = data["summary"]["ds"]["methods"][0]
    assert nominal["collision_free"] == 0.0 and nominal["collision_free_ci"][1] < 0.85
    bad = run_cli("report", str(tmp_path / "nothing"))
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1


def test_large_sweep_asks_for_yes(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from edsm_qp.cli import main

    assert main(["sweep", "--scenario", "tau-sweep", "--param", "tau=0.1:3:3000",
                 "--workers", "0", "--out", str(tmp_path / "s")]) == 2
    assert capsys.readouterr().err.strip().splitlines() == [
        "edsm-qp: error: this sweep is 3000 runs (more than 2000); pass --yes to run it, or "
        "use fewer values / seeds"]
    assert not (tmp_path / "s").exists()


def test_sweep_prints_the_run_count_and_an_estimate(tiny: Path, tmp_path: Path) -> None:
    res = run_cli("sweep", "--scenario", str(tiny), "--param", "rho=0.5:2:20",
                  "--workers", "0", "--no-figures", "--out", str(tmp_path))
    assert res.returncode == 0, res.stderr
    first = res.stdout.splitlines()[0]
    assert first.startswith("sweep: 20 runs, estimated ~") and "per run on 1 worker" in first
    assert "(min–max)" not in res.stdout  # a deterministic scenario: one seed, no spread


def test_interrupt_under_dask_is_one_line(tmp_path: Path) -> None:
    import socket

    pytest.importorskip("distributed")
    busy = socket.socket()  # dask's dashboard port taken: no "Port 8787 is already in use"
    try:
        busy.bind(("127.0.0.1", 8787))
        busy.listen()
    except OSError:
        pass  # already taken by someone else: the same situation
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.Popen(
        [sys.executable, "-m", "edsm_qp.cli", "compare", "--scenario", "random-2d",
         "--seeds", "100", "--workers", "2", "--no-figures", "--out", str(tmp_path)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT, env=env,
        start_new_session=True,  # Ctrl-C in a terminal signals the whole process group
        preexec_fn=default_sigint,
    )
    csv_path = tmp_path / "results.csv"
    wait_for_lines(csv_path, 3, timeout=150)
    os.killpg(proc.pid, signal.SIGINT)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 130
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("edsm-qp: interrupted;"), err
    assert "Traceback" not in err and out == ""
    with csv_path.open(encoding="utf-8") as fh:
        assert len(list(csv.DictReader(fh))) >= 2
    busy.close()


def test_bench_json_and_no_banners(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    import edsm_qp.bench as bench
    from edsm_qp.cli import main

    monkeypatch.setattr(bench, "available_areas", lambda: ["fine"])
    monkeypatch.setattr(bench, "run_area", lambda name, quick=False: {
        "results": [{"name": "call", "median_us": 1.5, "p95_us": 2.0, "max_us": 3.0}]})
    assert main(["bench", "--json", "--no-figures", "--out", str(tmp_path)]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["fine"]["results"][0]["median_us"] == 1.5
    # C-level banners (HiGHS prints its copyright on fd 1) do not reach the terminal
    code = ("import os\nfrom edsm_qp.bench import _silenced\nwith _silenced():\n"
            "    os.write(1, b'Running HiGHS banner\\n')\n    print('py banner')\nprint('after')")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT,
                         env=dict(os.environ, PYTHONPATH=str(ROOT)), timeout=60)
    assert res.stdout == "after\n" and res.stderr == ""


def test_examples_without_matplotlib_say_what_to_install(tmp_path: Path) -> None:
    env = _env_without("matplotlib", tmp_path)
    res = subprocess.run([sys.executable, str(ROOT / "examples" / "fig6_double_integrator.py")],
                         capture_output=True, text=True, timeout=60, env=env, cwd=tmp_path)
    assert res.returncode == 1
    assert res.stderr.strip() == 'this example needs matplotlib: pip install -e ".[plot]"'
