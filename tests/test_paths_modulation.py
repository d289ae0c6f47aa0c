"""Every fast path of the modulation, by name, equal to its reference.

Four tables: the paper's rule (:data:`edsm_qp.modulation.paper.PATHS`), the safe rule
(:data:`edsm_qp.modulation.safe.PATHS`), the least-distance projection
(:data:`edsm_qp.modulation.ldp.PATHS`) and DSM (:data:`edsm_qp.modulation.dsm.PATHS`).  Each
path is called directly on seeded scenes chosen to reach its rare branches (vanishing gradients,
states on and inside surfaces, the tail effect, dependent and unreachable normals, m-nearest
selection, biased free vectors, moving and non-quadric obstacles, an upper part, lean shortcuts
declining, infeasible bounds, ragged and large LDP problems); a test per table fails when a path
has no case, and one asserts that the scenes really reach the rare branches.
"""

from __future__ import annotations

import functools
from typing import Any

import numpy as np
import pytest

from edsm_qp import (
    DSM,
    EDSM,
    Ellipsoid,
    ExpandedObstacle,
    HalfSpace,
    Sphere,
    exponential,
    power,
    scale_factors,
)
from edsm_qp.modulation import dsm as dsm_paths
from edsm_qp.modulation import ldp as ldp_paths
from edsm_qp.modulation import paper, safe


def _rows_close(a: np.ndarray, b: np.ndarray, rel: np.ndarray) -> np.ndarray:
    scale = 1.0 + np.abs(a).max(axis=1) + np.abs(b).max(axis=1)
    return np.abs(a - b).max(axis=1) <= rel * scale


def _custom() -> Any:
    """A scale-factor pair whose η is not 2 - ξ (the lean paths and η = 2 - ξ shortcuts off)."""
    return scale_factors(lambda h: -np.expm1(-0.8 * h), lambda h: 1.0 + 0.5 * np.exp(-0.8 * h))


# -- scenes: obstacles, EDSM arguments, and states that reach the branches --------------------
def _obstacles(name: str) -> tuple[list[Any], dict[str, Any], float]:
    """Obstacles, EDSM keyword arguments and time ``t`` of a scene, by content."""
    rng = np.random.default_rng(len(name) * 7919)  # seeded by the scene
    if name == "2d-five-spheres":
        obs = [Sphere([2.0, 0.0], 1.0), Sphere([0.0, 2.5], 1.0), Sphere([-2.0, -1.0], 0.7),
               Sphere([1.0, -2.2], 0.8), Sphere([-1.5, 2.0], 0.6)]
        return obs, {}, 0.0
    if name == "2d-far-and-near":
        return [Sphere([2.0, 0.0], 1.0), Sphere([1e7, 0.0], 1.0)], {}, 0.0
    if name == "3d-rotated-ellipsoids-exponential":
        obs = []
        for _ in range(4):
            q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
            obs.append(Ellipsoid(rng.normal(size=3) * 2.0, rng.uniform(0.5, 1.2, 3),
                                 exponents=rng.integers(1, 3, 3), rotation=q))
        return obs, {"scaling": exponential(0.7)}, 0.0
    if name == "3d-custom-eta":
        obs = [Sphere([2.0, 0.0, 0.0], 1.0), Sphere([0.0, 2.2, 0.3], 0.9),
               Ellipsoid([-1.0, -2.0, 0.5], [0.8, 1.1, 0.6], exponents=[1, 2, 1])]
        return obs, {"scaling": _custom()}, 0.0
    if name == "3d-m1-static":
        obs = [Sphere([2.0, 0.0, 0.0], 1.0), Sphere([0.0, 2.2, 0.0], 1.0),
               Sphere([-2.0, 0.0, 1.0], 0.8)]
        return obs, {"m": 1, "scaling": power(2.0)}, 0.0
    if name == "3d-m2-on-a-ray":  # two spheres on one ray: parallel normals, one dependent
        obs = [Sphere([2.0, 0.0, 0.0], 1.0), Sphere([4.5, 0.0, 0.0], 1.0),
               Sphere([0.0, 2.2, 0.0], 1.0)]
        return obs, {"m": 2}, 0.0
    if name == "2d-moving-m1":
        obs = [Sphere([2.0, 0.0], 1.0, velocity=[-0.4, 0.2]),
               Sphere([0.0, 2.5], 0.8, velocity=[0.1, -0.3])]
        return obs, {"m": 1}, 0.7
    if name == "4d-upper-moving":
        obs = [Sphere(rng.normal(size=4) * 1.5, rng.uniform(0.6, 1.0), velocity=rng.normal(size=4))
               for _ in range(4)]
        return obs, {"upper": (0,), "scaling": power(2.0)}, 0.4
    if name == "2d-upper-unreachable":  # ẋ₁ = x₂: at the leftmost point the normal is ē₁
        return [Sphere([0.0, 0.0], 1.0), Sphere([0.0, 2.6], 0.8)], {"upper": (0,)}, 0.0
    if name == "2d-biased":
        return ([Sphere([2.0, 0.0], 1.0), Sphere([0.3, 2.2], 0.9)],
                {"free": ("biased", 0.8)}, 0.0)
    if name == "4d-biased-upper":
        obs = [Sphere(rng.normal(size=4) * 1.5, rng.uniform(0.6, 1.0)) for _ in range(4)]
        return obs, {"upper": (0,), "free": ("biased", -1.3), "m": 2}, 0.0
    if name == "4d-biased-side-moving":
        obs = [Sphere(rng.normal(size=4) * 1.5, rng.uniform(0.6, 1.0),
                      velocity=rng.normal(size=4) * 0.5) for _ in range(3)]
        return obs, {"free": ("biased", 1.0, [0.0, 1.0, 1.0, 0.5]), "m": 2}, 0.3
    if name == "4d-expanded-balls":
        obs = [ExpandedObstacle([1.5, 0.0], 0.6, k=0.8, alpha=0.1, dim=4),
               ExpandedObstacle([-0.5, 1.6], 0.5, k=1.2, dim=4),
               ExpandedObstacle([0.2, -1.7], 0.7, k=0.6, velocity=[0.2, 0.3], dim=4)]
        return obs, {"upper": (0, 1)}, 0.5
    if name == "4d-expanded-unequal-gains":  # static: the braking fallback relaxes bounds
        obs = [ExpandedObstacle([1.5, 0.0], 1.0, k=2.0, dim=4),
               ExpandedObstacle([-1.05, 0.0], 1.0, k=0.5, alpha=0.02, dim=4),
               ExpandedObstacle([0.1, 1.8], 0.6, k=3.5, alpha=0.1, dim=4)]
        return obs, {"upper": (0, 1)}, 0.0
    if name == "6d-expanded-common-velocity":  # one centre velocity: the fallback applies
        vel = [0.3, -0.2, 0.1]
        obs = [ExpandedObstacle([1.4, 0.0, 0.0], 0.9, k=2.5, velocity=vel),
               ExpandedObstacle([-1.2, 0.3, 0.0], 0.9, k=0.6, velocity=vel),
               ExpandedObstacle([0.0, -1.3, 0.8], 0.7, k=1.1, alpha=0.05, velocity=vel)]
        return obs, {"upper": (0, 1, 2), "scaling": power(3.0)}, 0.4
    if name == "6d-twelve-balls-unequal":  # the vehicle scene of the benchmark, gains per ball
        C = rng.normal(size=(12, 3)) * 2.0
        obs = [ExpandedObstacle(c, float(rng.uniform(0.3, 0.7)), k=float(rng.uniform(0.5, 4.0)),
                                alpha=float(rng.uniform(0.0, 0.1))) for c in C]
        return obs, {"upper": (0, 1, 2)}, 0.0
    if name == "6d-forest-moving":  # balls on [p; v] and columns on (x, y) only (two groups),
        # equal gains, one ball moving, power(2)
        obs = [ExpandedObstacle(rng.normal(size=3) * 1.2, float(rng.uniform(0.2, 0.4)), k=4.0,
                                alpha=0.09, velocity=[0.2, -0.1, 0.0] if i == 0 else None)
               for i in range(6)]
        obs += [ExpandedObstacle(rng.normal(size=2) * 1.2, float(rng.uniform(0.1, 0.2)), k=4.0,
                                 alpha=0.09, position=[0, 1], speed=[3, 4], dim=6)
                for _ in range(4)]
        return obs, {"upper": (0, 1, 2), "scaling": power(2.0)}, 0.3
    if name == "2d-sample-time":  # the zero-order hold's floors: the kernel does not cover it
        return ([Sphere([2.0, 0.0], 1.0), Sphere([0.0, 2.5], 1.0), Sphere([-2.0, -1.0], 0.7)],
                {"sample_time": 0.05}, 0.0)
    if name == "3d-extreme-scales":  # |f| from 1e-250 to 1e250: the kernel defers outside
        # [SCALE_LO, SCALE_HI], the scaled Python path answers
        return ([Sphere([2.0, 0.0, 0.0], 1.0), Sphere([0.0, 2.2, 0.0], 0.9),
                 HalfSpace([0.0, 0.0, 1.0], -1.5)], {}, 0.0)
    if name == "3d-halfspace-and-sphere":
        return ([HalfSpace([0.0, 0.0, 1.0], -1.0), Sphere([2.0, 0.0, 0.0], 1.0),
                 Sphere([0.0, 2.2, -0.2], 0.9)], {}, 0.0)
    raise KeyError(name)


SCENES = (
    "2d-five-spheres", "2d-far-and-near", "3d-rotated-ellipsoids-exponential", "3d-custom-eta",
    "3d-m1-static", "3d-m2-on-a-ray", "2d-moving-m1", "4d-upper-moving", "2d-upper-unreachable",
    "2d-biased", "4d-biased-upper", "4d-biased-side-moving", "4d-expanded-balls",
    "3d-halfspace-and-sphere", "4d-expanded-unequal-gains", "6d-expanded-common-velocity",
    "6d-twelve-balls-unequal", "6d-forest-moving", "2d-sample-time", "3d-extreme-scales",
)


def _surface_point(o: Any, c0: np.ndarray, u: np.ndarray, t: float) -> np.ndarray:
    s = 1.0
    while o.h(c0 + s * u, t) < 0:
        s *= 1.5
    lo, hi = 0.0, s
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if o.h(c0 + mid * u, t) < 0 else (lo, mid)
    return c0 + hi * u


def _states(obs: list[Any], n: int, t: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """~30 states: random, just outside surfaces heading in, exactly on a surface, at a centre
    (vanishing gradient), inside, far away, and a zero nominal velocity."""
    rng = np.random.default_rng(seed)
    X, F = [], []
    for _ in range(8):
        X.append(rng.normal(size=n) * 2.5)
        F.append(rng.normal(size=n) * 2.0)
    balls = [o for o in obs if isinstance(o, Ellipsoid)]
    for _ in range(14):
        o = obs[int(rng.integers(len(obs)))]
        if isinstance(o, Ellipsoid):
            c0 = o.center_at(t)
            u = rng.normal(size=n)
            u /= np.linalg.norm(u)
            x = _surface_point(o, c0, u, t) + u * rng.uniform(1e-7, 0.2)
            X.append(x)
            F.append((c0 - x) * rng.uniform(0.5, 2.0) + rng.normal(size=n) * 0.3)
        else:
            X.append(rng.normal(size=n) * 1.5)
            F.append(rng.normal(size=n) * 3.0)
    if balls:
        b = balls[0]
        c0 = b.center_at(t)
        X.append(c0.copy())  # the centre: the gradient vanishes
        F.append(rng.normal(size=n))
        X.append(c0 + 0.3 * np.asarray(b.axes) * np.eye(n)[0])  # inside
        F.append(rng.normal(size=n))
    sph = [o for o in obs if type(o) is Sphere and not np.any(o.velocity_at(t))]
    if sph:
        s0 = sph[0]
        e = np.zeros(n)
        e[-1] = 1.0
        X.append(np.asarray(s0.center) + float(s0.radius) * e)  # exactly on the surface
        F.append(-e + 0.1 * rng.normal(size=n))
    X.append(np.full(n, 1e7))  # far from everything
    F.append(rng.normal(size=n))
    X.append(rng.normal(size=n))
    F.append(np.zeros(n))  # equilibrium of the nominal field
    return np.array(X), np.array(F)


def _scene(name: str, selection: str) -> tuple[EDSM, np.ndarray, np.ndarray, float]:
    obs, kw, t = _obstacles(name)
    n = obs[0].dim
    e = EDSM(obs, selection=selection, **kw)
    X, F = _states(obs, n, t, seed=SCENES.index(name))
    if name == "2d-upper-unreachable":  # approaching along ē₁ at the leftmost point
        X = np.vstack([X, [[-1.05, 0.0], [-1.001, 1e-9]]])
        F = np.vstack([F, [[1e-3, 0.0], [0.5, 0.0]]])
    if name == "4d-expanded-balls":  # positions near the balls, velocities towards them
        rng = np.random.default_rng(4)
        P = np.array([[1.5, 0.0], [-0.5, 1.6], [0.2, -1.7]])
        R = np.array([0.6, 0.5, 0.7])
        u = rng.normal(size=(12, 2))
        u /= np.linalg.norm(u, axis=1, keepdims=True)
        i = rng.integers(3, size=12)
        p = P[i] + u * (R[i, None] + rng.uniform(0.12, 0.6, (12, 1)))
        v = -u * rng.uniform(0.0, 1.5, (12, 1))
        Xe = np.hstack([p, v])
        Fe = np.hstack([v, rng.normal(size=(12, 2)) * 2.0])
        X, F = np.vstack([X, Xe]), np.vstack([F, Fe])
    if name == "3d-extreme-scales":
        X = np.vstack([X, X[:10]])
        F = np.vstack([F, F[:10]])
        F[-10:-5] *= 1e250
        F[-5:] *= 1e-250
    if name in ("6d-twelve-balls-unequal", "6d-forest-moving"):
        # positions near a ball (some inside its expanded radius or with h < 0), velocities
        # towards it: the terms, the tail band, the relaxation and the completion bind
        rng = np.random.default_rng(6)
        balls = [o for o in obs if o.center.shape[0] == 3]
        K = 40
        i = rng.integers(len(balls), size=K)
        C = np.array([balls[j].center_at(t) for j in i])
        R = np.array([balls[j].radius for j in i])
        u = rng.normal(size=(K, 3))
        u /= np.linalg.norm(u, axis=1, keepdims=True)
        p = C + u * (R[:, None] + rng.uniform(0.02, 0.8, (K, 1)))
        v = -u * rng.uniform(0.0, 3.0, (K, 1)) + rng.normal(size=(K, 3)) * 0.5
        Xe = np.hstack([p, v])
        Fe = np.hstack([v, -2.0 * (p - 2.5) - 3.0 * v])
        X, F = np.vstack([X, Xe]), np.vstack([F, Fe])
    if name in ("4d-expanded-unequal-gains", "6d-expanded-common-velocity"):
        # between the balls, moving fast towards the stiffest (the relaxation binds), some
        # starts inside an expanded radius (b < 0: the bound stays strict near its surface)
        rng = np.random.default_rng(5)
        d = n // 2
        C = np.array([o.center_at(t) for o in obs])
        cd = obs[0].velocity
        i0 = int(np.argmax([o.k for o in obs]))
        K = 30
        p = C.mean(axis=0) + rng.normal(size=(K, d)) * 0.4
        u = C[i0] - p
        u /= np.linalg.norm(u, axis=1, keepdims=True)
        v = cd + u * rng.uniform(0.3, 2.5, (K, 1)) + rng.normal(size=(K, d)) * 0.3
        Xe = np.hstack([p, v])
        Fe = np.hstack([v, rng.normal(size=(K, d)) * 2.0])
        X, F = np.vstack([X, Xe]), np.vstack([F, Fe])
    return e, X, F, t


# -- the paper's rule ---------------------------------------------------------------------------
PAPER_SCENES = tuple(s for s in SCENES if s != "2d-sample-time")  # sample_time: safe only
PAPER_CASES = {
    "reference": PAPER_SCENES,
    "one": PAPER_SCENES,
    "batch": PAPER_SCENES,
    "matrix": PAPER_SCENES,
}


def test_every_paper_path_has_a_case():
    assert set(paper.PATHS) == set(PAPER_CASES)


@pytest.mark.parametrize("name", sorted(paper.PATHS))
def test_paper_path_equals_reference(name):
    path = paper.PATHS[name]
    for scene in PAPER_CASES[name]:
        e, X, F, t = _scene(scene, "nearest")
        st = e._cfg
        Y = path(st, X, F, t)
        Y_ref = paper.reference(st, X, F, t)
        ok = _rows_close(Y, Y_ref, np.full(len(X), 1e-9))
        assert ok.all(), (scene, np.flatnonzero(~ok), Y[~ok], Y_ref[~ok])
        if name == "matrix" and not st.rates:  # G f is the answer for static obstacles
            G = paper.run(st, X, F, t, matrix=True).G
            assert np.allclose(np.einsum("kij,kj->ki", G, F), Y_ref,
                               atol=1e-9 * (1.0 + np.abs(F).max()))


# -- the safe rule ------------------------------------------------------------------------------
SAFE_CASES = {
    "reference": SCENES,
    "one": SCENES,
    "one_general": SCENES,
    "lean_one": SCENES,
    "batch": SCENES,
    "batch_general": SCENES,
    "lean_batch": SCENES,
    "native_one": SCENES,
}


def test_every_safe_path_has_a_case():
    assert set(safe.PATHS) == set(SAFE_CASES)


def _safe_tolerance(st: Any, X: np.ndarray, F: np.ndarray, t: float) -> np.ndarray:
    """Per state: 1e-12 relative, 1e-9 where the completion ran (reference NNLS, fast paths by
    enumeration), 1e-6 where the bounds are incompatible (the slack weight amplifies
    round-off)."""
    rel = np.full(len(X), 1e-12)
    for k, (x, f) in enumerate(zip(X, F)):
        info = safe.reference(st, x, f, t)[1]
        rel[k] = 1e-6 if info.infeasible else 1e-9 if info.completed else 1e-12
    return rel


@functools.cache
def _safe_expected(scene: str) -> tuple[np.ndarray, np.ndarray]:
    """The reference's answers on a scene and their tolerances (computed once per scene for
    all the path tests: the scenes are seeded by content)."""
    e, X, F, t = _scene(scene, "safe")
    st = e._cfg
    return safe.PATHS["reference"](st, X, F, t), _safe_tolerance(st, X, F, t)


@pytest.mark.parametrize("name", sorted(safe.PATHS))
def test_safe_path_equals_reference(name):
    path = safe.PATHS[name]
    applied = 0
    for scene in SAFE_CASES[name]:
        e, X, F, t = _scene(scene, "safe")
        st = e._cfg
        Y = path(st, X, F, t)
        Y_ref, rel = _safe_expected(scene)
        # the lean and native adapters: NaN where they decline
        rows = np.all(np.isfinite(Y), axis=1)
        applied += int(rows.sum())
        if not name.startswith(("lean", "native")):
            assert rows.all(), (scene, np.flatnonzero(~rows))
        ok = _rows_close(Y[rows], Y_ref[rows], rel[rows])
        assert ok.all(), (scene, np.flatnonzero(rows)[~ok], Y[rows][~ok], Y_ref[rows][~ok])
    assert applied >= 40, applied  # the path really answered


# -- the least-distance projection -------------------------------------------------------------
def _ldp_problems(kind: str) -> tuple[np.ndarray, np.ndarray, int]:
    rng = np.random.default_rng(len(kind))
    if kind == "random":  # feasible and infeasible, 1-6 rows, 2-4 columns
        n, p, K = 3, 6, 200
        G = rng.normal(size=(K, p, n))
        c = rng.normal(size=(K, p))
        c[rng.random((K, p)) < 0.3] = -np.inf  # absent rows, ragged problems
        return G, c, n
    if kind == "rank-deficient":  # rows in a plane of R^4 (rank 2 < n): the lower part
        n, p, K = 4, 5, 100
        G = rng.normal(size=(K, p, n))
        G[..., 2:] = 0.0
        c = rng.normal(size=(K, p))
        return G, c, 2
    if kind == "nothing-to-do":
        return rng.normal(size=(20, 4, 3)), -rng.uniform(0, 1, (20, 4)), 3
    if kind == "large":  # more than 4096 candidate sets: problem by problem
        n, p, K = 5, 20, 6
        return rng.normal(size=(K, p, n)), rng.normal(size=(K, p)) - 1.5, n
    if kind == "barely-intersecting":  # two nearly opposite half-spaces with a thin slab
        K = 50
        u = rng.normal(size=(K, 3))
        u /= np.linalg.norm(u, axis=1, keepdims=True)
        G = np.stack([u, -u + 1e-7 * rng.normal(size=(K, 3))], axis=1)
        c = np.stack([np.ones(K), -np.ones(K) - rng.uniform(-1e-6, 1e-3, K)], axis=1)
        return G, c, 3
    raise KeyError(kind)


LDP_KINDS = ("random", "rank-deficient", "nothing-to-do", "large", "barely-intersecting")
LDP_CASES = {"reference": LDP_KINDS, "enumeration": LDP_KINDS}


def test_every_ldp_path_has_a_case():
    assert set(ldp_paths.PATHS) == set(LDP_CASES)


@pytest.mark.parametrize("name", sorted(ldp_paths.PATHS))
def test_ldp_path_equals_reference(name):
    infeasible = 0
    for kind in LDP_CASES[name]:
        G, c, rank = _ldp_problems(kind)
        d, ok = ldp_paths.PATHS[name](G, c, rank)
        d_ref, ok_ref = ldp_paths.PATHS["reference"](G, c, rank)
        assert np.array_equal(ok, ok_ref), kind
        infeasible += int((~ok).sum())
        rel = np.where(ok_ref, 1e-9, 1e-6)
        close = _rows_close(d, d_ref, rel)
        assert close.all(), (kind, np.flatnonzero(~close))
        # feasible answers meet every present row
        for k in np.flatnonzero(ok):
            rows = np.isfinite(c[k])
            assert np.all(G[k][rows] @ d[k] >= c[k][rows] - 1e-7 * (1 + np.abs(c[k][rows])))
    assert infeasible > 5


def test_ldp_at_extreme_scales_returns_a_status_not_an_assertion():
    """Row scales from 1e-150 to 1e150 used to end in ``assert da is not None``."""
    rng = np.random.default_rng(0)
    flagged = 0
    for _ in range(400):
        n, p = int(rng.integers(1, 5)), int(rng.integers(1, 7))
        G = rng.normal(size=(p, n)) * 10.0 ** rng.integers(-150, 150, size=(p, 1))
        c = rng.normal(size=p) * 10.0 ** rng.integers(-150, 150, size=p)
        with np.errstate(over="raise", divide="raise", invalid="raise"):
            d, ok = ldp_paths.ldp(G, c)
        assert d.shape == (n,) and np.all(np.isfinite(d))
        flagged += not ok
    assert flagged > 50


# -- DSM ----------------------------------------------------------------------------------------
DSM_SCENES = ("2d-five-spheres", "2d-far-and-near", "3d-rotated-ellipsoids-exponential",
              "3d-m1-static")
DSM_CASES = {"reference": DSM_SCENES, "one": DSM_SCENES}


def test_every_dsm_path_has_a_case():
    assert set(dsm_paths.PATHS) == set(DSM_CASES)


@pytest.mark.parametrize("name", sorted(dsm_paths.PATHS))
def test_dsm_path_equals_reference(name):
    for scene in DSM_CASES[name]:
        obs, _, t = _obstacles(scene)
        X, F = _states(obs, obs[0].dim, t, seed=SCENES.index(scene))
        for tail in (True, False):
            d = DSM(obs, rho=1.7, tail_effect=tail)
            Y = dsm_paths.PATHS[name](d, X, F, t)
            Y_ref = dsm_paths.PATHS["reference"](d, X, F, t)
            ok = _rows_close(Y, Y_ref, np.full(len(X), 1e-12))
            assert ok.all(), (scene, tail, np.flatnonzero(~ok))


# -- the scenes reach the rare branches ----------------------------------------------------------
def test_the_scenes_reach_the_rare_branches():
    seen: dict[str, int] = dict.fromkeys(
        ("zero_grad", "inside", "on_surface", "tail", "completed", "infeasible",
         "unreachable_safe", "dependent", "unreachable_paper", "two_rows", "lean_one",
         "lean_one_declined", "lean_batch", "lean_batch_declined", "moving", "upper",
         "biased", "relaxed", "tail_band", "native", "native_declined", "native_inside",
         "native_completed", "native_relaxed"), 0)
    for scene in SCENES:
        e, X, F, t = _scene(scene, "safe")
        st = e._cfg
        seen["moving"] += st.rates
        seen["upper"] += bool(st.upper)
        seen["biased"] += st.beta is not None
        for x, f in zip(X, F):
            _, info = safe.reference(st, x, f, t)
            seen["zero_grad"] += bool(info.zero_grad.any())
            seen["inside"] += bool((info.h < 0).any())
            seen["on_surface"] += bool((info.h == 0).any())
            seen["tail"] += bool((info.influence & ~info.approaching).any())
            seen["completed"] += info.completed
            seen["infeasible"] += info.infeasible
            seen["unreachable_safe"] += bool(info.unreachable)
            seen["relaxed"] += bool(info.relaxed)
            Hh, G, Ht = st.oset.evaluate_batch(x[None], t)
            gn = np.maximum(np.linalg.norm(G[0], axis=1), 1e-300)  # the centre: gradient 0
            rf = (G[0] @ f + Ht[0]) / gn
            with np.errstate(over="ignore"):  # |f| = inf for the largest f: sg = 0, fine
                sg = safe.tail_weight(rf, np.linalg.norm(f) + np.abs(Ht[0]) / gn)
            seen["tail_band"] += bool((info.influence & (sg > 0.0) & (sg < 1.0)).any())
        nat = np.all(np.isfinite(safe.PATHS["native_one"](st, X, F, t)), axis=1)
        seen["native"] += int(nat.sum())
        seen["native_declined"] += int((~nat).sum())
        for x, f in zip(X[nat], F[nat]):
            _, info = safe.reference(st, x, f, t)
            seen["native_inside"] += bool((info.h < 0).any())
            seen["native_completed"] += info.completed
            seen["native_relaxed"] += bool(info.relaxed)
        if st.lean and not st.rates:
            lean1 = np.all(np.isfinite(safe.PATHS["lean_one"](st, X, F, t)), axis=1)
            leanb = np.all(np.isfinite(safe.PATHS["lean_batch"](st, X, F, t)), axis=1)
            seen["lean_one"] += int(lean1.sum())
            seen["lean_one_declined"] += int((~lean1).sum())
            seen["lean_batch"] += int(leanb.sum())
            seen["lean_batch_declined"] += int((~leanb).sum())
        if scene not in PAPER_SCENES:
            continue
        ep, X, F, t = _scene(scene, "nearest")
        w = paper.run(ep._cfg, X, F, t, matrix=False, explicit=True)
        seen["dependent"] += int(w.dependent.any(axis=1).sum())
        seen["unreachable_paper"] += int(w.unreachable.any(axis=1).sum())
        seen["two_rows"] += int((w.nsel >= 2).sum())
    missing = [k for k, v in seen.items() if v == 0]
    assert not missing, (missing, seen)


# -- the compiled kernel on seeded random scenes ------------------------------------------------
def _random_kernel_scene(rng: np.random.Generator) -> tuple[EDSM, np.ndarray, np.ndarray, float]:
    """A random scene of a kind the kernel covers: 2-D/3-D quadrics (moving or not, a half-space
    sometimes) or 4-D/6-D expanded balls (``upper`` = positions, gains, radii, margins and
    centre velocities per ball); ``power(ρ)`` and ``ε`` per scene; states near a surface
    heading in (some inside), the nominal field's magnitude from 1e-3 to 1e3."""
    kind = rng.integers(2)
    t = float(rng.uniform(0.0, 1.0))
    N = int(rng.integers(1, 9))
    kw: dict[str, Any] = {"scaling": power(float(rng.uniform(0.3, 4.0))),
                          "influence_eps": float(10.0 ** rng.uniform(-8, -2))}
    if kind == 0:
        n = int(rng.integers(2, 4))
        obs: list[Any] = []
        for _ in range(N):
            vel = rng.normal(size=n) * 0.5 if rng.random() < 0.3 else None
            obs.append(Ellipsoid(rng.normal(size=n) * 2.0, rng.uniform(0.3, 1.2, n),
                                 velocity=vel))
        if rng.random() < 0.3:
            u = rng.normal(size=n)
            obs.append(HalfSpace(u / np.linalg.norm(u), float(rng.uniform(-4.0, -2.0))))
        d = n
    else:
        d = int(rng.integers(2, 4))
        n = 2 * d
        common = rng.random() < 0.5  # one centre velocity (the relaxation's Brake) or per ball
        cv = rng.normal(size=d) * 0.3
        obs = [ExpandedObstacle(rng.normal(size=d) * 1.5, float(rng.uniform(0.2, 0.7)),
                                k=float(rng.uniform(0.3, 5.0)), alpha=float(rng.uniform(0, 0.1)),
                                velocity=cv if common else rng.normal(size=d) * 0.3)
               for _ in range(N)]
        kw["upper"] = tuple(range(d))
    e = EDSM(obs, **kw)
    K = 4
    X = np.empty((K, n))
    F = np.empty((K, n))
    for k in range(K):
        o = obs[int(rng.integers(N))]  # a ball or an ellipsoid (the half-space comes last)
        u = rng.normal(size=d)
        u /= np.linalg.norm(u)
        c = np.asarray(o.center_at(t))[:d] if hasattr(o, "center_at") else np.zeros(d)
        reach = float(np.max(getattr(o, "axes", [getattr(o, "radius", 1.0)])))
        p = c + u * reach * rng.uniform(0.9, 2.0)
        if kind == 0:
            X[k] = p
            F[k] = (c - p) * rng.uniform(0.3, 2.0) + rng.normal(size=n) * 0.5
        else:
            v = -u * rng.uniform(0.0, 3.0) + rng.normal(size=d) * 0.5
            X[k] = np.concatenate([p, v])
            F[k] = np.concatenate([v, rng.normal(size=d) * 2.0])
        F[k] *= 10.0 ** rng.uniform(-3, 3)
    return e, X, F, t


def test_native_equals_reference_on_random_scenes():
    """The kernel against the reference on 300 seeded random scenes (1,200 states; seeds of
    this test only, base 27_271): every answer it gives equals the reference's, and it answers
    the states the loops meet (inside, completed, relaxed bounds, moving obstacles)."""
    seen = dict.fromkeys(("answered", "declined", "completed", "relaxed", "inside", "moving"), 0)
    for s in range(300):
        rng = np.random.default_rng(27_271 + s)
        e, X, F, t = _random_kernel_scene(rng)
        st = e._cfg
        assert safe.kernel(st), s
        Y = safe.PATHS["native_one"](st, X, F, t)
        for k in range(len(X)):
            y_ref, info = safe.reference(st, X[k], F[k], t)
            if not np.all(np.isfinite(Y[k])):
                seen["declined"] += 1
                continue
            seen["answered"] += 1
            seen["completed"] += info.completed
            seen["relaxed"] += bool(info.relaxed)
            seen["inside"] += bool((info.h < 0).any())
            seen["moving"] += st.rates
            rel = 1e-6 if info.infeasible else 1e-9 if info.completed else 1e-12
            ok = _rows_close(Y[k][None], y_ref[None], np.array([rel]))
            assert ok.all(), (s, k, Y[k], y_ref)
    assert seen["answered"] >= 1000, seen
    assert min(v for k, v in seen.items() if k != "declined") >= 20, seen


def test_kernel_defers_on_strided_input_and_is_rebuilt_after_a_copy():
    """A strided view or a float32 array is not the kernel's (the Python path answers, same
    value); a deep copy of an EDSM drops its kernel and builds its own."""
    import copy

    obs = [ExpandedObstacle([1.0, 0.0, 0.0], 0.5, k=2.0), ExpandedObstacle([0.0, 1.5, 0.0], 0.5)]
    e = EDSM(obs, upper=(0, 1, 2))
    x = np.array([0.2, 0.1, 0.0, 1.0, 0.0, 0.0])
    f = np.array([1.0, 0.0, 0.0, -1.0, 0.0, 0.0])
    y = e.modulate(x, f)
    assert safe.kernel(e._cfg)
    Z = np.zeros(12)
    Z[::2] = x
    assert np.allclose(e.modulate(Z[::2], f), y, rtol=1e-12, atol=1e-12)
    out = np.empty(6)
    assert not e._cfg.native.one(Z[::2], f, 0.0, out)
    assert not e._cfg.native.one(x.astype(np.float32), f, 0.0, out)
    e2 = copy.deepcopy(e)
    assert np.array_equal(e2.modulate(x, f), y)
    assert e2._cfg.native is not e._cfg.native
