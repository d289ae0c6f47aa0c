"""
3-D guidance among moving spheres
=================================

PN and EDSM avoidance of moving spheres in three dimensions.

*Scenario family:* ``paper-case1-3d``, ``paper-case2-3d`` (UAV in 3-D, moving spheres;
constant-velocity and weaving target); ``clutter-uav``, ``clutter-uav-3d`` (the same laws in
clutter: overlapping pairs and closed gaps astride the line of sight, run them with
``edsm-qp compare --scenario clutter-uav``).

Runs the ``paper-case2-3d`` scenario (the planar ``paper-case2`` scene given altitude offsets
and vertical velocities, a target weaving in heading *and* climb; our design values) with pure
PN, PN + EDSM, PN + EDSM + QP and PN + CBF-QP, and plots (a) the paths in 3-D, (b) a top view
(x-y) and (c) a side view (x-z) with the safety spheres at closest approach, (d) the clearance
to the nearest sphere and (e) the overload ``|a| / g0`` (the cap 2.5 g applies to the norm of
the two normal-acceleration components).  Pure PN flies through two spheres that cross the line
of sight vertically; every avoiding law climbs over or ducks under them.  Writes
``examples/output/guidance_3d.png`` and prints one line of metrics per law.

Run: ``python examples/guidance_3d.py``
"""

from __future__ import annotations

import numpy as np
from _plotting import pyplot, save

from edsm_qp.guidance import G0, load_scenario, simulate

LAWS = (("pn", "0.5", "--"), ("pn+edsm", "tab:blue", "-"), ("pn+edsm+qp", "tab:green", "-"),
        ("pn+cbf-qp", "tab:purple", "-"))


def main(case: str = "paper-case2-3d") -> dict[str, object]:
    """Run the four laws on ``case``, write the figure, print the metrics; return the runs."""
    plt = pyplot()
    sc = load_scenario(case)
    runs = {name: simulate(sc, name) for name, _, _ in LAWS}
    ed = runs["pn+edsm"]
    fig = plt.figure(figsize=(15, 9))
    gs = fig.add_gridspec(2, 6)
    ax3 = fig.add_subplot(gs[0, 0:2], projection="3d")
    top = fig.add_subplot(gs[0, 2:4])
    side = fig.add_subplot(gs[0, 4:6])
    clr = fig.add_subplot(gs[1, 0:3])
    ovl = fig.add_subplot(gs[1, 3:6])
    u, v = np.mgrid[0 : 2 * np.pi : 16j, 0 : np.pi : 9j]
    sphere = np.stack([np.cos(u) * np.sin(v), np.sin(u) * np.sin(v), np.cos(v)], axis=-1)
    for j, o in enumerate(sc.obstacles):
        tr = ed.obstacles[:, j]
        k = int(np.argmin(ed.obstacle_distance[:, j]))
        pts = sphere * o.radius + tr[k]
        ax3.plot_wireframe(pts[..., 0], pts[..., 1], pts[..., 2], color="orange", lw=0.4)
        for ax, (i0, i1) in ((top, (0, 1)), (side, (0, 2))):
            ax.plot(tr[:, i0], tr[:, i1], ":", color="k", lw=0.8)
            ax.add_patch(plt.Circle((tr[k, i0], tr[k, i1]), o.radius, color="orange",
                                    alpha=0.45))
            ax.annotate(f"O{j + 1}", (tr[k, i0] + o.radius, tr[k, i1] + o.radius), fontsize=8)
    for name, col, ls in LAWS:
        r = runs[name]
        p = r.uav
        ax3.plot(p[:, 0], p[:, 1], p[:, 2], ls, color=col, lw=1.5, label=name)
        top.plot(p[:, 0], p[:, 1], ls, color=col, lw=1.5, label=name)
        side.plot(p[:, 0], p[:, 2], ls, color=col, lw=1.5, label=name)
        radii = np.array([o.radius for o in sc.obstacles])
        clr.plot(r.t, (r.obstacle_distance - radii).min(axis=1), ls, color=col, lw=1.3,
                 label=name)
        ovl.plot(r.t, r.accel_norm / G0, ls, color=col, lw=1.3, label=name)
        m = r.metrics
        print(f"{name:11s} collided={m.collided!s:5s} min clearance {m.min_clearance.min():6.2f} m"
              f"  intercepted={m.intercepted} at {m.intercept_time:.2f} s"
              f"  peak overload {m.peak_overload_g:.2f} g")
    for ax in (top, side, ax3):
        t = ed.target
        if ax is ax3:
            ax.plot(t[:, 0], t[:, 1], t[:, 2], "r-", lw=1.5, label="target")
        else:
            j = 1 if ax is top else 2
            ax.plot(t[:, 0], t[:, j], "r-", lw=1.5, label="target")
    ax3.set_xlabel("x [m]")
    ax3.set_ylabel("y [m]")
    ax3.set_zlabel("z [m]")
    ax3.set_title("(a) 3-D paths (spheres at closest approach to PN + EDSM)")
    for ax, lab, title in ((top, "y [m]", "(b) top view (x-y)"),
                           (side, "z [m]", "(c) side view (x-z)")):
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
        ax.set_ylabel(lab)
        ax.set_title(title)
    top.legend(fontsize=7, loc="upper left")
    clr.axhline(0.0, color="r", lw=0.8)
    clr.set_ylim(-15, 60)
    clr.set_xlabel("t [s]")
    clr.set_ylabel("clearance min_i (d_i - R_i) [m]")
    clr.set_title("(d) clearance to the nearest sphere (< 0: inside)")
    clr.legend(fontsize=8)
    cap = float(sc.guidance.get("n_max", 2.5))
    ovl.axhline(cap, color="r", lw=0.8)
    ovl.set_xlabel("t [s]")
    ovl.set_ylabel("overload |a| / g0 [g]")
    ovl.set_title(f"(e) overload (cap {cap:g} g on |a|)")
    save(fig, "guidance_3d.png", dpi=110, tight=False, layout=True,
         title=f"{case}: 3-D engagement, 5 moving spheres (R = 10 m); our scenario values")
    return dict(runs)


if __name__ == "__main__":
    main()
