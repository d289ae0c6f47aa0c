"""
Fig. 9: fixed alpha, varying sensitivity tau
============================================

The parameter sweep of Zhang, Wang & Yu (2022), Fig. 9: one static obstacle, a static target,
the expansion alpha fixed and the sensitivity tau varied.

*Scenario family:* ``tau-sweep`` (UAV parameter sweep).

Runs the ``tau-sweep`` scenario (one static obstacle, static target; our design values) for
every tau of its ``[sweep]`` table with the default scale factor
``xi = 1 - (1 + Gamma)^(-tau)`` (``Gamma`` in m/s, tau [-]; **our choice** of the paper's lost
Eq. (33), see ``edsm_qp/guidance/laws.py``) and plots (a) the trajectories, (b) the overload
histories, (c) the control effort and the interception time against tau with the optimum
marked, (d) the reaction distance: the obstacle clearance when the UAV first leaves its
initial line of sight by 2 m (smaller tau reacts earlier).  Writes
``examples/output/fig9_tau_sweep.png`` and prints one line per tau.

Run: ``python examples/fig9_tau_sweep.py``
"""

from __future__ import annotations

import numpy as np
from _plotting import XI_NOTE, pyplot, save, sweep_axes, twin_legend

from edsm_qp.guidance import G0, GuidanceResult, load_scenario, run_sweep


def reaction_index(res: GuidanceResult, offset: float = 2.0) -> int:
    """First sample at which the UAV is ``offset`` [m] off its initial line of sight."""
    p0 = res.uav[0]
    los = (res.target[0] - p0) / np.hypot(*(res.target[0] - p0))
    lateral = np.abs((res.uav - p0) @ np.array([-los[1], los[0]]))
    idx = np.flatnonzero(lateral > offset)
    return int(idx[0]) if idx.size else len(res.t) - 1


def main() -> None:
    """Write the figure and print one line per tau."""
    plt = pyplot()
    import matplotlib

    sc = load_scenario("tau-sweep")
    out = run_sweep(sc)
    ob = sc.obstacles[0]
    taus = np.array([t for t, _ in out])
    effort = np.array([r.metrics.effort for _, r in out])
    t_int = np.array([r.metrics.intercept_time for _, r in out])
    react = np.array([r.obstacle_distance[reaction_index(r), 0] - ob.radius for _, r in out])
    best = int(np.argmin(effort))
    print(f"{'tau [-]':>7} {'effort [m^2/s^3]':>16} {'int |a| [m/s]':>13} {'peak [g]':>8} "
          f"{'intercept [s]':>13} {'min clear. [m]':>14} {'reaction clear. [m]':>19}")
    for j, (tau, r) in enumerate(out):
        m = r.metrics
        absint = float(np.sum(np.abs(r.accel[:-1]) * np.diff(r.t)))
        mark = "  <- least effort" if j == best else ""
        print(f"{tau:7.2f} {m.effort:16.1f} {absint:13.1f} {m.peak_overload_g:8.2f} "
              f"{m.intercept_time:13.3f} {m.min_clearance[0]:14.1f} {react[j]:19.1f}{mark}")

    fig, ax = sweep_axes(plt)
    cmap = plt.get_cmap("viridis")
    norm = matplotlib.colors.Normalize(vmin=float(taus.min()), vmax=float(taus.max()))
    for tau, r in out:
        col = cmap(norm(tau))
        ax[0].plot(r.uav[:, 0], r.uav[:, 1], color=col, lw=1.2)
        ax[1].plot(r.t, r.accel / G0, color=col, lw=1.2)
    rb = out[best][1]
    ax[0].plot(rb.uav[:, 0], rb.uav[:, 1], color="k", ls="--", lw=1.0,
               label=f"least effort, tau = {taus[best]:g}")
    ax[0].add_patch(plt.Circle(ob.position, ob.radius, color="orange", alpha=0.5,
                               label="safety circle R"))
    ax[0].add_patch(plt.Circle(ob.position, ob.radius + sc.guidance["alpha"], fill=False,
                               ls=":", color="orange", label="R + alpha"))
    ax[0].plot(*sc.target.position, "r*", ms=12, label="target")
    ax[0].set_xlim(-10, sc.target.position[0] + 20)
    ax[0].set_ylim(-200, 110)
    ax[0].set_aspect("equal")
    ax[0].set_xlabel("x [m]")
    ax[0].set_ylabel("y [m]")
    ax[0].set_title(f"(a) trajectories, alpha = {sc.guidance['alpha']:g} m")
    ax[0].legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.12, 1.0))
    sm = matplotlib.cm.ScalarMappable(norm=norm, cmap=cmap)
    fig.colorbar(sm, ax=ax[0], label="tau [-]", fraction=0.03)
    fig.colorbar(sm, ax=ax[1], label="tau [-]")
    ax[1].set_xlabel("t [s]")
    ax[1].set_ylabel("overload a / g0 [g]")
    ax[1].set_title("(b) overload")

    ax[2].semilogy(taus, effort, "o-", color="C0", label="effort int a^2 dt")
    ax[2].semilogy(taus[best], effort[best], "*", ms=16, color="C3",
                   label=f"optimum tau = {taus[best]:g}")
    ax[2].set_xlabel("tau [-]")
    ax[2].set_ylabel("effort [m^2/s^3] (log)")
    tw = ax[2].twinx()
    tw.plot(taus, t_int, "s--", color="C2", label="interception time")
    tw.set_ylabel("interception time [s]", color="C2")
    ax[2].axvline(taus[best], color="C3", lw=0.8, ls=":")
    twin_legend(ax[2], tw, loc="center right")
    ax[2].set_title("(c) least effort and shortest interception at the same tau")

    ax[3].plot(taus, react, "o-", color="C1")
    ax[3].axvline(taus[best], color="C3", lw=0.8, ls=":")
    ax[3].set_xlabel("tau [-]")
    ax[3].set_ylabel("clearance d - R at reaction [m]")
    ax[3].set_title("(d) smaller tau reacts earlier (2 m off the line of sight)")
    save(fig, "fig9_tau_sweep.png", dpi=110, tight=False, layout=True,
         title=f"Fig. 9: fixed alpha, varying tau; {XI_NOTE}")


if __name__ == "__main__":
    main()
