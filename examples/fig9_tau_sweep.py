"""Fig. 9 of Zhang, Wang & Yu (2022): fixed alpha, varying sensitivity tau.

Runs the ``tau-sweep`` scenario (one static obstacle, static target; our design values) for
every tau of its ``[sweep]`` table and plots (a) the trajectories, (b) the overload histories,
(c) the reaction distance (obstacle clearance when the command first exceeds 0.02 g) and the
control effort against tau.  Writes ``examples/output/fig9_tau_sweep.png``.

Run: ``python examples/fig9_tau_sweep.py``
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from edsm_qp.guidance import G0, load_scenario, run_sweep

OUT = Path(__file__).with_name("output")


def main() -> None:
    """Write the figure and print one line per tau."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sc = load_scenario("tau-sweep")
    out = run_sweep(sc)
    ob = sc.obstacles[0]
    fig, ax = plt.subplots(1, 3, figsize=(15, 4.6))
    cmap = plt.get_cmap("viridis")
    react, effort = [], []
    for j, (tau, r) in enumerate(out):
        col = cmap(j / max(1, len(out) - 1))
        ax[0].plot(r.uav[:, 0], r.uav[:, 1], color=col, label=f"tau = {tau:g}")
        ax[1].plot(r.t, r.accel / G0, color=col, label=f"tau = {tau:g}")
        idx = np.flatnonzero(np.abs(r.accel) > 0.02 * G0)
        k = int(idx[0]) if idx.size else len(r.t) - 1
        react.append(float(r.obstacle_distance[k, 0] - ob.radius))
        effort.append(r.metrics.effort)
        print(f"tau = {tau:4g} s/m: reaction at clearance {react[-1]:6.1f} m, "
              f"min clearance {r.metrics.min_clearance[0]:5.1f} m, peak "
              f"{r.metrics.peak_overload_g:4.2f} g, effort {r.metrics.effort:6.0f} m^2/s^3, "
              f"intercept {r.metrics.intercept_time:.2f} s")
    ax[0].add_patch(plt.Circle(ob.position, ob.radius, color="orange", alpha=0.5))
    ax[0].add_patch(plt.Circle(ob.position, ob.radius + sc.guidance["alpha"], fill=False,
                               ls="--", color="orange"))
    ax[0].plot(*sc.target.position, "r*", ms=12)
    ax[0].set_xlim(ob.position[0] - 200, ob.position[0] + 150)
    ax[0].set_ylim(ob.position[1] - 90, ob.position[1] + 40)
    ax[0].set_xlabel("x [m]")
    ax[0].set_ylabel("y [m]")
    ax[0].set_title(f"(a) trajectories, alpha = {sc.guidance['alpha']:g} m")
    ax[0].legend(fontsize=7, loc="lower left", ncol=2)
    ax[1].set_xlabel("t [s]")
    ax[1].set_ylabel("overload [g]")
    ax[1].set_title("(b) overload")
    taus = [t for t, _ in out]
    ax[2].plot(taus, react, "o-", label="reaction clearance [m]")
    ax[2].set_xlabel("tau [s/m]")
    ax[2].set_ylabel("clearance at reaction [m]")
    tw = ax[2].twinx()
    tw.plot(taus, effort, "s--", color="C3", label="effort")
    tw.set_ylabel("effort [m^2/s^3]", color="C3")
    ax[2].set_title("(c) smaller tau reacts earlier")
    fig.suptitle("Fig. 9: fixed alpha, varying tau (our scenario values)")
    fig.tight_layout()
    OUT.mkdir(parents=True, exist_ok=True)
    path = OUT / "fig9_tau_sweep.png"
    fig.savefig(path, dpi=120)
    plt.close(fig)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
