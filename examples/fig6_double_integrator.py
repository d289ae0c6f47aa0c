"""
Fig. 6: DSM vs EDSM on the double integrator
============================================

DSM and EDSM on the double integrator ``ẋ₁ = x₂`` (the paper's Cases 4 and 5).

*Scenario family:* ``fig6-double-integrator`` (second-order, upper part ``ẋ₁ = x₂``).

A circle in the ``(x₁, x₂)`` state plane (scenario ``fig6-double-integrator``, ours). Both
modulations avoid it, but DSM modulates ``ẋ₁`` too, so its path breaks ``ẋ₁ = x₂`` — no input
can realise it; EDSM keeps the upper part exactly. Third panel: ``|ẋ₁ − x₂|`` over time.
Writes ``examples/output/fig6_double_integrator.png``.

Run: ``python examples/fig6_double_integrator.py``
"""

from __future__ import annotations

import numpy as np
from _plotting import draw_obstacles_2d, pyplot, save

from edsm_qp import DSM, EDSM, simulate_rk4
from edsm_qp.compare.scenarios import builtin_ds_scenarios


def main() -> None:
    plt = pyplot()

    sc = builtin_ds_scenarios()["fig6-double-integrator"]
    real = sc.realize(0)
    methods = {"DSM (Case 4)": DSM(real.obstacles), "EDSM (Case 5)": EDSM(real.obstacles,
                                                                          upper=real.upper)}
    colors = {"DSM (Case 4)": "tab:orange", "EDSM (Case 5)": "tab:green"}
    fig, axes = plt.subplots(1, 3, figsize=(16, 5.0))
    lim = ((-7, 1), (-2.0, 3.0))
    for ax, (name, method) in zip(axes[:2], methods.items()):
        draw_obstacles_2d(ax, real.obstacles, lim)
        for j, x0 in enumerate(real.x0):
            orig = simulate_rk4(real.system, x0, sc.t_final, sc.dt)
            tr = simulate_rk4(lambda x, t, m=method: m.modulate(x, real.system(x), t), x0,
                              sc.t_final, sc.dt, obstacles=real.obstacles)
            viol = np.abs(tr.xdot[:-1, 0] - tr.x[:-1, 1])
            ax.plot(orig.x[:, 0], orig.x[:, 1], "--", color="tab:red", lw=1)
            ax.plot(tr.x[:, 0], tr.x[:, 1], "-", color="tab:blue", lw=1.6)
            axes[2].semilogy(tr.t[:-1], np.maximum(viol, 1e-17),
                             color=colors[name],
                             label=name if j == 0 else None)
            print(f"{name:14s} x0={x0.tolist()}: min h = {tr.min_h.min():.3f}, "
                  f"max |x1' - x2| = {viol.max():.3g}")
        ax.plot(0, 0, "k*", ms=12)
        ax.set(xlim=lim[0], ylim=lim[1], title=name, xlabel="x1 (position) [state units]",
               ylabel="x2 = x1' (velocity) [state units/s]", aspect="equal")
    axes[2].set(title="upper-part violation |x1' - x2|\n(EDSM: exactly 0, drawn at 1e-17)",
                xlabel="t [s]", ylabel="|x1' - x2| [state units/s] (log)", ylim=(1e-18, 10))
    axes[2].legend(fontsize=8)
    save(fig, "fig6_double_integrator.png", layout=True,
         title="Double integrator: original (red, dashed) vs modulated (blue, solid) — "
               "scenario is ours")


if __name__ == "__main__":
    main()
