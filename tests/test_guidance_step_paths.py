"""The UAV loop's step: the snapshot fast paths of :mod:`edsm_qp.guidance.motion` held
bit-identical to the validating reference (:meth:`Motion.reference_snapshot`, the public
:class:`Snapshot` constructor), the trusted constructor equal to the public one, the closed loop
unchanged, and bad input to the public surface still raising the same errors."""

from __future__ import annotations

import math
import zlib
from dataclasses import replace
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import edsm_qp.guidance.simulation as gsim
from edsm_qp.errors import InputError, NonFiniteError, ShapeError
from edsm_qp.guidance import Snapshot, load_scenario, make_law, simulate
from edsm_qp.guidance.motion import (
    PATHS,
    PlanarMotion,
    SpatialMotion,
    motion_for,
    trusted_snapshot,
)

#: the seed base of this file (distinct from the other tests' seeds)
SEED = zlib.crc32(b"uavstep")

#: the motion class of each path
CASES = {"planar_snapshot": PlanarMotion, "spatial_snapshot": SpatialMotion}

FIELDS = ("t", "uav_pos", "heading", "speed", "target_pos", "target_vel", "obstacle_pos",
          "obstacle_vel", "obstacle_acc", "flight_path")
ARRAYS = ("uav_pos", "target_pos", "target_vel", "obstacle_pos", "obstacle_vel", "obstacle_acc")


def _scene(rng: np.random.Generator, dim: int) -> tuple[Any, np.ndarray]:
    """A motion with 0-12 obstacles whose speed, turn rate and climb speed are drawn per
    obstacle, and a random state of it (headings far outside [-pi, pi] too)."""
    n = int(rng.integers(0, 13))
    obs = [SimpleNamespace(speed=float(rng.uniform(0.0, 12.0)) * float(rng.integers(0, 2)),
                           turn_rate=float(rng.normal(0.0, 0.3)),
                           vertical_speed=float(rng.normal(0.0, 2.0)),
                           radius=float(rng.uniform(1.0, 20.0))) for _ in range(n)]
    sc = SimpleNamespace(obstacles=obs, uav=SimpleNamespace(speed=float(rng.uniform(5, 40))),
                         target=SimpleNamespace(speed=float(rng.uniform(0.0, 15.0))))
    mo = (SpatialMotion if dim == 3 else PlanarMotion)(sc)  # type: ignore[arg-type]
    S = rng.uniform(-500.0, 500.0, (n + 2, mo.columns))
    S[:, dim:] = rng.uniform(-40.0, 40.0, (n + 2, mo.columns - dim))
    return mo, S


def _same(a: Snapshot, b: Snapshot) -> None:
    """Field by field, bit for bit (``-0.0`` against ``0.0`` too), same types and layout."""
    assert type(a) is type(b) is Snapshot
    assert list(vars(a)) == list(vars(b)) == list(FIELDS)
    for name in FIELDS:
        x, y = getattr(a, name), getattr(b, name)
        assert type(x) is type(y), name
        if isinstance(y, np.ndarray):
            assert x.dtype == y.dtype == np.float64, name
            assert x.shape == y.shape, name
            assert x.flags.c_contiguous, name
            assert x.tobytes() == y.tobytes(), name
        else:
            assert math.copysign(1.0, x) == math.copysign(1.0, y) and x == y, name


def test_every_path_has_a_case() -> None:
    assert set(PATHS) == set(CASES)
    for name, cls in CASES.items():
        assert PATHS[name] is cls.snapshot


@pytest.mark.parametrize("name", sorted(CASES))
def test_snapshot_fast_path_is_bit_identical_to_the_validating_reference(name: str) -> None:
    """1,000 seeded random scenes per dimension: the loop's snapshot equals the reference's,
    and the law's command on both is the same float."""
    cls = CASES[name]
    dim = 3 if cls is SpatialMotion else 2
    rng = np.random.default_rng([SEED, dim])
    for _ in range(1000):
        mo, S = _scene(rng, dim)
        t = float(rng.uniform(0.0, 60.0))
        fast = PATHS[name](mo, t, S)
        ref = mo.reference_snapshot(t, S)
        _same(fast, ref)
        _same(Snapshot(**vars(fast)), ref)  # the public constructor accepts it unchanged
        again = PATHS[name](mo, t, S)  # the memoised products: equal, but fresh arrays
        _same(again, ref)
        for f in ARRAYS:
            assert not np.shares_memory(getattr(again, f), getattr(fast, f)), f
        # fresh arrays each step: a kept snapshot is not overwritten by the next one
        before = [getattr(fast, f).copy() for f in ARRAYS]
        PATHS[name](mo, t + 1.0, S[::-1].copy())
        for f, keep in zip(ARRAYS, before, strict=True):
            assert getattr(fast, f).tobytes() == keep.tobytes(), f
        radii = [o.radius for o in mo.scenario.obstacles]
        if radii:
            a, b = make_law("pn+edsm", radii=radii), make_law("pn+edsm", radii=radii)
            assert np.asarray(a(fast)).tobytes() == np.asarray(b(ref)).tobytes()


@given(dim=st.sampled_from([2, 3]), seed=st.integers(0, 2**31 - 1))
@settings(max_examples=40, deadline=None)
def test_trusted_snapshot_equals_the_public_constructor(dim: int, seed: int) -> None:
    rng = np.random.default_rng([SEED, 7, seed])
    n = int(rng.integers(0, 6))
    kw: dict[str, Any] = {
        "t": float(rng.uniform(0, 9)), "uav_pos": rng.normal(size=dim),
        "heading": float(rng.normal()), "speed": float(rng.uniform(1, 30)),
        "target_pos": rng.normal(size=dim), "target_vel": rng.normal(size=dim),
        "obstacle_pos": rng.normal(size=(n, dim)), "obstacle_vel": rng.normal(size=(n, dim)),
        "obstacle_acc": rng.normal(size=(n, dim))}
    if dim == 3:
        kw["flight_path"] = float(rng.uniform(-1, 1))
    a = trusted_snapshot(**kw)
    b = Snapshot(**kw)
    assert vars(a).keys() == vars(b).keys()
    for name in FIELDS:
        assert np.array_equal(getattr(a, name), getattr(b, name))
    assert repr(a) == repr(b)


@pytest.mark.parametrize("name", ["paper-case1", "paper-case1-3d"])
def test_closed_loop_is_unchanged_by_the_fast_snapshot(name: str,
                                                       monkeypatch: pytest.MonkeyPatch) -> None:
    """A whole flight with the fast snapshot and with the validating reference: the same
    histories bit for bit (the law at 25 Hz instead of 100: a quarter of the steps)."""
    scen = load_scenario(name)
    scen = replace(scen, simulation=replace(scen.simulation, control_rate=25.0))
    fast = simulate(scen, "pn+edsm")
    orig = gsim.motion_for

    def reference_motion(sc: Any) -> Any:
        mo = orig(sc)
        mo.snapshot = mo.reference_snapshot  # type: ignore[method-assign]
        return mo

    monkeypatch.setattr(gsim, "motion_for", reference_motion)
    ref = simulate(scen, "pn+edsm")
    for f in ("t", "uav", "heading", "target", "obstacles", "accel", "range_",
              "obstacle_distance", "flight_path"):
        x, y = np.asarray(getattr(fast, f)), np.asarray(getattr(ref, f))
        assert x.shape == y.shape and x.tobytes() == y.tobytes(), f
    assert fast.notes == ref.notes


def _public(**over: Any) -> Snapshot:
    kw: dict[str, Any] = {"t": 0.0, "uav_pos": [0.0, 0.0], "heading": 0.0, "speed": 20.0,
                          "target_pos": [100.0, 0.0], "target_vel": [0.0, 0.0],
                          "obstacle_pos": [[50.0, 1.0]], "obstacle_vel": [[0.0, 0.0]],
                          "obstacle_acc": [[0.0, 0.0]]}
    kw.update(over)
    return Snapshot(**kw)


@pytest.mark.parametrize(("over", "error", "match"), [
    ({"heading": math.nan}, NonFiniteError, "snapshot heading must be finite"),
    ({"speed": 0.0}, InputError, r"snapshot speed must be > 0 \[m/s\], got 0.0"),
    ({"speed": True}, InputError, "snapshot speed must be a real number"),
    ({"flight_path": math.inf}, NonFiniteError, "snapshot flight_path must be finite"),
    ({"uav_pos": ["a", 0.0]}, InputError, "snapshot uav_pos must be real numbers"),
])
def test_the_public_constructor_still_validates(over: dict[str, Any], error: type,
                                                match: str) -> None:
    with pytest.raises(error, match=match):
        _public(**over)


def test_bad_input_to_the_laws_and_the_command_still_raises() -> None:
    law = make_law("pn+edsm", radii=[5.0])
    with pytest.raises(NonFiniteError, match=r"obstacle_pos\[0\]"):
        law(_public(obstacle_pos=[[math.nan, 0.0]]))
    with pytest.raises(ShapeError, match=r"\(1, 2\)"):
        law(_public(obstacle_pos=[[1.0, 2.0], [3.0, 4.0]]))
    with pytest.raises(ShapeError, match="2 or 3 components"):
        law(_public(uav_pos=[0.0]))
    mo = motion_for(load_scenario("paper-case1-3d"))
    with pytest.raises(ShapeError, match="two normal-acceleration components"):
        mo.command(np.zeros(3))
    with pytest.raises(ShapeError, match="two normal-acceleration components"):
        mo.command(1.0)
    # the fast branch and the general one agree
    a = np.array([1.5, -2.25])
    assert mo.command(a) == mo.command(a.tolist()) == mo.command(a.astype(np.float32)) \
        == (1.5, -2.25)
    assert all(type(x) is float for x in mo.command(a))
