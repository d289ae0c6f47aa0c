r"""Wind for :func:`~edsm_qp.sim.fly`: rotorpy's own models, built from a plain specification.

``make_wind(spec, dt, seed)`` returns a rotorpy wind profile (``.update(t, p) -> (3,)`` [m/s],
world frame) for ``spec["model"]``:

* ``"constant"`` — :class:`rotorpy.wind.default_winds.ConstantWind`, ``mean`` (3) [m/s];
* ``"sinusoid"`` — :class:`rotorpy.wind.default_winds.SinusoidWind`, ``amplitude`` (3) [m/s],
  ``frequency`` (3) [Hz], ``phase`` (3) [s], plus the constant ``mean``;
* ``"dryden"`` — rotorpy's Dryden gust (``rotorpy.wind.dryden_utils.DrydenWind``, the model
  behind ``DrydenGust``): ``mean`` (3) and turbulence intensity ``sigma`` (3) [m/s],
  ``altitude`` [m] (sets the length scales), stepped once per call by ``dt``.

**Seeding (our choice).** rotorpy's Dryden filter draws from numpy's *global* random state.
:class:`SeededDryden` runs rotorpy's own classes from a private copy of their module whose
``np.random`` is a ``RandomState`` seeded from ``seed``: the same seed flies the same gusts and
numpy's global random state is never touched.  (rotorpy's ``Multirotor.step`` itself draws
its motor noise, zero for both vehicles, from the global state.)

rotorpy 3.0's ``dryden_utils`` imports ``torch`` at module level for its batched classes
only; without torch the numpy classes are loaded with a stand-in ``torch`` module that is
removed again at once (:func:`_dryden_module`).
"""

from __future__ import annotations

import importlib
import importlib.util
import sys
import types
from collections.abc import Mapping
from functools import cache
from typing import Any

import numpy as np

from ..errors import InputError

__all__ = ["WIND_MODELS", "SeededDryden", "check_wind", "dryden_std", "make_wind",
           "wind_speed_bound"]

#: Wind models by name, with the keys each takes (besides ``model``).
WIND_MODELS: dict[str, tuple[str, ...]] = {
    "none": (),
    "constant": ("mean",),
    "sinusoid": ("mean", "amplitude", "frequency", "phase"),
    "dryden": ("mean", "sigma", "altitude"),
}

_HINT = 'wind needs rotorpy: pip install "edsm_qp[sim]"'


def _vec3(spec: Mapping[str, Any], key: str, *, nonneg: bool = False) -> np.ndarray:
    v = spec.get(key, [0.0, 0.0, 0.0])
    try:
        arr = np.asarray(v, dtype=float)
    except (TypeError, ValueError):
        arr = np.zeros(0)
    if arr.shape != (3,) or not np.all(np.isfinite(arr)) or (nonneg and np.any(arr < 0)):
        want = "3 finite numbers >= 0" if nonneg else "3 finite numbers"
        raise InputError(f"wind.{key} must be a list of {want}, got {v!r}")
    return arr


def check_wind(spec: Mapping[str, Any]) -> dict[str, Any]:
    """A validated copy of a wind specification (no rotorpy needed).

    Raises
    ------
    InputError
        Unknown ``model`` or key, or a bad value (naming the key and the value).
    """
    if not isinstance(spec, Mapping):
        raise InputError(f"wind must be a table, got {spec!r}")
    model = spec.get("model", "none")
    if model not in WIND_MODELS:
        raise InputError(f"wind.model must be one of {', '.join(WIND_MODELS)}, got {model!r}")
    allowed = ("model", *WIND_MODELS[model])
    for key in spec:
        if key not in allowed:
            raise InputError(f"unknown key {key!r} in wind (model {model!r}); allowed: "
                             f"{', '.join(allowed)}")
    out: dict[str, Any] = {"model": model}
    for key in WIND_MODELS[model]:
        if key == "altitude":
            a = spec.get("altitude", 2.0)
            if isinstance(a, bool) or not isinstance(a, (int, float)) or not np.isfinite(a) \
                    or a <= 0:
                raise InputError(f"wind.altitude must be a finite number > 0 [m], got {a!r}")
            out[key] = float(a)
        else:
            out[key] = _vec3(spec, key, nonneg=key in ("sigma", "amplitude", "frequency"))
            out[key] = out[key].tolist()
    return out


def dryden_std(sigma: Any, altitude: float, dt: float, duration: float) -> np.ndarray:
    r"""Standard deviation [m/s] of rotorpy's Dryden gust per axis after ``duration`` [s].

    rotorpy's ``GustModelBase`` is a second-order filter (airspeed 1 m/s, length scales from
    ``altitude``; discretised by the bilinear transform at the call step ``dt``) driven by
    uniform noise on ``[-1, 1]`` (variance 1/3) from a zero state.  Its output after ``n``
    steps has variance :math:`	frac13 \sum_{i<n} g_i^2` with ``g`` the filter's impulse
    response, computed here from rotorpy's own coefficients.  The length scales are tens of
    metres, so over a flight of seconds the gust is far below ``sigma`` (rotorpy's
    "turbulence intensity"): about 1 % of it after 10 s at ``dt = 0.01``.
    """
    mod = _dryden_copy()
    sig = np.broadcast_to(np.asarray(sigma, dtype=float), (3,))
    w = mod.DrydenWind(0.0, 0.0, 0.0, 1.0, 1.0, 1.0, float(altitude))
    n = max(int(round(duration / dt)), 1)
    out = np.empty(3)
    for i, g in enumerate((w.wx_gust, w.wy_gust, w.wz_gust)):
        c1 = 1.0 + 2 * g.delta / dt + 4 * g.gamma / dt / dt
        c2 = 2.0 - 8 * g.gamma / dt / dt
        c3 = 1.0 - 2 * g.delta / dt + 4 * g.gamma / dt / dt
        c4, c5, c6 = g.alpha + 2 * g.beta / dt, 2 * g.alpha, g.alpha - 2 * g.beta / dt
        u = np.zeros(n)
        u[0] = 1.0
        y = np.zeros(n + 2)
        for k in range(n):
            um1 = u[k - 1] if k >= 1 else 0.0
            um2 = u[k - 2] if k >= 2 else 0.0
            y[k + 2] = (c4 * u[k] + c5 * um1 + c6 * um2 - c2 * y[k + 1] - c3 * y[k]) / c1
        out[i] = sig[i] * float(np.sqrt(np.sum(y[2:] ** 2) / 3.0))
    return out


def wind_speed_bound(spec: Mapping[str, Any], z: float = 3.0, *, dt: float = 0.01,
                     duration: float = 10.0) -> float:
    """A bound on the wind speed [m/s] over a flight of ``duration`` [s] stepped by ``dt`` [s].

    ``|mean| + |amplitude|`` (sinusoid) or ``|mean| + z |std|`` (Dryden, :func:`dryden_std`,
    needs rotorpy).
    """
    s = check_wind(spec)
    out = float(np.linalg.norm(s.get("mean", np.zeros(3))))
    if s["model"] == "sinusoid":
        out += float(np.linalg.norm(s["amplitude"]))
    if s["model"] == "dryden":
        out += z * float(np.linalg.norm(dryden_std(s["sigma"], s["altitude"], dt, duration)))
    return out


def _dryden_module(random: Any = None) -> Any:
    """A private copy of ``rotorpy.wind.dryden_utils`` whose ``np.random`` is ``random``.

    rotorpy's gust filter draws ``np.random.uniform`` from the module's global ``np``; each
    copy gets a numpy stand-in whose ``random`` is the flight's own ``RandomState``, so the
    gusts are seeded and numpy's global random state is never touched.  rotorpy 3.0 imports
    ``torch`` at the top of that module for its batched classes only: without torch a stand-in
    module is put in ``sys.modules`` while the copy loads and removed at once.
    """
    spec = importlib.util.find_spec("rotorpy.wind.dryden_utils")
    if spec is None or spec.loader is None:
        raise ImportError(_HINT)
    stub = None
    if "torch" not in sys.modules and importlib.util.find_spec("torch") is None:
        stub = types.ModuleType("torch")
        sys.modules["torch"] = stub
    try:
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
    finally:
        if stub is not None and sys.modules.get("torch") is stub:
            del sys.modules["torch"]
    if random is not None:
        setattr(mod, "np", _NumpyWith(random))  # noqa: B010 -- the module's global
    return mod


@cache
def _dryden_copy() -> Any:
    return _dryden_module()


class _NumpyWith:
    """numpy, with ``random`` replaced (for one private copy of rotorpy's gust module)."""

    def __init__(self, random: Any) -> None:
        self.random = random

    def __getattr__(self, name: str) -> Any:
        return getattr(np, name)


class SeededDryden:
    """rotorpy's Dryden gust, stepped by ``dt`` per call as rotorpy's ``DrydenGust`` does, with
    its own seeded random state (see the module docstring).

    Parameters
    ----------
    mean, sigma
        Mean wind and rotorpy's turbulence intensity per axis [m/s], ``(3,)``.
    altitude
        Sets rotorpy's length scales [m].
    dt
        Time between calls [s].
    seed
        Seed of its ``numpy.random.RandomState``.
    """

    def __init__(self, mean: np.ndarray, sigma: np.ndarray, altitude: float, dt: float,
                 seed: int) -> None:
        mod = _dryden_module(np.random.RandomState(seed))
        self.dt = dt
        self.wind = mod.DrydenWind(*mean, *sigma, altitude)

    def update(self, t: float, position: np.ndarray) -> np.ndarray:
        return np.asarray(self.wind.getWind(self.dt), dtype=float)


class _Shifted:
    def __init__(self, profile: Any, mean: np.ndarray) -> None:
        self.profile, self.mean = profile, mean

    def update(self, t: float, position: np.ndarray) -> np.ndarray:
        return self.mean + np.asarray(self.profile.update(t, position), dtype=float)


def make_wind(spec: Mapping[str, Any] | None, dt: float, seed: int = 0) -> Any:
    """A rotorpy wind profile for ``spec`` (module docstring), or ``None`` for no wind.

    Parameters
    ----------
    spec
        ``{"model": ..., ...}``; ``None`` or model ``"none"``: no wind.
    dt
        Time between calls [s] (the Dryden filter's step).
    seed
        Seed of the gusts (Dryden).

    Raises
    ------
    InputError
        For a bad specification.
    ImportError
        When rotorpy is not installed.
    """
    if spec is None:
        return None
    s = check_wind(spec)
    model = s["model"]
    if model == "none":
        return None
    try:
        from rotorpy.wind.default_winds import ConstantWind, SinusoidWind
    except ImportError:
        raise ImportError(_HINT) from None
    mean = np.asarray(s["mean"], dtype=float)
    if model == "constant":
        return ConstantWind(*mean)
    if model == "sinusoid":
        sine = SinusoidWind(np.asarray(s["amplitude"]), np.asarray(s["frequency"]),
                            np.asarray(s["phase"]))
        return _Shifted(sine, mean)
    return SeededDryden(mean, np.asarray(s["sigma"]), s["altitude"], dt, int(seed))
