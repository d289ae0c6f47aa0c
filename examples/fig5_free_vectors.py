"""
Fig. 5: free vectors choose the side of avoidance
=================================================

Original vs EDSM-modulated trajectories of linear attractors in 2-D and 3-D (the paper's Fig. 5).

*Scenario family:* ``fig5-case1``, ``fig5-case2``, ``fig5-case3`` (first-order linear
attractors).

Three scenes (ours — the paper's Table 1 values are lost), shipped as built-in scenarios:

* ``fig5-case1`` — 2-D linear attractor, orthogonal free vectors (no side preference);
* ``fig5-case2`` — the same scene with the paper's biased free vectors ``e = t + β n`` (a
  definite side of avoidance);
* ``fig5-case3`` — 3-D linear attractor among spheres and an ellipsoid.

Dashed: original state trajectories (mostly through the obstacles); solid: modulated ones.
Writes ``examples/output/fig5_free_vectors.png``.

Run: ``python examples/fig5_free_vectors.py``
"""

from __future__ import annotations

import numpy as np
from _plotting import draw_obstacles_2d, ellipsoid_surface, pyplot, save

from edsm_qp import EDSM, power, simulate_rk4
from edsm_qp.compare.scenarios import builtin_ds_scenarios


def trajectories(scenario, free):
    real = scenario.realize(0)
    mod = EDSM(real.obstacles, free=free, scaling=power(scenario.modulation.get("rho", 1.0)))
    out = []
    for x0 in real.x0:
        orig = simulate_rk4(real.system, x0, scenario.t_final, scenario.dt)
        modl = simulate_rk4(lambda x, t: mod.modulate(x, real.system(x), t), x0,
                            scenario.t_final, scenario.dt, obstacles=real.obstacles)
        out.append((orig, modl))
    return real, out


def main() -> None:
    plt = pyplot()
    scen = builtin_ds_scenarios()
    fig = plt.figure(figsize=(15, 4.8))
    for k, (name, free, title) in enumerate([
        ("fig5-case1", "orthogonal", "(a) Case 1: orthogonal free vectors"),
        ("fig5-case2", ("biased", 1.0), "(b) Case 2: biased free vectors e = t + n"),
    ]):
        ax = fig.add_subplot(1, 3, k + 1)
        real, runs = trajectories(scen[name], free)
        lim = ((-11, 1.5), (-5.5, 6))
        draw_obstacles_2d(ax, real.obstacles, lim)
        for orig, modl in runs:
            ax.plot(orig.x[:, 0], orig.x[:, 1], "--", color="tab:red", lw=1)
            ax.plot(modl.x[:, 0], modl.x[:, 1], "-", color="tab:blue", lw=1.6)
            print(f"{name} x0={modl.x[0].round(2).tolist()}: min h = {modl.min_h.min():.3f}, "
                  f"final |x - x*| = {np.linalg.norm(modl.final):.2e}")
        ax.plot(0, 0, "k*", ms=12)
        ax.set(xlim=lim[0], ylim=lim[1], aspect="equal", title=title, xlabel="x1", ylabel="x2")
    ax3 = fig.add_subplot(1, 3, 3, projection="3d")
    real, runs = trajectories(scen["fig5-case3"], "orthogonal")
    for spec in real.obstacle_specs:
        ellipsoid_surface(ax3, spec["center"], spec.get("radius", spec.get("axes", 1.0)))
    for orig, modl in runs:
        ax3.plot(*orig.x.T, "--", color="tab:red", lw=1)
        ax3.plot(*modl.x.T, "-", color="tab:blue", lw=1.6)
        print(f"fig5-case3 x0={modl.x[0].round(2).tolist()}: min h = {modl.min_h.min():.3f}")
    ax3.set(title="(c) Case 3: 3-D system", xlabel="x1", ylabel="x2", zlabel="x3")
    save(fig, "fig5_free_vectors.png",
         title="EDSM (solid) vs original trajectories (dashed) — scenarios are ours")


if __name__ == "__main__":
    main()
