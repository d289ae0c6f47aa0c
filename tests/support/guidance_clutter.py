"""Seeded cluttered UAV engagements flown as one batch, for ``tests/test_guidance_safe.py``.

:func:`clutter_scenes` draws planar and 3-D engagements (3-10 static or moving obstacles of
their own radii and speeds, overlapping pairs and pairs with a closed gap straddling the line
of sight, constant-velocity or weaving targets, obstacles near the target's track, gains and
expansions drawn per obstacle, ``tau`` and the cap per scene); :func:`fly_batch` integrates all
of them at once -- the UAV states of every scene in one array, one RK4 step for all (obstacles
move at constant velocity, targets weave in heading), the law called per scene at the control
rate with the command held -- and reports per scene what the property tests assert.

The equations are those of :mod:`edsm_qp.guidance.simulation` (the 3-D form, of which the plane
is ``z = gamma = a_2 = 0``); the test harness only, not a second simulator of the library.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from edsm_qp.guidance import G0, Snapshot, make_law


@dataclass
class Scene:
    """One engagement (3-D layout; ``dim = 2`` keeps ``z``, ``gamma`` and ``a_2`` zero)."""

    dim: int
    speed: float
    heading: float
    flight_path: float
    target: np.ndarray        # (3,) start [m]
    target_speed: float
    target_heading: float     # azimuth [rad]
    target_climb: float       # flight-path angle [rad]
    weave_amp: float          # [rad]
    weave_period: float       # [s]
    obs_pos: np.ndarray       # (N, 3) [m]
    obs_vel: np.ndarray       # (N, 3) [m/s]
    radii: np.ndarray         # (N,) [m]
    params: dict[str, Any]


def _unit(rng: np.random.Generator, dim: int) -> np.ndarray:
    if dim == 2:
        a = rng.uniform(-math.pi, math.pi)
        return np.array([math.cos(a), math.sin(a), 0.0])
    v = rng.normal(size=3)
    v[2] *= 0.3
    return v / np.linalg.norm(v)


def clutter_scenes(n: int, seed_base: int, moving_share: float = 0.5) -> list[Scene]:
    """``n`` seeded engagements, half planar and half 3-D (seed ``seed_base + i`` each)."""
    out = []
    for i in range(n):
        rng = np.random.default_rng(seed_base + i)
        dim = 2 if i % 2 == 0 else 3
        v = float(rng.uniform(25.0, 35.0))
        rng_t = float(rng.uniform(220.0, 280.0))
        los = _unit(rng, 2)
        if dim == 3:
            el = float(rng.uniform(-0.15, 0.15))
            los = np.array([los[0] * math.cos(el), los[1] * math.cos(el), math.sin(el)])
        target = rng_t * los
        lat1 = np.array([-los[1], los[0], 0.0])
        lat1 /= np.linalg.norm(lat1)
        lat2 = np.cross(los, lat1)
        n_obs = int(rng.integers(3, 11))
        R = rng.uniform(8.0, 18.0, n_obs)
        P = np.zeros((n_obs, 3))
        j = 0
        while j < n_obs:
            s = float(rng.uniform(0.25, 0.8)) * rng_t
            off = rng.normal(0.0, 20.0, 2)
            if dim == 2:
                off[1] = 0.0
            P[j] = s * los + off[0] * lat1 + off[1] * lat2
            if j + 1 < n_obs and rng.uniform() < 0.5:  # a pair astride the line of sight
                gap = float(rng.uniform(-0.6, 1.0)) * (R[j] + R[j + 1]) \
                    if rng.uniform() < 0.5 else float(rng.uniform(0.0, 40.0))
                sep = R[j] + R[j + 1] + gap
                dirn = lat1 if dim == 2 else _rand_lateral(rng, lat1, lat2)
                mid = s * los + float(rng.uniform(-6.0, 6.0)) * dirn
                P[j] = mid + 0.5 * sep * dirn
                P[j + 1] = mid - 0.5 * sep * dirn
                j += 2
            else:
                j += 1
        V = np.zeros((n_obs, 3))
        if rng.uniform() < moving_share:
            for q in range(n_obs):
                V[q] = float(rng.uniform(0.0, 5.0)) * _unit(rng, dim)
        t_spd = float(rng.uniform(0.0, 8.0))
        t_head = float(rng.uniform(-math.pi, math.pi))
        weave = float(rng.uniform(0.2, 0.5)) if rng.uniform() < 0.3 else 0.0
        # keep starts out of reach: the UAV's start clear of every obstacle, the target's too
        d_uav = np.linalg.norm(P, axis=1) - R
        d_tgt = np.linalg.norm(P - target, axis=1) - R
        keep = (d_uav > 60.0) & (d_tgt > 25.0)
        if keep.sum() < 3:
            keep[:] = False
            keep[np.argsort(-np.minimum(d_uav, d_tgt))[:3]] = True
        P, V, R = P[keep], V[keep], R[keep]
        if dim == 2:
            P, V = P.copy(), V.copy()
            P[:, 2] = V[:, 2] = 0.0
        N = R.shape[0]
        head = math.atan2(los[1], los[0]) + float(rng.uniform(-0.2, 0.2))
        fp = math.asin(los[2]) if dim == 3 else 0.0
        params = {
            "k": rng.uniform(0.5, 1.5, N).tolist(),
            "alpha": rng.uniform(0.0, 5.0, N).tolist(),
            "tau": float(rng.uniform(0.5, 2.0)),
            "n_max": float(rng.uniform(2.0, 4.0)),
        }
        out.append(Scene(dim, v, head, fp, target, t_spd, t_head,
                         float(rng.uniform(-0.1, 0.1)) if dim == 3 else 0.0, weave,
                         float(rng.uniform(6.0, 10.0)), P, V, R, params))
    return out


def _rand_lateral(rng: np.random.Generator, l1: np.ndarray, l2: np.ndarray) -> np.ndarray:
    a = float(rng.uniform(-math.pi, math.pi))
    return math.cos(a) * l1 + math.sin(a) * l2


@dataclass
class BatchResult:
    """Per-scene outcome of :func:`fly_batch` (arrays of shape ``(K,)``)."""

    min_clearance: np.ndarray   # smallest d_i - R_i over the run and the obstacles [m]
    intercepted: np.ndarray
    infeasible_calls: np.ndarray
    peak_ratio: np.ndarray      # max |a| / (n_max G0)
    sign_changes: np.ndarray    # sign changes of the lateral command a_1 (|a_1| > 0.5 m/s^2)
    max_jump: np.ndarray        # largest |a(t_k+1) - a(t_k)| [m/s^2]
    target_blocked: np.ndarray  # the target came within an obstacle's safety radius
    calls: int


def fly_batch(scenes: list[Scene], law: str = "pn+edsm", rate: float = 50.0,
              substeps: int = 2, t_max: float = 25.0, hit: float = 1.5,
              extra: dict[str, Any] | None = None) -> BatchResult:
    """Fly every scene with ``law`` at once (module docstring)."""
    K = len(scenes)
    Nm = max(sc.radii.shape[0] for sc in scenes)
    OP = np.zeros((K, Nm, 3))
    OV = np.zeros((K, Nm, 3))
    RR = np.full((K, Nm), -1e9)
    for q, sc in enumerate(scenes):
        n = sc.radii.shape[0]
        OP[q, :n], OV[q, :n], RR[q, :n] = sc.obs_pos, sc.obs_vel, sc.radii
    # body states: UAV (x, y, z, psi, gamma) and target (x, y, z, psi)
    U = np.array([[0.0, 0.0, 0.0, sc.heading, sc.flight_path] for sc in scenes])
    T = np.array([[*sc.target, sc.target_heading] for sc in scenes])
    spd = np.array([sc.speed for sc in scenes])
    tsp = np.array([sc.target_speed for sc in scenes])
    tcl = np.array([sc.target_climb for sc in scenes])
    wA = np.array([sc.weave_amp for sc in scenes])
    wW = np.array([2.0 * math.pi / sc.weave_period for sc in scenes])
    laws = [make_law(law, radii=sc.radii.tolist(), **sc.params, **(extra or {})) for sc in scenes]
    for lw in laws:
        lw.reset()
    am = np.array([lw.a_max for lw in laws])
    A = np.zeros((K, 2))
    alive = np.ones(K, bool)
    dmin = np.full(K, np.inf)
    hitk = np.zeros(K, bool)
    blocked = np.zeros(K, bool)
    peak = np.zeros(K)
    signs = np.zeros(K, int)
    last_sign = np.zeros(K)
    jump = np.zeros(K)
    dt = 1.0 / rate
    h = dt / substeps
    r_prev = np.linalg.norm(T[:, :3] - U[:, :3], axis=1)
    n_steps = int(round(t_max * rate))
    calls = 0

    def rhs(Us: np.ndarray, Ts: np.ndarray, tt: float, a: np.ndarray,
            ix: np.ndarray) -> tuple[np.ndarray, ...]:
        spd_, tsp_, tcl_, wA_, wW_ = spd[ix], tsp[ix], tcl[ix], wA[ix], wW[ix]
        cs, sn = np.cos(Us[:, 3]), np.sin(Us[:, 3])
        cg, sg = np.cos(Us[:, 4]), np.sin(Us[:, 4])
        dU = np.stack((spd_ * cg * cs, spd_ * cg * sn, spd_ * sg, a[:, 0] / (spd_ * cg),
                       a[:, 1] / spd_), axis=1)
        tc, ts = np.cos(Ts[:, 3]), np.sin(Ts[:, 3])
        ctl = np.cos(tcl_)
        dT = np.stack((tsp_ * ctl * tc, tsp_ * ctl * ts, tsp_ * np.sin(tcl_),
                       wA_ * wW_ * np.cos(wW_ * tt)), axis=1)
        return dU, dT

    t = 0.0
    for step in range(n_steps):
        idx = np.flatnonzero(alive)
        if idx.size == 0:
            break
        OPt = OP + OV * t
        tv_all = np.stack((tsp * np.cos(tcl) * np.cos(T[:, 3]),
                           tsp * np.cos(tcl) * np.sin(T[:, 3]), tsp * np.sin(tcl)), axis=1)
        for q in idx.tolist():
            sc = scenes[q]
            d = sc.dim
            n = sc.radii.shape[0]
            snap = Snapshot(t, U[q, :d].copy(), float(U[q, 3]), float(spd[q]), T[q, :d].copy(),
                            tv_all[q, :d].copy(), OPt[q, :n, :d].copy(), OV[q, :n, :d].copy(),
                            np.zeros((n, d)), float(U[q, 4]) if d == 3 else 0.0)
            a = laws[q](snap)
            calls += 1
            a_new = (float(a), 0.0) if d == 2 else (float(a[0]), float(a[1]))
            if step:
                jump[q] = max(jump[q], math.hypot(a_new[0] - A[q, 0], a_new[1] - A[q, 1]))
            A[q] = a_new
            s1 = 1.0 if a_new[0] > 0.5 else (-1.0 if a_new[0] < -0.5 else 0.0)
            if s1 and last_sign[q] and s1 != last_sign[q]:
                signs[q] += 1
            if s1:
                last_sign[q] = s1
        peak[idx] = np.maximum(peak[idx], np.hypot(A[idx, 0], A[idx, 1]) / am[idx])
        Ua, Ta = U[idx], T[idx]
        Aa = A[idx]
        for sub in range(substeps):
            ts_ = t + sub * h
            k1 = rhs(Ua, Ta, ts_, Aa, idx)
            k2 = rhs(Ua + 0.5 * h * k1[0], Ta + 0.5 * h * k1[1], ts_ + 0.5 * h, Aa, idx)
            k3 = rhs(Ua + 0.5 * h * k2[0], Ta + 0.5 * h * k2[1], ts_ + 0.5 * h, Aa, idx)
            k4 = rhs(Ua + h * k3[0], Ta + h * k3[1], ts_ + h, Aa, idx)
            Un = Ua + (h / 6.0) * (k1[0] + 2 * (k2[0] + k3[0]) + k4[0])
            Tn = Ta + (h / 6.0) * (k1[1] + 2 * (k2[1] + k3[1]) + k4[1])
            Oc = OP[idx] + OV[idx] * (ts_ + h)
            dist = np.linalg.norm(Oc - Un[:, None, :3], axis=2) - RR[idx]
            dmin[idx] = np.minimum(dmin[idx], dist.min(axis=1))
            tb = np.linalg.norm(Oc - Tn[:, None, :3], axis=2) - RR[idx]
            blocked[idx] |= tb.min(axis=1) < 0.0
            # range: the segment minimum (relative motion linear within the sub-step)
            r0 = Ta[:, :3] - Ua[:, :3]
            r1 = Tn[:, :3] - Un[:, :3]
            dr = r1 - r0
            s_ = np.clip(-np.sum(r0 * dr, 1) / np.maximum(np.sum(dr * dr, 1), 1e-300), 0, 1)
            seg = np.linalg.norm(r0 + s_[:, None] * dr, axis=1)
            hitk[idx] |= seg <= hit
            Ua, Ta = Un, Tn
        U[idx], T[idx] = Ua, Ta
        t = (step + 1) * dt
        r_now = np.linalg.norm(T[:, :3] - U[:, :3], axis=1)
        cg = np.cos(U[:, 4])
        vh = np.stack((cg * np.cos(U[:, 3]), cg * np.sin(U[:, 3]), np.sin(U[:, 4])), axis=1)
        ahead = np.sum((T[:, :3] - U[:, :3]) * vh, axis=1)
        passed = (r_now > r_prev) & (ahead < 0.0)
        alive &= ~hitk & ~passed
        r_prev = r_now
    return BatchResult(dmin, hitk, np.array([getattr(lw, "infeasible_calls", 0) for lw in laws]),
                       peak, signs, jump, blocked, calls)


__all__ = ["G0", "BatchResult", "Scene", "clutter_scenes", "fly_batch"]
