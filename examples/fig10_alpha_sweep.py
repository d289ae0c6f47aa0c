"""
Fig. 10: fixed tau, varying expansion alpha
===========================================

The parameter sweep of Zhang, Wang & Yu (2022), Fig. 10: one static obstacle, a static target,
the sensitivity tau fixed and the expansion alpha varied.

*Scenario family:* ``alpha-sweep`` (UAV parameter sweep).

Runs the ``alpha-sweep`` scenario (one static obstacle, static target; our design values) for
every alpha of its ``[sweep]`` table (tau fixed; scale factor ``xi = 1 - (1 + Gamma)^(-tau)``,
**our choice**, see ``edsm_qp/guidance/laws.py``) and plots (a) the trajectories, (b) the
obstacle clearance, (c) the overload histories and (d) the minimum clearance and the peak
overload against alpha: alpha raises the minimum distance and barely changes the overload (the
paper's Fig. 10).  Writes ``examples/output/fig10_alpha_sweep.png``.

Run: ``python examples/fig10_alpha_sweep.py``
"""

from __future__ import annotations

import numpy as np
from _plotting import XI_NOTE, pyplot, save, sweep_axes, twin_legend

from edsm_qp.guidance import G0, load_scenario, run_sweep


def main() -> None:
    """Write the figure and print one line per alpha."""
    plt = pyplot()
    sc = load_scenario("alpha-sweep")
    out = run_sweep(sc)
    ob = sc.obstacles[0]
    fig, ax = sweep_axes(plt)
    cmap = plt.get_cmap("plasma")
    for j, (alpha, r) in enumerate(out):
        col = cmap(j / max(1, len(out) - 1))
        lab = f"alpha = {alpha:g} m"
        ax[0].plot(r.uav[:, 0], r.uav[:, 1], color=col, label=lab)
        ax[1].plot(r.t, r.obstacle_distance[:, 0] - ob.radius, color=col, label=lab)
        ax[2].plot(r.t, r.accel / G0, color=col, label=lab)
        absint = float(np.sum(np.abs(r.accel[:-1]) * np.diff(r.t)))
        print(f"alpha = {alpha:4g} m: min clearance {r.metrics.min_clearance[0]:5.1f} m, "
              f"peak {r.metrics.peak_overload_g:4.2f} g, int |a| dt {absint:5.1f} m/s, "
              f"effort {r.metrics.effort:5.1f} m^2/s^3, "
              f"intercept {r.metrics.intercept_time:.3f} s")
    ax[0].add_patch(plt.Circle(ob.position, ob.radius, color="orange", alpha=0.5))
    ax[0].plot(*sc.target.position, "r*", ms=12)
    ax[0].set_xlim(ob.position[0] - 200, ob.position[0] + 150)
    ax[0].set_ylim(ob.position[1] - 90, ob.position[1] + 40)
    ax[0].set_xlabel("x [m]")
    ax[0].set_ylabel("y [m]")
    ax[0].set_title(f"(a) trajectories, tau = {sc.guidance['tau']:g} [-]")
    ax[0].set_aspect("equal")
    ax[0].legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    ax[1].set_ylim(0, 120)
    ax[1].set_xlabel("t [s]")
    ax[1].set_ylabel("clearance d - R [m]")
    ax[1].set_title("(b) larger alpha, larger minimum distance")
    ax[2].set_xlabel("t [s]")
    ax[2].set_ylabel("overload [g]")
    ax[2].set_title("(c) overload")
    alphas = [a for a, _ in out]
    ax[3].plot(alphas, [r.metrics.min_clearance[0] for _, r in out], "o-", color="C0",
               label="min clearance d - R [m]")
    ax[3].set_xlabel("alpha [m]")
    ax[3].set_ylabel("min clearance [m]", color="C0")
    ax[3].set_ylim(0, None)
    tw = ax[3].twinx()
    tw.plot(alphas, [r.metrics.peak_overload_g for _, r in out], "s--", color="C3",
            label="peak overload [g]")
    tw.set_ylim(0, sc.guidance["n_max"])
    tw.set_ylabel("peak overload [g] (axis up to the cap)", color="C3")
    twin_legend(ax[3], tw, loc="lower right")
    ax[3].set_title("(d) alpha moves the clearance, not the overload")
    save(fig, "fig10_alpha_sweep.png", dpi=120, tight=False, layout=True,
         title=f"Fig. 10: fixed tau, varying alpha; {XI_NOTE}")


if __name__ == "__main__":
    main()
