"""Helpers shared by several test modules (no tests here; test modules never import each other).

* :mod:`support.clutter_harness` — closed loops on many seeded clutter scenes integrated as one
  batch (``test_clutter_safety.py``);
* :mod:`support.guidance_harness` — the Γ-invariance study of the planar and 3-D guidance tests;
* :mod:`support.qp_optimum` — the normalised projection QP solved by Clarabel directly, and the
  optimality check against it (``test_qp_fuzz.py``, ``test_native.py``).

Importable as ``support`` because pytest puts ``tests/`` (a directory without ``__init__.py``)
on ``sys.path`` when it collects the test modules there.  Generators that the benchmarks use as
well live in :mod:`edsm_qp.testing`.
"""
