"""Closed loops on simulated vehicles (the ``sim`` extra: ``pip install "edsm_qp[sim]"``).

* :func:`fly` — an avoidance method (EDSM, a :class:`~edsm_qp.SafetyFilter`, ...) as the outer
  loop of a rotorpy multirotor tracked by rotorpy's SE(3) geometric controller;
* :func:`acceleration_lag` — the effective lag of that tracking (for safety margins);
* :func:`fly_fixedwing` — a UAV guidance law (:mod:`edsm_qp.guidance`) as the 100 Hz guidance
  layer of a JSBSim fixed-wing aircraft flown by our autopilot (:mod:`edsm_qp.sim.autopilot`);
* :func:`fixedwing_lag` — the lag of the achieved normal acceleration behind the command;
* :func:`margin` — the tracking margin ``α`` derived from the lag, the control period, the
  latency, the noise and the wind (MATH §4.1);
* :func:`make_wind` — rotorpy's wind models (constant, sinusoid, Dryden) from a specification,
  the gusts seeded;
* :class:`IntegralPD` — the PD attractor with a clamped, conditionally integrated integral of
  the position error (removes the steady-wind bias; :mod:`edsm_qp.sim.nominal`).

Importing this package imports neither rotorpy nor jsbsim; the functions do, and raise an
:class:`ImportError` naming the extra when it is missing.
"""

from __future__ import annotations

from .autopilot import STATED_LAG, AircraftState, Autopilot, AutopilotGains
from .disturbances import WIND_MODELS, make_wind
from .fixedwing import (
    AIRCRAFT,
    Airframe,
    FixedWingFlight,
    KinematicTarget,
    MovingSphere,
    TrimError,
    airframe,
    fixedwing_lag,
    fly_fixedwing,
    jsbsim_available,
    trim,
)
from .margin import Margin, drag_rate, margin
from .nominal import IntegralPD, integral_gain_bound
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
    "AIRCRAFT",
    "AircraftState",
    "Airframe",
    "Autopilot",
    "AutopilotGains",
    "FixedWingFlight",
    "Flight",
    "IntegralPD",
    "KinematicTarget",
    "Margin",
    "MovingSphere",
    "STATED_LAG",
    "TrimError",
    "VEHICLES",
    "VEHICLE_DRAG",
    "VEHICLE_LAG",
    "WIND_MODELS",
    "acceleration_lag",
    "airframe",
    "drag_rate",
    "fixedwing_lag",
    "fly",
    "fly_fixedwing",
    "integral_gain_bound",
    "jsbsim_available",
    "make_wind",
    "margin",
    "rotorpy_available",
    "trim",
    "vehicle_params",
]
