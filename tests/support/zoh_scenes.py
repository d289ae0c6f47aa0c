"""Seeded scenes of the zero-order-hold tests (tests/test_zoh.py): layouts of every obstacle
type, some moving, with many starts each, run as one batch per layout and sample time."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from edsm_qp import EDSM, evaluate_obstacles
from edsm_qp.obstacles import Ellipsoid, ExpandedObstacle, HalfSpace, Sphere
from edsm_qp.scaling import exponential, power

#: Seed base of this branch's tests (``int.from_bytes(b"zoh", "big")``): distinct from others.
SEED = 8_023_912


@dataclass
class Layout:
    """One obstacle layout with ``S`` starts: order 1 (goal ``x*``, field ``-A (x - x*)`` with
    ``A`` per start) or order 2 (state ``[p; v]``, PD gains per start)."""

    order: int
    obstacles: list
    goal: np.ndarray
    x0: np.ndarray
    gains: np.ndarray  # order 1: A (S,); order 2: (S, 2) kp, kd
    scaling: object
    bodies: list = field(default_factory=list)  # order 2: (centre(t) fn, R + alpha)


def _rot(rng, d):
    q, r = np.linalg.qr(rng.normal(size=(d, d)))
    return q * np.sign(np.diag(r))


def _disjoint(c, r, placed, gap):
    return all(np.linalg.norm(c - c2) > r + r2 + gap for c2, r2 in placed)


def _scaling(rng):
    return power(float(rng.uniform(0.5, 3.0))) if rng.random() < 0.7 else exponential(
        float(rng.uniform(0.5, 3.0)))


def first_order(seed: int, d: int, S: int, T: float, t_final: float) -> Layout:
    """2-6 spheres / rotated ellipsoids / superquadrics (exponents 1-3 per axis) around the
    goal, one half-space wall in half the layouts, a third of the bodies moving (constant
    velocity, or a circular callable centre); starts on a circle of radius 4-5.5; half the
    starts have a fast field ``A T in [0.4, 1.2]`` (one step longer than an obstacle)."""
    rng = np.random.default_rng(seed)
    goal = rng.uniform(-0.5, 0.5, d)
    dirs = rng.normal(size=(S, d))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    x0 = goal + dirs * rng.uniform(4.0, 5.5, (S, 1))
    obs, placed = [], []
    for _ in range(int(rng.integers(2, 7))):
        for _try in range(50):
            ax = rng.uniform(0.15, 0.8, d)
            r = float(np.linalg.norm(ax))
            c = goal + rng.normal(size=d) * 1.3 + rng.uniform(-1, 1, d) * 1.5
            vel = rng.normal(size=d) * 0.2 if rng.random() < 0.33 else None
            sweep = 0.0 if vel is None else float(np.linalg.norm(vel)) * t_final
            if (np.linalg.norm(c - goal) > r + sweep + 0.3
                    and np.min(np.linalg.norm(x0 - c, axis=1)) > r + 0.3
                    and _disjoint(c, r + sweep, placed, 0.1)):
                break
        else:
            continue
        kind = rng.integers(0, 3)
        if kind == 0:
            o = Sphere(c, float(ax[0]), velocity=vel)
        else:
            p = rng.integers(1, 4, d) if kind == 2 else 1
            o = Ellipsoid(c, ax, exponents=p, rotation=_rot(rng, d), velocity=vel)
        placed.append((c, r + sweep))
        obs.append(o)
    if rng.random() < 0.3:  # a callable centre: a small circle (the hold's Δc is exact)
        for _try in range(50):
            c = goal + rng.normal(size=d) * 2.0
            rad, om, a0 = 0.3, float(rng.uniform(0.3, 1.0)), float(rng.uniform(0.15, 0.4))
            if (np.linalg.norm(c - goal) > a0 + rad + 0.3
                    and np.min(np.linalg.norm(x0 - c, axis=1)) > a0 + rad + 0.3
                    and _disjoint(c, a0 + rad, placed, 0.1)):
                e1 = np.zeros(d)
                e1[0] = rad
                e2 = np.zeros(d)
                e2[1] = rad

                def centre(t, c=c, om=om, e1=e1, e2=e2):
                    return c + np.cos(om * t) * e1 + np.sin(om * t) * e2
                obs.append(Sphere(centre, a0))
                placed.append((c, a0 + rad))
                break
    if rng.random() < 0.5:  # a wall behind the goal
        nrm = rng.normal(size=d)
        nrm /= np.linalg.norm(nrm)
        off = min(float(nrm @ goal), float((x0 @ nrm).min())) - rng.uniform(0.5, 1.5)
        obs.append(HalfSpace(nrm, off))
    if not obs:
        obs.append(Sphere(goal + 2.0, 0.3))
    fast = rng.random(S) < 0.5
    A = np.where(fast, rng.uniform(0.4, 1.2, S) / T, rng.uniform(1.0, 3.0, S))
    return Layout(1, obs, goal, x0, A, _scaling(rng))


def second_order(seed: int, d: int, S: int, T: float, t_final: float) -> Layout:
    """2-5 expanded balls (``R``, ``k``, ``α`` per ball, a third moving) around the goal; starts
    at distance 3.5-5 moving at up to 3 (those that keep every barrier >= 0.05)."""
    rng = np.random.default_rng(seed)
    goal = rng.uniform(-0.5, 0.5, d)
    obs, placed, bodies = [], [], []
    for _ in range(int(rng.integers(2, 6))):
        for _try in range(50):
            R = float(rng.uniform(0.2, 0.7))
            al = float(rng.uniform(0.0, 0.3))
            c = goal + rng.normal(size=d) * 1.5
            vel = rng.normal(size=d) * 0.15 if rng.random() < 0.33 else np.zeros(d)
            sweep = float(np.linalg.norm(vel)) * t_final
            if (np.linalg.norm(c - goal) > R + al + sweep + 0.4
                    and _disjoint(c, R + al + sweep, placed, 0.15)):
                placed.append((c, R + al + sweep))
                k = float(rng.uniform(0.5, 2.0))
                obs.append(ExpandedObstacle(c, R, k=k, alpha=al, velocity=vel))
                bodies.append((c, vel, R))
                break
    x0 = []
    while len(x0) < S:
        u = rng.normal(size=d)
        p = goal + u / np.linalg.norm(u) * rng.uniform(3.5, 5.0)
        v = (goal - p) / np.linalg.norm(goal - p) * rng.uniform(0.0, 3.0) + rng.normal(size=d) * 0.3
        x = np.concatenate([p, v])
        if all(float(o.h(x)) > 0.05 and np.linalg.norm(p - o.center) > o.radius + o.alpha + 0.1
               for o in obs):
            x0.append(x)
    kp = rng.uniform(1.0, 2.5, S)
    kd = 2.0 * np.sqrt(kp) * rng.uniform(0.8, 1.3, S)
    return Layout(2, obs, goal, np.array(x0), np.column_stack([kp, kd]), _scaling(rng), bodies)


def run(lay: Layout, T: float | None, steps: int, dt: float, starts=None, x0=None,
        t0: float = 0.0) -> dict:
    """Closed loop of every start of a layout as one batch: ``x ← hold(x, modulate(x))`` at
    ``dt`` for ``steps`` samples (``T``: the rule's sample_time, ``None`` the continuous rule).

    Returns ``hmin (S,)`` (smallest barrier over the samples), ``ball (S,)`` (order 2: the
    smallest ``|p - c| - R``), ``dist (S,)`` the final distance to the goal, ``x (S, n)``.
    ``starts`` (indices) and ``x0``, ``t0``: continue those starts from ``x0`` at ``t0``."""
    d = lay.goal.shape[0]
    upper = tuple(range(d)) if lay.order == 2 else ()
    e = EDSM(lay.obstacles, upper=upper, scaling=lay.scaling, sample_time=T)
    X = (lay.x0 if x0 is None else x0).astype(float).copy()
    gains = lay.gains if starts is None else lay.gains[starts]
    S = X.shape[0]
    hmin = np.full(S, np.inf)
    ball = np.full(S, np.inf)
    for k in range(steps):
        t = t0 + k * dt
        if lay.order == 1:
            F = -gains[:, None] * (X - lay.goal)
            Y = e.modulate(X, F, t)
            X = X + dt * Y
        else:
            P, V = X[:, :d], X[:, d:]
            a = -gains[:, :1] * (P - lay.goal) - gains[:, 1:] * V
            Y = e.modulate(X, np.hstack([V, a]), t)
            A = Y[:, d:]
            X = np.hstack([P + dt * V + 0.5 * dt * dt * A, V + dt * A])
            for c, v, R in lay.bodies:
                ball = np.minimum(ball, np.linalg.norm(X[:, :d] - c - v * (t + dt), axis=1) - R)
        Hh = evaluate_obstacles(e.obstacle_set, X, t + dt)[0]
        hmin = np.minimum(hmin, Hh.min(axis=1))
    dist = np.linalg.norm(X[:, :d] - lay.goal, axis=1)
    return {"hmin": hmin, "ball": ball, "dist": dist, "x": X, "edsm": e}
