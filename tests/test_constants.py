"""One source for the numbers Python and C share: ``edsm_qp/constants.py``, the header
generated from it (``edsm_qp/_constants.h``, committed) and the compiled extension."""

from __future__ import annotations

import runpy
from pathlib import Path

import pytest

from edsm_qp import constants
from edsm_qp.qp import exact

ROOT = Path(__file__).resolve().parents[1]


def test_committed_header_is_a_fresh_generation() -> None:
    fresh = runpy.run_path(str(ROOT / "edsm_qp" / "constants.py"))["c_header"]()
    assert (ROOT / "edsm_qp" / "_constants.h").read_text() == fresh
    assert fresh == constants.c_header()


def test_header_defines_every_shared_name_once() -> None:
    text = constants.c_header()
    for name in constants.C_CONSTANTS:
        assert text.count(f"#define {name} ") == 1
        assert name in constants.__all__


def test_exact_codes_are_the_constants() -> None:
    assert (exact.SOLVED, exact.SLACK, exact.SHORTCUT, exact.DEFER, exact.NONFINITE,
            exact.SOLVE) == (constants.CODE_SOLVED, constants.CODE_SLACK,
                             constants.CODE_SHORTCUT, constants.CODE_DEFER,
                             constants.CODE_NONFINITE, constants.CODE_SOLVE)
    codes = [getattr(constants, n) for n in constants.C_CONSTANTS if n.startswith("CODE_")]
    assert len(set(codes)) == len(codes)


@pytest.mark.skipif(not exact.native_available(), reason="extension not built")
def test_extension_reports_the_same_numbers() -> None:
    import importlib

    native = importlib.import_module("edsm_qp._native")
    for name in constants.C_CONSTANTS:
        py_name = name[len("CODE_"):] if name.startswith("CODE_") else name
        assert getattr(native, py_name) == getattr(constants, name), name
