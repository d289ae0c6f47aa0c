"""Shared helpers of the modulation methods (internal)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from ._validate import FloatArray, as_states, as_time
from .errors import InputError, ShapeError
from .obstacles import Obstacle, ObstacleSet


def make_set(obstacles: Sequence[Obstacle] | ObstacleSet | Obstacle) -> ObstacleSet:
    """Validate and stack an obstacle list (a single obstacle is accepted too)."""
    if isinstance(obstacles, Obstacle):
        obstacles = [obstacles]
    oset = ObstacleSet(obstacles)
    if len(oset) == 0:
        raise InputError("obstacles must hold at least one Obstacle, got an empty list")
    return oset


def prepare(
    oset: ObstacleSet, x: ArrayLike, f_x: ArrayLike, t: float
) -> tuple[FloatArray, FloatArray, float, bool]:
    """Validate ``x``, ``f_x`` (same shape, ``(n,)`` or ``(K, n)``) and ``t``."""
    X, single = as_states(x, "x", oset.dim)
    F, single_f = as_states(f_x, "f_x", oset.dim)
    if single != single_f or F.shape != X.shape:
        raise ShapeError(
            f"f_x must have the shape of x {np.shape(x)}, got shape {np.shape(f_x)}"
        )
    return X, F, as_time(t), single


#: A gradient with norm at or below this is treated as vanishing (its direction is round-off):
#: the obstacle's fallback normal is used and the time rate is not divided by it.
GRAD_TINY = 1e-12


def unit_normals(
    oset: ObstacleSet, G: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Normalise gradients ``(K, N, n)``; returns ``(nhat, norm, degenerate)``.

    Where a gradient vanishes the obstacle's fallback normal is used, its norm reported as 1
    and ``degenerate`` set.
    """
    norm = np.sqrt(np.einsum("kij,kij->ki", G, G))
    bad = ~(norm > GRAD_TINY)
    if np.any(bad):
        fb = oset.fallback_normals()
        safe = np.where(bad, 1.0, norm)
        nhat = np.where(bad[..., None], fb[None, :, :], G / safe[..., None])
        return nhat, safe, bad
    return G / norm[..., None], norm, bad
