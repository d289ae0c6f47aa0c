"""A seeded fuzz of EDSM's safe rule at every scale (issue #25, item 1), the named regressions
of the issue, and scale equivariance.

The fuzz draws scenes in numpy — every obstacle type (spheres, rotated superquadric
ellipsoids, half-spaces incl. contradictory pairs, expanded balls, moving obstacles), states
inside, on surfaces, at centres and around, geometry scaled by 1e-6 … 1e6 and ``|f|`` up to
1e300 (with entries of 1e308) — and calls :meth:`EDSM.modulate` on batches and single states
(more than 20,000 states in all), with warnings as errors.  It asserts: no exception at all
(an :class:`~edsm_qp.EDSMError` would be one too: every input here is valid), finite answers,
single = batch, ``ẋ_U = f_U``, and the theorem's rate bound ``r_i(ẋ) >= β_i``
(:mod:`edsm_qp.modulation.safe`) on every obstacle within influence wherever the diagnostics
do not report ``infeasible``.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from edsm_qp import EDSM, Ellipsoid, ExpandedObstacle, HalfSpace, Sphere, exponential, power
from edsm_qp.modulation import safe
from edsm_qp.modulation.common import unit_normals

pytestmark = pytest.mark.filterwarnings("error")

SEED = 250_125


def _rotation(rng: np.random.Generator, n: int) -> np.ndarray:
    q, r = np.linalg.qr(rng.normal(size=(n, n)))
    return q * np.sign(np.diag(r))


def _scene(rng: np.random.Generator) -> tuple[EDSM, np.ndarray, np.ndarray, float]:
    """One random scene: an EDSM, states ``X (K, n)``, velocities ``F (K, n)``, time ``t``."""
    expanded = rng.random() < 0.2
    d = int(rng.integers(1, 4)) if expanded else 0
    n = 2 * d if expanded else int(rng.integers(2, 7))
    s = 10.0 ** rng.uniform(-6, 6)  # the geometry's scale
    N = int(rng.integers(1, 8)) if rng.random() < 0.9 else int(rng.integers(20, 50))
    moving = rng.random() < 0.25
    obs: list = []
    centres = []
    if expanded:
        if d == 1:
            n = 2
        for _ in range(N):
            c = rng.uniform(-3, 3, d) * s
            v = rng.normal(0, 0.5, d) * s if moving else None
            obs.append(ExpandedObstacle(c, rng.uniform(0.2, 1.0) * s, k=rng.uniform(0.5, 2.0),
                                        alpha=rng.uniform(0, 0.2) * s, velocity=v))
            centres.append(np.concatenate([c, np.zeros(d)]))
        upper = list(range(d)) if rng.random() < 0.8 else []
    else:
        for _ in range(N):
            kind = rng.integers(0, 4)
            c = rng.uniform(-3, 3, n) * s
            v = rng.normal(0, 0.5, n) * s if moving and rng.random() < 0.6 else None
            if kind == 0:
                obs.append(Sphere(c, rng.uniform(0.2, 1.5) * s, velocity=v))
            elif kind == 1:
                ax = rng.uniform(0.2, 1.5, n) * s
                p = rng.integers(1, 3, n) if rng.random() < 0.4 else 1
                R = _rotation(rng, n) if rng.random() < 0.5 else None
                obs.append(Ellipsoid(c, ax, p, R, velocity=v))
            elif kind == 2:
                nv = rng.normal(size=n)
                obs.append(HalfSpace(nv, float(nv @ c) / np.linalg.norm(nv)))
            else:  # a contradictory pair: the free set between them is empty or a thin slab
                nv = rng.normal(size=n)
                nv /= np.linalg.norm(nv)
                b = float(nv @ c)
                obs += [HalfSpace(nv, b), HalfSpace(-nv, -b - rng.uniform(-1.0, 0.5) * s)]
            centres.append(c)
        upper = [int(i) for i in rng.choice(n, int(rng.integers(0, n - 1)), replace=False)] \
            if rng.random() < 0.3 else []
    scaling = exponential(rng.uniform(0.5, 10)) if rng.random() < 0.5 else power(
        rng.uniform(0.5, 3))
    free = ("biased", float(rng.uniform(-2, 2))) if rng.random() < 0.2 else "orthogonal"
    e = EDSM(obs, upper=upper, scaling=scaling, free=free)
    K = 64
    C = np.array(centres)
    X = C[rng.integers(0, len(C), K)] + rng.normal(size=(K, n)) * s * rng.choice(
        [0.0, 1e-9, 0.3, 1.0, 3.0], size=(K, 1))
    # on surfaces: spheres exactly, the rest by a few Newton steps along the gradient
    on = rng.random(K) < 0.25
    if on.any():
        Xs = X[on]
        for _ in range(3):
            Hh, G, _ = e.obstacle_set.evaluate_batch(Xs, 0.0)
            i = np.argmin(np.abs(Hh), axis=1)
            g = G[np.arange(len(i)), i]
            g2 = np.einsum("kn,kn->k", g, g)
            step = np.where(g2 > 0, Hh[np.arange(len(i)), i] / np.where(g2 > 0, g2, 1.0), 0.0)
            Xs = Xs - step[:, None] * g
        X[on] = Xs
    mag = 10.0 ** rng.uniform(-6, 300, size=(K, 1)) * s / max(s, 1.0)
    F = rng.normal(size=(K, n)) * mag
    huge = rng.random(K) < 0.05
    F[huge] = np.where(rng.random((int(huge.sum()), n)) < 0.5, 1e308, -1e308)
    F[rng.random(K) < 0.03] = 0.0
    t = float(rng.uniform(0, 2)) if moving else 0.0
    return e, X, F, t


def _rel_diff(a: np.ndarray, b: np.ndarray) -> float:
    """``|a - b|_∞ / max(|a|_∞, |b|_∞)`` without overflow (0 for two zero vectors)."""
    m = max(float(np.abs(a).max()), float(np.abs(b).max()))
    if m == 0.0:
        return 0.0
    k = np.frexp(m)[1]
    return float(np.abs(np.ldexp(a, -k) - np.ldexp(b, -k)).max()) / np.ldexp(m, -k)


def _bound_shortfall(e: EDSM, x: np.ndarray, f: np.ndarray, y: np.ndarray, t: float) -> float:
    """The largest ``β_i - r_i(y)`` over obstacles within influence, in units of
    ``|f| + |∂_t h|/|n|`` (everything first divided by a power of two near ``|f|_∞``)."""
    fm = float(np.abs(f).max())
    k = np.frexp(fm)[1] if fm > 0 else 0
    fs, ys = np.ldexp(f, -k), np.ldexp(y, -k)
    Hh, G, Ht = e.obstacle_set.evaluate_batch(x[None], t)
    nh, gn, _ = unit_normals(e.obstacle_set, G)
    nh, gn, h, rt = nh[0], gn[0], Hh[0], np.ldexp(Ht[0] / gn[0], -k)
    xi = safe.xi_odd(e.scaling, h)
    infl = xi < 1.0 - e.influence_eps
    phi = np.where(infl, safe.activeness(e, xi), 1.0)
    scale = np.linalg.norm(fs) + np.abs(rt)
    beta = safe.bound(xi, phi, nh @ fs + rt, scale)
    bk = e._cfg.brake
    if bk is not None:  # expanded balls with unequal gains: the relaxed (certified) bound
        beta = safe.relax(bk, beta, bk.group, np.maximum(h, 0.0), nh, gn, rt, x, fs,
                          np.ldexp(1.0, -k))
    short = (beta - (nh @ ys + rt)) / np.where(scale > 0, scale, 1.0)
    return float(np.max(np.where(infl, short, -np.inf)))


def test_fuzz_every_scale_no_exception_nan_or_warning():
    rng = np.random.default_rng(SEED)
    states = singles = checked = compared = 0
    warnings.simplefilter("error")
    for _ in range(330):
        e, X, F, t = _scene(rng)
        Y = e.modulate(X, F, t)
        states += X.shape[0]
        assert Y.shape == X.shape and np.all(np.isfinite(Y)), (e, X, F)
        if e.upper:  # kept exactly, unless the answer was shrunk into the float range
            up, kept = list(e.upper), np.abs(Y).max(axis=1) < 0.999 * safe.SATURATE
            assert np.array_equal(Y[kept][:, up], F[kept][:, up])
        Hb = e.obstacle_set.evaluate_batch(X, t)[0]
        for k in rng.choice(X.shape[0], 6, replace=False):
            y = e.modulate(X[k], F[k], t)
            singles += 1
            assert np.all(np.isfinite(y))
            # The blend weights φ/h jump where an obstacle's h is exactly 0 (those at 0 share
            # the weight): a state on a surface to round-off, whose h the single and the batch
            # evaluation round to different sides of 0, may get different answers.
            if np.array_equal(e.obstacle_set.evaluate_one(X[k], t)[0] <= 0.0, Hb[k] <= 0.0):
                compared += 1
                r = _rel_diff(y, Y[k])
                # the least violation (infeasible bounds) is an NNLS answer, less well
                # conditioned: the same tolerance as tests/test_edsm_safe.py's, loosened
                assert r <= 1e-8 or (r <= 1e-4 and e.diagnostics(X[k], F[k], t).infeasible), (
                    e, X[k], F[k], t, y, Y[k])
        for k in rng.choice(X.shape[0], 3, replace=False):
            d = e.diagnostics(X[k], F[k], t)
            if not d.infeasible:
                checked += 1
                short = _bound_shortfall(e, X[k], F[k], Y[k], t)
                assert short <= 1e-6, (e, X[k], F[k], t, short)
    assert states + singles >= 20_000
    assert checked >= 600 and compared >= 0.95 * singles, (checked, compared, singles)


# -- the reproducers of issue #25 ----------------------------------------------------------
def test_issue25_one_ellipsoid_at_scale_1e6_at_its_centre():
    c = np.array([846773.0793360178, -6916640.786135011])
    ax = np.array([1982637.4286335818, 1763574.4741671486])
    f = np.array([-1426516.359910064, 34025.92302927409])
    for s in (1.0, 1e-6):
        e = EDSM([Ellipsoid(c * s, ax * s)], upper=[0])
        y = e.modulate(c * s, f * s, 3.08)
        assert np.all(np.isfinite(y)) and y[0] == f[0] * s
        yb = e.modulate((c * s)[None], (f * s)[None], 3.08)[0]
        np.testing.assert_allclose(yb, y, rtol=1e-12)
        np.testing.assert_allclose(y / s, f, rtol=1e-9)  # the normal lies in the upper span
        assert e.diagnostics(c * s, f * s, 3.08).infeasible


def test_issue25_contradictory_halfspaces_large_f():
    n = np.array([-0.7839953980595635, 0.6207666355575392])
    e = EDSM([HalfSpace(n, 0.7711054407428097), HalfSpace(-n, -0.5902122501592962),
              Ellipsoid([1.1539370006882517, 3.11164657272975],
                        [0.5163200443063116, 1.3899152642883954])], scaling=exponential(10))
    x = np.array([-0.6927161196277154, 0.07591580718116922])
    f = np.array([-0.675, -2.69])
    y1 = e.modulate(x, f, 0.019)
    for m in (1e-300, 1e-6, 1e11, 1e300):
        y = e.modulate(x, m * f, 0.019)
        np.testing.assert_allclose(y / m, y1, rtol=1e-9)
        np.testing.assert_allclose(e.modulate(x[None], m * f[None], 0.019)[0], y, rtol=1e-12)
        assert e.diagnostics(x, m * f, 0.019).infeasible  # the two half-spaces overlap


def test_issue25_two_spheres_f_1e308_finite_single_equals_batch():
    e = EDSM([Sphere([3.692310668887523, 2.3020653255713004], 1.4339755720652505),
              Sphere([4.1306803834256405, 2.333528543874623], 1.1456377804563067)])
    x, f = np.array([3.6, 0.6]), np.array([1e308, 1e308])
    y = e.modulate(x, f)
    assert np.all(np.isfinite(y))
    np.testing.assert_allclose(e.modulate(x[None], f[None])[0], y, rtol=1e-12)
    small = e.modulate(x, f * 2.0**-1000)
    if np.abs(small).max() * 2.0**1000 < safe.SATURATE:
        np.testing.assert_allclose(y, small * 2.0**1000, rtol=1e-12)
    else:  # the answer is beyond the float range: shrunk along its direction
        np.testing.assert_allclose(y / np.abs(y).max(), small / np.abs(small).max(), rtol=1e-12)
    unit = e.modulate(x, np.array([1.0, 1.0]))
    for o in (1e-300, 1e-6, 1e6, 1e300):
        np.testing.assert_allclose(e.modulate(x, np.array([o, o])) / o, unit, rtol=1e-9)


# -- scale equivariance --------------------------------------------------------------------
def _equivariance_scene(s: float, moving: bool) -> list:
    """Spheres and rotated superquadrics scaled by ``s`` (their ``h`` is dimensionless; a
    half-space's is a length, so a half-space scene is not scale invariant)."""
    rng = np.random.default_rng(SEED + 7 + int(moving))
    R = _rotation(rng, 3)
    v = (lambda: rng.normal(0, 0.3, 3) * s) if moving else (lambda: None)
    obs = [Sphere([2.0 * s, 0.0, 0.0], 1.0 * s, velocity=v()),
           Sphere([-1.0 * s, 2.0 * s, 0.5 * s], 0.7 * s, velocity=v()),
           Ellipsoid(np.array([0.0, -2.0, 1.0]) * s, np.array([1.0, 0.5, 0.8]) * s, [1, 2, 1], R,
                     velocity=v()),
           Ellipsoid(np.array([0.5, 0.5, -2.0]) * s, np.array([0.6, 0.9, 0.4]) * s)]
    return obs


@pytest.mark.parametrize("moving", [False, True])
@pytest.mark.parametrize("upper", [(), (2,)])
def test_scaled_scene_gives_the_scaled_answer(moving, upper):
    rng = np.random.default_rng(SEED + 1)
    X1 = rng.uniform(-3.5, 3.5, (300, 3))
    F1 = rng.normal(size=(300, 3)) * 2.0
    # half of them just off the first sphere's surface, heading at it
    u = rng.normal(size=(150, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    X1[:150] = np.array([2.0, 0.0, 0.0]) + 1.05 * u
    F1[:150] = -u * 2.0 + rng.normal(size=(150, 3))
    t = 0.4
    base = EDSM(_equivariance_scene(1.0, moving), upper=upper)
    Y1 = base.modulate(X1, F1, t)
    assert np.mean(np.abs(Y1[:150] - F1[:150]).max(axis=1) > 1e-3) > 0.5  # modulation acts
    for s in (1e-6, 1e-3, 1e3, 1e6):
        e = EDSM(_equivariance_scene(s, moving), upper=upper)
        Ys = e.modulate(X1 * s, F1 * s, t)
        np.testing.assert_allclose(Ys / s, Y1, rtol=1e-9, atol=1e-9 * np.abs(F1).max())
        for k in range(0, 300, 30):
            np.testing.assert_allclose(e.modulate(X1[k] * s, F1[k] * s, t) / s, Y1[k],
                                       rtol=1e-9, atol=1e-9 * np.abs(F1).max())
