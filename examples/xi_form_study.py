"""
Which scale factor makes tau behave as Fig. 9 says?
===================================================

No figure, a table; not run by the documentation build (2-3 minutes): the numbers below are the
committed ones, ``python docs/make_figures.py xi_form`` reprints them.

*Scenario family:* ``tau-sweep`` and nine variants of it.

.. literalinclude:: /img/examples/xi_form_study.txt
   :language: text

The paper's Eq. (33) (the UAV law's scale factor) is lost; only "sensitivity tau, usually best
in 0.1-3" and "best near 1.8-2.2: less energy and shorter interception" survive.  This script
runs tau = 0.1 ... 3 for each form of ``xi`` offered by :class:`edsm_qp.guidance.EDSMGuidance`
(``xi_form``) on the ``tau-sweep`` scenario and nine variants of it (obstacle offset, slope k,
expansion alpha, obstacle distance, UAV speed), and prints per variant the tau of least effort
``int a^2 dt``, how much worse both ends of the range are, and the tau of the shortest
interception.  It is the measurement behind the default ``xi_form="power"`` (**our choice**).

Run: ``python examples/xi_form_study.py`` (about 2-3 minutes on one core).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from edsm_qp.guidance import XI_FORMS, load_scenario, simulate

TAUS = (0.1, 0.2, 0.4, 0.6, 0.8, 1.0, 1.2, 1.4, 1.8, 2.2, 3.0)
VARIANTS: tuple[dict[str, float], ...] = (
    {}, {"offset": 0.5}, {"offset": 8.0}, {"k": 1.0}, {"k": 0.25}, {"alpha": 0.0},
    {"alpha": 15.0}, {"distance": 200.0}, {"speed": 20.0}, {"speed": 45.0},
)


def variant(offset: float = 3.0, k: float = 0.5, alpha: float = 5.0, speed: float = 30.0,
            distance: float = 300.0):
    """The ``tau-sweep`` scenario with one setting changed (obstacle at ``(distance, offset)``)."""
    base = load_scenario("tau-sweep")
    ob = replace(base.obstacles[0], position=(distance, offset))
    sc = replace(base, obstacles=(ob,), uav=replace(base.uav, speed=speed))
    return sc.with_guidance(k=k, alpha=alpha)


def main(forms: tuple[str, ...] = XI_FORMS, variants=VARIANTS, taus=TAUS) -> list[dict]:
    """Print one line per form x variant; return the rows."""
    rows = []
    print(f"tau = {', '.join(f'{t:g}' for t in taus)}; tau [s/m] for xi_form='exp', else [-]")
    for form in forms:
        for v in variants:
            sc = variant(**v)
            ms = [simulate(sc, "pn+edsm", tau=t, xi_form=form).metrics for t in taus]
            e = np.array([m.effort for m in ms])
            t_int = np.array([m.intercept_time if m.intercepted else np.inf for m in ms])
            i, j = int(np.argmin(e)), int(np.argmin(t_int))
            row = {"form": form, "variant": v or "as shipped", "tau_least_effort": taus[i],
                   "effort": e[i], "first_end_ratio": e[0] / e[i], "last_end_ratio": e[-1] / e[i],
                   "tau_shortest_interception": taus[j],
                   "collisions": sum(m.collided for m in ms)}
            rows.append(row)
            print(f"{form:9s} {str(row['variant']):18s} least effort at tau = {taus[i]:<4g} "
                  f"({e[i]:6.1f} m^2/s^3; ends x{row['first_end_ratio']:5.1f}, "
                  f"x{row['last_end_ratio']:5.1f}), shortest interception at tau = "
                  f"{taus[j]:<4g} collisions {row['collisions']}", flush=True)
    return rows


if __name__ == "__main__":
    main()
