"""Regenerate the tutorial figures and outputs from ``examples/`` (run it after changing the code).

    python docs/make_figures.py            # every example script
    python docs/make_figures.py fig6       # only the scripts whose name starts with fig6

Runs each ``examples/*.py`` script (needs the plot extra), stores what it printed as
``docs/img/examples/<script>.txt`` and a down-sampled copy of its PNG (at most ``MAX_WIDTH``
pixels wide, 256 colours) as ``docs/img/examples/<script>.png``. The documentation's gallery
runs the fast scripts itself (sphinx-gallery, ``docs/conf.py``); the pages of the long studies
it does not run (``NOT_RUN`` in ``docs/conf.py``) show these committed files instead.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples"
IMG = ROOT / "docs" / "img" / "examples"
MAX_WIDTH = 1200  # [px]


def example_scripts(root: Path = EXAMPLES) -> list[Path]:
    """The example scripts (``examples/*.py`` without the ``_`` helpers), in name order."""
    return sorted(p for p in root.glob("*.py") if not p.name.startswith("_"))


def shrink(src: Path, dst: Path, max_width: int = MAX_WIDTH) -> None:
    """Copy the PNG ``src`` to ``dst``, down-sampled to at most ``max_width`` pixels wide."""
    from PIL import Image

    with Image.open(src) as im:
        im = im.convert("RGB")
        if im.width > max_width:
            im = im.resize((max_width, round(im.height * max_width / im.width)), Image.LANCZOS)
        # a 256-colour palette keeps line plots sharp at a third of the size
        im.quantize(colors=256, method=Image.Quantize.MEDIANCUT).save(dst, optimize=True)


def main(argv: list[str]) -> int:
    IMG.mkdir(parents=True, exist_ok=True)
    scripts = [s for s in example_scripts() if not argv or any(s.stem.startswith(a) for a in argv)]
    path = os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])
    env = dict(os.environ, PYTHONPATH=path, MPLBACKEND="Agg")
    for script in scripts:
        start = time.perf_counter()
        proc = subprocess.run([sys.executable, str(script)], cwd=ROOT, env=env,
                              capture_output=True, text=True, check=False)
        if proc.returncode != 0:
            print(proc.stdout, proc.stderr, sep="\n", file=sys.stderr)
            print(f"{script.name} failed (exit {proc.returncode})", file=sys.stderr)
            return proc.returncode
        png = EXAMPLES / "output" / f"{script.stem}.png"
        if png.exists():
            shrink(png, IMG / png.name)
        lines = [ln for ln in proc.stdout.splitlines() if not ln.startswith("wrote ")]
        (IMG / f"{script.stem}.txt").write_text("\n".join(lines) + "\n", encoding="utf-8")
        print(f"{script.name}: {time.perf_counter() - start:.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
