"""The Fig. 5 and Fig. 6 example scripts: their printed numbers and their PNGs."""

from __future__ import annotations

import importlib.util
import re
import sys
from pathlib import Path

import pytest

pytest.importorskip("matplotlib")

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _run(name: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys) -> str:
    monkeypatch.syspath_prepend(str(EXAMPLES))
    import _plotting

    monkeypatch.setattr(_plotting, "OUTPUT", tmp_path)
    spec = importlib.util.spec_from_file_location(name, EXAMPLES / f"{name}.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    monkeypatch.setitem(sys.modules, name, mod)
    spec.loader.exec_module(mod)
    mod.main()
    png = tmp_path / f"{name}.png"
    assert png.is_file() and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    return capsys.readouterr().out


def test_fig5_every_modulated_trajectory_avoids_and_converges(tmp_path, monkeypatch, capsys):
    out = _run("fig5_free_vectors", tmp_path, monkeypatch, capsys)
    hs = [float(v) for v in re.findall(r"min h = (-?[0-9.e+-]+)", out)]
    assert len(hs) == 14 and min(hs) > 0.0
    finals = [float(v) for v in re.findall(r"final \|x - x\*\| = ([0-9.e+-]+)", out)]
    assert len(finals) == 10 and max(finals) < 1e-3


def test_fig6_dsm_breaks_the_upper_part_edsm_keeps_it(tmp_path, monkeypatch, capsys):
    out = _run("fig6_double_integrator", tmp_path, monkeypatch, capsys)
    rows = re.findall(r"^(DSM|EDSM).*min h = (-?[0-9.e+-]+), max \|x1' - x2\| = ([0-9.e+-]+)",
                      out, re.M)
    assert len(rows) == 6
    for method, h, viol in rows:
        assert float(h) > 0.0
        assert (float(viol) > 0.5) if method == "DSM" else (float(viol) == 0.0)
