"""The normalised projection QP solved by Clarabel directly, and the optimality check of a
filter's answer against it (shared by ``test_qp_fuzz.py`` and ``test_native.py``)."""

from __future__ import annotations

import numpy as np

from edsm_qp.qp import ProjectionSpec


def clarabel_delta(spec: ProjectionSpec, nd) -> np.ndarray:
    """The normalised projection QP solved by Clarabel directly (interior point)."""
    import clarabel
    import scipy.sparse as sp

    from edsm_qp.qp.projection import INACTIVE, slack_linear_weight

    nz, N = spec.nz, spec.n_rows
    act = nd.b > INACTIVE
    Ga, ba = nd.G[act], nd.b[act]
    k = int(act.sum())
    P = sp.diags(np.concatenate([spec.w, np.full(k, spec.slack_weight)])).tocsc()
    q = np.concatenate([-spec.w * nd.r,
                        np.full(k, slack_linear_weight(spec, nd.r, nd.zl, nd.zu))])
    eq = np.isfinite(nd.zl) & (nd.zl == nd.zu)
    rows_A, rows_b, cones = [], [], []
    I = np.eye(nz + k)
    if eq.any():
        rows_A.append(I[:nz][eq])
        rows_b.append(nd.zl[eq])
        cones.append(clarabel.ZeroConeT(int(eq.sum())))
    ineq_A = [-np.hstack([Ga, np.eye(k)]), -I[nz:]]
    ineq_b = [-ba, np.zeros(k)]
    up = np.isfinite(nd.zu) & ~eq
    lo = np.isfinite(nd.zl) & ~eq
    ineq_A += [I[:nz][up], -I[:nz][lo]]
    ineq_b += [nd.zu[up], -nd.zl[lo]]
    A_in = np.vstack(ineq_A)
    rows_A.append(A_in)
    rows_b.append(np.concatenate(ineq_b))
    cones.append(clarabel.NonnegativeConeT(A_in.shape[0]))
    st = clarabel.DefaultSettings()
    st.verbose = False
    st.tol_gap_abs = st.tol_gap_rel = st.tol_feas = 1e-10
    solver = clarabel.DefaultSolver(P, q, sp.csc_matrix(np.vstack(rows_A)),
                                    np.concatenate(rows_b), cones, st)
    sol = solver.solve()
    del N
    return np.asarray(sol.x[:nz]), str(sol.status) == "Solved"


def qp_cost(spec: ProjectionSpec, nd, delta: np.ndarray) -> float:
    """The normalised QP's objective at ``delta`` with the least slacks."""
    from edsm_qp.qp.projection import INACTIVE, slack_linear_weight

    act = nd.b > INACTIVE
    s = np.maximum(nd.b[act] - nd.G[act] @ delta, 0.0)
    lin = slack_linear_weight(spec, nd.r, nd.zl, nd.zu)
    return float(0.5 * spec.w @ (delta - nd.r) ** 2 + 0.5 * spec.slack_weight * s @ s
                 + lin * s.sum())


def assert_optimal(spec: ProjectionSpec, nd, got: np.ndarray, tol: float) -> float:
    """``got`` is the optimum: Clarabel's point to ``tol`` where Clarabel reports "Solved",
    and never a higher cost than Clarabel's point (Clarabel may stop early, e.g. at its
    iteration limit: then only the cost comparison is made)."""
    delta, solved = clarabel_delta(spec, nd)
    delta = np.clip(delta, nd.zl, nd.zu)  # an interior-point answer can be off the box by eps
    ours, theirs = qp_cost(spec, nd, got), qp_cost(spec, nd, delta)
    assert ours <= theirs + 1e-5 * (1.0 + abs(theirs)), (ours, theirs)
    if not solved:
        return 0.0
    err = float(np.abs(got - delta).max() / (1.0 + np.abs(delta).max()))
    assert err <= tol, err
    return err
