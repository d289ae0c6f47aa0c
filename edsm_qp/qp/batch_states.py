r"""The solve of :meth:`~edsm_qp.qp.filter.SafetyFilter.filter_batch`: ``K`` states, exactly.

The same QP as one call for every state (normalisation :func:`edsm_qp.qp.problem.normalise`,
rows :mod:`edsm_qp.qp.rows`, tolerances).  :func:`solve_states_compiled` runs the compiled exact
path (one C loop over the states) and hands the states it defers to :func:`solve_states`, the
numpy reference: :func:`edsm_qp.qp.batch.solve_batch_enum` (every working set at once), then
the vectorised active-set method :func:`edsm_qp.qp.batch.solve_batch_rows` (up to
:data:`BATCH_MAX_ROWS` rows), then one DAQP solve per state left (and for every state with more
rows).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from edsm_qp.constants import CODE_DEFER, CODE_SHORTCUT, CODE_SLACK, TINY
from edsm_qp.qp.batch import solve_batch_enum, solve_batch_rows
from edsm_qp.qp.problem import normalise_batch
from edsm_qp.qp.projection import ProjectionSpec
from edsm_qp.qp.rows import unit_rows_batch

__all__ = ["BATCH_MAX_ROWS", "solve_states", "solve_states_compiled"]

#: filter_batch solves all states at once (:func:`edsm_qp.qp.batch.solve_batch_rows`) up to
#: this many obstacle rows, one DAQP solve per state above **[our choice]**: on the 2-D cbfpy
#: scenes (``edsm_qp/testing/cbf_scenes.py``, 2,000 states, loaded machine) the vectorised
#: solve ran ~6e4 states/s with 5 circles but ~2.5e3 with 20 (more iterations, larger
#: working sets), where a DAQP loop ran ~3.7e4
BATCH_MAX_ROWS = 10

#: ``solve_states``' answer: value, status, slack, active, violated, solver, scale, iterations
States = tuple[Any, ...]


def solve_states_compiled(
    ws: Any, R: np.ndarray, Fa: np.ndarray, Gr: np.ndarray, target: np.ndarray,
    norm: np.ndarray, zl: np.ndarray, zu: np.ndarray,
    rest: Callable[..., States],
) -> States:
    """The states by the compiled exact path (workspace ``ws``), state by state in C; the
    states it defers go to ``rest`` (:func:`solve_states` with the filter's settings, same
    arguments).  ``R, Fa, zl, zu (K, n)``, ``Gr (K, N, n)``, ``target, norm (K, N)``."""
    K, n = R.shape
    N = Gr.shape[1]
    out = np.empty((K, n + N))
    outb = np.empty((K, 2 * N), dtype=bool)
    codes = np.empty(K, dtype=np.intc)
    iters = np.empty(K, dtype=np.intc)
    scale = np.empty(K)
    ws.batch(np.ascontiguousarray(Gr), np.ascontiguousarray(target),
             np.ascontiguousarray(R), zl, zu, out, outb, codes, iters, scale)
    value, slack = out[:, :n], out[:, n:]
    active, violated = outb[:, :N], outb[:, N:]
    short = codes == CODE_SHORTCUT
    scale[short] = np.maximum(np.abs(value[short]).max(axis=1), TINY)
    status = np.where(codes == CODE_SLACK, "solved_with_slack", "solved").astype(object)
    solver = np.where(short, "shortcut", "exact").astype(object)
    its = iters.astype(int)
    left = np.flatnonzero(codes >= CODE_DEFER)
    if left.size:  # the Python path, exactly (DAQP where its batch solvers do not settle)
        sub = rest(R[left], Fa[left], Gr[left], target[left], norm[left], zl[left], zu[left])
        arrays: list[np.ndarray] = [value, status, slack, active, violated, solver, scale, its]
        for arr, part in zip(arrays, sub):
            arr[left] = part
    return value, status.astype(str), slack, active, violated, solver.astype(str), scale, its


def solve_states(
    spec: ProjectionSpec, R: np.ndarray, Fa: np.ndarray, Gr: np.ndarray, target: np.ndarray,
    norm: np.ndarray, zl: np.ndarray, zu: np.ndarray, upper: np.ndarray | None,
    slack_tol: float, active_tol: float, daqp: Callable[[], Any],
) -> States:
    """The states in numpy (the reference of the compiled path): value, status, slack,
    active, violated, solver, scale, iterations.  ``upper``: the upper-part indices (None:
    none), ``slack_tol`` / ``active_tol`` the filter's [dimensionless], ``daqp()`` its DAQP
    core for the states solved one by one."""
    N = Gr.shape[1]
    G, b = unit_rows_batch(target, Gr, norm)
    z0, gap, sigma, solve, rn, zln, zun, bn = normalise_batch(R, zl, zu, G, b)
    value = z0.copy()
    solver = np.full(R.shape[0], "shortcut", dtype=object)
    iters = np.zeros(R.shape[0], dtype=int)
    idx = np.flatnonzero(solve)
    if idx.size:
        sg = sigma[idx, None]
        Gi = G[idx]
        if N <= BATCH_MAX_ROWS:
            # small problems: every working set at once; the rest by the active-set loop
            delta, conv = solve_batch_enum(spec, rn, zln, zun, Gi, bn)
            iters[idx] = 1
            rest = np.flatnonzero(~conv)
            if rest.size:
                d2, c2, its = solve_batch_rows(spec, rn[rest], zln[rest], zun[rest],
                                               Gi[rest], bn[rest])
                delta[rest], conv[rest] = d2, c2
                iters[idx[rest]] = its
            solver[idx] = "batch"
        else:  # many rows: one exact DAQP solve per state is faster
            delta = np.empty_like(rn)
            conv = np.zeros(idx.size, dtype=bool)
        for j in np.flatnonzero(~conv):  # one by one, exactly
            raw = daqp().solve(rn[j], zln[j], zun[j], Gi[j], bn[j])
            if not raw.ok or raw.z is None:  # pragma: no cover - DAQP solves these
                raise RuntimeError(f"DAQP failed on a batch state: {raw.status}")
            delta[j] = raw.z
            iters[idx[j]] += raw.iterations
            solver[idx[j]] = "daqp"
        delta = np.minimum(np.maximum(delta, zln), zun)
        value[idx] = z0[idx] + sg * delta
    np.maximum(value, zl, out=value)
    np.minimum(value, zu, out=value)
    if upper is not None:
        value[:, upper] = Fa[:, upper]
    rows_gap = gap - np.einsum("kin,kn->ki", G, value - z0)
    short = np.maximum(rows_gap, 0.0)
    scale = np.where(solve, sigma, np.maximum(np.abs(z0).max(axis=1), TINY))
    violated = short > slack_tol * sigma[:, None]
    violated &= solve[:, None]
    active = rows_gap >= -active_tol * scale[:, None]
    slack = short * norm
    status = np.where(violated.any(axis=1), "solved_with_slack", "solved")
    return value, status, slack, active, violated, solver.astype(str), scale, iters
