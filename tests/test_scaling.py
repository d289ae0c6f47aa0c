"""Scale factors: closed forms and the scale-factor condition check."""

from __future__ import annotations

import numpy as np
import pytest

from edsm_qp import InputError, ScaleFactorError, exponential, power, scale_factors


def test_power_is_the_paper_eq10():
    s = power(2.0)
    h = np.array([0.0, 1.0, 3.0, 99.0])
    gamma = 1 + h
    assert np.allclose(s.xi(h), 1 - gamma ** -0.5)
    assert np.allclose(s.eta(h), 1 + gamma ** -0.5)
    assert s.xi(-0.5) == 0.0  # inside: clamped to the surface
    assert s.eta(np.array([1e12]))[0] == pytest.approx(1.0, abs=1e-5)


def test_exponential_closed_form():
    s = exponential(0.5)
    h = np.array([0.0, 2.0, 10.0])
    assert np.allclose(s.xi(h), 1 - np.exp(-0.5 * h))
    assert np.allclose(s.eta(h), 1 + np.exp(-0.5 * h))


def test_user_pair_passes_and_is_used():
    s = scale_factors(lambda h: h / (1 + h), lambda h: 1 + 1 / (1 + h), name="rational")
    assert s.xi(np.array([1.0]))[0] == pytest.approx(0.5)
    assert repr(s) == "rational"


@pytest.mark.parametrize(
    "xi, eta, text",
    [
        (lambda h: 0.1 + 0 * h, lambda h: 1 + 0 * h, "xi(0) = 0"),
        (lambda h: 2 * h / (1 + h), lambda h: 1 + 0 * h, "[0, 1]"),
        (lambda h: np.minimum(h, 0.5), lambda h: 1 + 0 * h, "tend to 1"),
        (lambda h: h / (1 + h), lambda h: h / (1 + h), "eta(0) != 0"),
        (lambda h: h / (1 + h), lambda h: 2 + 0 * h, "eta must tend to 1"),
        (lambda h: h / (1 + h), lambda h: np.log(h), "not finite"),
        (lambda h: 1.0, lambda h: 1.0, "shaped like h"),
    ],
)
def test_user_pair_failing_the_condition_raises(xi, eta, text):
    with pytest.raises(ScaleFactorError) as info:
        scale_factors(xi, eta)
    assert text in str(info.value)
    assert isinstance(info.value, ValueError)


@pytest.mark.parametrize("bad", [0.0, -1.0, np.nan, np.inf, "x"])
def test_bad_parameters(bad):
    with pytest.raises(InputError):
        power(bad)
    with pytest.raises(InputError):
        exponential(bad)
