"""The nominal systems' single-state fast paths (issue 27) against their checked paths.

Every entry of :data:`edsm_qp.systems.PATHS` answers a table of inputs -- one float64 state
(contiguous, strided, at the equilibrium, signed zeros, huge, subnormal), batches, lists,
ints, float32 / big-endian / subclass arrays, wrong shapes and non-finite entries -- with the
same bits (dtype, shape, bytes) as its checked path, or raises the same error with the same
message; a hypothesis property does the same on random systems (gains, goal, A drawn) and
random finite states.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from edsm_qp.systems import PATHS, LinearAttractor, SecondOrderSystem

SEED = 0x5F57  # this file's seed base ("fastsys")


class _Sub(np.ndarray):
    pass


def _systems(cls: type) -> list:
    rng = np.random.default_rng(SEED)
    if cls is LinearAttractor:
        return [LinearAttractor([0.5, -1.0]),  # A = -I: the diagonal fast path
                LinearAttractor([0.0, 0.0, 2.0], A=2.5),
                LinearAttractor([1.0, 2.0], A=[[-1.0, 0.0], [-0.0, -3.0]]),
                LinearAttractor(rng.normal(size=3), A=rng.normal(size=(3, 3))),
                LinearAttractor([0.0, 0.0], A=0.0)]
    return [SecondOrderSystem(1), SecondOrderSystem(2, kp=2.5, kd=0.3, goal=[1.0, -2.0]),
            SecondOrderSystem(3, kp=1e-3, kd=7.0, goal=rng.normal(size=3))]


def _inputs(sys) -> list:
    n = sys.dim
    rng = np.random.default_rng(SEED + n)
    x = rng.normal(size=n)
    eq = (np.asarray(sys.x_star) if isinstance(sys, LinearAttractor)
          else np.concatenate([sys.goal, np.zeros(sys.d)]))
    long = rng.normal(size=2 * n)
    ins = [x, long[::2], eq.copy(), -0.0 * np.ones(n), np.zeros(n), np.full(n, 1e308),
           np.full(n, -1e308), np.full(n, 5e-324), x * 1e-300, x * 1e300,
           x.reshape(1, n), rng.normal(size=(4, n)), np.zeros((0, n)), x.tolist(),
           tuple(x.tolist()), np.arange(n), list(range(n)), x.astype(np.float32),
           x.astype(">f8"), x.view(_Sub), x.astype(np.longdouble), np.asfortranarray(
               rng.normal(size=(3, n))),
           # wrong shapes, non-finite entries, not numbers: must raise as the checked path
           rng.normal(size=n + 1), rng.normal(size=(n, 1)) if n > 1 else np.zeros((2, 2)),
           rng.normal(size=(2, n + 1)), rng.normal(size=(1, 1, n)), np.float64(1.0), [],
           np.array([np.nan] + [0.0] * (n - 1)), np.array([0.0] * (n - 1) + [np.inf]),
           np.full(n, -np.inf), np.vstack([x, np.full(n, np.nan)]), [np.nan] * n,
           np.ones(n, dtype=bool), np.ones(n, dtype=complex), ["a"] * n, None]
    return ins


def _answer(fn, x):
    """``("ok", dtype, shape, bytes)`` or ``("raise", type, message)``."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the checked path may warn on overflow (1e308)
        try:
            y = fn(x)
        except Exception as exc:  # noqa: BLE001 - the error itself is what is compared
            return ("raise", type(exc), str(exc))
    return ("ok", type(y), y.dtype, y.shape, np.ascontiguousarray(y).tobytes())


def _case(cls):
    return [(s, x) for s in _systems(cls) for x in _inputs(s)]


def test_every_path_has_a_case():
    assert set(PATHS) == {"LinearAttractor.__call__", "SecondOrderSystem.__call__",
                          "SecondOrderSystem.control"}


@pytest.mark.parametrize("name", sorted(PATHS))
def test_fast_path_equals_checked_path(name):
    cls, fast, ref = PATHS[name]
    n_ok = n_raise = 0
    for s, x in _case(cls):
        got = _answer(getattr(s, fast), x)
        want = _answer(getattr(s, ref), x)
        assert got == want, (s, x, got, want)
        n_ok += got[0] == "ok"
        n_raise += got[0] == "raise"
    assert n_ok >= 20 and n_raise >= 20  # the table exercises both outcomes


def test_fast_path_is_taken_and_known_answer():
    """The fast path runs for a float64 state (no as_states call) and gives the closed form."""
    import edsm_qp.systems as systems

    s = SecondOrderSystem(2, kp=2.0, kd=0.5, goal=[1.0, -1.0])
    la = LinearAttractor([1.0, 2.0], A=-2.0)
    x = np.array([3.0, 1.0, 0.5, -4.0])
    orig = systems.as_states
    try:
        systems.as_states = None  # type: ignore[assignment]  # any checked call would fail
        y = s(x)
        u = s.control(x)
        z = la(np.array([0.0, 0.0]))
    finally:
        systems.as_states = orig
    assert y.tolist() == [0.5, -4.0, -2.0 * 2.0 - 0.25, -2.0 * 2.0 + 2.0]
    assert u.tolist() == y[2:].tolist()
    assert z.tolist() == [2.0, 4.0]


def test_no_warning_on_huge_state():
    """A finite state whose answer overflows: inf, no numpy warning, on every path."""
    s = SecondOrderSystem(1, kp=2.0, goal=[-1e308])
    la = LinearAttractor([-1e308, 0.0])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for y in (s(np.array([1e308, 1e308])), s(np.array([[1e308, 1e308]]))[0],
                  s._checked(np.array([1e308, 1e308]))):
            assert y[0] == 1e308 and y[1] == -np.inf
        assert s.control(np.array([1e308, 1e308]))[0] == -np.inf
        assert la(np.array([1e308, 0.0]))[0] == -np.inf
        assert la(np.array([[1e308, 0.0]]))[0, 0] == -np.inf


_FIN = st.floats(allow_nan=False, allow_infinity=False, width=64)


_POS = st.floats(1e-3, 1e3)


@st.composite
def _random_system(draw: st.DrawFn, cls: type):
    """A system with every parameter drawn: gains, goal, A (diagonal, scalar or full)."""
    if cls is LinearAttractor:
        n = draw(st.integers(1, 4))
        xs = draw(hnp.arrays(np.float64, (n,), elements=st.floats(-1e3, 1e3)))
        kind = draw(st.sampled_from(["scalar", "diagonal", "full"]))
        if kind == "scalar":
            A = draw(st.floats(-1e3, 1e3))
        elif kind == "diagonal":
            A = np.diag(draw(hnp.arrays(np.float64, (n,), elements=st.floats(-1e3, 1e3))))
        else:
            A = draw(hnp.arrays(np.float64, (n, n), elements=st.floats(-1e3, 1e3)))
        return LinearAttractor(xs, A=A)
    d = draw(st.integers(1, 3))
    goal = draw(hnp.arrays(np.float64, (d,), elements=st.floats(-1e3, 1e3)))
    return SecondOrderSystem(d, kp=draw(_POS), kd=draw(_POS), goal=goal)


@settings(max_examples=150, deadline=None, derandomize=True)
@given(data=st.data())
def test_random_states_bit_identical(data):
    for name, (cls, fast, ref) in sorted(PATHS.items()):
        s = data.draw(_random_system(cls), label=name)
        x = data.draw(hnp.arrays(np.float64, (s.dim,), elements=_FIN))
        assert _answer(getattr(s, fast), x) == _answer(getattr(s, ref), x)
        x = data.draw(hnp.arrays(np.float64, (s.dim,), elements=st.floats(-1e3, 1e3)))
        assert _answer(getattr(s, fast), x) == _answer(getattr(s, ref), x)
