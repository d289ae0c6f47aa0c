"""Input validation shared by every public entry point (internal)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import InputError, NonFiniteError, ShapeError

FloatArray = NDArray[np.float64]


def as_vector(value: ArrayLike, name: str, dim: int | None = None) -> FloatArray:
    """Return ``value`` as a finite float vector of shape ``(dim,)``."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{name} must be an array of numbers, got {value!r}") from exc
    if arr.ndim != 1 or (dim is not None and arr.shape[0] != dim):
        want = f"({dim},)" if dim is not None else "(n,)"
        raise ShapeError(f"{name} must have shape {want}, got shape {arr.shape}")
    if arr.shape[0] == 0:
        raise ShapeError(f"{name} must not be empty")
    if not np.all(np.isfinite(arr)):
        raise NonFiniteError(f"{name} must be finite, got {arr.tolist()}")
    return arr


def as_states(value: ArrayLike, name: str, dim: int) -> tuple[FloatArray, bool]:
    """Return ``value`` as a finite ``(K, dim)`` array and whether the input was one state."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{name} must be an array of numbers, got {value!r}") from exc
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
    if not np.all(np.isfinite(arr2)):
        bad = np.argwhere(~np.isfinite(arr2))[0]
        raise NonFiniteError(
            f"{name} must be finite, got {arr2[tuple(bad)]} at index {tuple(int(i) for i in bad)}"
        )
    return arr2, single


def as_finite(value: float, name: str, unit: str = "") -> float:
    """Return ``value`` as a finite float (``unit`` is quoted in the message, e.g. ``" [s]"``)."""
    try:
        v = float(value)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{name} must be a real number{unit}, got {value!r}") from exc
    if not np.isfinite(v):
        raise NonFiniteError(f"{name} must be finite{unit}, got {v}")
    return v


def as_time(t: float, name: str = "t") -> float:
    """Return ``t`` as a finite float [s]."""
    return as_finite(t, name, " [s]")


def _number(value: float, name: str, unit: str, strict: bool) -> float:
    """``value`` as a finite float that is > 0 (``strict``) or >= 0."""
    want = "> 0" if strict else ">= 0"
    try:
        v = float(value)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{name} must be a number {want}{unit}, got {value!r}") from exc
    if not np.isfinite(v) or v < 0.0 or (strict and v == 0.0):
        raise InputError(f"{name} must be a finite number {want}{unit}, got {value!r}")
    return v


def positive(value: float, name: str, unit: str = "") -> float:
    """Return ``value`` as a float, raising if it is not finite and > 0."""
    return _number(value, name, unit, strict=True)


def nonnegative(value: float, name: str, unit: str = "") -> float:
    """Return ``value`` as a float, raising if it is not finite and >= 0."""
    return _number(value, name, unit, strict=False)


def index_tuple(values: Sequence[int] | ArrayLike, name: str, dim: int) -> tuple[int, ...]:
    """Return sorted unique state indices in ``[0, dim)``, raising on anything else."""
    arr = np.asarray(values)
    if arr.size == 0:
        return ()
    if arr.ndim != 1 or not np.issubdtype(arr.dtype, np.integer):
        raise InputError(f"{name} must be a sequence of integer state indices, got {values!r}")
    out = tuple(int(i) for i in arr)
    for i in out:
        if i < 0 or i >= dim:
            raise InputError(
                f"{name} index {i} is out of range: expected 0 <= index < {dim} (state dimension)"
            )
    if len(set(out)) != len(out):
        raise InputError(f"{name} has repeated indices: {list(out)}")
    return tuple(sorted(out))


def readonly(arr: FloatArray) -> FloatArray:
    """Mark ``arr`` read-only and return it."""
    arr.setflags(write=False)
    return arr
