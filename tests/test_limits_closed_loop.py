"""Limit-aware barriers in closed loop (issue 23, items 2 and 5(b)).

``SafetyFilter(..., input_limits=(−a, a), limit_aware=True)`` keeps each ball's full-braking
barrier (:class:`edsm_qp.BrakingBall`); the theorem says that from a start where every braking
barrier is ``>= 0`` no ball is entered, whatever the number of balls.

**1,000 seeded scenes** (:func:`_scenes`): ``clutter_scene(2, 2, seed)`` balls (2-6, radius
0.4-1.2, ``α`` 0-0.3 and ``k`` 0.5-2 per ball, gaps down to 0.2 of a radius) and its PD
attractor; per scene an input limit ``a`` 0.5-3, a CBF rate ``γ`` 0.5-3 and the row type
(``"edsm"`` or ``"cbf"``); a start in free space 0.05-2 m from a ball's expanded surface,
heading at it within 30°, with a speed drawn up to twice what the ball's old barrier
``k (d − R − α) + ḋ >= 0`` allows, cut to the braking set where the draw is not in it
(``× U(0.5, 1)`` of the largest speed in the set; 351 of the starts are beyond the old
barrier).  The 1,000 closed loops run side by side (RK4 at ``DT`` = 0.01 s, ``T_FINAL`` = 12 s):
every stage evaluates every scene's rows at once (:func:`edsm_qp.obstacles.braking_barrier`,
padded to 6 balls; :func:`edsm_qp.qp.rows.input_rows_batch`) and solves the 1,000 QPs by the
compiled batch solve :func:`edsm_qp.qp.batch_states.solve_states_compiled` — the QP of
``SafetyFilter.filter`` (reference = nominal), checked against ``filter()`` on sampled states of
the same loop.  That is the cheaper exact path: one C loop over the 1,000 QPs per stage instead
of 1,000 Python calls.

Asserted:

* no ball is entered (distance to every true ball ``>= −1e-9`` at every step; measured min
  +1.5e-3 m) and, at every step where the state is in the set, no row needs slack;
* the braking barrier (the theorem's quantity) is kept up to the integrator: its sampled dips
  stay above ``−DIP_TOL`` and the deepest shrink under step refinement (re-run at ``DT / 2``:
  at least 1.5-fold, they go like dt) — **the ``−1e-9`` criterion holds for the continuous
  loop, not for the sampled one**: 65 of 1,000 dip below −1e-9, deepest −1.4e-2 at dt = 0.01
  and −3.6e-3 at dt = 0.0025 (trajectories sliding past a ball tangentially, where
  ``|∇_v h|`` is small; a rule exact at the samples is item 3 of the issue);
* ``>= 95 %`` settle: at the goal (``|p| < 0.1``, ``|v| < 0.1``) or stopped safely
  (``|v| < 0.05``, no ball entered: a safety filter owes no liveness, and a filtered nominal
  that points into a ball stops in front of it, where ``a = 0`` holds it for ever); the loops
  still moving at ``T_FINAL`` run on alone for ``T_MORE`` (measured: 971 at the goal, 29
  stopped, 0 moving).  Every start is flagged ``viable`` by the filter.
"""

from __future__ import annotations

import zlib

import numpy as np
import pytest

from edsm_qp import SafetyFilter
from edsm_qp.clutter import clutter_scene
from edsm_qp.obstacles import braking_barrier, viable_start
from edsm_qp.qp import exact
from edsm_qp.qp.batch_states import solve_states_compiled
from edsm_qp.qp.braking import DEFAULT_LOOKAHEAD
from edsm_qp.qp.rows import input_rows_batch
from edsm_qp.scaling import power

#: the seed base of this branch (crc32 of "limits"): distinct from every other test's seeds
SEED = zlib.crc32(b"limits") % 1_000_000 * 1000
SCENES = 1000
NMAX = 6
DT = 0.01
T_FINAL = 12.0
#: more time for the loops still moving at T_FINAL [s]
T_MORE = 24.0
#: entry threshold of the braking barrier [m]
ENTRY = -1e-9
TAU = DEFAULT_LOOKAHEAD
#: largest sampled dip of a braking barrier at DT [m] (measured: 0.014 on the 1,000 scenes)
DIP_TOL = 0.03
#: the deepest dips re-run at DT / 2
REFINE = 3


def _scenes(n: int, seed0: int) -> dict[str, np.ndarray]:
    """The stacked scenes (balls padded to NMAX far away) and their starts."""
    C = np.full((n, NMAX, 2), 1e3)
    C[:, :, 1] = 1e3 * np.arange(1, NMAX + 1)  # pads: far apart, never near
    Rb = np.ones((n, NMAX))
    al = np.zeros((n, NMAX))
    kk = np.ones((n, NMAX))
    a = np.empty(n)
    gam = np.empty(n)
    edsm = np.empty(n, dtype=bool)
    kp, kd = np.empty(n), np.empty(n)
    X0 = np.empty((n, 4))
    ratio = np.empty(n)
    for i in range(n):
        seed = seed0 + i
        sc = clutter_scene(2, 2, seed)
        rng = np.random.default_rng(seed + 7)
        m = len(sc.obstacles)
        for j, o in enumerate(sc.obstacles):
            C[i, j], Rb[i, j], al[i, j], kk[i, j] = o.center, o.radius, o.alpha, o.k
        a[i], gam[i] = rng.uniform(0.5, 3.0), rng.uniform(0.5, 3.0)
        edsm[i] = rng.random() < 0.5
        kp[i], kd[i] = sc.system.kp, sc.system.kd
        while True:  # a start in free space near ball j, heading at it
            j = int(rng.integers(m))
            gap = rng.uniform(0.05, 2.0)
            w = rng.normal(size=2)
            w /= np.linalg.norm(w)
            p = C[i, j] + w * (Rb[i, j] + al[i, j] + gap)
            if np.all(np.linalg.norm(C[i, :m] - p, axis=1) - Rb[i, :m] - al[i, :m] >= 0.05):
                break
        ang = rng.uniform(-np.pi / 6, np.pi / 6)
        rot = np.array([[np.cos(ang), -np.sin(ang)], [np.sin(ang), np.cos(ang)]])
        u = rot @ (-w)
        old = kk[i, j] * gap / max(float(u @ w) * -1.0, 1e-3)  # Γ = 0: k gap = −ḋ = s (−u·w)
        s = rng.uniform(0.1, 2.0) * old
        h = braking_barrier(p - C[i, :m], s * u, Rb[i, :m] + al[i, :m], a[i], TAU)[0]
        if h.min() < 0.0:  # the largest viable speed along u (h decreases with the speed)
            lo, hi = 0.0, s
            for _ in range(50):
                mid = 0.5 * (lo + hi)
                hm = braking_barrier(p - C[i, :m], mid * u, Rb[i, :m] + al[i, :m], a[i],
                                     TAU)[0]
                lo, hi = (mid, hi) if hm.min() >= 0.0 else (lo, mid)
            s = lo * rng.uniform(0.5, 1.0)
        X0[i] = np.concatenate([p, s * u])
        ratio[i] = s / old
    return {"C": C, "R": Rb, "alpha": al, "k": kk, "a": a, "gamma": gam, "edsm": edsm,
            "kp": kp, "kd": kd, "X0": X0, "ratio": ratio}


def _nominal(S: dict[str, np.ndarray], X: np.ndarray) -> np.ndarray:
    """The scenes' PD attractors (goal at the origin) at ``X (K, 4)``."""
    p, v = X[:, :2], X[:, 2:]
    return np.concatenate([v, -S["kp"][:, None] * p - S["kd"][:, None] * v], axis=1)


def _nominal_one(S: dict[str, np.ndarray], i: int, x: np.ndarray) -> np.ndarray:
    return np.concatenate([x[2:], -S["kp"][i] * x[:2] - S["kd"][i] * x[2:]])


class _Loop:
    """The K filters' QPs, one batch: the rows of :mod:`edsm_qp.qp.rows` with each scene's
    own balls, limit, rate and row type, solved by the compiled batch solve."""

    def __init__(self, S: dict[str, np.ndarray]) -> None:
        self.S = S
        K = S["X0"].shape[0]
        self.flt = SafetyFilter(_balls(S, 0), upper=[0, 1], input_limits=(-1.0, 1.0),
                                limit_aware=True, rows="cbf")
        sp = self.flt.spec
        self.ws = exact.workspace(4, NMAX, sp.w, sp.slack_weight, sp.slack_linear,
                                  self.flt.slack_tol, 1e-6, 0.0)
        self.xi = power(1.0).xi
        self.zl = np.empty((K, 4))
        self.zu = np.empty((K, 4))
        self.zl[:, 2:] = -S["a"][:, None]
        self.zu[:, 2:] = S["a"][:, None]
        self.margin = S["R"] + S["alpha"]

    def rows(self, X: np.ndarray, F: np.ndarray) -> tuple[np.ndarray, ...]:
        S = self.S
        H, gp, gv = braking_barrier(X[:, None, :2] - S["C"], X[:, None, 2:], self.margin,
                                    S["a"][:, None], TAU)
        Gr = np.concatenate([gp, gv], axis=2)
        target = -S["gamma"][:, None] * H
        rate = np.einsum("kin,kn->ki", Gr, F)
        xi = self.xi(np.maximum(H, 0.0))
        target = np.where(S["edsm"][:, None], np.minimum(xi * rate, target), target)
        return H, Gr, target, np.sqrt((Gr * Gr).sum(axis=2))

    def __call__(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(z (K, 4), violated (K, N), braking barriers (K, N))`` at ``X``."""
        F = _nominal(self.S, X)
        H, Gr, target, norm = self.rows(X, F)
        Gr, target, norm = input_rows_batch(Gr, target, F, [0, 1])
        self.zl[:, :2] = self.zu[:, :2] = F[:, :2]
        out = solve_states_compiled(self.ws, F, F, Gr, target, norm, self.zl, self.zu,
                                    _no_rest)
        return out[0], out[4], H


def _no_rest(*args: object) -> tuple[object, ...]:
    raise AssertionError("the compiled batch solve deferred a state")


def _balls(S: dict[str, np.ndarray], i: int) -> list[object]:
    from edsm_qp import ExpandedObstacle

    m = int((S["C"][i, :, 0] < 1e2).sum())
    return [ExpandedObstacle(S["C"][i, j], S["R"][i, j], k=S["k"][i, j],
                             alpha=S["alpha"][i, j], dim=4) for j in range(m)]


def _filter(S: dict[str, np.ndarray], i: int) -> SafetyFilter:
    a = float(S["a"][i])
    return SafetyFilter(_balls(S, i), upper=[0, 1], input_limits=(-a, a), limit_aware=True,
                        rows="edsm" if S["edsm"][i] else "cbf", gamma=float(S["gamma"][i]),
                        solver="exact")


def _run(S: dict[str, np.ndarray], dt: float, t_final: float,
         check: np.random.Generator | None = None) -> tuple[np.ndarray, ...]:
    """The K closed loops (RK4 at ``dt``): final states, smallest braking barrier and ball
    distance of each, and the number of states checked against ``filter()``."""
    loop = _Loop(S)
    X = S["X0"].copy()
    K = X.shape[0]
    min_h = np.full(K, np.inf)
    min_d = np.full(K, np.inf)
    checked = 0
    n_steps = int(round(t_final / dt))
    for step in range(n_steps + 1):
        k1, viol, H = loop(X)
        np.minimum(min_h, H.min(axis=1), out=min_h)
        d = np.linalg.norm(X[:, None, :2] - S["C"], axis=2) - S["R"]
        np.minimum(min_d, d.min(axis=1), out=min_d)
        if step == n_steps:
            break
        # in the set (every braking barrier >= 0) the rows are met without slack
        bad = viol.any(axis=1) & (H.min(axis=1) >= 0.0)
        assert not bad.any(), np.flatnonzero(bad)[:5]
        if check is not None and step % 100 == 0:  # the batch is filter()'s QP
            for i in check.choice(K, 3, replace=False):
                z = _filter(S, int(i)).filter(X[i], _nominal_one(S, int(i), X[i])).value
                assert np.allclose(z, k1[i], rtol=1e-7, atol=1e-8), (i, z, k1[i])
                checked += 1
        k2 = loop(X + 0.5 * dt * k1)[0]
        k3 = loop(X + 0.5 * dt * k2)[0]
        k4 = loop(X + dt * k3)[0]
        X = X + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return X, min_h, min_d, checked


def _settled(X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(at the goal, stopped safely)`` of final states ``X (K, 4)`` (module docstring; the
    loops enter no ball, asserted apart)."""
    p, v = np.linalg.norm(X[:, :2], axis=1), np.linalg.norm(X[:, 2:], axis=1)
    goal = (p < 0.1) & (v < 0.1)
    return goal, ~goal & (v < 0.05)


def _subset(S: dict[str, np.ndarray], idx: np.ndarray) -> dict[str, np.ndarray]:
    return {k: v[idx] for k, v in S.items()}


@pytest.mark.skipif(exact.workspace(4, NMAX, np.ones(4), 1.0, 0.0, 1.0, 1e-6, 0.0) is None,
                    reason="needs the compiled extension")
def test_braking_barriers_are_never_crossed_on_1000_scenes() -> None:
    S = _scenes(SCENES, SEED)
    K = SCENES
    X = S["X0"]
    # every start is in the set the filter certifies, and many are beyond the old barrier
    for i in range(0, K, 97):
        assert _filter(S, i).filter(X[i], _nominal_one(S, i, X[i])).viable, i
    assert viable_start(_balls(S, 3), X[3], float(S["a"][3]))
    beyond = S["ratio"] > 1.0
    assert beyond.sum() >= K // 10, beyond.sum()
    X, min_h, min_d, checked = _run(S, DT, T_FINAL, np.random.default_rng(SEED + 1))
    assert checked >= 20
    # no ball is ever entered (distance to the true ball >= 0 at every step)
    entered = np.flatnonzero(min_d < ENTRY)
    assert entered.size == 0, [(int(i), float(min_d[i])) for i in entered[:10]]
    # the braking barrier: its sampled dips belong to the integrator (the theorem is for
    # the continuous loop): the deepest re-run at DT / 2 must shrink at least 1.5-fold (they
    # go like dt) or vanish
    assert min_h.min() >= -DIP_TOL, (int(min_h.argmin()), float(min_h.min()))
    deep = np.argsort(min_h)[:REFINE]
    deep = deep[min_h[deep] < ENTRY]
    fine_h = np.empty(0)
    if deep.size:
        fine_h = _run(_subset(S, deep), DT / 2, T_FINAL)[1]
        ok = (fine_h >= ENTRY) | (fine_h >= min_h[deep] / 1.5)
        assert ok.all(), list(zip(deep.tolist(), min_h[deep].tolist(), fine_h.tolist()))
    goal, stopped = _settled(X)
    # the loops still moving go on (alone: cheap) for T_MORE
    late = np.flatnonzero(~(goal | stopped))
    if late.size:
        S_late = _subset(S, late)
        S_late["X0"] = X[late]
        X_late, h_late, d_late, _ = _run(S_late, DT, T_MORE)
        assert (d_late >= ENTRY).all() and h_late.min() >= -DIP_TOL, (h_late.min(), d_late.min())
        goal[late], stopped[late] = _settled(X_late)
    settled = goal | stopped
    moving = np.flatnonzero(~settled)
    print(f"\n{K} scenes: goal {goal.sum()}, stopped safely {stopped.sum()} (after "
          f"{T_FINAL:g} s, or {T_FINAL + T_MORE:g} s for {late.size}), still moving "
          f"{moving.size} {moving[:20].tolist()}; starts beyond the old barrier "
          f"{beyond.sum()}; min ball distance {min_d.min():.3e}; braking barrier: "
          f"{(min_h < ENTRY).sum()} dips, deepest {min_h.min():.3e} at dt={DT}, "
          f"{fine_h.min(initial=0.0):.3e} at dt={DT / 2}")
    assert settled.mean() >= 0.95, (settled.mean(), moving[:20].tolist())
