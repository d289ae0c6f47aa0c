"""sphinx-gallery hooks: show the PNG an example script writes (not a re-drawn figure); order.

The example scripts save their figure with ``_plotting.save`` into ``examples/output/`` (and
close it), exactly as when they run from the command line. ``mark_start`` (a ``reset_modules``
entry, called before every example) records the time; ``png_scraper`` (the only image scraper)
copies every PNG in ``examples/output/`` written since then into the gallery's image folder and
returns the reST that shows it, so the page shows the very file ``python examples/<x>.py``
writes.
"""

from __future__ import annotations

import re
import shutil
import time
from pathlib import Path
from typing import Any

OUTPUT = Path(__file__).resolve().parents[2] / "examples" / "output"
_state = {"start": 0.0}


def mark_start(gallery_conf: dict[str, Any], fname: str | None, when: str) -> None:
    """Remember when the next example starts (``reset_modules`` hook)."""
    if when == "before":
        _state["start"] = time.time() - 1e-3


def png_scraper(block: Any, block_vars: dict[str, Any], gallery_conf: dict[str, Any]) -> str:
    """The reST showing the PNGs written to ``examples/output/`` by the block just run."""
    from sphinx_gallery.scrapers import figure_rst

    new = sorted((p for p in OUTPUT.glob("*.png") if p.stat().st_mtime >= _state["start"]),
                 key=lambda p: p.stat().st_mtime)
    _state["start"] = time.time()  # a later block of the same script shows only its own PNGs
    images = []
    for src, dst in zip(new, block_vars["image_path_iterator"]):
        shutil.copyfile(src, dst)
        images.append(dst)
    return figure_rst(images, gallery_conf["src_dir"])


def figure_order(filename: str) -> tuple[int, str]:
    """Gallery order (``within_subsection_order``): the paper's figures in their order (Fig. 5
    before Fig. 10), then the other scripts by name."""
    m = re.match(r"fig(\d+)", Path(filename).stem)
    return (int(m.group(1)) if m else 1000, Path(filename).stem)
