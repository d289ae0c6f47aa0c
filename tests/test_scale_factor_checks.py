"""``scale_factors`` refuses a ξ outside the impenetrability theorem (issue 23, item 4):
``ξ(0) != 0`` beyond round-off, and ``ξ`` not Lipschitz at 0 (``ξ ~ h^p``, ``p < 1``, e.g.
``1 - e^{-√h}``, whose surface is reached in finite time); Lipschitz families pass."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from edsm_qp import ScaleFactorError, scale_factors
from edsm_qp.scaling import LIPSCHITZ_SLOPE, XI0_TOL


def _eta(xi):
    return lambda h: 2.0 - xi(h)


def _lipschitz(kind: int, a: float):
    if kind == 0:
        return lambda h: -np.expm1(-a * h)  # exponential, τ = a
    if kind == 1:
        return lambda h: h / (h + a)
    if kind == 2:
        return lambda h: np.tanh(a * h)
    if kind == 3:
        r = 0.2 + 2.8 * (np.log10(a) + 2.0) / 5.0  # power, ρ in 0.2 ... 3
        return lambda h: -np.expm1(-np.log1p(h) / r)
    return lambda h: h ** (1.0 + a) / (1.0 + h ** (1.0 + a))  # flat at 0: p = 1 + a


@settings(max_examples=200, deadline=None)
@given(st.integers(0, 4), st.floats(-2.0, 3.0))
def test_lipschitz_families_pass(kind, loga):
    a = 10.0 ** loga if kind != 4 else (loga + 2.0) / 2.5  # the last: exponent 1 ... 3
    xi = _lipschitz(kind, a)
    sf = scale_factors(xi, _eta(xi))
    assert float(sf.xi(0.0)) == 0.0


@settings(max_examples=200, deadline=None)
@given(st.integers(0, 1), st.floats(0.1, 0.8))
def test_non_lipschitz_xi_is_refused(kind, p):
    if kind == 0:
        def xi(h):
            return -np.expm1(-h ** p)
    else:
        q = 0.3 + (p - 0.1) * 5.0 / 7.0  # 0.3 ... 0.8 (far: ξ(1e12) ~ 1)

        def xi(h):
            return h ** q / (1.0 + h ** q)
    with pytest.raises(ScaleFactorError, match="Lipschitz"):
        scale_factors(xi, _eta(xi))


def test_the_issues_example_is_refused():
    def xi(h):
        return 1.0 - np.exp(-np.sqrt(h))
    with pytest.raises(ScaleFactorError, match=r"h\^0\.5"):
        scale_factors(xi, _eta(xi))
    assert LIPSCHITZ_SLOPE > 0.5


@settings(max_examples=200, deadline=None)
@given(st.floats(-14.0, -0.3), st.booleans())
def test_nonzero_xi_at_zero_is_refused(logc, negative):
    c = 10.0 ** logc
    if negative:  # just below 0: inside the [0, 1] tolerance, still not ξ(0) = 0
        c = -min(c, 1e-6)

    def xi(h):
        return c + (1.0 - c) * -np.expm1(-h)
    with pytest.raises(ScaleFactorError, match=r"xi\(0\) = 0"):
        scale_factors(xi, _eta(xi))
    assert abs(c) > XI0_TOL


def test_round_off_at_zero_passes_and_too_steep_is_refused():
    def xi(h):  # 1 - (1 - h) rounds, but vanishes at 0 to round-off
        return np.maximum(0.0, 1.0 - (1.0 - h) * (1.0 + XI0_TOL / 8))
    scale_factors(lambda h: -np.expm1(-h) + 0.0 * xi(h), _eta(lambda h: -np.expm1(-h)))

    def steep(h):
        return -np.expm1(-1e13 * h)
    with pytest.raises(ScaleFactorError, match="Lipschitz"):
        scale_factors(steep, _eta(steep))
