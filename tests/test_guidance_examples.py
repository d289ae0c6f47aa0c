"""The Fig. 7-10 example scripts run and write their PNGs (into a temporary directory)."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType

import pytest

pytest.importorskip("matplotlib")

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _load(name: str, out: Path, monkeypatch: pytest.MonkeyPatch) -> ModuleType:
    spec = importlib.util.spec_from_file_location(name, EXAMPLES / f"{name}.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    monkeypatch.setitem(sys.modules, name, mod)
    spec.loader.exec_module(mod)
    if hasattr(mod, "OUT"):
        monkeypatch.setattr(mod, "OUT", out)
    return mod


@pytest.mark.parametrize("name, png", [
    ("fig8_paper_case2", "fig8_paper_case2.png"),  # also exercises fig7's plot_case
    ("fig9_tau_sweep", "fig9_tau_sweep.png"),
    ("fig10_alpha_sweep", "fig10_alpha_sweep.png"),
])
def test_example_writes_its_figure(name: str, png: str, tmp_path: Path,
                                   monkeypatch: pytest.MonkeyPatch) -> None:
    _load("fig7_paper_case1", tmp_path, monkeypatch)  # fig8 imports it from sys.modules
    _load(name, tmp_path, monkeypatch).main()
    out = tmp_path / png
    assert out.is_file() and out.stat().st_size > 10_000
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
