r"""Nominal dynamical systems :math:`\dot x = f(x, t)`.

Each system is a callable ``f(x, t=0.0)`` accepting one state ``(n,)`` or a batch ``(K, n)``
and declares ``upper``: the indices of its upper-part states (no input in their dynamics).
Plain Python callables ``f(x, t)`` can be used wherever a system is expected.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike

from ._validate import FloatArray, as_states, as_vector, readonly
from .errors import InputError, ShapeError

__all__ = ["LinearAttractor", "SecondOrderSystem", "VectorField"]

VectorField = Callable[[FloatArray, float], FloatArray]


class LinearAttractor:
    r"""Linear system :math:`\dot x = A (x - x^*)`.

    Parameters
    ----------
    A
        System matrix ``(n, n)`` [1/s], or a scalar ``a`` for ``a I``. Default ``-1``.
    x_star
        Equilibrium (attractor) ``(n,)`` [state units].
    """

    upper: tuple[int, ...] = ()

    def __init__(self, x_star: ArrayLike, A: ArrayLike = -1.0) -> None:
        xs = as_vector(x_star, "x_star")
        n = xs.shape[0]
        Am = np.asarray(A, dtype=float)
        if Am.ndim == 0:
            Am = float(Am) * np.eye(n)
        if Am.shape != (n, n):
            raise ShapeError(f"A must be a scalar or shape ({n}, {n}), got shape {Am.shape}")
        if not np.all(np.isfinite(Am)):
            raise InputError("A must be finite")
        self.A = readonly(Am.copy())
        self.x_star = readonly(xs)
        self.dim = n

    def __call__(self, x: ArrayLike, t: float = 0.0) -> FloatArray:
        X, single = as_states(x, "x", self.dim)
        out = (X - self.x_star) @ self.A.T
        return out[0] if single else out

    def __repr__(self) -> str:
        return f"LinearAttractor(x_star={self.x_star.tolist()})"


class SecondOrderSystem:
    r"""Second-order point :math:`\dot p = v`, :math:`\dot v = u` with a PD law.

    State ``x = [p; v]`` (``2 d``), nominal input
    :math:`u = -k_p (p - p^*) - k_d v`.  The upper part is ``p`` (``ṗ = v`` has no input).

    Parameters
    ----------
    dim
        Dimension ``d`` of the position ``p``.
    kp
        Stiffness ``k_p > 0`` [1/s²]. Default 1.
    kd
        Damping ``k_d > 0`` [1/s]. Default 1.
    goal
        Goal position ``p*`` ``(d,)`` [m]. Default the origin.
    """

    def __init__(
        self, dim: int, kp: float = 1.0, kd: float = 1.0, goal: ArrayLike | None = None
    ) -> None:
        if isinstance(dim, bool) or not isinstance(dim, (int, np.integer)) or dim < 1:
            raise InputError(f"dim must be an integer >= 1, got {dim!r}")
        self.d = int(dim)
        self.dim = 2 * self.d
        if not (np.isfinite(kp) and kp > 0 and np.isfinite(kd) and kd > 0):
            raise InputError(f"kp and kd must be finite and > 0, got kp={kp!r}, kd={kd!r}")
        self.kp = float(kp)
        self.kd = float(kd)
        self.goal = readonly(np.zeros(self.d) if goal is None else as_vector(goal, "goal", self.d))
        self.upper: tuple[int, ...] = tuple(range(self.d))
        self.lower: tuple[int, ...] = tuple(range(self.d, 2 * self.d))

    def control(self, x: ArrayLike) -> FloatArray:
        """Nominal input ``u`` [m/s²], ``(d,)`` or ``(K, d)``."""
        X, single = as_states(x, "x", self.dim)
        u = -self.kp * (X[:, : self.d] - self.goal) - self.kd * X[:, self.d :]
        return u[0] if single else u

    def __call__(self, x: ArrayLike, t: float = 0.0) -> FloatArray:
        X, single = as_states(x, "x", self.dim)
        u = -self.kp * (X[:, : self.d] - self.goal) - self.kd * X[:, self.d :]
        out = np.concatenate([X[:, self.d :], u], axis=1)
        return out[0] if single else out

    @property
    def equilibrium(self) -> FloatArray:
        """The equilibrium ``[p*; 0]``."""
        return np.concatenate([self.goal, np.zeros(self.d)])

    def __repr__(self) -> str:
        return f"SecondOrderSystem(dim={self.d}, kp={self.kp:g}, kd={self.kd:g})"
