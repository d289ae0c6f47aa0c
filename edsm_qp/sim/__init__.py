"""Closed loops on simulated vehicles (the ``sim`` extra: ``pip install "edsm_qp[sim]"``).

* :func:`fly` — an avoidance method (EDSM, a :class:`~edsm_qp.SafetyFilter`, ...) as the outer
  loop of a rotorpy multirotor tracked by rotorpy's SE(3) geometric controller;
* :func:`acceleration_lag` — the effective lag of that tracking (for safety margins);
* :func:`margin` — the tracking margin ``α`` derived from the lag, the control period, the
  latency, the noise and the wind (MATH §4.1);
* :func:`make_wind` — rotorpy's wind models (constant, sinusoid, Dryden) from a specification,
  the gusts seeded.

Importing this package does not import rotorpy; the functions do, and raise an
:class:`ImportError` naming the extra when it is missing.
"""

from __future__ import annotations

from .disturbances import WIND_MODELS, make_wind
from .margin import Margin, drag_rate, margin
from .rotorpy_loop import (
    VEHICLE_DRAG,
    VEHICLE_LAG,
    VEHICLES,
    Flight,
    acceleration_lag,
    fly,
    rotorpy_available,
    vehicle_params,
)

__all__ = [
    "Flight",
    "Margin",
    "VEHICLES",
    "VEHICLE_DRAG",
    "VEHICLE_LAG",
    "WIND_MODELS",
    "acceleration_lag",
    "drag_rate",
    "fly",
    "make_wind",
    "margin",
    "rotorpy_available",
    "vehicle_params",
]
