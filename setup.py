"""Build of the optional compiled exact path (``edsm_qp._native``); everything else is in
``pyproject.toml``.  ``optional=True``: where no C compiler is found the package installs
without it and ``SafetyFilter(solver="exact")`` answers through DAQP instead."""

from setuptools import Extension, setup

setup(
    ext_modules=[
        Extension(
            "edsm_qp._native",
            ["edsm_qp/_native.c"],
            extra_compile_args=["-O2", "-std=c99"],
            optional=True,
        )
    ]
)
