"""
A quadrotor through a forest (rotorpy)
======================================

EDSM and the QP filter in front of rotorpy's SE(3) controller. Not run by the documentation
build (it needs the sim extra): the figure below is the committed one, ``python
docs/make_figures.py quadrotor`` redraws it.

*Scenario family:* ``quadrotor-forest``, ``quadrotor-moving`` (a rotorpy Crazyflie, the ``sim``
extra).

.. image:: /img/examples/quadrotor_forest.png
   :alt: the flown paths in 3-D, the top view and the clearance over time

.. literalinclude:: /img/examples/quadrotor_forest.txt
   :language: text

Scenario ``quadrotor-forest`` (seed 0): a Crazyflie (rotorpy: rigid body, motor lag, rotor drag)
flies from start to goal between seven spheres and five floor-to-ceiling columns.  The nominal
behaviour is a PD attractor ``a = -kp (p - goal) - kd v``; the avoidance layer turns the
*measured* position and velocity into a commanded acceleration at 100 Hz, and rotorpy's
``SE3Control`` tracks the reference ``p + v dt + a dt²/2``, ``v + a dt``, ``a`` (position,
velocity and acceleration feed-forward) — the recipe for any controller that takes a position /
velocity / acceleration set-point:

1. the state the method sees is ``x = [p; v]`` with ``upper = (0, 1, 2)`` (``ṗ = v`` is physics,
   not an input);
2. each obstacle becomes an :class:`~edsm_qp.ExpandedObstacle` inflated by the vehicle's radius
   (here 0.1 m) plus a margin ``α`` for the tracking lag (:func:`edsm_qp.sim.margin`, from
   ``τ`` = 0.15 s measured with :func:`edsm_qp.sim.acceleration_lag`, the control period and an
   approach-speed bound; the derivation is MATH §4.1); columns use the same barrier on the
   horizontal position;
3. every period: ``z = edsm.modulate(x, f(x))`` (or ``SafetyFilter.filter(x, f(x)).velocity``),
   send ``a = z[3:]`` as feed-forward with the one-period-ahead position / velocity.

Collisions are judged on the true geometry with the true vehicle position.  Left: the flown paths
in 3-D; middle: top view; right: clearance of the vehicle ball to the nearest true obstacle.
Needs the sim extra (``pip install -e ".[sim,plot]"``).  Writes
``examples/output/quadrotor_forest.png``.

Run: ``python examples/quadrotor_forest.py``
"""

from __future__ import annotations

import numpy as np
from _plotting import pyplot, save

from edsm_qp import EDSM, SafetyFilter
from edsm_qp.compare.multirotor import builtin_multirotor_scenarios, true_clearance
from edsm_qp.sim import fly

# sphinx_gallery_thumbnail_path = "img/examples/quadrotor_forest.png"


def main() -> None:
    plt = pyplot()
    scen = builtin_multirotor_scenarios()["quadrotor-forest"]
    real = scen.realize(0)  # the DS view: PD system, inflated expanded obstacles, x0 = [p0; 0]
    f = real.system
    start, goal = real.x0[0, :3], real.goal[:3]
    specs = list(real.obstacle_specs)  # the true geometry (collisions are judged on it)
    print(f"{scen.name}: {len(specs)} obstacles, vehicle radius {scen.radius} m, "
          f"margin alpha = {scen.margin:.3f} m, k = {scen.k} 1/s")

    edsm = EDSM(real.obstacles, upper=real.upper)
    qp = SafetyFilter(real.obstacles, upper=list(real.upper), reference=EDSM(real.obstacles,
                      upper=real.upper), input_limits=(-6.0, 6.0), dt=scen.dt)

    def with_qp(x, t):
        res = qp.filter(x, f(x, t), t)
        return res.velocity, res

    laws = {
        "nominal": lambda x, t: f(x, t),
        "edsm": lambda x, t: edsm.modulate(x, f(x, t), t),
        "edsm+qp": with_qp,
    }
    colors = {"nominal": "0.45", "edsm": "tab:blue", "edsm+qp": "tab:green"}
    fig = plt.figure(figsize=(16, 5.2))
    ax3 = fig.add_subplot(1, 3, 1, projection="3d")
    top = fig.add_subplot(1, 3, 2)
    clr = fig.add_subplot(1, 3, 3)
    th = np.linspace(0, 2 * np.pi, 24)
    u, v = np.mgrid[0 : 2 * np.pi : 20j, 0 : np.pi : 10j]
    for s in specs:
        c, R = np.asarray(s["center"]), float(s["radius"])
        top.add_patch(plt.Circle(c[:2], R, color="0.6", alpha=0.5))
        if s["type"] == "column":
            TH, ZZ = np.meshgrid(th, [0.0, s["height"]])
            ax3.plot_surface(c[0] + R * np.cos(TH), c[1] + R * np.sin(TH), ZZ, color="0.6",
                             alpha=0.35, linewidth=0)
        else:
            ax3.plot_surface(c[0] + R * np.cos(u) * np.sin(v), c[1] + R * np.sin(u) * np.sin(v),
                             c[2] + R * np.cos(v), color="0.55", alpha=0.35, linewidth=0)
    for name, law in laws.items():
        fl = fly(law, start, scen.t_final, dt=scen.dt, goal=goal, goal_tol=scen.goal_tol,
                 stop=lambda t, p, v: "collision" if true_clearance(specs, p, t, scen.radius)
                 .min() < 0 else None)
        C = np.array([true_clearance(specs, p, t, scen.radius).min()
                      for t, p in zip(fl.t, fl.p)])
        print(f"{name:8s} {fl.status:18s} min clearance = {C.min():+.3f} m, "
              f"t = {fl.t[-1]:.2f} s, tracking error <= {fl.tracking_error.max() * 1e3:.2f} mm, "
              f"accel. error rms = {np.sqrt(np.mean(fl.accel_error ** 2)):.2f} m/s^2, "
              f"peak tilt = {np.degrees(fl.tilt.max()):.1f} deg, "
              f"compute median = {np.median(fl.compute_s) * 1e6:.0f} us")
        ax3.plot(*fl.p.T, color=colors[name], lw=1.6, label=f"{name} ({fl.status})")
        top.plot(fl.p[:, 0], fl.p[:, 1], color=colors[name], lw=1.6, label=name)
        clr.plot(fl.t, C, color=colors[name], lw=1.4, label=name)
    for a in (top,):
        a.plot(*start[:2], "k.", ms=6)
        a.plot(*goal[:2], "k*", ms=11)
        a.set_aspect("equal")
        a.set_xlabel("x [m]")
        a.set_ylabel("y [m]")
    ax3.scatter(*goal, color="k", marker="*", s=80)
    lims = np.array([ax3.get_xlim3d(), ax3.get_ylim3d(), ax3.get_zlim3d()])
    ax3.set_box_aspect(tuple(lims[:, 1] - lims[:, 0]))
    ax3.set_xlabel("x [m]")
    ax3.set_ylabel("y [m]")
    ax3.set_zlabel("z [m]")
    ax3.legend(fontsize=8, loc="upper left")
    ax3.set_title("flown paths (rotorpy Crazyflie)")
    top.set_title("top view")
    clr.axhline(0.0, color="k", lw=0.8)
    clr.set_xlabel("t [s]")
    clr.set_ylabel("clearance [m]")
    clr.set_title("true clearance (vehicle ball to nearest obstacle)")
    clr.legend(fontsize=8)
    save(fig, "quadrotor_forest.png", layout=True)


if __name__ == "__main__":
    main()
