"""Many seeded scenes in one batch, each state seeing only its own scene's obstacles.

Stacking scenes side by side in one :class:`~edsm_qp.ObstacleSet` (``clutter_harness``) costs
``O(S²)`` per call: every state is evaluated against every scene's obstacles.  Here the batch
path of the safe rule (:func:`edsm_qp.modulation.safe.fast_batch`, what ``EDSM.modulate`` runs
on a ``(K, n)`` batch) is given the settings of an EDSM whose obstacle set is replaced by a
*row-wise* one: row ``k`` of the batch sees the ``N`` obstacles of scene ``rows[k]`` (scenes with
fewer obstacles are padded with obstacles 1e20 away, beyond influence).  Same formulas as
:class:`~edsm_qp.ExpandedObstacle` and the quadric :class:`~edsm_qp.Ellipsoid`, re-written per
row; ``test_row_scenes_equal_the_real_edsm`` holds a row-wise call equal to ``EDSM.modulate``
of each scene's own obstacles (pads included), so a run here is that scene's run.

Scenes: static; expanded balls (second order, ``upper`` = positions) or rotated quadric
ellipsoids (first order).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from edsm_qp import EDSM, Ellipsoid, ExpandedObstacle
from edsm_qp.modulation.common import Brake
from edsm_qp.modulation.safe import fast_batch
from edsm_qp.simulate import rk4_stages

#: Where padding obstacles sit: h ~ 1e20 puts them beyond influence for power(ρ <= 3).
FAR = 1e20


class RowBalls:
    """Static expanded balls per scene: ``C (S, N, d)``, ``R``, ``alpha``, ``k`` ``(S, N)``."""

    def __init__(self, C, R, alpha, k):
        self.C, self.R, self.alpha, self.k = C, R, alpha, k
        self.d = C.shape[2]
        self.dim = 2 * self.d
        self.rows = np.zeros(0, dtype=int)

    def __len__(self):
        return self.C.shape[1]

    def obstacles(self, s):
        """The real obstacles of scene ``s`` (pads included)."""
        return [ExpandedObstacle(c, r, k=kk, alpha=a) for c, r, a, kk in
                zip(self.C[s], self.R[s], self.alpha[s], self.k[s])]

    def evaluate_batch(self, X, t):
        s, d = self.rows, self.d
        P = X[:, None, :d] - self.C[s]
        W = np.broadcast_to(X[:, None, d:], P.shape)
        rho = np.sqrt(np.einsum("kij,kij->ki", P, P))
        U = P / rho[..., None]
        uw = np.einsum("kij,kij->ki", U, W)
        k = self.k[s]
        h = k * (rho - self.R[s] - self.alpha[s]) + uw
        tang = (W - uw[..., None] * U) / rho[..., None]
        g = np.concatenate([k[..., None] * U + tang, U], axis=2)
        return h, g, np.zeros_like(h)

    def fallback_normals(self):
        e = np.zeros((len(self), self.dim))
        e[:, self.d] = 1.0
        return e

    def clearance(self, X):
        """Smallest distance to a ball's surface, ``min_i |p - c_i| - R_i``, per row."""
        P = X[:, None, :self.d] - self.C[self.rows]
        return (np.sqrt(np.einsum("kij,kij->ki", P, P)) - self.R[self.rows]).min(axis=1)


class RowQuadrics:
    """Static rotated quadric ellipsoids per scene: ``C (S, N, n)``, ``M (S, N, n, n)``
    (``h = (x - c)ᵀ M (x - c) - 1``, ``M = Q diag(a⁻²) Qᵀ``)."""

    def __init__(self, C, axes, Q):
        self.C, self.axes, self.Q = C, axes, Q
        self.M = np.einsum("sNij,sNj,sNkj->sNik", Q, axes ** -2.0, Q)
        self.dim = C.shape[2]
        self.rows = np.zeros(0, dtype=int)

    def __len__(self):
        return self.C.shape[1]

    def obstacles(self, s):
        """The real obstacles of scene ``s`` (an infinite semi-axis, a cylinder's, as 1e8)."""
        return [Ellipsoid(c, np.minimum(a, 1e8), rotation=q)
                for c, a, q in zip(self.C[s], self.axes[s], self.Q[s])]

    def evaluate_batch(self, X, t):
        s = self.rows
        P = X[:, None, :] - self.C[s]
        MP = np.einsum("kNij,kNj->kNi", self.M[s], P)
        h = np.einsum("kNi,kNi->kN", P, MP) - 1.0
        return h, 2.0 * MP, np.zeros_like(h)

    def fallback_normals(self):
        e = np.zeros((len(self), self.dim))
        e[:, 0] = 1.0
        return e

    def clearance(self, X):
        return self.evaluate_batch(X, 0.0)[0].min(axis=1)


def row_settings(template: EDSM, rows_obj, mu: float | None = None):
    """The settings of ``template`` (its ``upper``, scaling, ...) on the row-wise obstacles;
    ``mu``: the braking gain of the expanded balls (every scene's largest ``k``, a pad's)."""
    st = template._cfg
    brake = None
    if mu is not None:
        d = rows_obj.d
        brake = Brake(group=np.ones(len(rows_obj), dtype=bool), mu=float(mu),
                      position=tuple(range(d)), speed=tuple(range(d, 2 * d)),
                      cdot=np.zeros(d))
    return dataclasses.replace(st, oset=rows_obj, brake=brake, rates=False, free_term=False,
                               lean=False)


def modulate(st, rows_obj, rows, X, F, t=0.0):
    """The safe rule's batch path for the states ``X`` of the scenes ``rows``."""
    rows_obj.rows = rows
    return fast_batch(st, X, F, t, lean=False)


def integrate(st, rows_obj, scene_of, X0, goal, nominal, T, dt, goal_tol, t_dip=None):
    """RK4 of all rows at once (rows within ``goal_tol`` of their goal, or at rest, freeze);
    ``nominal(X, rows) -> F``.  Returns ``(final states, min h, converged, min clearance)``
    per row: the smallest barrier value at any step and the smallest
    distance to a body (a ball's surface; the quadric's ``h``).  ``t_dip``, a dict, receives
    per row the time of its smallest barrier value."""
    X = X0.copy()
    rows_obj.rows = scene_of
    min_h = rows_obj.evaluate_batch(X, 0.0)[0].min(axis=1)
    clear = rows_obj.clearance(X)
    done = np.linalg.norm(X - goal, axis=1) < goal_tol
    steps = int(np.ceil(T / dt - 1e-12))
    state = {"act": np.arange(len(X))}

    def field(Z, t):
        act = state["act"]
        rows_obj.rows = scene_of[act]
        return modulate(st, rows_obj, scene_of[act], Z, nominal(Z, act), t)

    for k in range(steps):
        if done.all():
            break
        act = np.flatnonzero(~done)
        state["act"] = act
        Z = X[act]
        _, stages = rk4_stages(field, Z, k * dt, dt)
        X = X.copy()
        X[act] = Z + dt * stages / 6.0
        rows_obj.rows = scene_of[act]
        hn = rows_obj.evaluate_batch(X[act], 0.0)[0].min(axis=1)
        if t_dip is not None:
            for i in act[hn < min_h[act]]:
                t_dip[int(i)] = (k + 1) * dt
        min_h[act] = np.minimum(min_h[act], hn)
        clear[act] = np.minimum(clear[act], rows_obj.clearance(X[act]))
        done |= np.linalg.norm(X - goal, axis=1) < goal_tol
        still = np.zeros(len(X), dtype=bool)
        still[act] = np.linalg.norm(X[act] - Z, axis=1) < 1e-7 * dt
        done |= still
    conv = np.linalg.norm(X - goal, axis=1) < goal_tol
    return X, min_h, conv, clear


def run_families(rows_obj, X0, goal, nominal, fams, fam_of, upper, dt, T, goal_tol, *,
                 mu=None, only=None, dips=None):
    """The scenes (``only``: some of them) integrated by :func:`integrate`, one batch per
    scale-factor family (``fams[fam_of[s]]`` is scene ``s``'s); ``goal (S, n)``,
    ``nominal(X, scenes) -> F``.  Returns ``(final, min h, converged, min clearance)`` per
    scene; ``dips`` (a dict) receives the time of each scene's smallest barrier value."""
    S = X0.shape[0]
    final = X0.copy()
    min_h, conv, clear = np.full(S, np.inf), np.zeros(S, bool), np.full(S, np.inf)
    for g, sc in enumerate(fams):
        rows = np.flatnonzero(fam_of == g)
        if only is not None:
            rows = np.intersect1d(rows, only)
        if rows.size == 0:
            continue
        st = row_settings(EDSM(rows_obj.obstacles(int(rows[0])), upper=upper, scaling=sc),
                          rows_obj, mu)
        td: dict[int, float] = {}
        Xf, mh, cv, cl = integrate(
            st, rows_obj, rows, X0[rows], goal[rows],
            lambda Z, act, rows=rows: nominal(Z, rows[act]), T, dt, goal_tol, t_dip=td)
        final[rows], min_h[rows], conv[rows], clear[rows] = Xf, mh, cv, cl
        if dips is not None:
            dips.update({int(rows[i]): t for i, t in td.items()})
    return final, min_h, conv, clear
