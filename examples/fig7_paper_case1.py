"""
Fig. 7: UAV guidance among five moving obstacles
================================================

The UAV guidance law of Zhang, Wang & Yu (2022), proportional navigation plus EDSM avoidance,
among five moving obstacles with a steady (constant-velocity) target.

*Scenario family:* ``paper-case1`` (UAV, moving obstacles, constant-velocity target).

Runs the ``paper-case1`` scenario (our design values; the paper's Tables 2-4 are lost) with
pure PN and with PN + EDSM avoidance, and plots (a) the trajectories, (b) the range to the
target, (c) the overload history and (d) the distance to every obstacle against the 10 m
safety radius.  Writes ``examples/output/fig7_paper_case1.png``.

Run: ``python examples/fig7_paper_case1.py``
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from _plotting import pyplot, save

from edsm_qp.guidance import G0, load_scenario, simulate


def plot_case(case: str, out_name: str, title: str) -> Path:
    """Run ``case`` with PN and PN + EDSM and write the four-panel figure; returns the PNG path."""
    plt = pyplot()
    sc = load_scenario(case)
    pn = simulate(sc, "pn")
    ed = simulate(sc, "pn+edsm")
    m = ed.metrics
    print(f"{'law':8s} {'collided':>8} {'min clear. [m]':>14} {'intercept [s]':>13} "
          f"{'miss [m]':>8} {'peak [g]':>8} {'effort [m^2/s^3]':>16}")
    for name, res in (("pn", pn), ("pn+edsm", ed)):
        r = res.metrics
        it = "–" if r.intercept_time is None else f"{r.intercept_time:.2f}"
        print(f"{name:8s} {str(r.collided):>8} {r.min_clearance.min():14.1f} {it:>13} "
              f"{r.miss_distance:8.2f} {r.peak_overload_g:8.2f} {r.effort:16.1f}")
    fig, ax = plt.subplots(2, 2, figsize=(11, 8.5))
    a = ax[0, 0]
    a.plot(pn.uav[:, 0], pn.uav[:, 1], "--", color="0.5", lw=1, label="UAV, PN only")
    a.plot(ed.uav[:, 0], ed.uav[:, 1], "b-", lw=1.8, label="UAV, PN + EDSM")
    a.plot(ed.target[:, 0], ed.target[:, 1], "r-", lw=1.5, label="target")
    for j, o in enumerate(sc.obstacles):
        tr = ed.obstacles[:, j]
        a.plot(tr[:, 0], tr[:, 1], ":", color="k", lw=0.8)
        k = int(np.argmin(ed.obstacle_distance[:, j]))
        a.add_patch(plt.Circle(tuple(tr[k]), o.radius, color="orange", alpha=0.45))
        a.plot(*ed.uav[k], "b.", ms=5)
        a.annotate(f"O{j + 1}", tr[k] + o.radius, fontsize=8)
    a.set_aspect("equal")
    a.set_xlabel("x [m]")
    a.set_ylabel("y [m]")
    a.set_title("(a) trajectories (obstacles drawn at closest approach)")
    a.legend(fontsize=8, loc="upper left")
    b = ax[0, 1]
    b.plot(pn.t, pn.range_, "--", color="0.5", label="PN only")
    b.plot(ed.t, ed.range_, "b-", label="PN + EDSM")
    b.set_xlabel("t [s]")
    b.set_ylabel("range r [m]")
    b.set_title(f"(b) range; intercept at {m.intercept_time:.2f} s")
    b.legend(fontsize=8)
    c = ax[1, 0]
    c.plot(ed.t, ed.accel / G0, "b-", label="PN + EDSM")
    c.plot(pn.t, pn.accel / G0, "--", color="0.5", label="PN only")
    cap = sc.guidance.get("n_max", 2.5)
    c.axhline(cap, color="r", lw=0.8)
    c.axhline(-cap, color="r", lw=0.8)
    c.set_xlabel("t [s]")
    c.set_ylabel("overload a / g0 [g]")
    c.set_title(f"(c) overload; peak {m.peak_overload_g:.2f} g (cap {cap:g} g)")
    c.legend(fontsize=8)
    d = ax[1, 1]
    for j in range(len(sc.obstacles)):
        d.plot(ed.t, ed.obstacle_distance[:, j], label=f"O{j + 1}")
    d.axhline(sc.obstacles[0].radius, color="r", ls="--", lw=1, label="safety radius")
    d.set_ylim(0, 150)
    d.set_xlabel("t [s]")
    d.set_ylabel("distance d_i [m]")
    d.set_title(f"(d) obstacle distances; min clearance {m.min_clearance.min():.1f} m")
    d.legend(fontsize=8, ncol=2)
    return save(fig, out_name, dpi=120, tight=False, layout=True,
                title=title + " (our scenario values; the paper's tables are lost)")


def main() -> None:
    """Print the metrics of both laws and write the figure."""
    plot_case("paper-case1", "fig7_paper_case1.png",
              "Fig. 7: five moving obstacles, constant-velocity target")


if __name__ == "__main__":
    main()
