"""Seeded fuzz of :class:`~edsm_qp.qp.SafetyFilter`: the hard cases of the QP filter.

Test support, not user API (:mod:`edsm_qp.testing`).  Shared by ``tests/test_qp_fuzz.py``
(correctness: no fallback, honest status, rows, box, upper part, optimality against Clarabel),
``tests/test_native.py`` (the compiled path against the Python one) and ``edsm_qp.bench.qp``
(iteration and latency percentiles).  Each case is one filter and a few warm-started calls on it:

* dimension 2–6; 1–7 obstacles, or 50–100 on a fraction ``many`` of the cases;
* geometry: random half-spaces, *clustered* half-spaces (normals within a narrow cone),
  *contradictory* half-spaces (pairs with opposite normals and no free space between them),
  and circles / spheres (so that a state can sit at a centre, where the gradient vanishes);
* states: random, near a surface, inside an obstacle, at a centre;
* limits: none, a box, zero-width components, tight (±1e-3), half-infinite;
  the first state is an upper-part state on some cases;
* rows ``"edsm"`` and ``"cbf"``;
* everything (states, offsets, radii, nominal field, limits) multiplied by a scale
  ``10**U(-6, 6)``.

A circle's ``h = |x − c|²/R² − 1`` is scale-free, a half-space's ``h = n̂ᵀx − b`` scales with
the scene; both give row bounds ``b_i`` (divided by ``|∂h/∂x|``) that scale with the scene.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from edsm_qp.errors import InputError

__all__ = ["FuzzCase", "build_filter", "fuzz_cases"]

GEOMETRIES = ("random", "clustered", "contradictory", "spheres")
STATES = ("random", "near", "inside", "centre")
LIMITS = ("none", "box", "zero_width", "tight", "half_infinite")


@dataclass
class FuzzCase:
    """One filter of the fuzz and its calls (everything already multiplied by ``scale``)."""

    index: int
    dim: int
    geometry: str
    limits: str
    rows: str
    scale: float
    upper: tuple[int, ...]
    normals: np.ndarray | None  # (N, n) half-spaces, or None
    offsets: np.ndarray | None  # (N,)
    centres: np.ndarray | None  # (N, n) spheres, or None
    radii: np.ndarray | None  # (N,)
    lb: np.ndarray | None
    ub: np.ndarray | None
    gamma: float
    calls: list[tuple[np.ndarray, np.ndarray, str]] = field(default_factory=list)

    @property
    def n_obstacles(self) -> int:
        a = self.offsets if self.offsets is not None else self.radii
        if a is None:
            raise InputError("a fuzz case holds half-spaces (offsets) or spheres (radii)")
        return int(a.size)

    def scaled(self, c: float) -> FuzzCase:
        """The same case with every length multiplied by ``c`` (the scale-invariance check)."""
        def m(a: np.ndarray | None) -> np.ndarray | None:
            return None if a is None else a * c

        out = FuzzCase(self.index, self.dim, self.geometry, self.limits, self.rows,
                       self.scale * c, self.upper, self.normals, m(self.offsets),
                       m(self.centres), m(self.radii), m(self.lb), m(self.ub), self.gamma)
        out.calls = [(x * c, f * c, kind) for x, f, kind in self.calls]
        return out


def _unit(rng: np.random.Generator, k: int, n: int) -> np.ndarray:
    v = rng.standard_normal((k, n))
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def fuzz_cases(
    n_cases: int, seed: int = 0, calls_per_case: int = 4, many: float = 0.1
) -> list[FuzzCase]:
    """``n_cases`` seeded cases (``calls_per_case`` calls each); a fraction ``many`` of them
    with 50–100 obstacles."""
    rng = np.random.default_rng(seed)
    out = []
    for k in range(n_cases):
        n = int(rng.integers(2, 7))
        N = int(rng.integers(50, 101)) if rng.random() < many else int(rng.integers(1, 8))
        geometry = GEOMETRIES[int(rng.integers(len(GEOMETRIES)))]
        limits = LIMITS[int(rng.integers(len(LIMITS)))]
        rows = "edsm" if rng.random() < 0.5 else "cbf"
        scale = float(10.0 ** rng.uniform(-6.0, 6.0))
        upper: tuple[int, ...] = (0,) if (n >= 3 and rng.random() < 0.3) else ()
        normals = offsets = centres = radii = None
        if geometry == "spheres":
            centres = rng.uniform(-2.0, 2.0, (N, n))
            radii = rng.uniform(0.2, 1.0, N)
        else:
            if geometry == "clustered":
                axis = _unit(rng, 1, n)[0]
                normals = axis + 0.15 * rng.standard_normal((N, n))
                normals /= np.linalg.norm(normals, axis=1, keepdims=True)
            else:
                normals = _unit(rng, N, n)
            offsets = rng.uniform(-1.0, 1.0, N)
            if geometry == "contradictory" and N >= 2:
                half = N // 2
                normals[half : 2 * half] = -normals[:half]
                # n.x >= o1 and -n.x >= o2 with o1 + o2 > 0: no point meets both
                offsets[half : 2 * half] = -offsets[:half] + rng.uniform(0.05, 1.0, half)
        nl = n - len(upper)
        lb: np.ndarray | None
        ub: np.ndarray | None
        if limits == "none":
            lb = ub = None
        elif limits == "box":
            ub = rng.uniform(0.3, 2.0, nl)
            lb = -rng.uniform(0.3, 2.0, nl)
        elif limits == "zero_width":
            lb = -rng.uniform(0.3, 2.0, nl)
            ub = rng.uniform(0.3, 2.0, nl)
            fix = rng.random(nl) < 0.5
            fix[int(rng.integers(nl))] = True
            v = rng.uniform(-1.0, 1.0, nl)
            lb[fix] = ub[fix] = v[fix]
        elif limits == "tight":
            ub = np.full(nl, 1e-3)
            lb = -ub
        else:
            ub = rng.uniform(0.3, 2.0, nl)
            lb = -rng.uniform(0.3, 2.0, nl)
            side = rng.random(nl) < 0.5
            ub[side] = np.inf
            lb[~side] = -np.inf
        case = FuzzCase(k, n, geometry, limits, rows, scale, upper, normals, offsets,
                        centres, radii, lb, ub, float(rng.uniform(0.5, 2.0)))
        for _ in range(calls_per_case):
            kind = STATES[int(rng.integers(len(STATES)))]
            i = int(rng.integers(N))
            if centres is not None and radii is not None:
                d = _unit(rng, 1, n)[0]
                if kind == "centre":
                    x = centres[i].copy()
                elif kind == "inside":
                    x = centres[i] + d * radii[i] * rng.uniform(0.0, 0.95)
                elif kind == "near":
                    x = centres[i] + d * radii[i] * (1.0 + rng.uniform(-1e-3, 1e-2))
                else:
                    x = rng.uniform(-3.0, 3.0, n)
            elif normals is not None and offsets is not None:
                x = rng.uniform(-2.0, 2.0, n)
                h = float(normals[i] @ x - offsets[i])
                if kind == "near":
                    x = x - (h - rng.uniform(-1e-3, 1e-2)) * normals[i]
                elif kind in ("inside", "centre"):
                    x = x - (h + rng.uniform(0.0, 1.0)) * normals[i]
            else:  # not reached: every case holds spheres or half-spaces
                raise InputError(f"fuzz case {k} has neither spheres nor half-spaces")
            f = rng.standard_normal(n) * float(10.0 ** rng.uniform(-1.0, 1.0))
            case.calls.append((x * scale, f * scale, kind))
        for a in ("offsets", "centres", "radii", "lb", "ub"):
            v = getattr(case, a)
            if v is not None:
                setattr(case, a, v * scale)
        out.append(case)
    return out


def build_filter(case: FuzzCase, **kw: Any) -> Any:
    """The :class:`~edsm_qp.qp.SafetyFilter` of ``case`` (``kw`` override its arguments)."""
    from edsm_qp.obstacles import HalfSpace, Sphere
    from edsm_qp.qp import SafetyFilter

    if case.centres is not None and case.radii is not None:
        obs: list[Any] = [Sphere(c, float(r)) for c, r in zip(case.centres, case.radii)]
    elif case.normals is not None and case.offsets is not None:
        obs = [HalfSpace(nv, float(o)) for nv, o in zip(case.normals, case.offsets)]
    else:
        raise InputError(f"fuzz case {case.index} has neither spheres nor half-spaces")
    limits = None if case.lb is None else (case.lb, case.ub)
    args: dict[str, Any] = {"upper": case.upper, "input_limits": limits, "rows": case.rows,
                            "gamma": case.gamma}
    args.update(kw)
    return SafetyFilter(obs, **args)
