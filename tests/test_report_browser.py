"""``report.html`` in a real headless browser (Chromium) at 800 px: nothing cut off, no wrapped
values, collisions drawn red.  Skipped where no Chromium is installed (``.ci/run`` installs
Debian's ``chromium`` with apt)."""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

BROWSER = next((b for b in ("chromium", "chromium-browser", "google-chrome") if shutil.which(b)),
               None)
pytestmark = pytest.mark.skipif(BROWSER is None, reason="no chromium / google-chrome on PATH "
                                "(Debian: apt-get install -y chromium)")

PROBE = """<script>
window.addEventListener('load', () => {
  const W = window.innerWidth, doc = document.documentElement.scrollWidth;
  let cut = 0, wrapped = 0, verdictTooWide = 0;
  for (const t of document.querySelectorAll('table')) {
    const box = t.parentElement, r = t.getBoundingClientRect();
    const scrolls = getComputedStyle(box).overflowX === 'auto';
    if (r.right > W + 1 && !scrolls) cut++;
    if (t.classList.contains('verdict') && r.width > box.clientWidth + 1) verdictTooWide++;
    for (const td of t.querySelectorAll('td')) {
      const lh = parseFloat(getComputedStyle(td).lineHeight) || 16;
      if (td.getBoundingClientRect().height > 2.2 * lh) wrapped++;
    }
  }
  document.title = `W=${W} doc=${doc} cut=${cut} wrapped=${wrapped} verdict=${verdictTooWide}`;
});
</script>"""


def _rows() -> list[dict]:
    rows = []
    methods = ("nominal", "dsm", "edsm", "edsm-nearest", "dsm+qp", "edsm+qp", "cbf-qp")
    for scen in ("fig6-double-integrator", "random-2d"):
        for seed in (0, 1):
            for m in methods:
                bad = m == "nominal"
                rows.append({
                    "kind": "ds", "scenario": scen, "method": m, "seed": seed, "params": {},
                    "status": "ok", "n_traj": 4, "collisions": 2 if bad else 0,
                    "collision_free": 0.5 if bad else 1.0, "clearance_measure": "distance",
                    "min_clearance": -0.56 if bad else 4.44e-16, "upper_violation": 1.91
                    if m == "dsm" else 0.0, "limit_violation": 2.47 if bad else 1.0,
                    "converged": 0.75, "effort": 123.456, "path_length": 12.3,
                    "t_median_us": 105.2, "t_p99_us": 1234.5, "t_max_us": 1.1e6,
                    "solver_failures": 0 if "qp" in m else None,
                    "max_slack": 6.46 if m == "cbf-qp" else 0.0,
                    "violated_steps": 302 if m == "cbf-qp" else 0, "calls": 6000,
                })
    for m in ("pn", "pn+edsm", "pn+edsm+qp", "pn+cbf-qp"):
        rows.append({"kind": "uav", "scenario": "paper-case1", "method": m, "seed": 0,
                     "params": {}, "status": "ok", "n_traj": 1, "collisions": int(m == "pn"),
                     "collision_free": float(m != "pn"), "min_clearance": -7.99 if m == "pn"
                     else 10.5, "intercepted": True, "intercept_time": 21.2,
                     "miss_distance": 0.96, "peak_overload_g": 1.69, "limit_violation": 0.68,
                     "effort": 461.4, "t_median_us": 9.2, "t_p99_us": 31.5, "calls": 2500})
    return rows


def test_report_html_at_800px(tmp_path: Path) -> None:
    from edsm_qp.report import run_info, write_report

    rep = write_report(_rows(), [], tmp_path, run_info(["edsm-qp", "compare"]), figures=False)
    page = Path(rep["html"]).read_text(encoding="utf-8").replace("</body>", PROBE + "</body>")
    probe = tmp_path / "probe.html"
    probe.write_text(page, encoding="utf-8")
    flags = [BROWSER, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
             "--no-first-run", "--disable-background-networking", "--disable-component-update",
             "--disable-sync", f"--user-data-dir={tmp_path / 'profile'}", "--window-size=800,2000",
             "--hide-scrollbars"]
    dom = subprocess.run([*flags, "--dump-dom", probe.as_uri()], capture_output=True,
                         text=True, timeout=90)
    m = re.search(r"<title>W=(\d+) doc=(\d+) cut=(\d+) wrapped=(\d+) verdict=(\d+)</title>",
                  dom.stdout)
    assert m, dom.stderr[-2000:]
    width, doc, cut, wrapped, verdict = (int(g) for g in m.groups())
    assert width == 800
    assert doc <= width, "the page scrolls sideways"
    assert cut == 0, "a table is cut off on the right"
    assert wrapped == 0, "a table cell wraps (e.g. 'paper-\\ncase1', '4.44e-\\n16')"
    assert verdict == 0, "the summary table does not fit 800 px"
    shot = tmp_path / "shot.png"
    subprocess.run([*flags, f"--screenshot={shot}", Path(rep["html"]).as_uri()],
                   capture_output=True, timeout=90)
    from matplotlib.image import imread

    img = imread(str(shot))[..., :3]
    assert img.shape[1] == 800
    red = np.all(np.abs(img - np.array([0xF6, 0xB8, 0xB8]) / 255) < 0.03, axis=-1)
    assert red.sum() > 500, "no collision / violation cell drawn red in the screenshot"
