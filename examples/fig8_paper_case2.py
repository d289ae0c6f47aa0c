"""Fig. 8 of Zhang, Wang & Yu (2022): the obstacles of Fig. 7 and a manoeuvring (weaving) target.

Runs ``paper-case2`` (our design values) with PN and PN + EDSM and plots trajectories, range,
overload and obstacle distances.  Writes ``examples/output/fig8_paper_case2.png``.

Run: ``python examples/fig8_paper_case2.py``
"""

from __future__ import annotations

import sys
from pathlib import Path


def main() -> None:
    """Print the metrics of both laws and write the figure."""
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from fig7_paper_case1 import plot_case

    path = plot_case("paper-case2", "fig8_paper_case2.png",
                     "Fig. 8: five moving obstacles, weaving target")
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
