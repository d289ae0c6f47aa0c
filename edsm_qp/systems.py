r"""Nominal dynamical systems :math:`\dot x = f(x, t)`.

Each system is a callable ``f(x, t=0.0)`` accepting one state ``(n,)`` or a batch ``(K, n)``
and declares ``upper``: the indices of its upper-part states (no input in their dynamics).
Plain Python callables ``f(x, t)`` can be used wherever a system is expected.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike

from ._validate import (
    FloatArray,
    as_finite,
    as_index,
    as_matrix,
    as_real_array,
    as_states,
    as_vector,
    positive,
    readonly,
)
from .errors import InputError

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
        Am = as_real_array(A, "A", "a real number or an (n, n) matrix of real numbers")
        if Am.ndim == 0:
            Am = as_finite(Am, "A", " [1/s]") * np.eye(n)
        Am = as_matrix(Am, "A", (n, n))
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
        d = as_index(dim, "dim")
        if d < 1:
            raise InputError(f"dim must be an integer >= 1, got {dim!r}")
        self.d = d
        self.dim = 2 * self.d
        self.kp = positive(kp, "kp", " [1/s^2]")
        self.kd = positive(kd, "kd", " [1/s]")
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
