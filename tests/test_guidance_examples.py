"""The Fig. 7-10 and 3-D guidance example scripts run and write their PNGs (into a temporary
directory)."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest

from edsm_qp.guidance import load_scenario, simulate

pytest.importorskip("matplotlib")

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _load(name: str, out: Path, monkeypatch: pytest.MonkeyPatch) -> ModuleType:
    monkeypatch.syspath_prepend(str(EXAMPLES))  # the scripts import _plotting by name
    import _plotting

    monkeypatch.setattr(_plotting, "OUTPUT", out)  # every script saves through _plotting.save
    spec = importlib.util.spec_from_file_location(name, EXAMPLES / f"{name}.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    monkeypatch.setitem(sys.modules, name, mod)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.parametrize("name, png", [
    ("fig8_paper_case2", "fig8_paper_case2.png"),  # also exercises fig7's plot_case
    ("fig9_tau_sweep", "fig9_tau_sweep.png"),
    ("fig10_alpha_sweep", "fig10_alpha_sweep.png"),
    ("guidance_3d", "guidance_3d.png"),
])
def test_example_writes_its_figure(name: str, png: str, tmp_path: Path,
                                   monkeypatch: pytest.MonkeyPatch) -> None:
    _load("fig7_paper_case1", tmp_path, monkeypatch)  # fig8 imports it from sys.modules
    _load(name, tmp_path, monkeypatch).main()
    out = tmp_path / png
    assert out.is_file() and out.stat().st_size > 10_000
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_robustness_study_is_seeded_and_sigma_zero_is_the_plain_law(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    mod = _load("robustness_study", tmp_path, monkeypatch)
    settings = (("power, tau = 1.0", {"xi_form": "power", "tau": 1.0}),)
    a = mod.main(seeds=1, sigmas=(0.0, 2.0), settings=settings)
    b = mod.main(seeds=1, sigmas=(2.0,), settings=settings)
    assert (tmp_path / "robustness_study.png").is_file()
    key = ("power, tau = 1.0", 2.0)
    assert a[key][0].min_clearance.tolist() == b[key][0].min_clearance.tolist()  # seeded
    sc = mod.manoeuvring_target(load_scenario("paper-case1"), np.random.default_rng(7))
    plain = simulate(sc, "pn+edsm", tau=1.0).metrics
    assert a["power, tau = 1.0", 0.0][0].min_clearance.tolist() == plain.min_clearance.tolist()
    assert a[key][0].min_clearance.min() != plain.min_clearance.min()  # the error acts
