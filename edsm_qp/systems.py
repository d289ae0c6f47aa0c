r"""Nominal dynamical systems :math:`\dot x = f(x, t)`.

Each system is a callable ``f(x, t=0.0)`` accepting one state ``(n,)`` or a batch ``(K, n)``
and declares ``upper``: the indices of its upper-part states (no input in their dynamics).
Plain Python callables ``f(x, t)`` can be used wherever a system is expected.

Fast path (issue 27).  A closed loop calls the nominal once a step on one state, and the full
validation of :func:`~edsm_qp._validate.as_states` cost more than the arithmetic.  The
parameters are validated once, in the constructor; ``__call__`` (and
:meth:`SecondOrderSystem.control`) first checks only what is cheap -- an exact
``numpy.ndarray`` of dtype float64 and shape ``(n,)``, finite (the sum of the entries of the
answer, or of the state, is finite: one non-finite entry makes the sum non-finite; no numpy
warning) -- and computes the answer with the same floating-point
operations in the same order as the checked path, so the two are bit-identical
(``tests/test_systems_fastpath.py``).  Anything else (a batch, a list, ints, a wrong shape or
dtype, a non-finite entry) goes to the checked path, which raises the same errors as before.
Contiguity need not be checked: ``tolist()`` and numpy's ufuncs read strided input the same.
"""

from __future__ import annotations

import math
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

_F8 = np.dtype(np.float64)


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
        self._shape1 = (n,)
        self._AT = self.A.T  # the transpose view the checked path uses, made once
        # A diagonal (the usual a I): row j of (x - x*) A^T has one product a_j d_j and n - 1
        # products d_i * (+-0) = +-0; adding signed zeros to a nonzero finite value leaves it
        # unchanged whatever the order or FMA of the BLAS kernel, so a_j d_j *is* the checked
        # path's bits whenever it is nonzero and finite (else __call__ takes the checked path).
        off = Am - np.diag(np.diag(Am))
        diag = np.diag(Am)
        self._diag = (tuple(diag.tolist()) if not np.count_nonzero(off)
                      and np.count_nonzero(diag) == n else None)
        self._xs = tuple(xs.tolist())

    def __call__(self, x: ArrayLike, t: float = 0.0) -> FloatArray:
        """:math:`A (x - x^*)`: ``(n,)`` for one state ``(n,)``, ``(K, n)`` for a batch."""
        if type(x) is np.ndarray and x.dtype is _F8 and x.shape == self._shape1:
            xs = x.tolist()
            dg = self._diag
            if dg is not None:
                out = [a * (p - q) for a, p, q in zip(dg, xs, self._xs)]
                # every a_j != 0 here (else 0 in out): out finite => x finite; no zero => the
                # matmul's bits (see __init__)
                if 0.0 not in out and math.isfinite(sum(out)):
                    return np.array(out)
            elif math.isfinite(sum(xs)):  # a non-finite entry makes the sum non-finite
                return ((x[None, :] - self.x_star) @ self._AT)[0]  # the operations below
        return self._checked(x)

    def _checked(self, x: ArrayLike) -> FloatArray:
        """The fully validated path (the reference of :meth:`__call__`)."""
        X, single = as_states(x, "x", self.dim)
        with np.errstate(over="ignore", invalid="ignore"):  # a huge finite x: inf, no warning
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
        self._shape1 = (self.dim,)
        self._goal = tuple(self.goal.tolist())  # the goal as floats, for the fast path
        self._nkp = -self.kp  # the checked path's -kp

    def _fast_u(self, x: FloatArray) -> tuple[list[float], list[float]] | None:
        """``(v, u)`` as Python floats for one float64 state ``(2 d,)``, else ``None``.

        ``u_i = (-k_p) (p_i - p*_i) - k_d v_i``: each ``*`` and ``-`` is one IEEE double
        operation, in the order numpy applies them elementwise on the checked path, hence the
        same bits.  Finiteness is checked by the caller on the *answer*: with ``k_p, k_d``
        finite and > 0, a non-finite ``p_i`` or ``v_i`` makes ``u_i`` non-finite, so a finite
        ``u`` proves a finite state (a finite state whose ``u`` overflows goes to the checked
        path, which gives the same values).
        """
        if not (type(x) is np.ndarray and x.dtype is _F8 and x.shape == self._shape1):
            return None
        xs = x.tolist()
        d = self.d
        nkp = self._nkp
        kd = self.kd
        v = xs[d:]
        u = [nkp * (p - g) - kd * w for p, g, w in zip(xs[:d], self._goal, v)]
        return v, u

    def control(self, x: ArrayLike) -> FloatArray:
        """Nominal input ``u`` [m/s²], ``(d,)`` or ``(K, d)``."""
        vu = self._fast_u(x)  # type: ignore[arg-type]
        if vu is not None and math.isfinite(sum(vu[1])):  # finite u => finite x (_fast_u)
            return np.array(vu[1])
        return self._control_checked(x)

    def _control_checked(self, x: ArrayLike) -> FloatArray:
        """The fully validated :meth:`control` (its reference)."""
        X, single = as_states(x, "x", self.dim)
        u = self._u(X)
        return u[0] if single else u

    def __call__(self, x: ArrayLike, t: float = 0.0) -> FloatArray:
        """``[v; u]``: ``(2 d,)`` for one state ``(2 d,)``, ``(K, 2 d)`` for a batch."""
        vu = self._fast_u(x)  # type: ignore[arg-type]
        if vu is not None:
            out = vu[0] + vu[1]
            if math.isfinite(sum(out)):  # finite [v; u] => finite x (_fast_u)
                return np.array(out)
        return self._checked(x)

    def _checked(self, x: ArrayLike) -> FloatArray:
        """The fully validated :meth:`__call__` (its reference)."""
        X, single = as_states(x, "x", self.dim)
        out = np.concatenate([X[:, self.d :], self._u(X)], axis=1)
        return out[0] if single else out

    def _u(self, X: FloatArray) -> FloatArray:
        """The nominal input of validated states ``X (K, 2 d)``, the checked paths' one formula."""
        with np.errstate(over="ignore", invalid="ignore"):  # a huge finite x: inf, no warning
            return -self.kp * (X[:, : self.d] - self.goal) - self.kd * X[:, self.d :]

    @property
    def equilibrium(self) -> FloatArray:
        """The equilibrium ``[p*; 0]``."""
        return np.concatenate([self.goal, np.zeros(self.d)])

    def __repr__(self) -> str:
        return f"SecondOrderSystem(dim={self.d}, kp={self.kp:g}, kd={self.kd:g})"


#: The fast paths of this module and their references: ``name -> (class, fast method, checked
#: method)``; ``tests/test_systems_fastpath.py`` holds every entry bit-identical to its reference.
PATHS: dict[str, tuple[type, str, str]] = {
    "LinearAttractor.__call__": (LinearAttractor, "__call__", "_checked"),
    "SecondOrderSystem.__call__": (SecondOrderSystem, "__call__", "_checked"),
    "SecondOrderSystem.control": (SecondOrderSystem, "control", "_control_checked"),
}
