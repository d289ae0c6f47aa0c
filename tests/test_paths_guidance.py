"""The guidance kernel: scalar kinematics paths against the vectorised reference, the planar law
as the 3-D law in a plane, the scale factor against ``edsm_qp.scaling``, and the golden outputs
of the laws and runs from before the laws became one kernel
(``tests/support/guidance_golden.py``)."""

from __future__ import annotations

import inspect
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from support.guidance_golden import compute

from edsm_qp.guidance import (
    XI_FORMS,
    EDSMGuidance,
    QPGuidance,
    Snapshot,
    dimensions,
    law_parameters,
    make_law,
)
from edsm_qp.guidance.engagement import PATHS, kinematics_reference
from edsm_qp.guidance.parameters import xi_weight
from edsm_qp.scaling import exponential, power

GOLDEN = Path(__file__).with_name("data") / "guidance_golden.npz"

#: the dimension of the arrays each path takes
CASES = {"body_terms": 2, "body_terms_2d": 2, "body_terms_3d": 3}


def _bodies(rng: np.random.Generator, dim: int, n: int = 6) -> dict[str, Any]:
    """A UAV state and ``n`` bodies, one dead ahead (``g = 0``) and one coincident with the
    UAV (``d = 0``: the no-LOS branch), the others random."""
    p = rng.uniform(-50, 50, dim)
    h = float(rng.uniform(-math.pi, math.pi))
    fp = float(rng.uniform(-1.2, 1.2)) if dim == 3 else None
    cg = math.cos(fp or 0.0)
    vh = np.array([cg * math.cos(h), cg * math.sin(h), math.sin(fp or 0.0)][:dim])
    bp = rng.uniform(-120, 120, (n, dim))
    bp[0] = p + 37.0 * vh
    bp[1] = p
    return {"uav_pos": p, "heading": h, "speed": float(rng.uniform(15, 40)), "body_pos": bp,
            "body_vel": rng.uniform(-6, 6, (n, dim)), "body_acc": rng.uniform(-1, 1, (n, dim)),
            "flight_path": fp}


def test_every_path_has_a_case() -> None:
    assert set(PATHS) == set(CASES)


@pytest.mark.parametrize("name", sorted(PATHS))
def test_scalar_kinematics_path_equals_the_vectorised_reference(name: str) -> None:
    rng = np.random.default_rng(11)
    for _ in range(25):
        kw = _bodies(rng, CASES[name])
        got = PATHS[name](**kw)
        ref = kinematics_reference(**kw)
        assert got[0][1] == 0.0 and got[4][0] == pytest.approx(0.0, abs=1e-15)  # branches hit
        for g, r in zip(got, ref, strict=True):
            np.testing.assert_allclose(g, r, rtol=1e-12, atol=1e-12)


#: the laws each kernel fast path is run with (parameters chosen to reach every branch)
KERNEL_CASES: dict[str, list[tuple[str, dict[str, Any]]]] = {
    "planar_pn": [("pn", {}), ("tpn", {})],
    "planar_rows": [("pn+edsm", {}), ("tpn+edsm", {}), ("pn+edsm", {"side": "left"}),
                    ("pn+edsm", {"side": "right"}), ("pn+edsm", {"g_min": 0.5})],
}


def test_every_kernel_path_has_a_case() -> None:
    assert set(dimensions.PATHS) == set(KERNEL_CASES)


def _planar_snapshot(rng: np.random.Generator, j: int) -> Snapshot:
    """A planar snapshot; obstacle 0 dead ahead (``g = 0``: the head-on rule) every third
    time, obstacle 1 nearly ahead (``0 < |g| < g_min``) and obstacle 2 coincident (``d = 0``)
    every fifth."""
    p = rng.uniform(-50, 50, 2)
    h = float(rng.uniform(-math.pi, math.pi))
    vh = np.array([math.cos(h), math.sin(h)])
    op = rng.uniform(-80, 150, (5, 2))
    if j % 3 == 0:
        op[0] = p + 40.0 * vh
    if j % 5 == 0:
        op[1] = p + 50.0 * vh + 0.5 * np.array([-vh[1], vh[0]])
        op[2] = p
    return Snapshot(0.0, p, h, float(rng.uniform(15, 40)), rng.uniform(-100, 500, 2),
                    rng.uniform(-8, 8, 2), op, rng.uniform(-6, 6, (5, 2)),
                    rng.uniform(-1, 1, (5, 2)))


@pytest.mark.parametrize("name", sorted(dimensions.PATHS))
def test_kernel_fast_path_equals_the_nd_reference(name: str) -> None:
    # the planar fast paths give the n-D reference's numbers exactly (rows and nominal)
    rng = np.random.default_rng(13)
    reference = dimensions.reference_pn if name == "planar_pn" else dimensions.reference_rows
    branches: set[str] = set()
    for law_name, kw in KERNEL_CASES[name]:
        if name == "planar_pn":
            law = make_law(law_name, **kw)
        else:
            law = make_law(law_name, radii=[10.0, 5.0, 20.0, 8.0, 12.0], **kw)
        for j in range(40):
            s = _planar_snapshot(rng, j)
            got, want = dimensions.PATHS[name](law, s), reference(law, s)
            assert got == want
            for row in got[1]:
                g, ge = row[2], row[6]
                branches.add("weak" if ge == law.g_min and abs(g) < ge else
                             ("left" if g > 0 else "right"))
                branches.add("head-on" if g == 0.0 else "")
    if name == "planar_rows":
        assert {"weak", "left", "right", "head-on"} <= branches


def _embed(s: Snapshot) -> Snapshot:
    def z(a: np.ndarray) -> np.ndarray:
        return np.concatenate((a, np.zeros(a.shape[:-1] + (1,))), axis=-1)

    return Snapshot(s.t, z(s.uav_pos), s.heading, s.speed, z(s.target_pos), z(s.target_vel),
                    z(s.obstacle_pos), z(s.obstacle_vel), z(s.obstacle_acc), 0.0)


@pytest.mark.parametrize("name", ["pn", "tpn", "pn+edsm", "tpn+edsm", "pn+edsm-sum",
                                  "tpn+edsm-sum"])
@pytest.mark.parametrize("kw", [{}, {"m": 1}, {"side": "left"}, {"side": "right"},
                                {"xi_form": "exp", "tau": 0.3}, {"g_min": 0.5},
                                {"n_max": math.inf, "alpha": 3.0}])
def test_planar_law_is_the_3d_law_on_a_planar_engagement(name: str, kw: dict[str, Any]) -> None:
    # one kernel: the planar command is a_1 of the 3-D command in the plane z = 0 (to the
    # round-off of hypot against sqrt in the distance) and a_2 is exactly 0; that includes an
    # obstacle dead ahead (g = 0: the head-on rules agree there)
    rng = np.random.default_rng(12)
    if name in ("pn+edsm", "tpn+edsm") and "m" in kw:
        pytest.skip("the safe law has no m")
    if name in ("pn", "tpn"):
        law = law3 = make_law(name, **{k: v for k, v in kw.items() if k == "n_max"})
    else:  # the safe law keeps links and sides: one law object per dimension
        law = make_law(name, radii=[10.0, 5.0, 20.0, 8.0, 12.0], **kw)
        law3 = make_law(name, radii=[10.0, 5.0, 20.0, 8.0, 12.0], **kw)
    for j in range(40):
        p = rng.uniform(-50, 50, 2)
        h = float(rng.uniform(-math.pi, math.pi))
        op = rng.uniform(-80, 150, (5, 2))
        if j % 5 == 0:
            op[0] = p + 40.0 * np.array([math.cos(h), math.sin(h)])
        s2 = Snapshot(0.0, p, h, float(rng.uniform(15, 40)), rng.uniform(100, 500, 2),
                      rng.uniform(-8, 8, 2), op, rng.uniform(-6, 6, (5, 2)),
                      rng.uniform(-1, 1, (5, 2)))
        a2, a3 = law(s2), law3(_embed(s2))
        if getattr(law, "diagnostics", None) is not None and not (
                law.diagnostics.feasible and law3.diagnostics.feasible):
            continue  # the safe law's infeasible fallbacks differ: interval middle / disc
        assert float(a3[0]) == pytest.approx(a2, rel=1e-12, abs=1e-12)
        assert float(a3[1]) == 0.0


def test_head_on_rules_agree_ahead_and_differ_behind() -> None:
    # g = 0 exactly, side = "auto": the planar rule turns to the target's side of the obstacle
    # LOS, the 3-D rule along the target LOS projected on the normal plane (kernel docstring)
    law = make_law("pn+edsm-sum", radii=[10.0], n_max=math.inf)
    tp = np.array([400.0, 60.0])

    def snap(ox: float, vx: float) -> Snapshot:
        return Snapshot(0.0, np.zeros(2), 0.0, 30.0, tp, np.zeros(2), np.array([[ox, 0.0]]),
                        np.array([[vx, 0.0]]), np.zeros((1, 2)))

    pn = make_law("pn", n_max=math.inf)
    ahead = snap(60.0, 0.0)
    assert law(ahead) > pn(ahead)  # turns left, to the target's side
    assert float(law(_embed(ahead))[0]) == pytest.approx(law(ahead), rel=1e-12)
    behind = snap(-30.0, 45.0)  # overtaking from behind: approaching, so acting
    a_plane, a_space = law(behind), float(law(_embed(behind))[0])
    assert a_plane < pn(behind) < a_space  # the planar rule turns right here, the 3-D left
    assert a_plane - pn(behind) == pytest.approx(-(a_space - pn(behind)), rel=1e-12)


@pytest.mark.parametrize("form", XI_FORMS)
def test_xi_weight_is_the_complement_of_the_scaling_families(form: str) -> None:
    for tau in (0.1, 0.7, 1.0, 3.0):
        w = xi_weight(form, tau)
        gam = np.concatenate(([0.0, 1e-9], np.logspace(-6, 6, 60)))
        v = 30.0
        got = np.array([w(float(g), v) for g in gam])
        if form == "power":
            ref = 1.0 - power(1.0 / tau).xi(gam)
        elif form == "exp":
            ref = 1.0 - exponential(tau).xi(gam)
        else:
            ref = 1.0 - exponential(tau / v).xi(gam)
        np.testing.assert_allclose(got, ref, rtol=1e-12, atol=1e-15)
        assert w(-5.0, v) == 1.0  # Gamma clamped at 0: xi(0) = 0


def test_qp_law_takes_the_edsm_parameters_without_restating_them() -> None:
    edsm = [p for p in inspect.signature(EDSMGuidance.__init__).parameters
            if p not in ("self", "radii")]
    qp = law_parameters("pn+edsm+qp")
    assert set(edsm) - {"variant"} <= set(qp)
    assert {"gamma", "slack_weight", "polygon"} <= set(qp)
    law = QPGuidance([10.0, 12.0], "cbf", N=3.0, alpha=[1.0, 2.0], gamma=0.5, polygon=8)
    assert (law.N, law.alpha, law.gamma, law.polygon, law.rows) == (3.0, (1.0, 2.0), 0.5, 8,
                                                                   "cbf")
    with pytest.raises(TypeError):
        QPGuidance([10.0], bogus=1.0)


def test_laws_and_runs_reproduce_the_golden_outputs() -> None:
    # made by the code before the one-kernel change (tests/support/guidance_golden.py): the closed
    # forms and the runs to the last bit, the QP laws to their solver's round-off
    want = np.load(GOLDEN)
    got = compute()
    assert set(got) == set(want.files)
    for key, value in got.items():
        if "qp" in key:
            np.testing.assert_allclose(value, want[key], rtol=1e-9, atol=1e-9, err_msg=key)
        else:
            np.testing.assert_array_equal(value, want[key], err_msg=key)
