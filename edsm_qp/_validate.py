"""Input validation shared by every public entry point (internal): the one validation layer.

Every public constructor and call converts its inputs here, so the rules are the same
everywhere:

* numbers must be **real**: complex input (``1j``, a complex array) is an
  :class:`~edsm_qp.errors.InputError` *before* any cast (numpy would drop the imaginary part);
  so are strings, ``None``, booleans and other objects that are not numbers;
* valid unusual inputs give the float64 answer: Python ints, lists, ``float32``, 0-d arrays,
  numpy integers, read-only, non-contiguous and big-endian arrays;
* indices must be integers: a bool or a float (``0.7``, ``True``) is an
  :class:`~edsm_qp.errors.InputError`, never truncated;
* NaN/inf where finite numbers are required is a :class:`~edsm_qp.errors.NonFiniteError`, a
  wrong shape a :class:`~edsm_qp.errors.ShapeError`;
* a quantity derived from finite input that overflows float64 is reported
  (:class:`~edsm_qp.errors.NonFiniteError`), never returned as a silent 0 or inf.

Messages name the bad value and what was expected.  The checks cost a dtype test and one
finiteness test per array on the hot paths (:func:`all_finite`).
"""

from __future__ import annotations

import math
import operator
import warnings
from collections.abc import Callable, Mapping, Sequence
from typing import Any, TypeVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import InputError, NonFiniteError, ShapeError

FloatArray = NDArray[np.float64]

_F8 = np.dtype(np.float64)
_NOT_A_NUMBER = (str, bytes, complex, bool, np.bool_, np.complexfloating, type(None))


def _show(value: Any, limit: int = 120) -> str:
    """``repr(value)`` cut to ``limit`` characters (messages stay readable)."""
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _kind_error(value: Any, name: str, kind: str, what: str) -> InputError:
    if kind == "c":
        why = "complex values are not accepted (give the real part explicitly)"
    elif kind == "b":
        why = "booleans are not numbers here"
    elif kind in "US":
        why = "strings are not numbers"
    else:
        why = "these are not numbers"
    return InputError(f"{name} must be {what}, got {_show(value)}: {why}")


def as_real_array(value: ArrayLike, name: str, what: str = "real numbers") -> FloatArray:
    """Return ``value`` as a float64 array of any shape, rejecting what is not real numbers.

    Complex, boolean, string and object input that is not numbers raise
    :class:`~edsm_qp.errors.InputError`; the dtype is checked *before* any cast.  Does not
    check finiteness or shape.
    """
    if type(value) is np.ndarray:
        arr: np.ndarray = value
    else:
        try:
            arr = np.asarray(value)
        except (TypeError, ValueError, OverflowError) as exc:  # ragged lists, odd objects
            raise InputError(f"{name} must be {what}, got {_show(value)}") from exc
    dt = arr.dtype
    if dt == _F8:
        return arr
    kind = dt.kind
    if kind == "f":
        with np.errstate(over="ignore"):  # a longdouble beyond float64 becomes inf: checked later
            return arr.astype(np.float64)
    if kind in "iu":
        return arr.astype(np.float64)
    if kind == "O":
        for v in arr.flat:
            if isinstance(v, _NOT_A_NUMBER):
                raise _kind_error(value, name, "c" if isinstance(v, (complex, np.complexfloating))
                                  else "b" if isinstance(v, (bool, np.bool_)) else "O", what)
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("error")  # e.g. numpy's ComplexWarning: never truncate
                return arr.astype(np.float64)
        except (TypeError, ValueError, OverflowError, Warning) as exc:
            raise InputError(f"{name} must be {what}, got {_show(value)}") from exc
    raise _kind_error(value, name, kind, what)


def all_finite(arr: np.ndarray) -> bool:
    """True when every entry of the float array ``arr`` is finite (no warning, no overflow)."""
    if arr.ndim == 1 and arr.shape[0] <= 64:  # a Python loop beats two ufunc calls when short
        return all(map(math.isfinite, arr.tolist()))
    return bool(np.isfinite(arr).all())


def _first_bad(arr: np.ndarray) -> str:
    bad = np.argwhere(~np.isfinite(arr))[0]
    return f"{arr[tuple(bad)]} at index {tuple(int(i) for i in bad)}"


def as_vector(value: ArrayLike, name: str, dim: int | None = None) -> FloatArray:
    """Return ``value`` as a finite float vector of shape ``(dim,)``."""
    arr = as_real_array(value, name, "an array of real numbers")
    if arr.ndim != 1 or (dim is not None and arr.shape[0] != dim):
        want = f"({dim},)" if dim is not None else "(n,)"
        raise ShapeError(f"{name} must have shape {want}, got shape {arr.shape}")
    if arr.shape[0] == 0:
        raise ShapeError(f"{name} must not be empty")
    if not all_finite(arr):
        raise NonFiniteError(f"{name} must be finite, got {arr.tolist()}")
    return arr


def as_states(value: ArrayLike, name: str, dim: int) -> tuple[FloatArray, bool]:
    """Return ``value`` as a finite ``(K, dim)`` array and whether the input was one state."""
    arr = as_real_array(value, name, "an array of real numbers")
    if arr.ndim == 1 and arr.shape[0] == dim:
        single = True
        arr2 = arr[None, :]
    elif arr.ndim == 2 and arr.shape[1] == dim:
        single = False
        arr2 = arr
    else:
        raise ShapeError(
            f"{name} must have shape ({dim},) or (K, {dim}), got shape {arr.shape}"
        )
    if not (all_finite(arr) if single else bool(np.isfinite(arr2).all())):
        raise NonFiniteError(f"{name} must be finite, got {_first_bad(arr2)}")
    return arr2, single


def as_matrix(value: ArrayLike, name: str, shape: tuple[int, int]) -> FloatArray:
    """Return ``value`` as a finite float array of shape ``shape``."""
    arr = as_real_array(value, name, "a matrix of real numbers")
    if arr.shape != shape:
        raise ShapeError(f"{name} must have shape {shape}, got shape {arr.shape}")
    if not np.isfinite(arr).all():
        raise NonFiniteError(f"{name} must be finite, got {_first_bad(arr)}")
    return arr


def real_number(value: Any, name: str, unit: str = "") -> float:
    """Return ``value`` as a float: a real number (int, float, numpy number, 0-d array).

    Booleans, strings, ``None``, complex numbers and arrays with more than one entry raise
    :class:`~edsm_qp.errors.InputError`.  Not checked for finiteness (:func:`as_finite`).
    """
    tp = type(value)
    if tp is float:
        return value  # type: ignore[no-any-return]
    if tp is int:
        try:
            return float(value)
        except OverflowError:
            raise NonFiniteError(f"{name} is too large for a float{unit}, got {_show(value)}") \
                from None
    if isinstance(value, (bool, np.bool_)):
        raise InputError(f"{name} must be a real number{unit}, got {value!r}: booleans are not "
                         "numbers here")
    arr = as_real_array(value, name, f"a real number{unit}")
    if arr.ndim != 0:
        raise InputError(f"{name} must be a single real number{unit}, got {_show(value)} "
                         f"(shape {arr.shape})")
    return float(arr)


def as_finite(value: Any, name: str, unit: str = "") -> float:
    """Return ``value`` as a finite float (``unit`` is quoted in the message, e.g. ``" [s]"``)."""
    v = real_number(value, name, unit)
    if not math.isfinite(v):
        raise NonFiniteError(f"{name} must be finite{unit}, got {v}")
    return v


def as_time(t: Any, name: str = "t") -> float:
    """Return ``t`` as a finite float [s]."""
    if type(t) is float and math.isfinite(t):
        return t
    return as_finite(t, name, " [s]")


def _number(value: Any, name: str, unit: str, strict: bool) -> float:
    """``value`` as a finite float that is > 0 (``strict``) or >= 0."""
    want = "> 0" if strict else ">= 0"
    v = real_number(value, name, f" {want}{unit}")
    if not math.isfinite(v) or v < 0.0 or (strict and v == 0.0):
        raise InputError(f"{name} must be a finite number {want}{unit}, got {value!r}")
    return v


def positive(value: Any, name: str, unit: str = "") -> float:
    """Return ``value`` as a float, raising if it is not finite and > 0."""
    return _number(value, name, unit, strict=True)


def nonnegative(value: Any, name: str, unit: str = "") -> float:
    """Return ``value`` as a float, raising if it is not finite and >= 0."""
    return _number(value, name, unit, strict=False)


def in_open_interval(value: Any, name: str, low: float, high: float, unit: str = "") -> float:
    """Return ``value`` as a float in the open interval ``(low, high)``."""
    v = real_number(value, name, unit)
    if not low < v < high:
        raise InputError(f"{name} must lie in ({low:g}, {high:g}){unit}, got {value!r}")
    return v


def as_index(value: Any, name: str) -> int:
    """Return ``value`` as a Python int: an int, a numpy integer or a 0-d integer array.

    Booleans and floats (even ``2.0``) raise :class:`~edsm_qp.errors.InputError`: an index is
    never truncated.
    """
    if isinstance(value, (bool, np.bool_)) or (
        isinstance(value, np.ndarray) and value.dtype.kind not in "iu"
    ):
        raise InputError(f"{name} must be an integer, got {_show(value)}")
    try:
        return operator.index(value)
    except TypeError:
        raise InputError(f"{name} must be an integer, got {_show(value)}") from None


def as_indices(values: Any, name: str, dim: int | None = None) -> tuple[int, ...]:
    """Return a sequence of integer indices as a tuple of ints, in the given order.

    Each entry follows :func:`as_index` (no bools, no floats); with ``dim`` each must satisfy
    ``0 <= index < dim``.  Repeats are not checked here (:func:`index_tuple`).
    """
    if isinstance(values, np.ndarray):
        if values.ndim != 1 or (values.size and values.dtype.kind not in "iu"):
            raise InputError(f"{name} must be a sequence of integer indices, got "
                             f"{_show(values)}")
        items: list[Any] = values.tolist()
    elif isinstance(values, (str, bytes)) or not isinstance(values, Sequence):
        raise InputError(f"{name} must be a sequence of integer indices, got {_show(values)}")
    else:
        items = list(values)
    out = tuple(as_index(v, f"{name}[{j}]") for j, v in enumerate(items))
    if dim is not None:
        for i in out:
            if i < 0 or i >= dim:
                raise InputError(
                    f"{name} index {i} is out of range: expected 0 <= index < {dim} "
                    "(state dimension)"
                )
    return out


def index_tuple(values: Sequence[int] | ArrayLike, name: str, dim: int) -> tuple[int, ...]:
    """Return sorted unique state indices in ``[0, dim)``, raising on anything else."""
    out = as_indices(values, name, dim)
    if len(set(out)) != len(out):
        raise InputError(f"{name} has repeated indices: {list(out)}")
    return tuple(sorted(out))


def unit_vector(value: ArrayLike, name: str, dim: int | None = None
                ) -> tuple[FloatArray, float, float]:
    """``(value / |value|, big, ns)`` with ``|value| = big · ns``, without overflow.

    ``value`` must be a finite, non-zero vector.  The norm is formed on
    ``value / big`` with ``big = max_j |value_j|`` (so ``1 <= ns <= sqrt(n)``): entries near
    1e308 give the exact direction, and a quantity ``b`` is divided by ``|value|`` as
    ``(b / big) / ns``.
    """
    v = as_vector(value, name, dim)
    big = float(np.abs(v).max())
    if big == 0.0:
        raise InputError(f"{name} must be non-zero, got the zero vector")
    s = v / big
    ns = math.sqrt(float(s @ s))
    return s / ns, big, ns


def field_output(value: Any, field: Callable[..., Any], shape: tuple[int, ...],
                 what: str = "the shape of x") -> FloatArray:
    """Validate what a user ``field(x, t)`` returned: real numbers of shape ``shape``.

    Raises :class:`~edsm_qp.errors.ShapeError` naming the field on a wrong shape and
    :class:`~edsm_qp.errors.InputError` when the output is not real numbers.  Not checked
    for finiteness (the integrators report a non-finite step as a status).
    """
    name = f"field {getattr(field, '__qualname__', None) or type(field).__name__}"
    arr = as_real_array(value, f"{name} output")
    if arr.shape != shape:
        raise ShapeError(f"{name} returned shape {arr.shape}, expected {shape} ({what})")
    return arr


def readonly(arr: FloatArray) -> FloatArray:
    """Mark ``arr`` read-only and return it."""
    arr.setflags(write=False)
    return arr


_T = TypeVar("_T")


def lookup(table: Mapping[str, _T], name: str, what: str) -> _T:
    """``table[name]``, or an :class:`InputError` naming ``name`` as an unknown ``what`` and
    listing the registered names."""
    try:
        return table[name]
    except (KeyError, TypeError):
        raise InputError(f"unknown {what} {name!r}; expected one of {', '.join(table)}") from None


#: The most fixed steps one integration may take [steps]: a run's arrays (``steps × n``
#: floats) must fit in memory and its loop in time; more is an :class:`InputError` up front.
MAX_STEPS = 10_000_000


def step_count(t_final: float, dt: float, what: str = "t_final / dt") -> int:
    """``ceil(t_final / dt)``, the number of fixed steps, or an :class:`InputError` beyond
    :data:`MAX_STEPS` naming both values (``t_final``, ``dt`` [s] already validated > 0)."""
    ratio = t_final / dt  # inf past the float range: refused below
    if not ratio <= MAX_STEPS:
        raise InputError(
            f"{what} = {t_final:g} s / {dt:g} s is {ratio:.3g} steps: at most {MAX_STEPS:,} "
            "fixed steps fit in memory and time (use a larger step or a shorter horizon)")
    return int(math.ceil(ratio - 1e-12))


def bounded_count(value: Any, name: str, low: int, high: int, why: str = "") -> int:
    """``value`` as an integer with ``low <= value <= high`` (:func:`as_index` rules), naming
    the bad value and the range (``why`` says where ``high`` comes from)."""
    v = as_index(value, name)
    if not low <= v <= high:
        raise InputError(f"{name} must be an integer in [{low:,}, {high:,}]{why}, got "
                         f"{_show(value, 40)}")
    return v


def flag(value: Any, name: str) -> bool:
    """``value`` as a bool: ``True``/``False`` (or a numpy bool) only, never ``0.5`` or
    ``'no'`` taken as true."""
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    raise InputError(f"{name} must be True or False, got {_show(value)}")
