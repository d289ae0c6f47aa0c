"""``.. edsm-qp-cli::`` — the CLI reference, rendered from the real ``argparse`` parser.

Each sub-command gets a section with its ``--help`` text exactly as ``edsm-qp <command> --help``
prints it, so the page cannot drift from the code.
"""

from __future__ import annotations

import argparse
import os

from docutils import nodes
from sphinx.util.docutils import SphinxDirective


def subcommands(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    """The sub-parsers of ``parser`` by name, in the order they were added."""
    out: dict[str, argparse.ArgumentParser] = {}
    for action in parser._actions:  # argparse keeps sub-parsers only here
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                out.setdefault(name, sub)
    return out


def help_text(parser: argparse.ArgumentParser, width: int = 92) -> str:
    """``parser.format_help()`` at a fixed width (the terminal's width must not leak in)."""
    old = os.environ.get("COLUMNS")
    os.environ["COLUMNS"] = str(width)
    try:
        return parser.format_help()
    finally:
        if old is None:
            os.environ.pop("COLUMNS", None)
        else:
            os.environ["COLUMNS"] = old


class CliReference(SphinxDirective):
    """Render ``edsm-qp --help`` and every ``edsm-qp <command> --help``."""

    has_content = False

    def run(self) -> list[nodes.Node]:
        from edsm_qp.cli import build_parser

        parser = build_parser()
        result: list[nodes.Node] = []
        top = nodes.section(ids=["cli-edsm-qp"])
        top += nodes.title(text="edsm-qp")
        top += nodes.literal_block(text=help_text(parser), language="text")
        result.append(top)
        for name, sub in subcommands(parser).items():
            sec = nodes.section(ids=[f"cli-{name}"])
            sec += nodes.title(text=f"edsm-qp {name}")
            sec += nodes.literal_block(text=help_text(sub), language="text")
            result.append(sec)
        return result


def setup(app):  # noqa: ANN001, ANN201 - Sphinx's extension protocol
    app.add_directive("edsm-qp-cli", CliReference)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
