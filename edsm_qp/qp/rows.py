r"""The obstacle rows of the filter QP: the reference, its fast paths, ``PATHS``.

Row ``i`` of a :class:`~edsm_qp.qp.filter.SafetyFilter` call is ``n̂_iᵀ z ≥ b_i`` with the unit
normal ``n̂_i = ∇h_i/|∇h_i|`` and ``b_i = (β_i − ∂h_i/∂t)/|∇h_i|``, where

* ``rows="edsm"`` **[our choice, MATH §6]**: ``β_i = min(ξ_i (∇h_iᵀ f + ∂h_i/∂t), −γ h_i)``;
* ``rows="cbf"``: ``β_i = −γ h_i``;

and a row whose gradient vanishes (``|∇h_i| <= GRAD_EPS``, at a centre) is inactive
(``b_i = -inf``, ``n̂_i = ∇h_i``).  :func:`rows_reference` computes this obstacle by obstacle,
as written here; the filter uses the fast paths, each held equal to it by name in
``tests/test_paths_qp.py``:

* ``"python_single"`` — :meth:`~edsm_qp.obstacles.ObstacleSet.evaluate_one`,
  :func:`row_bounds` and :func:`unit_rows` (the Python call);
* ``"batch"`` — :meth:`~edsm_qp.obstacles.ObstacleSet.evaluate_batch`,
  :func:`row_bounds_batch` and :func:`unit_rows_batch` (``filter_batch``);
* ``"c_eval_rows"`` — ``eval_rows`` of ``edsm_qp/_native.c`` (all obstacles axis-aligned
  quadrics or all half-spaces, ``"cbf"`` rows or ``"edsm"`` rows with
  :func:`~edsm_qp.scaling.power` ``ξ``), divided by :func:`unit_rows`; where C hands the call
  back (far out, non-finite), the Python path's rows.

Far from an obstacle (``|x|, |f| ~ 1e200``) a product may overflow to ``±inf``; a bound is a
minimum, so only ``+inf`` or NaN is an error (the filter raises
:class:`~edsm_qp.errors.NonFiniteError`).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np

from edsm_qp.constants import CODE_NONFINITE, GRAD_EPS
from edsm_qp.errors import NonFiniteError

__all__ = [
    "PATHS",
    "RowSpec",
    "batch_rows",
    "input_rows",
    "input_rows_batch",
    "load_native_obstacles",
    "row_bounds",
    "row_bounds_batch",
    "rows_reference",
    "unit_rows",
    "unit_rows_batch",
    "xi_functions",
]


class RowSpec(NamedTuple):
    """What the rows depend on besides the state: ``rows`` (``"edsm"`` or ``"cbf"``),
    ``gamma`` ``γ > 0`` [1/s] and ``scaling`` (a :class:`~edsm_qp.scaling.ScaleFactors`, for
    ``"edsm"``)."""

    rows: str
    gamma: float
    scaling: Any


def rows_reference(oset: Any, x: np.ndarray, f: np.ndarray, t: float,
                   spec: RowSpec) -> tuple[np.ndarray, np.ndarray]:
    """``(G (N, n), b (N,))`` the rows at ``(x, f, t)`` [state units, state units/s, s], one
    obstacle at a time through the obstacle contract (``h``, ``∇h``, ``∂h/∂t``)."""
    N, n = len(oset.obstacles), x.shape[0]
    G, b = np.empty((N, n)), np.empty(N)
    with np.errstate(over="ignore", invalid="ignore"):
        for i, o in enumerate(oset.obstacles):
            h, grad, ht = o.evaluate(x[None], t)
            h, grad, ht = float(h[0]), grad[0], float(ht[0])
            beta = -spec.gamma * h
            if spec.rows == "edsm":
                xi = float(np.asarray(spec.scaling.xi(np.array([h])))[0])
                beta = min(xi * (float(grad @ f) + ht), beta)
            norm = float(np.sqrt(grad @ grad))
            if norm > GRAD_EPS:
                G[i], b[i] = grad / norm, (beta - ht) / norm
            else:
                G[i], b[i] = grad, -np.inf
    return G, b


def row_bounds(
    H: np.ndarray, Gr: np.ndarray, Ht: np.ndarray, f: np.ndarray, neg_gamma: float,
    xi_fn: Callable[[np.ndarray], np.ndarray] | None, xi: Callable[[Any], Any] | None,
) -> np.ndarray:
    """``(N,)`` the rows' bounds on ``∇h_i·z`` before the division by ``|∇h_i|``: ``β_i −
    ∂_t h_i``.  ``neg_gamma = −γ``; ``xi_fn`` (ξ on the clamped ``h >= 0``, a
    :class:`~edsm_qp.scaling.ScaleFactors`' own function) or else ``xi`` (its vectorised ``ξ``)
    for ``"edsm"`` rows, both None for ``"cbf"``.  Overflow to ``±inf`` is left to the caller
    (module docstring)."""
    with np.errstate(over="ignore", invalid="ignore"):
        if xi_fn is not None or xi is not None:
            x = xi_fn(np.maximum(H, 0.0)) if xi_fn is not None else xi(H)  # type: ignore[misc]
            target = np.minimum(x * (Gr @ f + Ht), H * neg_gamma)
        else:
            target = H * neg_gamma
        target -= Ht
    return target


def row_bounds_batch(
    H: np.ndarray, Gr: np.ndarray, Ht: np.ndarray, F: np.ndarray, neg_gamma: float,
    xi_fn: Callable[[np.ndarray], np.ndarray] | None, xi: Callable[[Any], Any] | None,
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`row_bounds` for ``K`` states: ``H, Ht (K, N)``, ``Gr (K, N, n)``, ``F (K, n)``;
    returns ``(target (K, N), norm (K, N))`` with ``norm = |∇h|``."""
    with np.errstate(over="ignore", invalid="ignore"):
        norm = np.sqrt((Gr * Gr).sum(axis=2))
        if xi_fn is not None or xi is not None:
            Hc = np.maximum(H, 0.0)
            x = xi_fn(Hc) if xi_fn is not None else xi(Hc)  # type: ignore[misc]
            target = np.minimum(x * (np.einsum("kin,kn->ki", Gr, F) + Ht), H * neg_gamma)
        else:
            target = H * neg_gamma
        target = target - Ht
    return target, norm


def batch_rows(
    oset: Any, X: np.ndarray, F: np.ndarray, t: float, neg_gamma: float,
    xi_fn: Callable[[np.ndarray], np.ndarray] | None, xi: Callable[[Any], Any] | None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``filter_batch``'s rows before the division: ``(Gr (K, N, n), target (K, N),
    norm (K, N))`` at the states ``X`` with velocities ``F`` ``(K, n)``, time ``t`` [s]
    (arguments of :func:`row_bounds`).  Raises :class:`~edsm_qp.errors.NonFiniteError` where a
    bound is ``+inf`` or NaN or a gradient norm overflows (module docstring)."""
    H, Gr, Ht = oset.evaluate_batch(X, t)
    target, norm = row_bounds_batch(H, Gr, Ht, F, neg_gamma, xi_fn, xi)
    if not ((target < np.inf).all() and (norm < np.inf).all()):
        k = int(np.argmax(~((target < np.inf) & (norm < np.inf)).all(axis=1)))
        raise NonFiniteError(f"the obstacle rows of state {k} (x={X[k].tolist()}, "
                             f"f_x={F[k].tolist()}) overflow float64")
    return Gr, target, norm


def input_rows(Gr: np.ndarray, target: np.ndarray, f: np.ndarray,
               upper: Any) -> tuple[np.ndarray, np.ndarray]:
    """The rows written on the input: the fixed upper part ``z_U = f_U`` moved to the bound,
    ``(Gr with the upper columns 0 (N, n), target − Gr_U f_U (N,))`` — the same constraint,
    whose unit normal (:func:`unit_rows`) is then the input's, so the slack's exact penalty
    and the call scale are in input units (``SafetyFilter(limit_aware=True)``,
    **[our choice]**: rows whose input part is small, such as a braking barrier with a short
    stopping segment, are otherwise left slack by the penalty although the limits allow them
    to be met).  A row with no input part is then inactive (it cannot be moved)."""
    Gi = Gr.copy()
    Gi[:, upper] = 0.0
    return Gi, target - Gr[:, upper] @ f[upper]


def input_rows_batch(Gr: np.ndarray, target: np.ndarray, F: np.ndarray,
                     upper: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`input_rows` for ``K`` states (``Gr (K, N, n)``, ``target (K, N)``,
    ``F (K, n)``); returns ``(Gr, target, norm (K, N))``."""
    Gi = Gr.copy()
    Gi[:, :, upper] = 0.0
    t = target - np.einsum("kiu,ku->ki", Gr[:, :, upper], F[:, upper])
    return Gi, t, np.sqrt((Gi * Gi).sum(axis=2))


def unit_rows(target: np.ndarray, Gr: np.ndarray, norm: np.ndarray, G: np.ndarray,
              b: np.ndarray, inactive: float) -> None:
    """Divide the rows by ``norm = |∇h|`` into ``G (N, n)`` and ``b (N,)`` (written in place);
    a row with ``norm <= GRAD_EPS`` keeps ``∇h`` and gets ``b = inactive``."""
    if norm.min() > GRAD_EPS:
        np.divide(target, norm, out=b)
        np.divide(Gr, norm[:, None], out=G)
    else:  # a vanishing gradient (at a centre): that row is inactive
        ok = norm > GRAD_EPS
        inv = 1.0 / np.where(ok, norm, 1.0)
        np.multiply(target, inv, out=b)
        b[~ok] = inactive
        np.multiply(Gr, inv[:, None], out=G)


def unit_rows_batch(target: np.ndarray, Gr: np.ndarray,
                    norm: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`unit_rows` for ``K`` states: ``(G (K, N, n), b (K, N))``, inactive ``-inf``."""
    ok_row = norm > GRAD_EPS
    inv = 1.0 / np.where(ok_row, norm, 1.0)
    return Gr * inv[:, :, None], np.where(ok_row, target * inv, -np.inf)


def xi_functions(spec: RowSpec) -> tuple[Callable[[np.ndarray], np.ndarray] | None,
                                         Callable[[Any], Any] | None]:
    """``(xi_fn, xi)`` of :func:`row_bounds` for ``spec`` (both None for ``"cbf"``)."""
    if spec.rows != "edsm":
        return None, None
    xi_fn = getattr(spec.scaling, "xi_fn", None)
    return (xi_fn if callable(xi_fn) else None), spec.scaling.xi


# ------------------------------------------------------------------------------------------
# PATHS: adapters with the reference's call signature
def _path_single(oset: Any, x: np.ndarray, f: np.ndarray, t: float,
                 spec: RowSpec) -> tuple[np.ndarray, np.ndarray]:
    """``"python_single"``: the Python call's rows."""
    H, Gr, Ht = oset.evaluate_one(x, t)
    xi_fn, xi = xi_functions(spec)
    target = row_bounds(H, Gr, Ht, f, -spec.gamma, xi_fn, xi)
    with np.errstate(over="ignore", invalid="ignore"):
        norm = np.sqrt((Gr * Gr).sum(axis=1))
    G, b = np.empty_like(Gr), np.empty_like(target)
    unit_rows(target, Gr, norm, G, b, -np.inf)
    return G, b


def _path_batch(oset: Any, x: np.ndarray, f: np.ndarray, t: float,
                spec: RowSpec) -> tuple[np.ndarray, np.ndarray]:
    """``"batch"``: ``filter_batch``'s rows (:func:`batch_rows`, :func:`unit_rows_batch`) with
    ``K = 1``."""
    xi_fn, xi = xi_functions(spec)
    Gr, target, norm = batch_rows(oset, x[None], f[None], t, -spec.gamma, xi_fn, xi)
    G, b = unit_rows_batch(target, Gr, norm)
    return G[0], b[0]


def load_native_obstacles(ws: Any, oset: Any, rows: str, gamma: float,
                          power_inv: float) -> bool:
    """Give the compiled workspace ``ws`` the obstacles of ``oset`` for its own row evaluation
    (``eval_rows``) where it can: ``"cbf"`` rows, or ``"edsm"`` with a power ``ξ``
    (``power_inv > 0``), and every obstacle an axis-aligned quadric in linear motion or every
    obstacle a half-space.  True if it did."""
    if not (rows == "cbf" or power_inv > 0.0):
        return False
    mode = 0 if rows == "cbf" else 1
    fast = oset.fast_data()
    if fast is not None:
        ws.set_obstacles(np.ascontiguousarray(fast.C0, dtype=np.float64),
                         np.ascontiguousarray(fast.V, dtype=np.float64),
                         np.ascontiguousarray(fast.inv_a, dtype=np.float64),
                         fast.moving, gamma, mode, power_inv)
        return True
    half = oset.halfspace_data()
    if half is not None:
        ws.set_halfspaces(np.ascontiguousarray(half.normals, dtype=np.float64),
                          np.ascontiguousarray(half.offsets, dtype=np.float64),
                          gamma, mode, power_inv)
        return True
    return False


def _path_c_eval_rows(oset: Any, x: np.ndarray, f: np.ndarray, t: float,
                      spec: RowSpec) -> tuple[np.ndarray, np.ndarray]:
    """``"c_eval_rows"``: the compiled rows (``Workspace.rows``), divided by
    :func:`unit_rows`; the Python call's rows where C hands the call back.  Raises where the
    obstacles or rows are not ones C evaluates, or without the extension."""
    from edsm_qp.qp import exact

    N, n = len(oset), x.shape[0]
    ws = exact.workspace(n, N, np.ones(n), 1.0, 0.0, 1.0, 1e-6, 0.0)
    power_inv = float(getattr(spec.scaling, "power_inv", 0.0) or 0.0)
    if ws is None or not load_native_obstacles(ws, oset, spec.rows, spec.gamma, power_inv):
        raise ValueError("these obstacles / rows are not evaluated in C")
    Gr, target = np.empty((N, n)), np.empty(N)
    if ws.rows(np.ascontiguousarray(x, dtype=np.float64),
               np.ascontiguousarray(f, dtype=np.float64), float(t), Gr, target) == CODE_NONFINITE:
        return _path_single(oset, x, f, t, spec)
    with np.errstate(over="ignore", invalid="ignore"):
        norm = np.sqrt((Gr * Gr).sum(axis=1))
    G, b = np.empty_like(Gr), np.empty_like(target)
    unit_rows(target, Gr, norm, G, b, -np.inf)
    return G, b


#: The rows' fast paths (name → adapter with :func:`rows_reference`'s signature).
PATHS: dict[str, Callable[..., tuple[np.ndarray, np.ndarray]]] = {
    "python_single": _path_single,
    "batch": _path_batch,
    "c_eval_rows": _path_c_eval_rows,
}
