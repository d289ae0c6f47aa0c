"""The report's document model: one list of blocks, rendered as Markdown and as HTML."""

from __future__ import annotations

from pathlib import Path

import pytest

import edsm_qp.report as report
from edsm_qp.report.documents import (
    Code,
    Heading,
    Image,
    ItemList,
    Paragraph,
    Table,
    render_html,
    render_markdown,
    write_documents,
)

#: The public names of the single-file ``edsm_qp.report`` before it became a package.
OLD_NAMES = (
    "DS_SUMMARY", "HIGHER_IS_BETTER", "KINDS", "KindReport", "LOWER_IS_BETTER", "PARAM_UNITS",
    "PLOT_HINT", "SWEEP_LABELS", "TERMINAL_HEADERS", "TERMINAL_SKIP", "TERMINAL_WIDTH", "TIMING",
    "UAV_SUMMARY", "VIOLATION_TOL", "format_table", "load_results", "load_traces",
    "make_figures", "method_verdicts", "plotting_available", "rank_methods", "recommendation",
    "register_kind", "run_info", "save_trace", "summarize", "sweep_points", "verdict_sections",
    "wilson", "write_report", "write_sweep_report",
)


def test_every_old_public_name_is_still_there():
    missing = [n for n in OLD_NAMES if not hasattr(report, n)]
    assert not missing
    assert set(report.__all__) <= set(dir(report))


BLOCKS = [
    Heading(2, "Tables & more"),
    Table(["method", "value"], [[("edsm", ""), ("0.5", "best")], [("dsm", "bad"), ("2", "")]],
          css="verdict"),
    Paragraph("plain **bold** <tag>"),
    Paragraph("small print", "note"),
    Paragraph("careful", "quote"),
    ItemList(["first **win**", "second"], ordered=True, bold=True),
    ItemList(["a **b**"]),
    Code("key: value\nother: 1"),
]


def test_markdown_of_each_block():
    md = render_markdown(BLOCKS)
    assert md.split("\n\n") == [
        "## Tables & more",
        "| method | value |\n|---|---|\n| edsm | **0.5** |\n| dsm ✗ | 2 |",
        "plain **bold** <tag>",
        "small print",
        "> careful",
        "1. first **win**\n2. second",
        "* a **b**",
        "```text\nkey: value\nother: 1\n```",
    ]


def test_html_of_each_block():
    page = render_html("t & u", BLOCKS)
    assert page.startswith("<!DOCTYPE html>") and page.endswith("</body></html>")
    assert "<title>t &amp; u</title>" in page
    assert '<h2 id="tables--more">Tables &amp; more</h2>' in page
    assert '<table class="verdict">' in page
    assert '<td class="best">0.5</td>' in page
    # a bad cell carries a glyph beside its colour
    assert '<tr class="bad"><td class="bad">dsm ✗</td><td>2</td></tr>' in page
    assert "<p>plain <strong>bold</strong> &lt;tag&gt;</p>" in page
    assert "<p class='note'>small print</p>" in page
    assert "<p><em>careful</em></p>" in page
    assert "<ol><li>first <strong>win</strong></li><li>second</li></ol>" in page
    assert "<ul><li>a **b**</li></ul>" in page  # bullets carry no markup
    assert "<pre>key: value\nother: 1</pre>" in page


def test_write_documents_links_and_embeds_the_same_figure(tmp_path: Path):
    png = tmp_path / "figures" / "a.png"
    png.parent.mkdir()
    png.write_bytes(b"\x89PNG fake")
    md_path, html_path = write_documents(
        tmp_path, "title", "intro", [("Section", [Paragraph("body")])], {"group": [png]},
        {"command": "edsm-qp x", "versions": {"numpy": "2"}}, "doc", "a note")
    md = md_path.read_text(encoding="utf-8")
    assert md == ("# title\n\nintro\n\n> a note\n\n"
                  "* [Section](#section)\n* [Figures](#figures)\n  * [group](#group)\n"
                  "* [How this was run](#how-this-was-run)\n\n## Section\n\nbody\n\n"
                  "## Figures\n\n### group\n\n![a](figures/a.png)\n\n*group: a*\n\n"
                  "## How this was run\n\n```text\ncommand: edsm-qp x\nversions: numpy 2\n"
                  "```\n")
    page = html_path.read_text(encoding="utf-8")
    assert '<figure><img alt="a" src="data:image/png;base64,' in page
    assert "<figcaption>group: a</figcaption></figure>" in page
    assert '<nav class="toc"><strong>Contents</strong><ul><li><a href="#section">' in page
    assert '<h3 id="group">group</h3>' in page
    assert "<pre>command: edsm-qp x\nversions: numpy 2</pre>" in page
    assert Image(png, "figures/a.png").rel == "figures/a.png"


def test_each_figure_sits_under_its_scenario_table_with_a_caption(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from test_report_browser import _fake_figures, _rows

    from edsm_qp.report import comparison, run_info, write_report

    monkeypatch.setattr(comparison, "make_figures", _fake_figures)
    rep = write_report(_rows(), [{"kind": "ds"}], tmp_path, run_info(["edsm-qp", "compare"]))
    md = Path(rep["markdown"]).read_text(encoding="utf-8")
    assert md.index("* [Summary](#summary)") < md.index("## Summary")  # a table of contents
    for scen in ("fig6-double-integrator", "random-2d", "paper-case1"):
        part = md.split(f"\n### {scen}\n", 1)[1].split("\n## ", 1)[0].split("\n### ", 1)[0]
        table = part.index("\n| method |")
        for what in ("trajectories", "histories"):
            img = part.index(f"](figures/{scen}_{what}.png)")
            assert table < img, f"{scen} {what}: the figure is not under its table"
            caption = part[img:].split("\n\n", 2)[1]
            assert caption.startswith("*") and scen in caption
    # scenario descriptions state horizon and tolerances; methods are described
    fig6 = md.split("\n### fig6-double-integrator\n", 1)[1]
    assert "horizon" in fig6.split("\n", 2)[1] and "input limit" in fig6.split("\n", 2)[1]
    assert "## Methods" in md and "**cbf-qp** — nominal reference + standard CBF-QP" in md
