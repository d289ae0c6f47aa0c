"""The QP guidance laws ``"pn+edsm+qp"`` and ``"pn+cbf-qp"``: PN plus a QP safety filter.

Built on the kernel of :mod:`edsm_qp.guidance.kernel` (the same rows, in the plane and in 3-D);
the filters are :class:`edsm_qp.qp.UAVSafetyFilter` (planar) and
:class:`edsm_qp.qp.UAVPolygonFilter` (3-D), imported when a QP law is built (osqp).
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from ..errors import InputError
from .kernel import EDSMGuidance, Snapshot
from .parameters import positive_parameter

__all__ = ["QPGuidance"]


class QPGuidance(EDSMGuidance):
    """PN plus a QP safety filter on the normal acceleration (MATH.md section 6).

    Solves, with :class:`edsm_qp.qp.UAVSafetyFilter` (OSQP, warm-started), ::

        min 1/2 (a - a_ref)^2 + 1/2 slack_weight |s|^2
        s.t. g_i a >= lower_i - s_i,  s_i >= 0,  |a| <= n_max G0

    * ``rows="edsm"`` ("pn+edsm+qp"): ``a_ref`` is the closed-form EDSM command and
      ``lower_i = min(xi_i Gamma_dot0_i, -gamma Gamma_i) - c_i`` for the active obstacles
      (the others inactive) **[our choice]**;
    * ``rows="cbf"`` ("pn+cbf-qp"): ``a_ref = a0`` (PN) and ``lower_i = -gamma Gamma_i - c_i``
      for every obstacle: the standard CBF-QP safety filter.

    Parameters
    ----------
    radii, N, variant, k, alpha, tau, m, g_min, side, n_max, xi_form, influence_eps
        As for :class:`EDSMGuidance` (``tau``, ``m``, ``g_min``, ``side``, ``xi_form``,
        ``influence_eps`` only matter for ``rows="edsm"``).
    rows : {"edsm", "cbf"}
        Constraint rows; default "edsm".
    gamma : float
        CBF rate ``gamma`` [1/s], > 0; default 1.
    slack_weight : float
        Weight of the squared slack [-], > 0; default 1e4.
    polygon : int
        3-D only: number of sides ``M >= 4`` of the regular polygon inscribed in the overload
        circle ``|a| <= n_max G0`` that bounds the two acceleration components (the QP needs
        linear constraints).  Inscribed, so the cap holds exactly; it gives away at most
        ``1 - cos(pi / M)`` of the cap between vertices (0.86 % for the default 24).

    Notes
    -----
    In 3-D the decision variable is ``a = (a_1, a_2)`` and the rows read ``g_i . a >=
    lower_i``, the same bounds as in the plane (:class:`~edsm_qp.qp.UAVPolygonFilter`).

    Solver trouble is counted in :attr:`solver_failures` (the filter then returns the reference
    clipped to the box); the largest slack is kept in :attr:`max_slack`.
    """


    def __init__(self, radii: Sequence[float], rows: str = "edsm", *, gamma: float = 1.0,
                 slack_weight: float = 1e4, polygon: int = 24, **params: Any) -> None:
        super().__init__(radii, **params)
        if rows not in ("edsm", "cbf"):
            raise InputError(f"rows must be 'edsm' or 'cbf', got {rows!r}")
        if math.isinf(self.n_max):
            raise InputError("n_max must be finite for a QP law (it is the box) [g], got inf")
        self.rows = rows
        self.gamma = positive_parameter(gamma, "gamma", " [1/s]")
        self.slack_weight = positive_parameter(slack_weight, "slack_weight", " [-]")
        self.name = ("pn" if self.variant == "pure" else "tpn") + (
            "+edsm+qp" if rows == "edsm" else "+cbf-qp")
        from ..qp import UAVSafetyFilter  # lazy: osqp only when a QP law is built

        self._filter = UAVSafetyFilter(self.n_obstacles, self.a_max, dims=1,
                                       slack_weight=self.slack_weight)
        self._G3 = np.zeros((self.n_obstacles, 2))
        self._G = self._G3[:, :1]  # the planar rows: the first column (g_2 = 0 in the plane)
        if isinstance(polygon, bool) or not isinstance(polygon, (int, float, np.number)) \
                or not float(polygon).is_integer() or polygon < 4:
            raise InputError(f"polygon must be an integer >= 4 (sides of the polygon inscribed "
                             f"in the 3-D overload circle), got {polygon!r}")
        self.polygon = int(polygon)
        self._filter3: Any = None
        self._lower = np.full(self.n_obstacles, -np.inf)
        self.last_result: Any = None

    def reset(self) -> None:
        """Forget statistics and the last result (the filter keeps its warm start)."""
        super().reset()
        self.last_result = None

    def _filter_3d(self) -> Any:
        if self._filter3 is None:
            from ..qp import UAVPolygonFilter

            self._filter3 = UAVPolygonFilter(self.n_obstacles, self.a_max, sides=self.polygon,
                                             slack_weight=self.slack_weight)
        return self._filter3

    def __call__(self, s: Snapshot) -> Any:
        """Return the filtered command [m/s^2] (``(2,)`` in 3-D)."""
        dm, a0, rows = self.obstacle_rows(s)
        G = self._G3
        lower = self._lower
        gamma = self.gamma
        if self.rows == "cbf":
            a_ref = a0
            for row in rows:
                i = row[7]
                G[i, 0] = row[2]
                G[i, 1] = row[3]
                lower[i] = -gamma * row[0] - row[1]
        else:
            acting = self.active(rows, s.speed)
            a_ref = self.avoid(a0, acting)
            act = {row[7]: (row[8], 1.0 - row[9]) for row in acting}
            for row in rows:
                i = row[7]
                G[i, 0] = row[2]
                G[i, 1] = row[3]
                if i in act:
                    gd0, xi = act[i]
                    lower[i] = min(xi * gd0, -gamma * row[0]) - row[1]
                else:
                    lower[i] = -np.inf
        if dm.d == 3:
            res = self._filter_3d().filter(np.array(a_ref), G, lower)
        else:
            res = self._filter.filter(a_ref[0], self._G, lower)
        self.last_result = res
        if not res.solved or res.fallback:
            self.solver_failures += 1
        if res.slack.size:
            self.max_slack = max(self.max_slack, float(np.max(res.slack)))
        a = np.asarray(res.value, dtype=float).reshape(-1).tolist()
        if len(a) == dm.d - 1 and all(map(math.isfinite, a)):
            return dm.out(self, a[0], a[-1])  # a[-1] is a[0] in the plane: ignored
        return dm.out(self, *a_ref)


def _forwarding_signature(init: Callable[..., None], base_init: Callable[..., None],
                          drop: tuple[str, ...] = ()) -> inspect.Signature:
    """``init``'s signature with the ``**params`` it forwards to ``base_init`` spelt out
    (keyword-only; ``drop`` left out), for :func:`inspect.signature`, ``help`` and
    :func:`~edsm_qp.guidance.law_parameters`."""
    own = inspect.signature(init).parameters
    inherited = inspect.signature(base_init).parameters
    head = [p for n, p in own.items() if p.kind is not p.VAR_KEYWORD
            and p.kind is not p.KEYWORD_ONLY]
    fwd = [p.replace(kind=p.KEYWORD_ONLY) for n, p in inherited.items()
           if n not in own and n != "self" and n not in drop]
    tail = [p for p in own.values() if p.kind is p.KEYWORD_ONLY]
    return inspect.Signature(head + fwd + tail)


QPGuidance.__init__.__signature__ = _forwarding_signature(  # type: ignore[attr-defined]
    QPGuidance.__init__, EDSMGuidance.__init__)
