"""Closed loops on many seeded clutter scenes at once (shared by the clutter tests).

Scenes are laid side by side, ``SPACING`` apart, in one state space, and integrated as one batch
(one ``modulate`` call per RK4 stage for all of them): an obstacle of another scene is then far
beyond influence (``ξ >= 1 - ε``: weight 0, no bound), so it changes nothing — the test
``test_stacked_scenes_equal_separate_runs`` holds the stacked result equal to separate runs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from edsm_qp import (
    Ellipsoid,
    ExpandedObstacle,
    ObstacleSet,
    Sphere,
    clutter_scene,
)
from edsm_qp.simulate import rk4_stages

#: Distance between stacked scenes: expanded barriers grow linearly (h ~ k ρ >= 1e6 needs
#: ρ >= 2e6 for k >= 0.5); quadrics quadratically.
SPACING = {1: 1e4, 2: 1e7}


def shifted(o, off):
    if isinstance(o, ExpandedObstacle):
        return ExpandedObstacle(o.center + off, o.radius, k=o.k, alpha=o.alpha,
                                velocity=o.velocity, dim=o.dim)
    if isinstance(o, Sphere) or (isinstance(o, Ellipsoid) and o.rotation is None
                                 and np.all(o.exponents == 1)):
        return Ellipsoid(o.center_at(0.0) + off, o.axes, exponents=o.exponents,
                         velocity=o.velocity_at(0.0))
    return Ellipsoid(o.center_at(0.0) + off, o.axes, exponents=o.exponents,
                     rotation=o.rotation, velocity=o.velocity_at(0.0))


@dataclass
class Outcome:
    seed: int
    start: int          # index of the start within its scene
    min_h: float         # smallest barrier value of the model obstacles
    clearance: float     # smallest barrier value of the true bodies (order 2: the balls)
    converged: bool
    final: np.ndarray    # last state, in the scene's own coordinates
    scene: object


def run_stack(make_method, order, dim, seeds, *, dt=0.01, t_final=None, moving=False,
              n_starts=2, goal_tol=1e-2):
    """Integrate the scenes of ``seeds`` together; ``make_method(obstacles, upper) -> method``.

    Returns one :class:`Outcome` per trajectory.
    """
    scenes = [clutter_scene(order, dim, s, n_starts=n_starts, moving=moving) for s in seeds]
    n = dim * order
    sp = SPACING[order]
    obs, X0, goals, offs, owner, local = [], [], [], [], [], []
    for j, sc in enumerate(scenes):
        off = np.zeros(dim)
        off[0] = j * sp
        offs.append(off)
        obs.extend(shifted(o, off) for o in sc.obstacles)
        shift = np.concatenate([off, np.zeros(n - dim)])
        X0.append(sc.x0 + shift)
        goals.append(np.repeat((sc.goal + shift)[None, :], sc.x0.shape[0], axis=0))
        owner.extend([j] * sc.x0.shape[0])
        local.extend(range(sc.x0.shape[0]))
    X0, G = np.vstack(X0), np.vstack(goals)
    upper = scenes[0].upper
    method = make_method(obs, upper)
    owner = np.array(owner)
    if order == 1:
        def f(X, rows):
            return -(X - G[rows])
    else:
        gain = np.array([[sc.system.kp, sc.system.kd] for sc in scenes])[owner]

        def f(X, rows):
            p, v = X[:, :dim], X[:, dim:]
            u = -gain[rows, :1] * (p - G[rows, :dim]) - gain[rows, 1:] * v
            return np.concatenate([v, u], axis=1)

    T = t_final if t_final is not None else (15.0 if order == 1 else 30.0)
    state = {"rows": np.arange(X0.shape[0])}

    def field(Z, t):
        rows = state["rows"]  # the rows still integrated (converged ones are frozen)
        return method.modulate(Z, f(Z, rows), t) if hasattr(method, "modulate") \
            else method(Z, f(Z, rows), t)

    tr = _integrate(field, state, X0, G, T, dt, obs, goal_tol)
    out = []
    for k in range(X0.shape[0]):
        j = owner[k]
        sc = scenes[j]
        own = [i for i, o in enumerate(obs) if _owner_of(o, sp) == j]
        shift = np.concatenate([offs[j], np.zeros(n - dim)])
        P = tr["x"][:, k, :dim] - offs[j]
        bodies = ObstacleSet([b for b, _ in sc.bodies])
        clr = float(bodies.evaluate_batch(P, 0.0)[0].min()) if moving is False else float(
            min(tr["min_h"][k, own]))
        out.append(Outcome(int(seeds[j]), local[k], float(tr["min_h"][k, own].min()), clr,
                           bool(tr["conv"][k]), tr["x"][-1, k] - shift, sc))
    return out


def _owner_of(o, sp):
    c = o.center if isinstance(o, ExpandedObstacle) else o.center_at(0.0)
    return int(round(c[0] / sp)) if abs(c[0]) > sp / 2 else 0


def _integrate(field, state, X0, G, T, dt, obs, goal_tol):
    """RK4 over all rows; rows within ``goal_tol`` of their goal freeze (like simulate_rk4_batch,
    with a per-row goal)."""
    X = X0.copy()
    oset = ObstacleSet(obs)
    min_h = oset.evaluate_batch(X, 0.0)[0]
    done = np.linalg.norm(X - G, axis=1) < goal_tol
    xs = [X.copy()]
    steps = int(np.ceil(T / dt - 1e-12))
    for k in range(steps):
        if done.all():
            break
        act = np.flatnonzero(~done)
        state["rows"] = act
        t = k * dt
        Z = X[act]
        _, stages = rk4_stages(field, Z, t, dt)
        X = X.copy()
        X[act] = Z + dt * stages / 6.0
        min_h[act] = np.minimum(min_h[act], oset.evaluate_batch(X[act], t + dt)[0])
        done |= np.linalg.norm(X - G, axis=1) < goal_tol
        # a row that no longer moves sits at an equilibrium: freeze it (certified later)
        still = np.zeros(X.shape[0], dtype=bool)
        still[act] = np.linalg.norm(X[act] - Z, axis=1) < 1e-6 * dt  # slower than 1e-6 per s
        done |= still
        xs.append(X)
    conv = np.linalg.norm(X - G, axis=1) < goal_tol
    return {"x": np.array(xs), "min_h": min_h, "conv": conv}


