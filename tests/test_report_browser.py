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
  let cut = 0, wrapped = 0, verdictTooWide = 0, wide = 0, unstuck = 0, noglyph = 0, over = 0;
  const overs = [];
  for (const t of document.querySelectorAll('table')) {
    const box = t.parentElement, r = t.getBoundingClientRect();
    const scrolls = getComputedStyle(box).overflowX === 'auto';
    if (r.right > W + 1 && !scrolls) cut++;
    if (box.getBoundingClientRect().right > W + 1) wide++;
    // the table itself fits the page (no scrolling inside its box either)
    if (t.scrollWidth > W || r.right > W + 1) { over++; overs.push(t.scrollWidth); }
    if (r.width > box.clientWidth + 1) {  // it scrolls: its first column must stay in view
      const first = t.querySelector('td');
      if (!first || getComputedStyle(first).position !== 'sticky') unstuck++;
    }
    if (t.classList.contains('verdict') && r.width > box.clientWidth + 1) verdictTooWide++;
    for (const td of t.querySelectorAll('td.bad')) if (!td.textContent.includes('✗')) noglyph++;
    for (const td of t.querySelectorAll('td')) {
      const lh = parseFloat(getComputedStyle(td).lineHeight) || 16;
      if (td.getBoundingClientRect().height > 2.2 * lh) wrapped++;
    }
  }
  const h2 = document.querySelectorAll('h2').length;
  let toc = 0, dead = 0;
  for (const a of document.querySelectorAll('nav.toc a')) {
    toc++;
    if (!document.getElementById(a.getAttribute('href').slice(1))) dead++;
  }
  let figs = 0, uncaptioned = 0;
  for (const img of document.querySelectorAll('img')) {
    figs++;
    const cap = img.closest('figure') && img.closest('figure').querySelector('figcaption');
    if (!cap || cap.textContent.trim().length < 20) uncaptioned++;
  }
  document.title = `W=${W} doc=${doc} cut=${cut} wrapped=${wrapped} verdict=${verdictTooWide}` +
    ` wide=${wide} unstuck=${unstuck} noglyph=${noglyph} h2=${h2} toc=${toc} dead=${dead}` +
    ` figs=${figs} uncaptioned=${uncaptioned} over=${over} [${overs.join(',')}]`;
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


def _fake_figures(traces: list, fig_dir: Path) -> dict[str, list[Path]]:
    """Two small PNGs per scenario instead of the real figures (the page is under test)."""
    from matplotlib.image import imsave

    fig_dir.mkdir(parents=True, exist_ok=True)
    out = {}
    for scen in ("fig6-double-integrator", "random-2d", "paper-case1"):
        out[scen] = []
        for what in ("trajectories", "histories"):
            p = fig_dir / f"{scen}_{what}.png"
            imsave(p, np.linspace(0, 1, 600 * 200).reshape(200, 600))
            out[scen].append(p)
    return out


def test_report_html_at_800px(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from edsm_qp.report import comparison, run_info, write_report

    monkeypatch.setattr(comparison, "make_figures", _fake_figures)
    rep = write_report(_rows(), [{"kind": "ds"}], tmp_path, run_info(["edsm-qp", "compare"]))
    page = Path(rep["html"]).read_text(encoding="utf-8").replace("</body>", PROBE + "</body>")
    probe = tmp_path / "probe.html"
    probe.write_text(page, encoding="utf-8")
    flags = [BROWSER, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
             "--no-first-run", "--disable-background-networking", "--disable-component-update",
             "--disable-sync", f"--user-data-dir={tmp_path / 'profile'}", "--window-size=800,2000",
             "--hide-scrollbars"]
    dom = subprocess.run([*flags, "--dump-dom", probe.as_uri()], capture_output=True,
                         text=True, timeout=90)
    m = re.search(r"<title>W=(\d+) doc=(\d+) cut=(\d+) wrapped=(\d+) verdict=(\d+) wide=(\d+) "
                  r"unstuck=(\d+) noglyph=(\d+) h2=(\d+) toc=(\d+) dead=(\d+) figs=(\d+) "
                  r"uncaptioned=(\d+) over=(\d+) \[([\d,]*)\]</title>", dom.stdout)
    assert m, dom.stderr[-2000:]
    (width, doc, cut, wrapped, verdict, wide, unstuck, noglyph, h2, toc, dead, figs,
     uncaptioned, over) = (int(g) for g in m.groups()[:-1])
    assert over == 0, f"a table is wider than the page: scrollWidth {m.groups()[-1]} > {width}"
    assert wide == 0, "a table (its scroll box) is wider than the page"
    assert unstuck == 0, "a table scrolls sideways but its first column does not stay"
    assert noglyph == 0, "a red cell without the ✗ glyph (colour alone)"
    assert toc >= h2 >= 5 and dead == 0, "no table of contents, or a link to nowhere"
    assert figs == 7 and uncaptioned == 0, "a figure without a caption"  # 3 × 2 + latency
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
