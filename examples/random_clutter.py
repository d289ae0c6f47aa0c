"""
Random clutter: EDSM, EDSM + QP and CBF-QP
==========================================

The avoiding methods on seeded fields of circles (``random-2d``).

*Scenario family:* ``random-2d``, ``random-3d`` (seeded random clutter); ``clutter-2d``,
``clutter-3d``, ``clutter-2nd-order`` (the seeded tight clutter of the safety tests, run by
``edsm-qp compare``); ``clutter-zoh``, ``clutter-zoh-2nd-order`` (the same scenes with the answer
held at 20 Hz, a zero-order hold).

Not a figure of the paper: a Monte Carlo check of the multi-obstacle rule. Each panel is one
seed of the built-in ``random-2d`` scenario (six circles of radius 0.5–1.2 around a 2-D linear
attractor, four starts on a circle of radius 8; ours). Dashed: original trajectories, most of
which run through a circle; solid: EDSM, EDSM + QP filter and nominal + CBF-QP. The script
prints, per seed and method, how many trajectories entered a circle and the smallest barrier
value met (``min h``, negative = inside). ``random-3d`` is the same in 3-D with eight spheres;
``edsm-qp compare --scenario random-2d --seeds 20`` runs the full Monte Carlo.
Writes ``examples/output/random_clutter.png``.

Run: ``python examples/random_clutter.py``
"""

from __future__ import annotations

import numpy as np
from _plotting import draw_obstacles_2d, pyplot, save

from edsm_qp import EDSM, SafetyFilter, simulate_rk4
from edsm_qp.compare.scenarios import builtin_ds_scenarios

SEEDS = (0, 1, 2)


def methods(obstacles):
    """The avoiding methods, each a function ``(x, f_x, t) -> ẋ`` (fresh filter per run)."""
    edsm = EDSM(obstacles)
    return {
        "EDSM": lambda: (lambda x, fx, t: edsm.modulate(x, fx, t)),
        # as `edsm-qp compare` runs them on this scenario: rows only (no limits), gamma = 1
        "EDSM + QP": lambda: _filtered(SafetyFilter(obstacles, reference=EDSM(obstacles),
                                                    rows="edsm", gamma=1.0)),
        "CBF-QP": lambda: _filtered(SafetyFilter(obstacles, reference=None, rows="cbf",
                                                 gamma=1.0)),
    }


def _filtered(flt):
    return lambda x, fx, t: flt.filter(x, fx, t).velocity


def main() -> None:
    plt = pyplot()
    sc = builtin_ds_scenarios()["random-2d"]
    colors = {"EDSM": "tab:blue", "EDSM + QP": "tab:green", "CBF-QP": "tab:purple"}
    fig, axes = plt.subplots(1, len(SEEDS), figsize=(5 * len(SEEDS), 5))
    lim = ((-9, 9), (-9, 9))
    for ax, seed in zip(axes, SEEDS):
        real = sc.realize(seed)
        draw_obstacles_2d(ax, real.obstacles, lim)
        hits = 0
        for x0 in real.x0:
            orig = simulate_rk4(real.system, x0, sc.t_final, sc.dt, obstacles=real.obstacles)
            ax.plot(orig.x[:, 0], orig.x[:, 1], "--", color="tab:red", lw=0.9)
            hits += int(orig.min_h.min() < 0)
        print(f"seed {seed}  original   entered {hits}/{len(real.x0)}")
        for name, make in methods(real.obstacles).items():
            worst, entered = np.inf, 0
            for j, x0 in enumerate(real.x0):
                step = make()
                tr = simulate_rk4(lambda x, t, s=step, r=real: s(x, r.system(x), t), x0,
                                  sc.t_final, sc.dt, obstacles=real.obstacles)
                worst = min(worst, float(tr.min_h.min()))
                entered += int(tr.min_h.min() < 0)
                ax.plot(tr.x[:, 0], tr.x[:, 1], "-", color=colors[name], lw=1.4,
                        label=name if j == 0 else None)
            print(f"seed {seed}  {name:9s}  entered {entered}/{len(real.x0)}, "
                  f"min h = {worst:.3g}")
        ax.plot(0, 0, "k*", ms=12)
        ax.set(xlim=lim[0], ylim=lim[1], aspect="equal", title=f"random-2d, seed {seed}",
               xlabel="x1", ylabel="x2")
    axes[0].legend(loc="lower left", fontsize=8)
    save(fig, "random_clutter.png",
         title="Random clutter: original (dashed, red) vs avoiding methods (solid) — "
               "scenario is ours")


if __name__ == "__main__":
    main()
