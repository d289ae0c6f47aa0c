"""Reports of a comparison or a sweep: Markdown, self-contained HTML, PNG figures.

:func:`write_report` turns the tidy rows (and the traces of seed 0 and of the worst seed per
scenario × method) of a comparison into

* ``report.md`` — a table of contents, then a ``## Summary`` (:func:`verdict_sections`: the
  verdict rules and thresholds of :mod:`~edsm_qp.report.rules`, then per scenario kind and
  method the verdict, the collision-free and task rates with Wilson 95 % intervals over every
  seed, the worst clearance per measure, the evidence of every rule, the median time, and a
  ranked recommendation), then per scenario a description, its table (units in every header,
  "best" in bold only among the collision-free methods, the column of a broken rule marked ✗)
  and its figures with captions, the methods, a timing table and a "how this was run" block
  (versions, command, seeds);
* ``report.html`` — the same, self-contained: figures embedded as base64 PNGs, best values
  green, broken rules red with ✗; tables scroll with their first column kept in view;
* ``figures/*.png`` (150 dpi) — per scenario: trajectories with the obstacles drawn, and
  clearance and input (DS) / overload (UAV) histories of every start, of seed 0, and the same
  of each method's worst seed where it is another (``*_worst_seed<k>_*.png``).

A scenario kind (``"ds"``, ``"uav"``, or a new one) plugs into the summary and the tables with
:func:`register_kind`.  :func:`load_results` / :func:`load_traces` read a run directory back
(``edsm-qp report DIR``).  :func:`write_sweep_report` does the same for a parameter sweep (line
plots with the min–max over seeds for one parameter, heat maps of the mean and of the spread
for two).  Figures need matplotlib (the ``plot`` extra); without it the reports are written
without figures and :data:`PLOT_HINT` says what to install.  matplotlib is imported only
inside the plotting functions (never by ``import edsm_qp``), with the non-interactive Agg
backend.

Modules (one concept each): :mod:`~edsm_qp.report.style` (colours, matplotlib, number format),
:mod:`~edsm_qp.report.tables` (scenario kinds' columns, aggregation, best / bad marks, terminal
tables), :mod:`~edsm_qp.report.rules` (the verdict rules and thresholds),
:mod:`~edsm_qp.report.verdict` (rates, ranking, recommendation),
:mod:`~edsm_qp.report.descriptions` (a line per scenario and method),
:mod:`~edsm_qp.report.files` (result files, traces, run info),
:mod:`~edsm_qp.report.figures` and ``figures_ds`` / ``figures_uav`` / ``figures_multirotor``
(figures per scenario kind), ``figures_timing`` (the per-run latency distribution),
:mod:`~edsm_qp.report.documents` (one document model rendered as Markdown and as HTML),
:mod:`~edsm_qp.report.comparison` (:func:`write_report`) and :mod:`~edsm_qp.report.sweep`
(:func:`write_sweep_report`).
"""

from __future__ import annotations

# The standard-library and typing names below were module attributes of the single-file
# ``edsm_qp.report``; they are kept so that ``dir(edsm_qp.report)`` does not lose a name.
import base64  # noqa: F401
import html  # noqa: F401
import math  # noqa: F401
import platform  # noqa: F401
import sys  # noqa: F401
from collections.abc import Mapping, Sequence  # noqa: F401
from dataclasses import dataclass  # noqa: F401
from pathlib import Path  # noqa: F401
from typing import Any  # noqa: F401

import numpy as np  # noqa: F401

from ..compare.metrics import HIGHER_IS_BETTER, LOWER_IS_BETTER  # noqa: F401
from .comparison import write_report
from .figures import make_figures
from .files import load_results, load_traces, run_info, save_trace
from .style import PLOT_HINT, fmt, plotting_available
from .sweep import PARAM_UNITS, SWEEP_LABELS, sweep_points, write_sweep_report
from .tables import (
    DS_SUMMARY,
    KINDS,
    TERMINAL_HEADERS,
    TERMINAL_SKIP,
    TERMINAL_WIDTH,
    TIMING,
    UAV_SUMMARY,
    VIOLATION_TOL,
    KindReport,
    format_table,
    register_kind,
    summarize,
    table_marks,
)
from .verdict import (
    method_verdicts,
    rank_methods,
    recommendation,
    verdict_cells,
    verdict_sections,
    wilson,
)

__all__ = [
    "DS_SUMMARY",
    "KINDS",
    "PARAM_UNITS",
    "PLOT_HINT",
    "SWEEP_LABELS",
    "TERMINAL_HEADERS",
    "TERMINAL_SKIP",
    "TERMINAL_WIDTH",
    "TIMING",
    "UAV_SUMMARY",
    "VIOLATION_TOL",
    "KindReport",
    "fmt",
    "format_table",
    "load_results",
    "load_traces",
    "make_figures",
    "method_verdicts",
    "plotting_available",
    "rank_methods",
    "recommendation",
    "register_kind",
    "run_info",
    "save_trace",
    "summarize",
    "sweep_points",
    "table_marks",
    "verdict_cells",
    "verdict_sections",
    "wilson",
    "write_report",
    "write_sweep_report",
]

