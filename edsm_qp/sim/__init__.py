"""Closed loops on simulated vehicles (the ``sim`` extra: ``pip install "edsm_qp[sim]"``).

* :func:`fly` — an avoidance method (EDSM, a :class:`~edsm_qp.SafetyFilter`, ...) as the outer
  loop of a rotorpy multirotor tracked by rotorpy's SE(3) geometric controller;
* :func:`acceleration_lag` — the effective lag of that tracking (for safety margins);
* :func:`fly_fixedwing` — a UAV guidance law (:mod:`edsm_qp.guidance`) as the 100 Hz guidance
  layer of a JSBSim fixed-wing aircraft flown by our autopilot (:mod:`edsm_qp.sim.autopilot`);
* :func:`fixedwing_lag` — the lag of the achieved normal acceleration behind the command.

Importing this package imports neither rotorpy nor jsbsim; the functions do, and raise an
:class:`ImportError` naming the extra when it is missing.
"""

from __future__ import annotations

from .autopilot import STATED_LAG, AircraftState, Autopilot, AutopilotGains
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
from .rotorpy_loop import VEHICLES, Flight, acceleration_lag, fly, rotorpy_available, vehicle_params

__all__ = [
    "AIRCRAFT",
    "STATED_LAG",
    "AircraftState",
    "Airframe",
    "Autopilot",
    "AutopilotGains",
    "FixedWingFlight",
    "Flight",
    "KinematicTarget",
    "MovingSphere",
    "TrimError",
    "VEHICLES",
    "acceleration_lag",
    "airframe",
    "fixedwing_lag",
    "fly",
    "fly_fixedwing",
    "jsbsim_available",
    "rotorpy_available",
    "trim",
    "vehicle_params",
]
