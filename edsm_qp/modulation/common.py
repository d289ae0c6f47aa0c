"""What every modulation rule shares: input checks, unit normals, the settings of an EDSM, the
Gram–Schmidt step and the direction of the biased free vector (each written once here).

The rules (:mod:`~edsm_qp.modulation.paper`, :mod:`~edsm_qp.modulation.safe`) are functions of a
:class:`Settings` — the frozen configuration an :class:`~edsm_qp.EDSM` builds once at
construction — so they read no private attribute of the class that calls them.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._validate import FloatArray, as_states, as_time
from ..constants import GRAD_EPS
from ..errors import InputError, ShapeError
from ..obstacles import ExpandedObstacle, Obstacle, ObstacleSet
from ..scaling import ScaleFactors
from .hold import Hold

__all__ = [
    "Brake",
    "Modulator",
    "Settings",
    "bias_direction_lower",
    "bias_direction_rows",
    "make_brake",
    "make_set",
    "orthogonal_residual",
    "prepare",
    "side_projection",
    "side_sign",
    "unit_normals",
]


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


def unit_normals(
    oset: ObstacleSet, G: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Normalise gradients ``(K, N, n)``; returns ``(nhat, norm, degenerate)``.

    Where a gradient vanishes (norm <= :data:`~edsm_qp.constants.GRAD_EPS`) the obstacle's
    fallback normal is used, its norm reported as 1 and ``degenerate`` set.
    """
    norm = np.sqrt(np.einsum("kij,kij->ki", G, G))
    bad = ~(norm > GRAD_EPS)
    if np.any(bad):
        fb = oset.fallback_normals()
        safe = np.where(bad, 1.0, norm)
        nhat = np.where(bad[..., None], fb[None, :, :], G / safe[..., None])
        return nhat, safe, bad
    return G / norm[..., None], norm, bad


def side_sign(dim: int, upper: tuple[int, ...], lower: tuple[int, ...]) -> float:
    """det of ``[e_L0; ē_1..ē_l; e_L1]``: orients the single free vector when ``n - l = 2``."""
    eye = np.eye(dim)
    rows = [eye[lower[0]], *eye[list(upper)], eye[lower[1]]]
    return float(np.sign(np.linalg.det(np.array(rows))))


class Modulator:
    """What EDSM and DSM share: the validated, stacked obstacles they modulate around."""

    _set: ObstacleSet

    @property
    def obstacle_set(self) -> ObstacleSet:
        """The validated, stacked obstacles (a filter built on this reference shares them, so
        the obstacles are evaluated once per call)."""
        return self._set


@dataclass(frozen=True, eq=False)
class Brake:
    r"""The certified fallback of the safe rule for expanded balls with unequal gains
    (``docs/mathematics.rst`` §3b, "Unequal gains"; :func:`edsm_qp.modulation.safe.relax`).

    For :class:`~edsm_qp.ExpandedObstacle` balls that share their position / speed indices
    and one constant centre velocity ``ċ``, with ``upper`` = those positions, the field

    .. math:: y_s = [\,f_U;\ -\mu\,(f_U - \dot c)\,], \qquad \mu = \max_i k_i

    (braking at the largest gain) meets every relaxed rate bound; ``μ`` is a constant, so the
    relaxed bound stays continuous.

    Attributes
    ----------
    group
        ``(N,)``: the obstacle is one of these balls (its bound may be relaxed).
    mu
        ``μ = max k_i`` over the balls [1/s].
    position, speed
        The balls' state indices of ``p`` and ``v`` (``d`` each).
    cdot
        Their common centre velocity ``ċ`` ``(d,)`` [m/s].
    """

    group: NDArray[np.bool_]
    mu: float
    position: tuple[int, ...]
    speed: tuple[int, ...]
    cdot: FloatArray


def make_brake(oset: ObstacleSet, upper: tuple[int, ...]) -> Brake | None:
    """The :class:`Brake` of a set, or ``None`` where it does not apply (nothing to relax).

    It applies when the set's :class:`~edsm_qp.ExpandedObstacle` balls all share their
    position and speed indices and their centre velocity, ``upper`` is exactly their
    positions, and their gains ``k`` are not all equal (with equal gains the relaxed bound is
    the bound itself: the rule is then unchanged, bit for bit).
    """
    balls = [(i, o) for i, o in enumerate(oset.obstacles) if isinstance(o, ExpandedObstacle)]
    if not balls:
        return None
    o0 = balls[0][1]
    same = all(o.position == o0.position and o.speed == o0.speed
               and np.array_equal(o.velocity, o0.velocity) for _, o in balls)
    ks = {o.k for _, o in balls}
    if not same or set(upper) != set(o0.position) or len(ks) == 1:
        return None
    group = np.zeros(len(oset), dtype=bool)
    group[[i for i, _ in balls]] = True
    group.setflags(write=False)
    cdot = np.array(o0.velocity, dtype=float)
    cdot.setflags(write=False)
    return Brake(group=group, mu=float(max(ks)), position=tuple(o0.position),
                 speed=tuple(o0.speed), cdot=cdot)


@dataclass(frozen=True, eq=False)
class Settings:
    """What the paths of EDSM's rules need, fixed when an :class:`~edsm_qp.EDSM` is built.

    Attributes
    ----------
    oset
        The stacked obstacles.
    dim, upper, lower
        State dimension ``n``; indices of the upper-part states (``l`` of them) and of the rest.
    m
        Largest number of obstacle rows (the paper's rule).
    beta
        ``β`` of the biased free vectors [-]; ``None`` for orthogonal free vectors.
    scaling
        The scale factors ``ξ``, ``η``.
    influence_eps, indep_tol
        ``ε`` of "within influence" (``ξ < 1 - ε``) and the independence tolerance [-].
    EU
        The upper vectors ``ē_j`` as rows ``(l, n)``.
    lowmask
        ``(n,)``: 1 on the lower-part states, 0 on the upper ones.
    side
        Unit side vector ``s`` of the biased free vectors (lower part) ``(n,)``.
    side_sign
        :func:`side_sign` when ``n - l = 2`` (else 1).
    lean
        The lean paths of the safe rule apply (``l = 0``, orthogonal free vectors,
        ``η = 2 - ξ``).
    free_term
        The free rows need the obstacles' velocities (moving, or not all quadrics).
    rates
        Some obstacle may have ``∂h/∂t != 0``.
    brake
        The certified fallback of expanded balls with unequal gains (:class:`Brake`), or
        ``None``.
    hold
        The zero-order hold of ``sample_time`` (:mod:`edsm_qp.modulation.hold`); ``None``:
        continuous time.
    native
        The compiled single-state safe rule built from these settings
        (:func:`edsm_qp.modulation.safe.native_kernel`): ``None`` until the safe rule's first
        single-state call fills it in (:func:`edsm_qp.modulation.safe.kernel`), then the kernel,
        or ``False`` where it does not cover the settings.
    """

    oset: ObstacleSet
    dim: int
    upper: tuple[int, ...]
    lower: tuple[int, ...]
    m: int
    beta: float | None
    scaling: ScaleFactors
    influence_eps: float
    indep_tol: float
    EU: FloatArray
    lowmask: FloatArray
    side: FloatArray
    side_sign: float
    lean: bool
    free_term: bool
    rates: bool
    brake: Brake | None = None
    hold: Hold | None = None
    native: Any = None

    def __getstate__(self) -> dict[str, Any]:
        """Pickle without the compiled kernel (it is rebuilt on first use)."""
        state = dict(self.__dict__)
        state["native"] = None
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)


def orthogonal_residual(Q: FloatArray, v: FloatArray) -> FloatArray:
    """One Gram–Schmidt step, applied twice for round-off: ``r = (I - Qᵀ Q) v``.

    ``Q`` holds orthonormal rows (zero rows allowed): one state ``Q (q, n)``, ``v (n,)``, or a
    batch ``Q (K, q, n)``, ``v (K, n)``; returns ``r`` of the shape of ``v``.
    """
    if v.ndim == 1:
        r = v - (Q @ v) @ Q
        return r - (Q @ r) @ Q
    r = v - np.einsum("kq,kqn->kn", np.einsum("kqn,kn->kq", Q, v), Q)
    return r - np.einsum("kq,kqn->kn", np.einsum("kqn,kn->kq", Q, r), Q)


def side_projection(Q: FloatArray, s: FloatArray) -> FloatArray:
    """``d = P_T s``: the side vector ``s`` with the span of orthonormal rows removed.

    ``Q`` has shape ``S + (q, n)`` (``q`` orthonormal rows per entry); returns ``S + (n,)``.
    """
    return s - np.einsum("...q,...qn->...n", np.einsum("...qn,n->...q", Q, s), Q)


def bias_direction_rows(
    st: Settings, Qk: FloatArray, Nrows: FloatArray, idx: FloatArray
) -> FloatArray:
    """Direction ``d`` of the biased free vector for rows ``[normals; ē]`` (paper's rule).

    ``Qk (Kg, qd, n)`` is an orthonormal basis of the rows, ``Nrows (Kg, s, n)`` the unit
    normals and ``idx (Kg, s)`` their obstacle indices.  One free direction: the unit vector
    orthogonal to the rows with ``det H > 0`` (normals in index order), i.e. the paper's 2-D
    ``e = t + β n``; more: ``d = P_T s`` (:func:`side_projection`), so no basis of the free
    space enters (**[our choice]**).
    """
    n, l = st.dim, len(st.upper)
    qd = Qk.shape[1]
    if n - qd == 1:
        _, _, Vt = np.linalg.svd(Qk, full_matrices=True)
        T = Vt[:, qd, :].copy()
        perm = np.argsort(idx, axis=1)
        EU = np.broadcast_to(st.EU, (Qk.shape[0], l, n))
        Hdet = np.concatenate(
            [np.take_along_axis(Nrows, perm[..., None], axis=1), EU, T[:, None, :]], axis=1)
        T[np.linalg.det(Hdet) < 0.0] *= -1.0
        return T
    return side_projection(Qk, st.side)


def bias_direction_lower(st: Settings, q: FloatArray) -> FloatArray:
    """:func:`bias_direction_rows` for one normal row whose lower part is the unit ``q``.

    ``q`` has shape ``S + (n,)`` (zero on the upper states).  With one free direction
    (``n - l = 2``) the rule ``det H > 0`` has the closed form of a quarter turn of ``q`` in
    the lower plane, oriented by :attr:`Settings.side_sign`; with more, ``d = P_T s``.
    """
    L = st.lower
    if len(L) == 2:
        d = np.zeros_like(q)
        s0 = st.side_sign
        d[..., L[0]] = -s0 * q[..., L[1]]
        d[..., L[1]] = s0 * q[..., L[0]]
        return d
    return side_projection(q[..., None, :], st.side)
