"""
Robustness of the PN + EDSM law to uncertainty
==============================================

A small seeded study (no paper figure), not run by the documentation build (about a minute):
the figure below is the committed one, ``python docs/make_figures.py robustness`` redraws it.

*Scenario family:* ``paper-case1`` with a random target manoeuvre and obstacle-velocity errors.

.. image:: /img/examples/robustness_study.png
   :alt: minimum clearance of every seeded run against the obstacle-velocity error sigma

.. literalinclude:: /img/examples/robustness_study.txt
   :language: text

The paper says a good (alpha, tau) "will significantly improve ... the robustness of the
obstacle avoidance, under the impact of uncertainty" but its study is lost.  Ours, on
``paper-case1`` (five moving obstacles, R = 10 m), with an uncertainty model that is **our
choice**:

* obstacle-velocity error: the law sees ``v_oi + b_i + n_i(t)`` instead of ``v_oi``, with a
  bias ``b_i ~ N(0, sigma^2 I)`` drawn per run and obstacle and a white error
  ``n_i(t) ~ N(0, sigma^2 I)`` drawn per control call; ``sigma`` = 0, 1, 2, 4 m/s (obstacle
  speeds are 3-6 m/s);
* target manoeuvre: the target turns at a rate drawn per run from U(-6, 6) deg/s and weaves
  with an amplitude drawn from U(0, 30) deg (period 8 s); the law is not told.

For each law setting (``xi_form="power"`` at tau = 0.6, 1.0, 1.8, and the former
``xi_form="exp"`` at tau = 0.15 s/m) and each sigma it flies ``SEEDS`` seeded runs and prints the
collision count, the worst and median minimum clearance, the interception count and the
largest peak overload; it plots the minimum clearance of every run against sigma.  Writes
``examples/output/robustness_study.png``.

Run: ``python examples/robustness_study.py`` (about a minute).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from _plotting import pyplot, save

from edsm_qp.guidance import GuidanceLaw, Snapshot, load_scenario, make_law, simulate

# sphinx_gallery_thumbnail_path = "img/examples/robustness_study.png"

SEEDS = 8
SIGMAS = (0.0, 1.0, 2.0, 4.0)  # obstacle-velocity error [m/s]
SETTINGS = (
    ("power, tau = 0.6", {"xi_form": "power", "tau": 0.6}),
    ("power, tau = 1.0", {"xi_form": "power", "tau": 1.0}),
    ("power, tau = 1.8", {"xi_form": "power", "tau": 1.8}),
    ("exp, tau = 0.15 s/m", {"xi_form": "exp", "tau": 0.15}),
)


class NoisyObstacleVelocity(GuidanceLaw):
    """Wraps a law: it sees the obstacle velocities with a per-run bias and a per-call error.

    Parameters
    ----------
    law : GuidanceLaw
        The law that is fooled.
    sigma : float
        Standard deviation of the bias and of the per-call error, per axis [m/s].
    n_obstacles : int
        Number of obstacles.
    seed : int
        Seed of the bias and error draws.
    """

    def __init__(self, law: GuidanceLaw, sigma: float, n_obstacles: int, seed: int) -> None:
        super().__init__(law.n_max)
        self.law = law
        self.sigma = float(sigma)
        self.name = law.name
        self._rng = np.random.default_rng(seed)
        self._bias = self._rng.normal(0.0, self.sigma, (n_obstacles, 2))

    def __call__(self, s: Snapshot) -> float:
        """The wrapped law's command on the perturbed snapshot [m/s^2]."""
        if self.sigma == 0.0:
            return self.law(s)
        err = self._bias + self._rng.normal(0.0, self.sigma, self._bias.shape)
        return self.law(replace(s, obstacle_vel=s.obstacle_vel + err))


def manoeuvring_target(base, rng: np.random.Generator):
    """``base`` with a target turning and weaving at rates drawn from ``rng``."""
    d = base.to_dict()
    d["target"].update(turn_rate_deg=float(rng.uniform(-6.0, 6.0)),
                       weave_amplitude_deg=float(rng.uniform(0.0, 30.0)), weave_period=8.0)
    return type(base).from_dict(d)


def main(seeds: int = SEEDS, sigmas=SIGMAS, settings=SETTINGS) -> dict:
    """Run the study, print the table, write the figure; return the raw results."""
    base = load_scenario("paper-case1")
    n_obs = len(base.obstacles)
    results: dict[tuple[str, float], list] = {}
    print(f"paper-case1, {seeds} seeds per cell; obstacle-velocity error sigma [m/s]; "
          "random target turn rate and weave")
    print(f"{'law':22s} {'sigma':>5s} {'collisions':>10s} {'worst clear. [m]':>16s} "
          f"{'median clear. [m]':>17s} {'intercepted':>11s} {'max peak [g]':>12s}")
    for label, params in settings:
        for sigma in sigmas:
            runs = []
            for seed in range(seeds):
                rng = np.random.default_rng(1000 * seed + 7)
                sc = manoeuvring_target(base, rng)
                law = NoisyObstacleVelocity(make_law("pn+edsm", sc, **params), sigma, n_obs,
                                            seed=seed)
                runs.append(simulate(sc, law).metrics)
            results[label, sigma] = runs
            clear = np.array([float(m.min_clearance.min()) for m in runs])
            print(f"{label:22s} {sigma:5.1f} {sum(m.collided for m in runs):10d} "
                  f"{clear.min():16.1f} {np.median(clear):17.1f} "
                  f"{sum(m.intercepted for m in runs):8d}/{len(runs):<2d} "
                  f"{max(m.peak_overload_g for m in runs):12.2f}")
    _figure(results, settings, sigmas)
    return results


def _figure(results, settings, sigmas) -> None:
    plt = pyplot()

    fig, ax = plt.subplots(figsize=(8.5, 4.8))
    width = 0.8 / len(settings)
    for j, (label, _) in enumerate(settings):
        for i, sigma in enumerate(sigmas):
            clear = [float(m.min_clearance.min()) for m in results[label, sigma]]
            x = i + (j - (len(settings) - 1) / 2) * width
            ax.plot(np.full(len(clear), x), clear, "o", ms=4, alpha=0.7, color=f"C{j}",
                    label=label if i == 0 else None)
    ax.axhline(0.0, color="k", lw=0.8, ls="--", label="safety radius (d - R = 0)")
    ax.set_xticks(range(len(sigmas)), [f"{s:g}" for s in sigmas])
    ax.set_xlabel("obstacle-velocity error sigma [m/s] (bias and per-call, per axis)")
    ax.set_ylabel("min clearance d - R over the run [m]")
    ax.set_title("paper-case1, random target manoeuvre: PN + EDSM under uncertainty")
    lo = min(float(m.min_clearance.min()) for runs in results.values() for m in runs)
    hi = max(float(m.min_clearance.min()) for runs in results.values() for m in runs)
    ax.set_ylim(min(lo, 0.0) - 2.0, hi + 0.45 * (hi - min(lo, 0.0)))
    ax.legend(fontsize=8, loc="upper right", ncol=2)
    save(fig, "robustness_study.png", dpi=110, tight=False, layout=True)


if __name__ == "__main__":
    main()
