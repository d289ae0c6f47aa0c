"""Issue #25: the paper's rule (``selection="nearest"``) and DSM at extreme scales.

Radius down to 1e-49 with |f| = 1 (gradients past 1e150), |f| up to 1.7e308, centres and
states up to 1e280: no numpy warning, no NaN, single state == batch, and the answers equal the
ordinary-scale computation by the rules' homogeneity (known answers, powers of two: exact).
"""

from __future__ import annotations

import itertools
import warnings

import numpy as np
import pytest

from edsm_qp import DSM, EDSM, Ellipsoid, HalfSpace, Sphere
from edsm_qp.errors import EDSMError
from edsm_qp.modulation.safe import SATURATE

SEED = 0x5CA1E  # this branch's seed base ("scale")


def _rule(sel: str, obs: list) -> EDSM | DSM:
    return DSM(obs) if sel == "dsm" else EDSM(obs, selection=sel)


def _fuzz_cases(rng: np.random.Generator):
    """The reproducer of issue #25 (/work/tools/paper_dsm_fuzz.py), seeded."""
    for sel, scale, fs, kind in itertools.product(
            ["nearest", "dsm"], [1e-49, 1e-6, 1.0, 1e6, 1e49],
            [1.0, 1e100, 1e200, 1e300, 1.7e308], ["sphere", "ell", "hs"]):
        for _ in range(3):
            with np.errstate(all="ignore"):
                c = np.clip(rng.normal(size=2), -1, 1) * min(
                    scale * rng.choice([1, 1e100, 1e200, 1e280]), 1e280)
                x = c + np.clip(rng.normal(size=2), -1, 1) * min(
                    scale * rng.choice([0.5, 1.0, 1.5, 3, 1e10, 1e250]), 1e290)
            f = np.clip(rng.normal(size=2), -1, 1) * fs
            if kind == "sphere":
                spec = [("s", c, scale)]
            elif kind == "ell":
                spec = [("e", c, [scale, 3 * scale])]
            else:
                spec = [("h", rng.normal(size=2), 0.3 * scale), ("s", c + 2 * scale, scale)]
            yield sel, spec, x, f


def _build(spec: list) -> list:
    out = []
    for k, a, b in spec:
        out.append(Sphere(a, b) if k == "s" else Ellipsoid(a, b) if k == "e" else HalfSpace(a, b))
    return out


def test_fuzz_no_warning_single_equals_batch() -> None:
    rng = np.random.default_rng(SEED)
    n_run = 0
    for sel, spec, x, f in _fuzz_cases(rng):
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            try:
                m = _rule(sel, _build(spec))
            except EDSMError:
                continue
            n_run += 1
            try:
                y = m.modulate(x, f)
                yb = m.modulate(np.array([x, x]), np.array([f, f]))
            except EDSMError:
                continue  # (only the library's errors may be raised: anything else fails)
        assert np.all(np.isfinite(y)) and np.all(np.isfinite(yb)), (sel, spec, x, f)
        assert np.all(np.abs(y) <= SATURATE)
        tol = 1e-9 * float(np.abs(y).max())
        np.testing.assert_allclose(yb[0], y, rtol=1e-9, atol=tol)
        np.testing.assert_array_equal(yb[0], yb[1])
    assert n_run > 250


@pytest.mark.parametrize("sel", ["nearest", "dsm"])
def test_huge_f_is_scaled_ordinary_answer(sel: str) -> None:
    """Homogeneity (known answer): ``y(x, 2^k f) = 2^k y(x, f)`` for ``|2^k f|`` far past
    ``SCALE_HI`` (up to the largest float; saturated answers shrunk along ``y``)."""
    rng = np.random.default_rng(SEED + 1)
    n_big = n_exact = 0
    for _ in range(20):
        C = rng.uniform(-3, 3, (5, 2))
        R = rng.uniform(0.3, 0.8, 5)
        m = _rule(sel, [Sphere(c, r) for c, r in zip(C, R)])
        X = rng.uniform(-4, 4, (8, 2))
        X = X[np.all(np.linalg.norm(X[:, None] - C, axis=2) > 1.05 * R, axis=1)]
        F = rng.normal(size=X.shape)
        # |F|_∞ in [0.9, 1): F 2^k finite for k <= 1024; an answer stretched past |F|_∞ = 1
        # saturates at k = 1024
        F *= rng.uniform(0.9, 0.999, (X.shape[0], 1)) / np.abs(F).max(axis=1, keepdims=True)
        k = np.where(rng.random(X.shape[0]) < 0.3, 1024, rng.integers(200, 1024, X.shape[0]))
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            try:
                Y0 = m.modulate(X, F)
            except EDSMError:
                continue
            Fk = np.ldexp(F, k[:, None])
            Yb = m.modulate(X, Fk)
            Y1 = np.array([m.modulate(x, f) for x, f in zip(X, Fk)])
        ym = np.abs(Y0).max(axis=1)
        big = ym > np.ldexp(SATURATE, -k)
        shrink = np.where(big, SATURATE / np.where(big, ym, 1.0), 1.0)
        want = np.ldexp(Y0 * shrink[:, None], np.where(big, 0, k)[:, None])
        n_big += int(big.sum())
        n_exact += int((~big).sum())
        for Y in (Yb, Y1):
            np.testing.assert_allclose(Y, want, rtol=1e-12, atol=0.0)
    assert n_big > 5 and n_exact > 5  # both branches (saturated or not) are exercised


@pytest.mark.parametrize("sel", ["nearest", "dsm"])
def test_tiny_far_obstacle_changes_nothing(sel: str) -> None:
    """Gradients past ``GRAD_HI`` (known answer): a sphere of radius 1e-49..1e-35 seen from
    distance ~1 (``|∂h/∂x| ~ 2 d / r² > 1e60``, ``Γ > 1e68``) is out of influence (the
    paper's rule) or modulates by ``1 ± 1/Γ`` (DSM, weight ~0): the answer is that of the
    scene without it, single state and batch, with no warning."""
    rng = np.random.default_rng(SEED + 2)
    for _ in range(20):
        C = rng.uniform(-3, 3, (4, 2))
        R = rng.uniform(0.3, 0.8, 4)
        X = rng.uniform(-4, 4, (8, 2))
        X = X[np.all(np.linalg.norm(X[:, None] - C, axis=2) > 1.05 * R, axis=1)]
        F = rng.normal(size=X.shape) * 10.0 ** rng.uniform(-3, 3, (X.shape[0], 1))
        tiny = Sphere(rng.uniform(-5, 5, 2), 10.0 ** rng.uniform(-49, -35))
        obs = [Sphere(c, r) for c, r in zip(C, R)]
        ref = _rule(sel, obs)
        m = _rule(sel, [*obs[:2], tiny, *obs[2:]])
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            Y0 = ref.modulate(X, F)
            Yb = m.modulate(X, F)
            Y1 = np.array([m.modulate(x, f) for x, f in zip(X, F)])
        atol = 1e-12 * np.abs(F).max()
        for Y in (Yb, Y1):
            np.testing.assert_allclose(Y, Y0, rtol=1e-10, atol=atol)


@pytest.mark.parametrize("sel", ["nearest", "dsm"])
def test_moving_obstacles_scale_with_f(sel: str) -> None:
    """Homogeneity with moving obstacles (known answer): ``f`` and every centre velocity
    multiplied by ``2^k`` (k = 250..900) multiply the answer by ``2^k`` exactly (the scaled
    rows carry the velocities in the same units), single state and batch."""
    rng = np.random.default_rng(SEED + 3)
    for _ in range(15):
        C = rng.uniform(-3, 3, (3, 2))
        R = rng.uniform(0.3, 0.8, 3)
        V = rng.normal(size=(3, 2))
        X = rng.uniform(-4, 4, (6, 2))
        X = X[np.all(np.linalg.norm(X[:, None] - C, axis=2) > 1.05 * R, axis=1)]
        F = rng.normal(size=X.shape)
        k = int(rng.integers(250, 900))
        m0 = _rule(sel, [Sphere(c, r, velocity=v) for c, r, v in zip(C, R, V)])
        m1 = _rule(sel, [Sphere(c, r, velocity=np.ldexp(v, k)) for c, r, v in zip(C, R, V)])
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            Y0 = m0.modulate(X, F)
            Fk = np.ldexp(F, k)
            Yb = m1.modulate(X, Fk)
            Y1 = np.array([m1.modulate(x, f) for x, f in zip(X, Fk)])
        for Y in (Yb, Y1):
            np.testing.assert_allclose(np.ldexp(Y, -k), Y0, rtol=1e-12, atol=1e-300)
