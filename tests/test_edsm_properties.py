"""EDSM with the paper's rule (``selection="nearest"``): P1–P6 as hypothesis properties, and edge
cases. The default safe rule has its own file, ``test_edsm_safe.py``."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from support.edsm_harness import draw_field

from edsm_qp import (
    DSM,
    EDSM,
    Ellipsoid,
    InputError,
    NonFiniteError,
    ShapeError,
    Sphere,
    evaluate_obstacles,
    power,
)

REL = 1e-9


def EDSM_N(*args, **kwargs):
    """The paper's rule: the m nearest approaching obstacles in one H."""
    return EDSM(*args, selection="nearest", **kwargs)


@st.composite
def scenes(draw, moving=False, min_upper=0):
    """A random dimension 2-6, 1-6 obstacles, upper part, state, f, scaling, free vectors."""
    seed = draw(st.integers(0, 2**31 - 1))
    rng = np.random.default_rng(seed)
    n = draw(st.integers(2, 6))
    l = draw(st.integers(min_upper, n - 1))
    N = draw(st.integers(1, 6))
    obs = []
    for _ in range(N):
        c = rng.normal(size=n) * 2.5
        v = rng.normal(size=n) * 0.5 if moving else None
        if rng.random() < 0.5:
            obs.append(Sphere(c, rng.uniform(0.3, 1.5), velocity=v))
        else:
            obs.append(Ellipsoid(c, rng.uniform(0.3, 1.5, n),
                                 exponents=rng.integers(1, 3, n), velocity=v))
    upper = tuple(sorted(rng.choice(n, size=l, replace=False).tolist()))
    x = rng.normal(size=n) * 3
    f, scaling, free, t = draw_field(rng, n, moving)
    return n, upper, obs, x, f, scaling, free, t


def _check(edsm, obs, x, f, t):
    y = edsm.modulate(x, f, t)
    d = edsm.diagnostics(x, f, t)
    h, g, ht = evaluate_obstacles(obs, x, t)
    return y, d, h, g, ht


@given(scenes(moving=False) | scenes(moving=True))
def test_p1_normal_rate_scaled(scene):
    n, upper, obs, x, f, scaling, free, t = scene
    e = EDSM_N(obs, upper=upper, free=free, scaling=scaling)
    y, d, h, g, ht = _check(e, obs, x, f, t)
    for i in d.selected:
        lhs = g[i] @ y + ht[i]
        rhs = d.xi[i] * (g[i] @ f + ht[i])
        scale = 1 + np.linalg.norm(g[i]) * (np.abs(f).sum() + np.abs(y).sum()) + abs(ht[i])
        assert abs(lhs - rhs) <= REL * scale


@given(scenes(moving=False, min_upper=1) | scenes(moving=True, min_upper=1))
def test_p2_upper_part_exact(scene):
    n, upper, obs, x, f, scaling, free, t = scene
    e = EDSM_N(obs, upper=upper, free=free, scaling=scaling)
    y = e.modulate(x, f, t)
    assert np.all(np.abs(y[list(upper)] - f[list(upper)]) <= 1e-12 * (1 + np.abs(f).max()))


@given(scenes(moving=False))
def test_p3_free_vectors_scaled_by_eta(scene):
    n, upper, obs, x, f, scaling, free, t = scene
    e = EDSM_N(obs, upper=upper, free=free, scaling=scaling)
    y = e.modulate(x, f, t)
    d = e.diagnostics(x, f, t)
    H = e.rows(x, f, t)
    q = d.m + len(upper)
    for row in H[q:]:
        scale = 1 + np.abs(row).sum() * np.abs(f).sum() * 4
        assert abs(row @ y - d.eta * (row @ f)) <= REL * scale
    if d.m:  # H's first rows are the selected unit normals, then the upper vectors
        nh = evaluate_obstacles(obs, x, t)[1][list(d.selected)]
        nh /= np.linalg.norm(nh, axis=1, keepdims=True)
        assert np.allclose(H[: d.m], nh)
        assert np.allclose(H[d.m:q], np.eye(n)[list(upper)])
        assert np.all(np.isfinite(d.cond_H)) and d.cond_H >= 1.0


@given(scenes(moving=False))
def test_p4_identity_far_away(scene):
    n, upper, obs, x, f, scaling, free, t = scene
    errs = []
    for dist in (1e2, 1e4, 1e6, 1e9):
        far = [Sphere(o.center + dist, o.axes.max()) for o in obs]
        e = EDSM_N(far, upper=upper, free=free, scaling=scaling)
        errs.append(np.abs(e.matrix(x + dist * 0.5, f) - np.eye(n)).max())
    assert errs[-1] < 1e-5 and errs[-1] <= max(errs[:-1]) + 1e-15  # G -> I


@given(scenes(moving=False))
def test_p5_equilibria_kept(scene):
    n, upper, obs, x, f, scaling, free, t = scene
    e = EDSM_N(obs, upper=upper, free=free, scaling=scaling)
    assert np.all(e.modulate(x, np.zeros(n)) == 0.0)
    y = e.modulate(x, f * 1e-300)  # tiny but nonzero: the modulation is linear in f
    assert np.all(np.isfinite(y)) and np.abs(y).max() < 1e-290


@given(scenes(moving=False) | scenes(moving=True))
def test_p6_dsm_is_the_special_case(scene):
    n, _, obs, x, f, scaling, _, t = scene
    rho = 1.7
    one = obs[:1]
    e = EDSM_N(one, upper=(), m=1, free="orthogonal", scaling=power(rho))
    dsm = DSM(one, rho=rho)
    assert np.allclose(e.matrix(x, f, t), dsm.matrix(x, f, t), atol=1e-12)
    tol = 1e-12 * (1 + np.abs(f).max())
    assert np.allclose(e.modulate(x, f, t), dsm.modulate(x, f, t), atol=tol)


@given(scenes(moving=False) | scenes(moving=True))
@settings(max_examples=30)
def test_batch_single_matrix_and_explicit_paths_agree(scene):
    n, upper, obs, x, f, scaling, free, t = scene
    e = EDSM_N(obs, upper=upper, free=free, scaling=scaling)
    rng = np.random.default_rng(int(abs(x[0]) * 1e6) % 1000)
    X = np.vstack([x, rng.normal(size=(15, n)) * 3])
    F = np.vstack([f, rng.normal(size=(15, n))])
    Y = e.modulate(X, F, t)
    Y1 = np.array([e.modulate(a, b, t) for a, b in zip(X, F)])
    assert np.allclose(Y, Y1, atol=1e-9 * (1 + np.abs(F).max()))
    if all(o.velocity_at(t).any() == 0 for o in obs):
        G = e.matrix(X, F, t)
        assert np.allclose(np.einsum("kij,kj->ki", G, F), Y, atol=1e-9 * (1 + np.abs(F).max()))
    w = e._run(X, F, t, matrix=False, explicit=True)
    assert np.allclose(w.Y, Y, atol=1e-8 * (1 + np.abs(F).max()))


def test_biased_free_vectors_change_the_side():
    obs = [Sphere([3.0, 0.0], 1.0)]
    x, f = np.array([1.5, 0.0]), np.array([1.0, 0.0])  # heading straight at the centre
    x = x + np.array([0.0, 1e-9])
    y0 = EDSM_N(obs).modulate(x, f)
    yp = EDSM_N(obs, free=("biased", 1.0)).modulate(x, f)
    ym = EDSM_N(obs, free=("biased", -1.0)).modulate(x, f)
    assert abs(y0[1]) < 1e-6  # orthogonal: no side preference on the axis
    assert yp[1] * ym[1] < 0 and abs(yp[1]) > 0.1  # biased: a definite side, flipped by beta


def test_far_obstacle_does_not_change_near_avoidance(rng):
    near = [Sphere([2.0, 0.0, 0.0], 1.0), Sphere([0.0, 2.5, 0.0], 1.0)]
    far = Sphere([1e6, 1e6, 0.0], 1.0)  # h ~ 1e12
    e1, e2 = EDSM_N(near), EDSM_N(near + [far])
    X = rng.normal(size=(300, 3)) * 2
    F = rng.normal(size=(300, 3))
    assert evaluate_obstacles([far], X[0])[0][0] > 1e11
    assert np.array_equal(e1.modulate(X, F), e2.modulate(X, F))
    for a, b in zip(X[:20], F[:20]):
        assert np.array_equal(e1.modulate(a, b), e2.modulate(a, b))


def test_inside_gives_finite_answer_and_flag():
    obs = [Sphere([0.0, 0.0], 1.0), Sphere([3.0, 0.0], 1.0)]
    e = EDSM_N(obs)
    for x in ([0.2, 0.1], [0.0, 0.0], [3.0, 0.0]):
        f = np.array([-1.0, 0.5])
        y = e.modulate(np.array(x), f)
        d = e.diagnostics(np.array(x), f)
        assert np.all(np.isfinite(y))
        assert d.any_inside
    d = e.diagnostics(np.array([0.0, 0.0]), np.array([1.0, 0.0]))
    assert d.degenerate  # zero gradient at the centre is flagged


def test_normal_in_upper_span_is_flagged_unreachable():
    # double integrator x1' = x2: at the leftmost point of a circle the normal is e1
    e = EDSM_N([Sphere([0.0, 0.0], 1.0)], upper=[0])
    x = np.array([-1.05, 0.0])
    f = np.array([0.0, 0.0]) + np.array([1e-3, 0.0])  # approaching along e1 only
    d = e.diagnostics(x, f)
    assert d.unreachable == (0,) and d.degenerate and d.m == 0
    y = e.modulate(x, f)
    assert np.all(np.isfinite(y)) and y[0] == f[0]


def test_m_nearest_selected_and_dependent_skipped():
    obs = [Sphere([2.0, 0.0, 0.0], 1.0), Sphere([4.0, 0.0, 0.0], 1.0), Sphere([0.0, 2.2, 0.0], 1.0)]
    e = EDSM_N(obs, m=2)
    x, f = np.array([0.0, 0.0, 0.0]), np.array([1.0, 1.0, 0.0])
    d = e.diagnostics(x, f)
    assert d.selected == (0, 2)  # nearest two approaching obstacles, nearest first
    # the second sphere on the same ray has a parallel normal: dependent, skipped
    d2 = EDSM_N(obs[:2], m=2).diagnostics(x, np.array([1.0, 0.0, 0.0]))
    assert d2.selected == (0,) and d2.dependent == (1,)


@pytest.mark.parametrize(
    "kwargs, exc, text",
    [
        ({"upper": [5]}, InputError, "out of range"),
        ({"upper": [0, 1]}, InputError, "lower-part"),
        ({"m": 2}, InputError, "1 <= m <= min(n - 1, n - l) = 1"),
        ({"m": 0}, InputError, "m must be"),
        ({"free": "sideways"}, InputError, "free must be"),
        ({"scaling": 3.0}, InputError, "ScaleFactors"),
    ],
)
def test_bad_constructor_arguments(kwargs, exc, text):
    with pytest.raises(exc) as info:
        EDSM_N([Sphere([0.0, 0.0], 1.0)], **kwargs)
    assert text in str(info.value)


def test_bad_call_arguments():
    e = EDSM_N([Sphere([0.0, 0.0], 1.0)])
    with pytest.raises(ShapeError, match=r"\(2,\) or \(K, 2\)"):
        e.modulate(np.zeros(3), np.zeros(3))
    with pytest.raises(ShapeError, match="shape of x"):
        e.modulate(np.zeros(2), np.zeros((4, 2)))
    with pytest.raises(NonFiniteError, match="f_x"):
        e.modulate(np.ones(2), np.array([np.nan, 0.0]))
    with pytest.raises(NonFiniteError, match="inf"):
        e.modulate(np.array([np.inf, 0.0]), np.ones(2))
    with pytest.raises(NonFiniteError):
        e.modulate(np.ones(2), np.ones(2), t=float("nan"))
    with pytest.raises(InputError):
        EDSM_N([])


def test_batch_equals_single_at_the_centre_of_moving_obstacles(rng):
    for trial in range(40):
        n = int(rng.integers(2, 5))
        obs = [Sphere(rng.normal(size=n) * 2, 1.0, velocity=rng.normal(size=n))
               for _ in range(3)]
        e = EDSM_N(obs, upper=(0,) if n > 2 and trial % 2 else ())
        t = float(rng.uniform(0, 2))
        X = np.vstack([o.center_at(t) for o in obs] + [rng.normal(size=(5, n)) * 2])
        F = rng.normal(size=X.shape)
        Y = e.modulate(X, F, t)
        Y1 = np.array([e.modulate(a, b, t) for a, b in zip(X, F)])
        assert np.all(np.isfinite(Y))
        assert np.allclose(Y, Y1, atol=1e-9 * (1 + np.abs(F).max())), trial
        # a state's answer does not depend on which other states share the batch
        assert np.allclose(e.modulate(X[:1], F[:1], t)[0], Y[0])


def test_far_superquadric_emits_no_overflow_warning():
    import warnings

    e = EDSM_N([Ellipsoid([1e7, 0.0], [1.0, 1.0], exponents=100), Sphere([1.5, 0.3], 1.0)])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        y = e.modulate(np.array([0.0, 0.0]), np.array([1.0, 0.0]))
        Y = e.modulate(np.zeros((3, 2)), np.tile([1.0, 0.0], (3, 1)))
    assert np.all(np.isfinite(y)) and np.allclose(Y, y)


def test_batch_equals_single_with_rigid_and_non_rigid_moving_obstacles(rng):
    from edsm_qp import ExpandedObstacle

    obs = [Sphere([2.0, 0.0, 0.0, 0.0], 1.0, velocity=[0.3, -0.2, 0.1, 0.0]),
           ExpandedObstacle([0.0, 3.0], 0.5, k=1.0, velocity=[0.2, -0.4])]
    for upper in ((), (0, 1)):
        for free in ("orthogonal", ("biased", 0.7)):
            e = EDSM_N(obs, upper=upper, free=free)
            X = rng.normal(size=(40, 4)) * 2
            F = rng.normal(size=(40, 4))
            Y = e.modulate(X, F, 0.6)
            Y1 = np.array([e.modulate(a, b, 0.6) for a, b in zip(X, F)])
            assert np.allclose(Y, Y1, atol=1e-9 * (1 + np.abs(F).max()))
    d = DSM(obs[:1])  # the rigid one keeps its centre velocity in DSM as well
    assert np.allclose(d.modulate(X[0], np.array([0.3, -0.2, 0.1, 0.0]), 0.6),
                       [0.3, -0.2, 0.1, 0.0])
