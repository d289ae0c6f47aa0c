"""
Fig. 8: the obstacles of Fig. 7 and a weaving target
====================================================

The guidance of Fig. 7 (Zhang, Wang & Yu, 2022) against a manoeuvring (weaving) target.

*Scenario family:* ``paper-case2`` (UAV, moving obstacles, weaving target).

Runs ``paper-case2`` (our design values) with PN and PN + EDSM and plots trajectories, range,
overload and obstacle distances.  Writes ``examples/output/fig8_paper_case2.png``.

Run: ``python examples/fig8_paper_case2.py``
"""

from __future__ import annotations

from fig7_paper_case1 import plot_case


def main() -> None:
    """Print the metrics of both laws and write the figure."""
    plot_case("paper-case2", "fig8_paper_case2.png",
              "Fig. 8: five moving obstacles, weaving target")


if __name__ == "__main__":
    main()
