"""The report documents, built once from one model and rendered as Markdown and as HTML.

A document is a list of :data:`Block` values (headings, paragraphs, tables with marked cells,
lists, code, images); :func:`render_markdown` and :func:`render_html` turn the same blocks into
``report.md`` and a self-contained ``report.html`` (figures embedded as base64 PNGs, best
values green, collisions and violations red, tables that scroll instead of being cut off).
:func:`write_documents` assembles a whole report: title, intro, an optional note, the
sections, the figures and the "how this was run" block.
"""

from __future__ import annotations

import base64
import html
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

__all__ = [
    "Block",
    "Code",
    "Heading",
    "Image",
    "ItemList",
    "PAGE_TABLE_PX",
    "Paragraph",
    "Table",
    "anchor",
    "fit_table",
    "how_run",
    "inline_html",
    "render_html",
    "render_html_body",
    "render_markdown",
    "write_documents",
]


@dataclass(frozen=True)
class Heading:
    """A heading of ``level`` 1 (the title) to 3."""

    level: int
    text: str


@dataclass(frozen=True)
class Paragraph:
    """A paragraph; ``**bold**`` is kept in Markdown and becomes ``<strong>`` in HTML.

    ``style``: ``""`` plain, ``"note"`` small print, ``"quote"`` a quoted note (Markdown
    ``>``, HTML emphasis).
    """

    text: str
    style: str = ""


@dataclass(frozen=True)
class Table:
    """A table of cells ``(text, mark)``; mark ``"best"`` is bold (green), ``"bad"`` ✗ (red).

    ``css``: an extra class of the HTML table (``"verdict"``).
    """

    header: Sequence[str]
    rows: Sequence[Sequence[tuple[str, str]]]
    css: str = ""


@dataclass(frozen=True)
class ItemList:
    """A numbered (``ordered``) or bulleted list; ``bold``: items carry ``**bold**`` markup."""

    items: Sequence[str]
    ordered: bool = False
    bold: bool = False


@dataclass(frozen=True)
class Code:
    """Preformatted text."""

    text: str


@dataclass(frozen=True)
class Image:
    """A PNG figure at ``path``, linked as ``rel`` from the Markdown file, with a caption
    under it saying what it shows (``""``: none)."""

    path: Path
    rel: str
    caption: str = ""


@dataclass(frozen=True)
class Toc:
    """A table of contents: ``(level, heading text)`` entries (levels 2 and 3), linked to the
    headings' anchors (:func:`anchor`)."""

    entries: Sequence[tuple[int, str]]


Block = Heading | Paragraph | Table | ItemList | Code | Image | Toc

_CSS = """
body{font-family:system-ui,sans-serif;max-width:1200px;margin:2em auto;padding:0 1em;color:#222}
.scroll{max-width:100%;overflow-x:auto}
table{border-collapse:separate;border-spacing:0;margin:1em 0;font-size:12.5px}
table.verdict{font-size:12px}
th,td{border:1px solid #ccc;padding:3px 6px;text-align:right;white-space:nowrap;background:#fff}
table.verdict th,table.verdict td{padding:3px 4px}
th{background:#f0f0f0;white-space:normal;vertical-align:bottom}
td:first-child,td:nth-child(2){text-align:left}
table.verdict td:nth-child(2){text-align:left}
th:first-child,td:first-child{position:sticky;left:0;z-index:1;box-shadow:2px 0 2px #ddd}
td.best{background:#d8f5d0;font-weight:bold}
tr.bad td{background:#fdecec}
tr.bad td.bad,td.bad{background:#f6b8b8;color:#8b0000;font-weight:bold}
p.note{font-size:13px;color:#444}
nav.toc{font-size:14px;border:1px solid #ddd;padding:0.4em 1em;display:inline-block}
nav.toc ul{margin:0.2em 0;padding-left:1.2em}
figure{margin:1em 0}
figcaption{font-size:13px;color:#333;margin-top:0.3em}
pre{background:#f6f6f6;padding:0.8em;overflow-x:auto;white-space:pre-wrap}
img{max-width:100%;height:auto;border:1px solid #eee}
"""


def anchor(text: str) -> str:
    """The id of a heading, as GitHub makes it for Markdown: lower case, punctuation left out,
    spaces as ``-``."""
    keep = "".join(ch for ch in text.lower() if ch.isalnum() or ch in " -_")
    return keep.replace(" ", "-")


def inline_html(text: str) -> str:
    """Escape ``text`` for HTML and turn Markdown ``**bold**`` into ``<strong>``."""
    parts = html.escape(text).split("**")
    return "".join(f"<strong>{p}</strong>" if i % 2 else p for i, p in enumerate(parts))


# -- Markdown ---------------------------------------------------------------------------------
def _md_cell(text: str, mark: str) -> str:
    text = text.replace("|", "\\|")  # a pipe in a cell would end it
    return f"**{text}**" if mark == "best" else f"{text} ✗" if mark == "bad" else text


def _md_block(b: Block) -> str:
    if isinstance(b, Heading):
        return f"{'#' * b.level} {b.text}"
    if isinstance(b, Paragraph):
        return f"> {b.text}" if b.style == "quote" else b.text
    if isinstance(b, Table):
        lines = ["| " + " | ".join(_md_cell(h, "") for h in b.header) + " |",
                 "|" + "---|" * len(b.header)]
        lines += ["| " + " | ".join(_md_cell(c, m) for c, m in row) + " |" for row in b.rows]
        return "\n".join(lines)
    if isinstance(b, Toc):
        return "\n".join(f"{'  ' * (lv - 2)}* [{t}](#{anchor(t)})" for lv, t in b.entries)
    if isinstance(b, ItemList):
        return "\n".join(f"{i}. {t}" if b.ordered else f"* {t}" for i, t in enumerate(b.items, 1))
    if isinstance(b, Code):
        return f"```text\n{b.text}\n```" if b.text else "```text\n```"
    img = f"![{b.path.stem}]({b.rel})"
    return f"{img}\n\n*{b.caption}*" if b.caption else img


def render_markdown(blocks: Sequence[Block]) -> str:
    """The blocks as Markdown, separated by blank lines."""
    return "\n\n".join(_md_block(b) for b in blocks)


# -- HTML -------------------------------------------------------------------------------------
def _html_cell(text: str, mark: str) -> str:
    """A cell; a bad one carries ✗ beside its colour (readable without colour)."""
    if mark == "bad":
        return f'<td class="bad">{html.escape(text)} ✗</td>'
    return f'<td class="{mark}">{html.escape(text)}</td>' if mark else \
        f"<td>{html.escape(text)}</td>"


#: Width a table may take on an 800 px page (800 less the body's padding and a margin) [px].
PAGE_TABLE_PX = 740


def _column_px(header: str, cells: Sequence[str]) -> float:
    """An estimate of a column's rendered width [px] (12.5 px font: ~7.2 px a character, the
    header wrapping at its spaces, a bad cell's " ✗", 14 px padding and border)."""
    word = max((len(w) for w in header.split()), default=0)
    text = max((len(c) for c in cells), default=0)
    return 7.2 * max(word, text) + 14.0


def fit_table(table: Table, width_px: float = PAGE_TABLE_PX) -> list[Table]:
    """``table`` split into tables of at most ``width_px`` (estimated, :func:`_column_px`),
    each repeating the first column (the method), so that none is wider than the page and no
    column scrolls out of view; one table when it fits."""
    if not table.rows:
        return [table]
    texts = [[c + (" ✗" if m == "bad" else "") for c, m in row] for row in table.rows]
    px = [_column_px(h, [r[j] for r in texts]) for j, h in enumerate(table.header)]
    parts: list[list[int]] = []
    cur, used = [0], px[0]
    for j in range(1, len(px)):
        if used + px[j] > width_px and len(cur) > 1:
            parts.append(cur)
            cur, used = [0], px[0]
        cur.append(j)
        used += px[j]
    parts.append(cur)
    return [Table([table.header[j] for j in cols], [[row[j] for j in cols] for row in table.rows],
                  table.css) for cols in parts]


def _html_block(b: Block) -> str:
    if isinstance(b, Heading):
        return f'<h{b.level} id="{anchor(b.text)}">{html.escape(b.text)}</h{b.level}>'
    if isinstance(b, Toc):
        def link(t: str) -> str:
            return f'<a href="#{anchor(t)}">{html.escape(t)}</a>'

        items: list[tuple[str, list[str]]] = []
        for lv, t in b.entries:
            if lv <= 2 or not items:
                items.append((t, []))
            else:
                items[-1][1].append(t)
        lis = "".join(f"<li>{link(t)}" + (f"<ul>{''.join(f'<li>{link(c)}</li>' for c in sub)}"
                                           "</ul>" if sub else "") + "</li>"
                      for t, sub in items)
        return f'<nav class="toc"><strong>Contents</strong><ul>{lis}</ul></nav>'
    if isinstance(b, Paragraph):
        if b.style == "quote":
            return f"<p><em>{inline_html(b.text)}</em></p>"
        cls = " class='note'" if b.style == "note" else ""
        return f"<p{cls}>{inline_html(b.text)}</p>"
    if isinstance(b, Table):
        cls = f' class="{b.css}"' if b.css else ""
        out = [f'<div class="scroll"><table{cls}>',
               "<tr>" + "".join(f"<th>{html.escape(h)}</th>" for h in b.header) + "</tr>"]
        for row in b.rows:
            bad = ' class="bad"' if any(m == "bad" for _, m in row) else ""
            out.append(f"<tr{bad}>" + "".join(_html_cell(c, m) for c, m in row) + "</tr>")
        out.append("</table></div>")
        return "\n".join(out)
    if isinstance(b, ItemList):
        tag = "ol" if b.ordered else "ul"
        text = inline_html if b.bold else html.escape
        return f"<{tag}>" + "".join(f"<li>{text(t)}</li>" for t in b.items) + f"</{tag}>"
    if isinstance(b, Code):
        return f"<pre>{html.escape(b.text)}</pre>"
    data = base64.b64encode(b.path.read_bytes()).decode("ascii")
    img = f'<img alt="{html.escape(b.path.stem)}" src="data:image/png;base64,{data}">'
    cap = f"<figcaption>{inline_html(b.caption)}</figcaption>" if b.caption else ""
    return f"<figure>{img}{cap}</figure>"


def render_html_body(blocks: Sequence[Block]) -> str:
    """The blocks as HTML elements, one a line (the body of :func:`render_html`)."""
    return "\n".join(_html_block(b) for b in blocks)


def render_html(title: str, blocks: Sequence[Block]) -> str:
    """A self-contained HTML page of the blocks (the style sheet inline)."""
    head = [f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{html.escape(title)}"
            "</title>",
            "<meta name='viewport' content='width=device-width, initial-scale=1'>",
            f"<style>{_CSS}</style></head><body>"]
    return "\n".join([*head, render_html_body(blocks), "</body></html>"])


# -- whole documents --------------------------------------------------------------------------
def how_run(meta: Mapping[str, Any]) -> Code:
    """The "how this was run" block: one ``key: value`` line per entry of ``meta``."""
    lines = []
    for key, value in meta.items():
        if key == "versions":
            value = ", ".join(f"{k} {v}" for k, v in value.items())
        lines.append(f"{key}: {value}")
    return Code("\n".join(lines))


def write_documents(
    out: Path,
    title: str,
    intro: str,
    sections: Sequence[tuple[str, Sequence[Block]]],
    figures: Mapping[str, Sequence[Path | Image]],
    meta: Mapping[str, Any],
    stem: str,
    note: str | None,
) -> tuple[Path, Path]:
    """Write ``<stem>.md`` and ``<stem>.html`` in ``out``; return their paths.

    Parameters
    ----------
    out
        Output directory (the figures are linked relative to it).
    title, intro
        The document's title and first paragraph.
    sections
        ``(heading, blocks)`` per section, in order.
    figures
        ``{group: [png paths or captioned images]}``: a "Figures" section with a sub-heading
        per group (a comparison puts its figures inside its sections instead).
    meta
        The "how this was run" entries (last section).
    stem
        File name without suffix.
    note
        A quoted note under the intro (e.g. that matplotlib is missing), or ``None``.
    """
    body: list[Block] = []
    for heading, blocks_ in sections:
        body += [Heading(2, heading), *blocks_]
    if figures:
        body.append(Heading(2, "Figures"))
        for group, paths in figures.items():
            body.append(Heading(3, group))
            body += [p if isinstance(p, Image) else
                     Image(p, p.relative_to(out).as_posix(), f"{group}: {p.stem}")
                     for p in paths]
    body += [Heading(2, "How this was run"), how_run(meta)]
    toc = Toc([(b.level, b.text) for b in body if isinstance(b, Heading) and b.level in (2, 3)])
    blocks: list[Block] = [Heading(1, title), Paragraph(intro)]
    if note:
        blocks.append(Paragraph(note, "quote"))
    blocks += [toc, *body]
    md_path = out / f"{stem}.md"
    html_path = out / f"{stem}.html"
    md_path.write_text(render_markdown(blocks) + "\n", encoding="utf-8")
    html_path.write_text(render_html(title, blocks), encoding="utf-8")
    return md_path, html_path
