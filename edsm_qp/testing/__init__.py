"""Test support, not user API: seeded generators shared by the test suite and the benchmarks.

Nothing here is part of the library's public interface or its compatibility promise; the
modules exist so that ``tests/`` and :mod:`edsm_qp.bench` draw the *same* seeded problems
(a benchmark's timings are then measured on the cases the tests hold correct).

* :mod:`edsm_qp.testing.qp_fuzz` — the seeded fuzz of :class:`~edsm_qp.qp.SafetyFilter`
  (``tests/test_qp_fuzz.py``, ``tests/test_native.py``, ``edsm_qp.bench.qp``);
* :mod:`edsm_qp.testing.cbf_scenes` — the 2-D circle scenes of the cbfpy comparison and of the
  batch benchmark (``edsm_qp.bench.qp``, ``benchmarks/bench_filter_batch.py``,
  ``tests/test_qp_core.py``).

Helpers that only the tests use live in ``tests/support/`` instead.  Layer: this package may
import the library (it builds filters), and only :mod:`edsm_qp.bench` above it imports it.
"""

__all__: list[str] = []
