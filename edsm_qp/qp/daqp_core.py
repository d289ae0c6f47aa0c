r"""DAQP core: the projection QP solved exactly by a dual active-set method.

The same QP as :mod:`edsm_qp.qp.projection` with the variables ``y = [z (nz); s (N)]``::

    minimise   ½ yᵀ diag(w, ρ_s 1) y + [−w∘r; ρ₁ 1]ᵀ y
    subject to zl <= z <= zu     (simple bounds; "equality" sense where zl = zu)
               0  <= s           (simple bounds)
               b  <= G z + s     (general rows)

handed straight to ``daqp.solve`` (Arnström, Bemporad and Axehill, "A dual active-set solver
for embedded quadratic programming using recursive LDLᵀ updates", IEEE TAC 2022), without
qpsolvers' conversions.  An active-set method terminates with the exact optimum of this
strictly convex QP (to round-off) after finitely many steps; :class:`~edsm_qp.qp.SafetyFilter`
uses it as ``solver="daqp"``, and where OSQP does not converge and the compiled exact solve
(:mod:`edsm_qp.qp.exact`) is not built or does not settle.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from edsm_qp.constants import INACTIVE, SOLVER_INF
from edsm_qp.errors import InputError
from edsm_qp.qp.projection import ProjectionSpec, RawSolution, slack_linear_weight

__all__ = ["DAQP_DEFAULTS", "DAQP_EXIT", "DAQP_INF", "DAQP_SETTINGS", "DAQPCore", "daqp_available",
           "daqp_status"]

#: DAQP's bound at or beyond which a bound is inactive (the solvers' infinity).
DAQP_INF = SOLVER_INF

#: Settings of ``daqp.solve`` that :class:`DAQPCore` accepts, with their check.  ``time_limit``
#: [s] (0 = none); the tolerances are DAQP's own (its defaults when not given).
DAQP_SETTINGS: dict[str, tuple[type, float, bool]] = {
    # name: (type, lower bound, strict)
    "primal_tol": (float, 0.0, True),
    "dual_tol": (float, 0.0, True),
    "zero_tol": (float, 0.0, True),
    "pivot_tol": (float, 0.0, True),
    "progress_tol": (float, 0.0, False),
    "cycle_tol": (int, 0.0, False),
    "iter_limit": (int, 1.0, False),
    "time_limit": (float, 0.0, False),
}

#: Defaults **[our choice]** over DAQP's own: ``primal_tol`` 1e-10 instead of 1e-6 (the
#: filter's QP is normalised to scale 1, so DAQP's absolute tolerance is relative to the call;
#: at 1e-6 answers differed from the batch solver and Clarabel by ~5e-7 of the call scale).
DAQP_DEFAULTS: dict[str, Any] = {"primal_tol": 1e-10}

#: DAQP's exit flags → snake_case status (:func:`daqp_status`).
DAQP_EXIT: dict[int, str] = {
    1: "solved",
    2: "solved",  # optimal with soft constraints (none are used here)
    -1: "primal_infeasible",
    -2: "cycling",
    -3: "unbounded",
    -4: "max_iter_reached",
    -5: "non_convex",
    -6: "overdetermined_initial_set",
    -7: "time_limit_reached",
}


def daqp_status(flag: int) -> str:
    """The status of DAQP's exit ``flag`` (:data:`DAQP_EXIT`; ``"daqp_exitflag_<flag>"`` for
    an unknown one)."""
    return DAQP_EXIT.get(int(flag), f"daqp_exitflag_{int(flag)}")


def daqp_available() -> bool:
    """True if the ``daqp`` package can be imported."""
    try:
        import daqp  # noqa: F401
    except ImportError:  # pragma: no cover - daqp is a core dependency
        return False
    return True


def check_daqp_settings(settings: dict[str, Any]) -> dict[str, Any]:
    """``settings`` validated against :data:`DAQP_SETTINGS`; raises :class:`InputError` naming
    the setting."""
    out: dict[str, Any] = {}
    for key, value in settings.items():
        if key not in DAQP_SETTINGS:
            raise InputError(
                f"unknown DAQP setting {key!r}; expected one of {sorted(DAQP_SETTINGS)}"
            )
        kind, low, strict = DAQP_SETTINGS[key]
        try:
            v = kind(value)
        except (TypeError, ValueError) as exc:
            raise InputError(f"DAQP setting {key} must be a number, got {value!r}") from exc
        if isinstance(value, bool) or not math.isfinite(v) or v < low or (strict and v == low):
            want = f"> {low:g}" if strict else f">= {low:g}"
            raise InputError(f"DAQP setting {key} must be finite and {want}, got {value!r}")
        out[key] = v
    return out


class DAQPCore:
    """The projection QP solved by DAQP, dense, rebuilt in preallocated arrays each call.

    Parameters
    ----------
    spec : ProjectionSpec
        Sizes, weights and fixed components.
    **settings
        ``daqp.solve`` settings (see :data:`DAQP_SETTINGS`), e.g. ``time_limit=1e-3`` [s].

    Raises
    ------
    InputError
        An unknown setting or a bad value (the message names it).
    """

    name = "daqp"

    def __init__(self, spec: ProjectionSpec, **settings: Any) -> None:
        import daqp

        self._solve = daqp.solve
        self.spec = spec
        self.settings = {**DAQP_DEFAULTS, **check_daqp_settings(settings)}
        nz, N = spec.nz, spec.n_rows
        self._nz, self._N = nz, N
        nv = nz + N
        self._H = np.diag(np.concatenate([spec.w, np.full(N, spec.slack_weight)]))
        self._f = np.zeros(nv)
        self._A = np.zeros((N, nv))
        self._A[:, nz:] = np.eye(N)
        self._Gv = self._A[:, :nz]
        self._bu = np.full(nv + N, DAQP_INF)
        self._bl = np.full(nv + N, -DAQP_INF)
        self._bl[nz:nv] = 0.0
        self._bl_z, self._bu_z = self._bl[:nz], self._bu[:nz]
        self._bl_rows = self._bl[nv:]
        self._sense = np.zeros(nv + N, dtype=np.intc)
        self._sense[list(spec.fixed)] = 5  # equality
        self._negw = -spec.w

    def solve(
        self,
        r: np.ndarray,
        zl: np.ndarray,
        zu: np.ndarray,
        G: np.ndarray,
        b: np.ndarray,
        time_limit: float | None = None,
    ) -> RawSolution:
        """Solve once; arguments as :meth:`edsm_qp.qp.core.OSQPCore.solve` (``±inf`` or
        ``±1e30`` for absent bounds, ``b <= -1e20`` inactive).  ``time_limit`` [s] overrides
        the setting for this call."""
        nz, N = self._nz, self._N
        np.multiply(self._negw, r, out=self._f[:nz])
        if N:
            self._f[nz:] = slack_linear_weight(self.spec, r, zl, zu)
        bl, bu = self._bl_z, self._bu_z
        np.maximum(zl, -DAQP_INF, out=bl)
        np.minimum(zu, DAQP_INF, out=bu)
        rows = self._bl_rows
        np.maximum(b, -DAQP_INF, out=rows)
        if rows.min() <= INACTIVE:
            rows[rows <= INACTIVE] = -DAQP_INF
        self._Gv[:] = G
        settings = self.settings
        if time_limit is not None:
            settings = {**settings, "time_limit": max(float(time_limit), 1e-9)}
        try:
            x, _, flag, info = self._solve(
                self._H, self._f, self._A, self._bu, self._bl, self._sense, **settings
            )
        except Exception as exc:  # any failure of the extension is a status
            return RawSolution(None, f"solver_error: {type(exc).__name__}", False, 0)
        status = daqp_status(flag)
        ok = status == "solved"
        z = np.array(x[:nz], dtype=float) if ok else None
        return RawSolution(z, status, ok, int(info.get("iterations", 0)))
