"""Generate one tutorial page per example script (``examples/*.py``) on every Sphinx build.

A page is the script's docstring (its explanation), the committed figure
``docs/img/examples/<script>.png`` and the numbers it printed (``<script>.txt``), both written
by ``python docs/make_figures.py``, then the whole script. Pages go to
``docs/tutorials/generated/`` (not committed) with ``toctree.inc``, the list of pages in figure
order that ``docs/tutorials/index.rst`` includes, so a new example script gets its page without
touching the docs.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"
IMG = ROOT / "docs" / "img" / "examples"
OUT = ROOT / "docs" / "tutorials" / "generated"

#: The built-in scenario family each script walks through (shown on its page).
FAMILIES = {
    "fig5": "``fig5-case1``, ``fig5-case2``, ``fig5-case3`` (first-order linear attractors)",
    "fig6": "``fig6-double-integrator`` (second-order, upper part ``ẋ₁ = x₂``)",
    "fig7": "``paper-case1`` (UAV, moving obstacles, constant-velocity target)",
    "fig8": "``paper-case2`` (UAV, moving obstacles, weaving target)",
    "fig9": "``tau-sweep`` (UAV parameter sweep)",
    "fig10": "``alpha-sweep`` (UAV parameter sweep)",
    "guidance_3d": "``paper-case1-3d``, ``paper-case2-3d`` (UAV in 3-D, moving spheres; "
                   "constant-velocity and weaving target)",
    "random": "``random-2d``, ``random-3d`` (seeded random clutter); ``clutter-2d``, "
              "``clutter-3d``, ``clutter-2nd-order`` (the seeded tight clutter of the safety "
              "tests, run by ``edsm-qp compare``)",
    "quadrotor": "``quadrotor-forest``, ``quadrotor-moving`` (a rotorpy Crazyflie, the ``sim`` "
                 "extra)",
}


def example_scripts(root: Path = EXAMPLES) -> list[Path]:
    """The example scripts (not the ``_`` helpers), in figure order (fig5 … fig10, then others)."""

    def key(p: Path) -> tuple[int, str]:
        m = re.match(r"fig(\d+)", p.stem)
        return (int(m.group(1)) if m else 1000, p.stem)

    return sorted((p for p in root.glob("*.py") if not p.name.startswith("_")), key=key)


def _rst_title(text: str, char: str = "=") -> str:
    return f"{text}\n{char * len(text)}\n"


def page(script: Path) -> str:
    """The reST source of the tutorial page for ``script``."""
    doc = ast.get_docstring(ast.parse(script.read_text(encoding="utf-8"))) or script.stem
    first, _, rest = doc.partition("\n")
    family = next((v for k, v in FAMILIES.items() if re.match(rf"{k}(?!\d)", script.stem)), None)
    parts = [f".. _tutorial-{script.stem}:\n", _rst_title(first.strip().rstrip(".")), ""]
    if family:
        parts += [f"*Scenario family:* {family}.", ""]
    parts += [rest.strip(), ""]
    png, txt = IMG / f"{script.stem}.png", IMG / f"{script.stem}.txt"
    if png.exists():
        parts += [
            f".. figure:: /img/examples/{png.name}",
            "   :width: 100%",
            f"   :alt: the figure written by examples/{script.name}",
            "",
            f"   What ``python examples/{script.name}`` draws (regenerate with "
            "``python docs/make_figures.py``).",
            "",
        ]
    if txt.exists() and txt.read_text(encoding="utf-8").strip():
        parts += [
            _rst_title("What it prints", "-"),
            f".. literalinclude:: /img/examples/{txt.name}",
            "   :language: text",
            "",
        ]
    parts += [
        _rst_title("The script", "-"),
        f"Needs the plot extra (``pip install -e \".[plot]\"``); run it from the repository root "
        f"with ``python examples/{script.name}``.",
        "",
        f".. literalinclude:: /../examples/{script.name}",
        "   :language: python",
        "   :linenos:",
        "",
    ]
    return "\n".join(parts)


def generate(out: Path = OUT) -> list[Path]:
    """Write every tutorial page into ``out`` (rewriting only what changed) and return them."""
    out.mkdir(parents=True, exist_ok=True)
    written = []
    wanted = {f"{s.stem}.rst": page(s) for s in example_scripts()}
    for stale in out.glob("*.rst"):
        if stale.name not in wanted:
            stale.unlink()
    toc = ["", ".. toctree::", "   :maxdepth: 1", ""]
    toc += [f"   generated/{name[:-4]}" for name in wanted]
    wanted_inc = "\n".join(toc) + "\n"
    inc = out / "toctree.inc"
    if not inc.exists() or inc.read_text(encoding="utf-8") != wanted_inc:
        inc.write_text(wanted_inc, encoding="utf-8")
    for name, text in wanted.items():
        path = out / name
        if not path.exists() or path.read_text(encoding="utf-8") != text:
            path.write_text(text, encoding="utf-8")
        written.append(path)
    return written


def _on_builder_inited(app) -> None:  # noqa: ANN001 - Sphinx application
    generate()


def setup(app):  # noqa: ANN001, ANN201 - Sphinx's extension protocol
    app.connect("builder-inited", _on_builder_inited)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
