"""Closed loops on simulated vehicles (the ``sim`` extra: ``pip install "edsm_qp[sim]"``).

* :func:`fly` — an avoidance method (EDSM, a :class:`~edsm_qp.SafetyFilter`, ...) as the outer
  loop of a rotorpy multirotor tracked by rotorpy's SE(3) geometric controller;
* :func:`acceleration_lag` — the effective lag of that tracking (for safety margins).

Importing this package does not import rotorpy; the functions do, and raise an
:class:`ImportError` naming the extra when it is missing.
"""

from __future__ import annotations

from .rotorpy_loop import VEHICLES, Flight, acceleration_lag, fly, rotorpy_available, vehicle_params

__all__ = ["Flight", "VEHICLES", "acceleration_lag", "fly", "rotorpy_available", "vehicle_params"]
