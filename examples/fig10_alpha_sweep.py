"""Fig. 10 of Zhang, Wang & Yu (2022): fixed tau, varying expansion alpha.

Runs the ``alpha-sweep`` scenario (one static obstacle, static target; our design values) for
every alpha of its ``[sweep]`` table and plots (a) the trajectories, (b) the obstacle
distance and (c) the overload histories.  Writes ``examples/output/fig10_alpha_sweep.png``.

Run: ``python examples/fig10_alpha_sweep.py``
"""

from __future__ import annotations

from pathlib import Path

from edsm_qp.guidance import G0, load_scenario, run_sweep

OUT = Path(__file__).with_name("output")


def main() -> None:
    """Write the figure and print one line per alpha."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sc = load_scenario("alpha-sweep")
    out = run_sweep(sc)
    ob = sc.obstacles[0]
    fig, ax = plt.subplots(1, 3, figsize=(15, 4.6))
    cmap = plt.get_cmap("plasma")
    for j, (alpha, r) in enumerate(out):
        col = cmap(j / max(1, len(out) - 1))
        lab = f"alpha = {alpha:g} m"
        ax[0].plot(r.uav[:, 0], r.uav[:, 1], color=col, label=lab)
        ax[1].plot(r.t, r.obstacle_distance[:, 0] - ob.radius, color=col, label=lab)
        ax[2].plot(r.t, r.accel / G0, color=col, label=lab)
        print(f"alpha = {alpha:4g} m: min clearance {r.metrics.min_clearance[0]:5.1f} m, "
              f"peak {r.metrics.peak_overload_g:4.2f} g, "
              f"intercept {r.metrics.intercept_time:.2f} s")
    ax[0].add_patch(plt.Circle(ob.position, ob.radius, color="orange", alpha=0.5))
    ax[0].plot(*sc.target.position, "r*", ms=12)
    ax[0].set_xlim(ob.position[0] - 200, ob.position[0] + 150)
    ax[0].set_ylim(ob.position[1] - 90, ob.position[1] + 40)
    ax[0].set_xlabel("x [m]")
    ax[0].set_ylabel("y [m]")
    ax[0].set_title(f"(a) trajectories, tau = {sc.guidance['tau']:g} s/m")
    ax[0].legend(fontsize=7, loc="lower left", ncol=2)
    ax[1].set_ylim(0, 120)
    ax[1].set_xlabel("t [s]")
    ax[1].set_ylabel("clearance d - R [m]")
    ax[1].set_title("(b) larger alpha, larger minimum distance")
    ax[2].set_xlabel("t [s]")
    ax[2].set_ylabel("overload [g]")
    ax[2].set_title("(c) overload")
    fig.suptitle("Fig. 10: fixed tau, varying alpha (our scenario values)")
    fig.tight_layout()
    OUT.mkdir(parents=True, exist_ok=True)
    path = OUT / "fig10_alpha_sweep.png"
    fig.savefig(path, dpi=120)
    plt.close(fig)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
