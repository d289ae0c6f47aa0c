r"""The tracking margin ``α`` of a flown multirotor, derived from what the loop knows (MATH §4.1).

A method that keeps the expanded barrier :math:`h = k (d - \bar R - \alpha) + \dot d \ge 0`
(:math:`\bar R = R + r`, obstacle plus vehicle radius) on the *ideal* model ``v̇ = a`` keeps the
true distance ``d >= R̄`` on the flown vehicle when ``α`` covers three errors, added up:

* **lag** — the flown acceleration follows the command through a first-order lag of time
  constant :math:`\tau_e = \tau + (L + \tfrac12)\,\Delta t` (``τ`` identified on the vehicle by
  :func:`~edsm_qp.sim.acceleration_lag`, ``L`` periods of latency and half a period of
  zero-order hold; **our choice**: the delays are counted as extra lag, which has the same
  velocity deficit for a step).  The worst case: the vehicle meets ``h = 0`` approaching at the
  speed bound ``V`` (so ``d - R̄ - α = V / k``) and the method brakes along the barrier,
  commanding :math:`a_n = -k \dot d`.  The closed loop
  :math:`\tau \dddot d + \ddot d + k \dot d = 0` overshoots the margin surface when
  :math:`4 k \tau_e > 1`, by

  .. math::

     \alpha_\text{lag} = V \sqrt{\tau_e / k}\;
         \exp\!\Big(-\frac{\pi - \arctan q}{q}\Big), \qquad q = \sqrt{4 k \tau_e - 1},

  and not at all when :math:`4 k \tau_e \le 1`.  A rate limit ``J`` [m/s³] on the command
  spreads the braking step ``k V`` over ``k V / J`` seconds: half of that is added to
  :math:`\tau_e`.
* **noise** — the method sees :math:`\hat p = p + n_p`, :math:`\hat v = v + n_v` (Gaussian, per
  axis ``σ_p``, ``σ_v``): the barrier it holds at zero differs from the true one by at most
  :math:`k |n_p| + |n_v|`, i.e. :math:`\alpha_\text{noise} = z (\sigma_p + \sigma_v / k)` with
  ``z`` standard deviations (3 by default; the normal component of an isotropic Gaussian has
  the per-axis ``σ``).
* **wind** — rotor drag turns a gust ``w`` into an acceleration :math:`c\,w` (``c`` the drag
  rate of the vehicle, :func:`drag_rate`) that the method does not model.  **Our choice** (an
  assumption the seeded study checks, not a bound): the method reacts to it after
  :math:`\tau_e + 1/k` (the lag, then the barrier's time constant), so the velocity error is
  :math:`c\,w\,(\tau_e + 1/k)` and :math:`\alpha_\text{wind} = c\,w\,(\tau_e + 1/k) / k`.

Why a velocity error ``δ`` costs ``δ / k`` of distance: if the true :math:`h \ge -\delta` then
:math:`g = d - \bar R - \alpha + \delta/k` obeys :math:`\dot g \ge -k g`, so ``g`` cannot cross
zero: :math:`d \ge \bar R + \alpha - \delta / k`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from .._validate import nonnegative, positive
from ..errors import InputError

__all__ = ["Margin", "drag_rate", "lag_overshoot", "margin"]


@dataclass(frozen=True)
class Margin:
    """The tracking margin and its parts [m] (see the module docstring).

    Attributes
    ----------
    lag, noise, wind
        The three parts [m].
    effective_lag
        :math:`\\tau_e` [s] used by the lag part.
    """

    lag: float
    noise: float
    wind: float
    effective_lag: float

    @property
    def total(self) -> float:
        """``α = lag + noise + wind`` [m]."""
        return self.lag + self.noise + self.wind


def lag_overshoot(k: float, tau: float) -> float:
    r"""Overshoot per unit approach speed, :math:`\alpha_\text{lag} / V` [s] (module docstring).

    The minimum of ``d - R̄ - α`` of :math:`\tau \dddot d + \ddot d + k \dot d = 0` from
    ``d - R̄ - α = V / k``, :math:`\dot d = -V`, :math:`\ddot d = 0`, divided by ``-V``; 0 when
    the loop is not oscillatory (:math:`4 k \tau \le 1`).

    Raises
    ------
    InputError
        For ``k <= 0`` or ``tau < 0``.
    """
    k = positive(k, "k", " [1/s]")
    tau = nonnegative(tau, "tau", " [s]")
    disc = 4.0 * k * tau - 1.0
    if disc <= 0.0:
        return 0.0
    q = math.sqrt(disc)
    return math.sqrt(tau / k) * math.exp(-(math.pi - math.atan(q)) / q)


def margin(
    k: float,
    speed: float,
    lag: float,
    dt: float,
    *,
    latency: int = 0,
    sigma_p: float = 0.0,
    sigma_v: float = 0.0,
    z: float = 3.0,
    drag: float = 0.0,
    wind: float = 0.0,
    rate_limit: float | None = None,
) -> Margin:
    r"""The derived tracking margin ``α`` [m] (its ``total``) and its parts.

    Parameters
    ----------
    k
        Barrier rate of the expanded obstacles [1/s].
    speed
        Bound ``V`` on the approach speed to an obstacle (own speed plus the obstacle's) [m/s].
    lag
        Identified acceleration lag ``τ`` of the vehicle [s] (:func:`acceleration_lag`).
    dt
        Control period [s].
    latency
        ``L``: control periods between measurement and command [count].
    sigma_p, sigma_v
        Standard deviation of the measurement noise per axis [m], [m/s].
    z
        Standard deviations the noise part covers [-].
    drag
        Drag rate ``c`` of the vehicle [1/s] (:func:`drag_rate`).
    wind
        Largest wind (gust) speed [m/s].
    rate_limit
        ``J``: bound enforced on the command's rate [m/s³]; ``None`` for none.

    Returns
    -------
    Margin

    Raises
    ------
    InputError
        Non-positive ``k`` or ``dt``, a negative ``speed``, ``lag``, ``sigma_p``, ``sigma_v``,
        ``z``, ``drag`` or ``wind``, a ``latency`` that is not an integer >= 0, a
        non-positive ``rate_limit``.
    """
    k = positive(k, "k", " [1/s]")
    dt = positive(dt, "dt", " [s]")
    speed = nonnegative(speed, "speed", " [m/s]")
    lag = nonnegative(lag, "lag", " [s]")
    if isinstance(latency, bool) or not isinstance(latency, int) or latency < 0:
        raise InputError(f"latency must be an integer >= 0 [periods], got {latency!r}")
    sigma_p = nonnegative(sigma_p, "sigma_p", " [m]")
    sigma_v = nonnegative(sigma_v, "sigma_v", " [m/s]")
    z = nonnegative(z, "z", " [-]")
    drag = nonnegative(drag, "drag", " [1/s]")
    wind = nonnegative(wind, "wind", " [m/s]")
    tau_e = lag + (latency + 0.5) * dt
    if rate_limit is not None:
        J = positive(rate_limit, "rate_limit", " [m/s^3]")
        tau_e += 0.5 * k * speed / J
    return Margin(
        lag=speed * lag_overshoot(k, tau_e),
        noise=z * (sigma_p + sigma_v / k),
        wind=drag * wind * (tau_e + 1.0 / k) / k,
        effective_lag=tau_e,
    )


def drag_rate(params: dict[str, Any]) -> float:
    r"""Rotor-drag rate ``c`` [1/s] of a rotorpy parameter set at hover.

    rotorpy's rotor drag is :math:`-k_d\,\omega_i\,v_\text{air}` per rotor (in the rotor
    plane), so at hover speed :math:`\omega_h = \sqrt{m g / (n k_\eta)}` the vehicle feels
    :math:`c = n k_d \omega_h / m` per m/s of airspeed; parasitic frame drag is quadratic and
    left out (zero for rotorpy's Crazyflie).

    Raises
    ------
    InputError
        When a needed key is missing or not positive.
    """
    try:
        m, n, k_eta, k_d = (float(params[key]) for key in ("mass", "num_rotors", "k_eta", "k_d"))
    except (KeyError, TypeError, ValueError):
        raise InputError("vehicle parameters need mass, num_rotors, k_eta and k_d") from None
    for name, val in (("mass", m), ("num_rotors", n), ("k_eta", k_eta)):
        positive(val, name)
    k_d = nonnegative(k_d, "k_d")
    omega = math.sqrt(m * 9.81 / (n * k_eta))
    return n * k_d * omega / m
