"""The one exception hierarchy of edsm_qp.

* :class:`EDSMError` — base of every error the library raises on purpose.
* :class:`InputError` — bad input (a :class:`ValueError`): wrong shape, NaN/inf, a value out of
  range.  Its message names the bad value and what was expected.
* :class:`ShapeError`, :class:`NonFiniteError`, :class:`ScaleFactorError`,
  :class:`ScenarioError` — the common kinds of bad input.
* :class:`SolverNotFoundError` — an optional solver backend is not installed (also an
  :class:`ImportError`); the message names the ``pip install`` to run.

Solver trouble is *not* an exception: it is a status in the result.
"""

from __future__ import annotations

__all__ = [
    "EDSMError",
    "InputError",
    "NonFiniteError",
    "ScaleFactorError",
    "ScenarioError",
    "ShapeError",
    "SolverNotFoundError",
]


class EDSMError(Exception):
    """Base class of every error raised by edsm_qp."""


class InputError(EDSMError, ValueError):
    """Bad input: the message names the value and what was expected."""


class ShapeError(InputError):
    """An array has the wrong shape."""


class NonFiniteError(InputError):
    """An array holds NaN or inf where finite numbers are required."""


class ScaleFactorError(InputError):
    """A scale-factor pair (xi, eta) fails the paper's scale-factor condition."""


class ScenarioError(InputError):
    """A scenario (built-in name or TOML file) is missing or malformed."""


class SolverNotFoundError(EDSMError, ImportError):
    """An optional QP solver backend is not installed."""
