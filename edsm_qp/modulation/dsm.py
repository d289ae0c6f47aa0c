r"""Dynamic System Modulation (DSM) — Khansari-Zadeh & Billard, Autonomous Robots 32 (2012).

The baseline EDSM extends. For one obstacle

.. math::

    M = E D E^{-1} = \lambda_e I + (\lambda_n - \lambda_e)\, \hat n \hat n^\top, \quad
    \lambda_n = 1 - \frac{\omega}{\Gamma^{1/\rho}}, \quad
    \lambda_e = 1 + \frac{\omega}{\Gamma^{1/\rho}}

(``E = [n, e_1 … e_{n-1}]`` with tangent ``e_j``; all tangent eigenvalues are equal, so the
inverse-free form is exact).  Several obstacles: :math:`M = \prod_k M_k` with the 2012 weights

.. math::  \omega_k = \prod_{i \ne k} \frac{\Gamma_i - 1}{(\Gamma_k - 1) + (\Gamma_i - 1)}

(``ω = 1`` for one obstacle).  Moving obstacles: :math:`\dot x = M (f - \dot x_o) + \dot x_o`,
:math:`\dot x_o = \sum_k \omega_k \dot x_o^k`.  Tail effect (default on): an obstacle that the
relative motion leaves (:math:`n_k^\top (f - \dot x_o^k) \ge 0`) gets :math:`M_k = I`.

DSM modulates every state symmetrically, so in a system whose first states are driven by the
others (``ẋ₁ = x₂``) its output breaks that relation — the weakness EDSM removes.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import cast

import numpy as np
from numpy.typing import ArrayLike

from .._validate import FloatArray, flag, positive
from ..constants import GRAD_EPS, TINY
from ..obstacles import Obstacle, ObstacleSet
from ..scaling import power
from .common import Modulator, make_set, prepare, unit_normals
from .paper import ordinary, tame_rows
from .safe import exponents, unscale

__all__ = ["DSM", "PATHS", "dsm_weights"]


def dsm_weights(h: FloatArray) -> FloatArray:
    r"""The 2012 weights :math:`\omega_k = \prod_{i\ne k} h_i / (h_k + h_i)` along the last axis.

    ``h`` (``Γ - 1``) is clamped to ``>=`` :data:`~edsm_qp.constants.TINY` (1e-300) so that a
    state on a surface gives that obstacle weight 1 and the others 0.
    """
    hc = np.maximum(np.asarray(h, dtype=float), TINY)
    N = hc.shape[-1]
    if N == 1:
        return np.ones_like(hc)
    ratio = hc[..., None, :] / (hc[..., :, None] + hc[..., None, :])  # [..., k, i]
    idx = np.arange(N)
    ratio[..., idx, idx] = 1.0
    return np.prod(ratio, axis=-1)


class DSM(Modulator):
    r"""Dynamic System Modulation (Khansari-Zadeh & Billard 2012).

    Parameters
    ----------
    obstacles
        Convex obstacles (same state dimension).
    rho
        Reactivity :math:`\rho > 0` [-] of :math:`\Gamma^{-1/\rho}`. Default 1.
    tail_effect
        If True (default), obstacles the state moves away from do not modulate.
    """

    def __init__(
        self,
        obstacles: Sequence[Obstacle] | ObstacleSet | Obstacle,
        rho: float = 1.0,
        tail_effect: bool = True,
    ) -> None:
        self._set = make_set(obstacles)
        self.obstacles: tuple[Obstacle, ...] = self._set.obstacles
        self.rho = positive(rho, "rho", " [-]")
        self.tail_effect = flag(tail_effect, "tail_effect")  # 0.5 or 'no' is not taken as True
        self.scaling = power(self.rho)
        self.dim = self._set.dim
        # the single-state path applies: static quadrics only
        self._one_ok = bool(not self._set.moving and self._set.all_fast)

    def __repr__(self) -> str:
        return (
            f"DSM({len(self.obstacles)} obstacles, n={self.dim}, rho={self.rho:g}, "
            f"tail_effect={self.tail_effect})"
        )

    def modulate(self, x: ArrayLike, f_x: ArrayLike, t: float = 0.0) -> FloatArray:
        """Modulated velocity ``M (f - ẋ_o) + ẋ_o``; ``(n,)`` or ``(K, n)`` like ``x``.

        Parameters
        ----------
        x
            State ``(n,)`` or batch ``(K, n)``.
        f_x
            Nominal velocity, same shape as ``x``.
        t
            Time [s].
        """
        X, F, tt, single = prepare(self._set, x, f_x, t)
        if single and self._one_ok:
            return self._one(X[0], F[0], tt)
        Y, _ = self._run(X, F, tt, matrix=False)
        return Y[0] if single else Y

    def _one(self, x: FloatArray, f: FloatArray, t: float) -> FloatArray:
        """Single state, static quadric obstacles: the fast path of :meth:`_run` (tested equal)."""
        h, G, _ = self._set.evaluate_one(x, t)
        if not ordinary(G, f):  # extreme scale: the batch path scales f and the gradients
            return self._run(x[None, :], f[None, :], t, matrix=False)[0][0]
        gn = np.sqrt((G * G).sum(axis=1))
        if not gn.min() > GRAD_EPS:
            return self._run(x[None, :], f[None, :], t, matrix=False)[0][0]
        nh = G / gn[:, None]
        om = dsm_weights(h)
        inv = 1.0 - self.scaling.xi_fn(np.maximum(h, 0.0))
        lam_n = 1.0 - om * inv
        lam_e = 1.0 + om * inv
        if self.tail_effect:
            leaving = nh @ f >= 0.0
            lam_n[leaving] = 1.0
            lam_e[leaving] = 1.0
        v = f.copy()
        for k in np.flatnonzero((lam_n != 1.0) | (lam_e != 1.0))[::-1].tolist():
            nk = nh[k]
            v = lam_e[k] * v + ((lam_n[k] - lam_e[k]) * float(nk @ v)) * nk
        return v

    def matrix(self, x: ArrayLike, f_x: ArrayLike, t: float = 0.0) -> FloatArray:
        """Modulation matrix ``M = Π_k M_k``, ``(n, n)`` or ``(K, n, n)``.

        For moving obstacles :meth:`modulate` returns ``M (f - ẋ_o) + ẋ_o``: the affine part
        ``(I - M) ẋ_o`` is not in ``M``.
        """
        X, F, tt, single = prepare(self._set, x, f_x, t)
        M = cast(FloatArray, self._run(X, F, tt, matrix=True)[1])  # formed with matrix=True
        return M[0] if single else M

    def _run(
        self, X: FloatArray, F: FloatArray, t: float, *, matrix: bool,
        inv: FloatArray | None = None,
    ) -> tuple[FloatArray, FloatArray | None]:
        """The reference: ``K`` states, any obstacles (the module docstring's formulas).

        Scale-safe (**[our choice]**, as :mod:`edsm_qp.modulation.safe`): ``M`` depends on
        ``h`` and the unit normals only and the tail test on the sign of ``n̂ᵀ(f - ẋ_o)``, so
        the output is homogeneous of degree one in ``(f, ẋ_o)``: a row whose ``|f|`` lies
        outside ``[SCALE_LO, SCALE_HI]`` is computed with ``f`` and the velocities multiplied
        by a power of two ``inv`` (internal argument) and scaled back (shrunk along its
        direction to ``SATURATE`` past the float range); gradient rows too large to square
        are scaled first (:func:`~edsm_qp.modulation.paper.tame_rows`).
        """
        if inv is None:
            e = exponents(F)
            if e.any():
                Y, M = self._run(X, np.ldexp(F, -e[:, None]), t, matrix=matrix,
                                 inv=np.ldexp(1.0, -e))
                return unscale(Y, e)[0], M
        K, n = X.shape
        Hh, Gr, Ht = self._set.evaluate_batch(X, t)
        Gr, Ht = tame_rows(Gr, Ht)
        nhat, gnorm, _ = unit_normals(self._set, Gr)
        Vo = self._set.velocities(t, np.arange(Hh.shape[1]), nhat, Ht / gnorm)  # (K, N, n)
        if inv is not None:
            Vo = Vo * inv[:, None, None]
        om = dsm_weights(Hh)
        inv = 1.0 - self.scaling.xi(Hh)  # 1 / Γ^(1/ρ), Γ clamped to >= 1
        lam_n = 1.0 - om * inv
        lam_e = 1.0 + om * inv
        if self.tail_effect:
            leaving = np.einsum("kin,kin->ki", nhat, F[:, None, :] - Vo) >= 0.0
            lam_n = np.where(leaving, 1.0, lam_n)
            lam_e = np.where(leaving, 1.0, lam_e)
        xo = np.einsum("ki,kin->kn", om, Vo)
        v = F - xo
        N = Hh.shape[1]
        M = np.broadcast_to(np.eye(n), (K, n, n)).copy() if matrix else None
        for k in range(N - 1, -1, -1):  # M f = M_1 (M_2 (… (M_N f)))
            nk = nhat[:, k]
            v = lam_e[:, k, None] * v + ((lam_n[:, k] - lam_e[:, k]) * np.einsum(
                "kn,kn->k", nk, v))[:, None] * nk
            if M is not None:
                Mk = lam_e[:, k, None, None] * np.eye(n) + (lam_n[:, k] - lam_e[:, k])[
                    :, None, None] * np.einsum("ka,kb->kab", nk, nk)
                M = np.einsum("kab,kbc->kac", Mk, M)
        return v + xo, M


def _reference_path(d: DSM, X: FloatArray, F: FloatArray, t: float) -> FloatArray:
    """Adapter: the batch reference ``DSM._run`` ``(K, n)``."""
    return d._run(X, F, t, matrix=False)[0]


def _one_path(d: DSM, X: FloatArray, F: FloatArray, t: float) -> FloatArray:
    """Adapter: the single-state fast path ``DSM._one``, state by state (static quadrics)."""
    return np.array([d._one(x, f, t) for x, f in zip(X, F)]).reshape(X.shape)


#: Both paths of DSM, by name: ``(dsm, X (K, n), F (K, n), t) -> (K, n)``.
PATHS: dict[str, Callable[[DSM, FloatArray, FloatArray, float], FloatArray]] = {
    "reference": _reference_path,
    "one": _one_path,
}
