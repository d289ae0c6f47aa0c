"""The built documentation in a real headless browser (Chromium) with networking disabled: the
mathematics page's formulas render (MathJax is bundled with the site), no page loads anything
from the web, and every gallery page shows its figure.

Needs a built site: ``EDSM_QP_DOCS_HTML`` (a folder holding ``index.html``) or
``docs/_build/html``; ``.ci/run`` builds the site and then runs this file. Building here would
run the gallery's examples (minutes), so without a site the test skips and says how to build
one. Skipped where no Chromium is installed (Debian: ``apt-get install -y chromium``).
"""

from __future__ import annotations

import html
import os
import re
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
BROWSER = next((b for b in ("chromium", "chromium-browser", "google-chrome") if shutil.which(b)),
               None)


def _site() -> Path | None:
    for cand in (os.environ.get("EDSM_QP_DOCS_HTML"), ROOT / "docs" / "_build" / "html"):
        if cand and (Path(cand) / "index.html").is_file():
            return Path(cand).resolve()
    return None


SITE = _site()
pytestmark = [
    pytest.mark.skipif(BROWSER is None, reason="no chromium / google-chrome on PATH "
                       "(Debian: apt-get install -y chromium)"),
    pytest.mark.skipif(SITE is None, reason="no built documentation: run `sphinx-build -b html "
                       "docs docs/_build/html` (or set EDSM_QP_DOCS_HTML to a built site)"),
]

#: Chromium with every network path closed: a proxy on the discard port for everything but
#: loopback, and a resolver that resolves no name; under ``unshare -n`` (an empty network
#: namespace) where the kernel allows it.
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--proxy-server=127.0.0.1:9", "--proxy-bypass-list=<-loopback>",
         "--host-resolver-rules=MAP * ~NOTFOUND", "--window-size=1280,1600", "--hide-scrollbars"]


def _offline_prefix() -> list[str]:
    unshare = shutil.which("unshare")
    if unshare and subprocess.run([unshare, "-n", "true"], capture_output=True).returncode == 0:
        return [unshare, "-n"]
    return []


def _dump(page: Path, profile: Path, budget_ms: int = 10_000) -> str:
    cmd = [*_offline_prefix(), str(BROWSER), *FLAGS, f"--user-data-dir={profile}",
           f"--virtual-time-budget={budget_ms}", "--dump-dom", page.as_uri()]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert proc.stdout.strip(), proc.stderr[-2000:]
    return proc.stdout


def _visible_text(dom: str) -> str:
    """The page's text as a reader sees it: no scripts, styles or tags, entities decoded."""
    dom = re.sub(r"<(script|style)\b.*?</\1>", " ", dom, flags=re.S | re.I)
    return html.unescape(re.sub(r"<[^>]+>", " ", dom))


def test_no_page_loads_anything_from_the_web() -> None:
    assert SITE is not None
    remote = re.compile(r"<(?:script|link|img|iframe)\b[^>]*\b(?:src|href)=\"(?:https?:)?//",
                        re.I)
    offenders = [str(p.relative_to(SITE)) for p in SITE.rglob("*.html")
                 if remote.search(p.read_text(encoding="utf-8"))]
    assert not offenders, f"pages that fetch from the web: {offenders[:10]}"


def test_the_mathematics_page_renders_offline(tmp_path: Path) -> None:
    assert SITE is not None
    page = SITE / "mathematics.html"
    raw = page.read_text(encoding="utf-8")
    inline = raw.count("\\(")
    display = len(re.findall(r'<div class="math notranslate nohighlight">', raw))
    assert inline > 100 and display > 5, "the page's math markup changed; update this test"
    dom = _dump(page, tmp_path / "profile")
    rendered = len(re.findall(r"<mjx-container\b", dom))
    assert rendered >= inline + display, f"{rendered} of {inline + display} formulas rendered"
    assert "<mjx-merror" not in dom, "a formula has a TeX error"
    text = _visible_text(dom)
    for raw_tex in ("\\(", "\\)", "\\[", "\\begin{", "\\end{"):
        assert raw_tex not in text, f"raw LaTeX {raw_tex!r} left in the page's text"


# Opens every gallery page in an iframe of one probe page (one browser start for all) and
# reports, per page, how many images its article has, how many the browser really decoded,
# and the URLs of those it could not load. Reading an iframe's DOM across file:// URLs needs
# --allow-file-access-from-files.
PROBE = """<!doctype html><html><head><title>probe</title></head><body><script>
const pages = %s;
const out = {};
for (const p of pages) {
  const f = document.createElement('iframe');
  f.width = 1280; f.height = 1600; f.src = p;
  f.onload = () => {
    try {
      const imgs = [...f.contentDocument.querySelectorAll('article img')];
      const ok = imgs.filter(i => i.complete && i.naturalWidth > 0);
      out[p] = {n: imgs.length, loaded: ok.length,
                bad: imgs.filter(i => !ok.includes(i)).map(i => i.getAttribute('src')),
                srcs: ok.map(i => i.getAttribute('src'))};
    } catch (e) { out[p] = {error: String(e)}; }
    if (Object.keys(out).length === pages.length) {
      const pre = document.createElement('pre');
      pre.id = 'result'; pre.textContent = JSON.stringify(out);
      document.body.appendChild(pre);
    }
  };
  document.body.appendChild(f);
}
</script></body></html>"""


def test_every_gallery_page_shows_its_figure(tmp_path: Path) -> None:
    import json

    assert SITE is not None
    site = tmp_path / "site"  # the probe is written into a copy, never into the build
    for part in ("tutorials", "_images", "_static"):
        shutil.copytree(SITE / part, site / part)
    scripts = sorted(p for p in (ROOT / "examples").glob("*.py") if not p.name.startswith("_"))
    draws = {p.stem for p in scripts if re.search(r"\bsave(?:fig)?\(", p.read_text("utf-8"))}
    assert draws, "no example draws a figure?"
    pages = [f"{s.stem}.html" for s in scripts]
    for name in pages:
        assert (site / "tutorials" / name).is_file(), f"no gallery page {name}"
    probe = site / "tutorials" / "_probe.html"
    probe.write_text(PROBE % json.dumps([*pages, "index.html"]), encoding="utf-8")
    cmd = [*_offline_prefix(), str(BROWSER), *FLAGS, "--allow-file-access-from-files",
           f"--user-data-dir={tmp_path / 'profile'}", "--virtual-time-budget=10000",
           "--dump-dom", probe.as_uri()]
    dom = subprocess.run(cmd, capture_output=True, text=True, timeout=180).stdout
    m = re.search(r'<pre id="result">(.*?)</pre>', dom, re.S)
    assert m, "the probe did not finish: " + dom[-1000:]
    result = json.loads(html.unescape(m.group(1)))
    for script in scripts:
        r = result[f"{script.stem}.html"]
        assert "error" not in r, r
        assert r["loaded"] == r["n"], f"{script.stem}.html: images that did not load: {r['bad']}"
        if script.stem in draws:  # its figure: an image of a file in the site, decoded
            files = [(site / "tutorials" / s).resolve() for s in r["srcs"]]
            assert any(f.is_file() and f.parent.name == "_images" for f in files), (
                f"{script.stem}.html shows no figure")
    index = result["index.html"]  # the gallery's index: one decoded thumbnail per example
    assert index["loaded"] == index["n"] >= len(scripts), index
