r"""Seeded random cluttered scenes: the test bed of the impenetrability claim.

:func:`clutter_scene` draws, for one seed, a start and a goal and 2–6 pairwise disjoint convex
obstacles placed along the straight path between them, some in tight pairs (gaps down to 0.2
of the smaller radius), so that several obstacles are near at once.  Two orders:

* ``order=1`` — a first-order field ``ẋ = -(x - x*)`` in 2-D or 3-D among spheres, rotated
  ellipsoids and superquadrics (exponent 2);
* ``order=2`` — a double integrator ``ṗ = v``, ``v̇ = u`` with the PD law of
  :class:`~edsm_qp.SecondOrderSystem` among balls, each an
  :class:`~edsm_qp.ExpandedObstacle` (``k``, ``α`` drawn per ball) with ``upper`` = the
  positions; starts from rest, or with a velocity that keeps every expanded barrier ``>= 0``.

``bodies`` holds the true geometry in position space (for collision checks): the obstacles
themselves for order 1, the balls of radius ``R`` for order 2.  Expanded balls (radius
``R + α``) never overlap, so the gap between them is open.  The same generator feeds the tests
and the built-in ``clutter-*`` comparison scenarios.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ._validate import as_index, bounded_count, flag
from .errors import InputError
from .obstacles import Ellipsoid, ExpandedObstacle, Obstacle, ObstacleSet, Sphere
from .systems import LinearAttractor, SecondOrderSystem

__all__ = ["MAX_STARTS", "ClutterScene", "clutter_scene"]

#: The most initial states one scene draws [count].
MAX_STARTS = 100_000


@dataclass(frozen=True)
class ClutterScene:
    """One random cluttered scene.

    Attributes
    ----------
    order, dim
        System order (1 or 2) and position dimension ``d`` (2 or 3).
    obstacles
        The obstacles the methods see (state dimension ``d`` or ``2 d``).
    bodies
        True geometry in position space: ``(Ellipsoid, bounding radius)`` pairs.
    specs
        Plain dictionaries of the obstacles (for reports and plots).
    system
        The nominal field ``f(x, t)``.
    x0
        Initial states ``(K, n)``.
    goal
        The equilibrium ``(n,)``.
    upper
        Upper-part indices (``()`` for order 1, the positions for order 2).
    gap
        Smallest distance between two (expanded) bounding balls [state units].
    """

    order: int
    dim: int
    obstacles: tuple[Obstacle, ...]
    bodies: tuple[tuple[Ellipsoid, float], ...]
    specs: tuple[dict[str, Any], ...]
    system: Any
    x0: np.ndarray
    goal: np.ndarray
    upper: tuple[int, ...]
    gap: float


def _rotation(rng: np.random.Generator, d: int) -> np.ndarray:
    q, r = np.linalg.qr(rng.normal(size=(d, d)))
    return q * np.sign(np.diag(r))


def clutter_scene(
    order: int, dim: int, seed: int, *, n_starts: int = 2, moving: bool = False
) -> ClutterScene:
    """Draw the cluttered scene of ``seed`` (deterministic).

    Parameters
    ----------
    order
        1 (first-order field) or 2 (double integrator with expanded balls).
    dim
        Position dimension, 2 or 3.
    seed
        Seed of :func:`numpy.random.default_rng`.
    n_starts
        Number of initial states, 1 .. :data:`MAX_STARTS` (order 2: the first from rest).
    moving
        Order 1 only: obstacles drift with constant velocities up to 0.3 [state units/s].
    """
    if as_index(order, "order") not in (1, 2) or as_index(dim, "dim") not in (2, 3):
        raise InputError(f"order must be 1 or 2 and dim 2 or 3, got order={order!r}, dim={dim!r}")
    order, dim = int(order), int(dim)
    seed = bounded_count(seed, "seed", 0, 2**63 - 1, " (numpy.random.default_rng)")
    n_starts = bounded_count(n_starts, "n_starts", 1, MAX_STARTS, " (initial states)")
    moving = flag(moving, "moving")  # 'no' is not taken as True
    if moving and order != 1:
        raise InputError("moving clutter is defined for order=1")
    rng = np.random.default_rng(seed)
    L = 8.0
    u = rng.normal(size=dim)
    u /= np.linalg.norm(u)
    goal_p = np.zeros(dim)
    start_p = L * u
    n_obs = int(rng.integers(2, 7))
    gap_frac = float(rng.uniform(0.2, 1.0))
    placed: list[tuple[np.ndarray, float]] = []  # centre, (expanded) bounding radius
    made: list[tuple[Obstacle, Ellipsoid, float, dict[str, Any]]] = []
    spec: dict[str, Any]
    tries = 0
    while len(made) < n_obs and tries < 400:
        tries += 1
        R = float(rng.uniform(0.4, 1.2))
        if placed and rng.random() < 0.5:  # a tight neighbour of an obstacle already placed
            c_ref, r_ref = placed[int(rng.integers(len(placed)))]
            w = rng.normal(size=dim)
            w /= np.linalg.norm(w)
            extra = 0.0
        else:
            s = rng.uniform(0.2, 0.8)
            c_ref, r_ref, w = s * start_p, 0.0, rng.normal(size=dim) * 1.2
            extra = -1.0
        if order == 1:
            kind = rng.choice(["sphere", "ellipsoid", "superquadric"])
            if kind == "sphere":
                bound, spec = R, {"type": "sphere", "radius": R}
            else:
                ax = rng.uniform(0.4, 1.2, dim)
                rot = _rotation(rng, dim)
                p = 1 if kind == "ellipsoid" else 2
                bound = float(ax.max()) if p == 1 else float(np.linalg.norm(ax))
                spec = {"type": "ellipsoid", "axes": ax.tolist(), "exponents": p,
                        "rotation": rot.tolist()}
            margin = 0.0
        else:
            k = float(rng.uniform(0.5, 2.0))
            alpha = float(rng.uniform(0.0, 0.3))
            bound, margin = R, alpha
            spec = {"type": "expanded", "radius": R, "k": k, "alpha": alpha}
        rb = bound + margin
        if extra < 0.0:
            c = c_ref + w
        else:
            c = c_ref + w * (r_ref + rb + gap_frac * min(R, r_ref) + 1e-9)
        if np.linalg.norm(c - goal_p) < rb + 0.6 or np.linalg.norm(c - start_p) < rb + 0.6:
            continue
        if any(np.linalg.norm(c - c2) < rb + r2 + gap_frac * min(R, r2) for c2, r2 in placed):
            continue
        placed.append((c, rb))
        spec = {**spec, "center": c.tolist()}
        if order == 1:
            vel = rng.uniform(-0.3, 0.3, dim) if moving else None
            geo: Ellipsoid
            if spec["type"] == "sphere":
                obs: Obstacle = Sphere(c, R, velocity=vel)
                geo = Sphere(c, R)
            else:
                obs = Ellipsoid(c, spec["axes"], exponents=spec["exponents"],
                                rotation=np.array(spec["rotation"]), velocity=vel)
                geo = Ellipsoid(c, spec["axes"], exponents=spec["exponents"],
                                rotation=np.array(spec["rotation"]))
            if vel is not None:
                spec["velocity"] = vel.tolist()
        else:
            obs = ExpandedObstacle(c, R, k=spec["k"], alpha=spec["alpha"], dim=2 * dim)
            geo = Sphere(c, R)
        made.append((obs, geo, bound, spec))
    gaps = [
        np.linalg.norm(ci - cj) - ri - rj
        for a, (ci, ri) in enumerate(placed) for (cj, rj) in placed[a + 1:]
    ]
    if order == 1:
        system: Any = LinearAttractor(goal_p)
        goal = goal_p
        x0 = [start_p]
        for _ in range(n_starts - 1):
            x0.append(start_p + rng.normal(size=dim) * 0.5)
        upper: tuple[int, ...] = ()
    else:
        kp = float(rng.uniform(0.5, 1.5))
        kd = 2.0 * np.sqrt(kp) * float(rng.uniform(0.8, 1.5))
        system = SecondOrderSystem(dim, kp=kp, kd=kd, goal=goal_p)
        goal = system.equilibrium
        x0 = [np.concatenate([start_p, np.zeros(dim)])]
        for _ in range(n_starts - 1):
            v = -u * rng.uniform(0.0, 1.0) + rng.normal(size=dim) * 0.3
            x0.append(np.concatenate([start_p + rng.normal(size=dim) * 0.3, v]))
        upper = tuple(range(dim))
    X0 = np.array(x0)
    obstacles = tuple(m[0] for m in made)
    # every start strictly outside every obstacle (and its expanded barrier)
    H = ObstacleSet(obstacles).evaluate_batch(X0, 0.0)[0]
    X0 = X0[np.all(H > 1e-3, axis=1)]
    if X0.shape[0] == 0:  # pragma: no cover - the start region is kept clear above
        X0 = np.array(x0[:1])
    return ClutterScene(
        order=order, dim=dim, obstacles=obstacles,
        bodies=tuple((m[1], m[2]) for m in made), specs=tuple(m[3] for m in made),
        system=system, x0=X0, goal=goal, upper=upper,
        gap=float(min(gaps)) if gaps else float("inf"),
    )
