"""Build of the optional compiled exact path (``edsm_qp._native``); everything else is in
``pyproject.toml``.  ``optional=True``: where no C compiler is found the package installs
without it and ``SafetyFilter(solver="exact")`` answers through DAQP instead.

The header ``edsm_qp/_constants.h`` (the numbers C shares with Python) is regenerated here
from ``edsm_qp/constants.py``, loaded by file path (the package itself is not imported)."""

import runpy
from pathlib import Path

from setuptools import Extension, setup

_HERE = Path(__file__).resolve().parent
_HEADER = _HERE / "edsm_qp" / "_constants.h"
_text = runpy.run_path(str(_HERE / "edsm_qp" / "constants.py"))["c_header"]()
if not _HEADER.exists() or _HEADER.read_text() != _text:
    _HEADER.write_text(_text)

setup(
    ext_modules=[
        Extension(
            "edsm_qp._native",
            ["edsm_qp/_native.c"],
            depends=["edsm_qp/_constants.h"],
            extra_compile_args=["-O2", "-std=c99"],
            optional=True,
        )
    ]
)
