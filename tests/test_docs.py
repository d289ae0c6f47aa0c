"""The documentation's contracts: every public name is in the API reference, every example is
a gallery page with its figure, the CLI reference covers every sub-command, the comparison
tables render from a results file, and the files pyproject.toml and the README name exist.

The Sphinx build itself (``sphinx-build -W``) runs in ``.ci/run``; these tests are the fast part.
"""

from __future__ import annotations

import importlib
import re
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"
sys.path.insert(0, str(DOCS / "_ext"))
sys.path.insert(0, str(DOCS))

PUBLIC_MODULES = ("edsm_qp", "edsm_qp.qp", "edsm_qp.guidance", "edsm_qp.compare", "edsm_qp.bench",
                  "edsm_qp.sim", "edsm_qp.report")

_DIRECTIVE = re.compile(
    r"^\.\. (?:auto(?:class|function|exception|data|module)|py:(?:data|module|function|class))"
    r":: (\S+)",
    re.M,
)
_MODULE = re.compile(r"^\.\. (?:currentmodule|module|py:module):: (\S+)", re.M)


def documented_names() -> set[str]:
    """Fully qualified names of every object the API pages document (reST directives)."""
    names: set[str] = set()
    for page in sorted((DOCS / "api").glob("*.rst")):
        module = "edsm_qp"
        for line in page.read_text(encoding="utf-8").splitlines():
            m = _MODULE.match(line)
            if m:
                module = m.group(1)
                continue
            d = _DIRECTIVE.match(line)
            if d:
                target = d.group(1)
                names.add(target if target.startswith("edsm_qp") else f"{module}.{target}")
    return names


@pytest.mark.parametrize("module_name", PUBLIC_MODULES)
def test_every_public_name_is_in_the_api_reference(module_name):
    module = importlib.import_module(module_name)
    documented = documented_names()
    # A re-export counts when the same object is documented under another public module.
    objects = {}
    for name in documented:
        mod, _, attr = name.rpartition(".")
        try:
            objects[name] = getattr(importlib.import_module(mod), attr)
        except (ImportError, AttributeError):
            continue
    missing = []
    for name in module.__all__:
        full = f"{module_name}.{name}"
        if full in documented:
            continue
        obj = getattr(module, name)
        if isinstance(obj, type) or callable(obj):
            if any(o is obj for o in objects.values()):
                continue
        missing.append(full)
    assert not missing, f"add to docs/api/*.rst: {missing}"


def test_api_pages_name_nothing_that_does_not_exist():
    stale = []
    for name in documented_names():
        mod, _, attr = name.rpartition(".")
        try:
            module = importlib.import_module(name)  # a module directive
            continue
        except ImportError:
            module = importlib.import_module(mod)
        if not hasattr(module, attr):
            stale.append(name)
    assert not stale, f"docs/api/*.rst documents names that are gone: {stale}"


_CLASS = re.compile(r"^\.\. auto(?:class|exception):: (\S+)\n((?:\n|   .*\n)*)", re.M)
_EXAMPLE = re.compile(r"^   \.\. code-block:: python\n\n((?:      .*\n|\n)+)", re.M)


def api_examples() -> list[tuple[str, str]]:
    """``(page:class, code)`` of the example under each class of the API pages."""
    out = []
    for page in sorted((DOCS / "api").glob("*.rst")):
        for m in _CLASS.finditer(page.read_text(encoding="utf-8")):
            ex = _EXAMPLE.search(m.group(2))
            code = "" if ex is None else "\n".join(ln[6:] for ln in ex.group(1).splitlines())
            out.append((f"{page.stem}:{m.group(1)}", code))
    return out


def test_every_class_in_the_api_reference_has_an_example():
    examples = api_examples()
    assert len(examples) > 40
    missing = [name for name, code in examples if not code.strip()]
    # one example serves the whole error hierarchy (it is shown under the base class)
    missing = [n for n in missing if not n.startswith("errors:") or n == "errors:EDSMError"]
    assert not missing, f"add a short example under these classes: {missing}"


@pytest.mark.parametrize("name, code", [e for e in api_examples() if e[1].strip()],
                         ids=[e[0] for e in api_examples() if e[1].strip()])
def test_api_example_runs(name, code, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    exec(compile(code, f"docs/api {name}", "exec"), {"__name__": "api_example"})  # noqa: S102


def example_scripts() -> list[Path]:
    """The gallery's scripts: ``examples/*.py`` without the ``_`` helpers."""
    return sorted(p for p in (ROOT / "examples").glob("*.py") if not p.name.startswith("_"))


def test_every_example_is_a_gallery_page_with_its_figure():
    import ast

    import conf

    scripts = example_scripts()
    assert {s.stem for s in scripts} >= {"fig5_free_vectors", "fig6_double_integrator"}
    gallery = conf.sphinx_gallery_conf
    assert (ROOT / "examples" / "GALLERY_HEADER.txt").is_file()
    assert re.search(gallery["ignore_pattern"], "_plotting.py")
    assert set(conf.NOT_RUN) <= {s.stem for s in scripts}, "NOT_RUN names a script that is gone"
    docs = {}
    for script in scripts:
        text = script.read_text(encoding="utf-8")
        doc = ast.get_docstring(ast.parse(text), clean=False) or ""
        docs[script.stem] = doc
        lines = doc.strip("\n").splitlines()
        # sphinx-gallery's header: a reST title (text, then '=' as long), then a description
        assert len(lines) > 3 and lines[0].strip() and lines[1] == "=" * len(lines[0]), (
            f"{script.name}: the docstring must open with a reST title for the gallery")
        assert not re.search(gallery["ignore_pattern"], str(script))
        runs = re.search(gallery["filename_pattern"], str(script)) is not None
        assert runs == (script.stem not in conf.NOT_RUN), script.name
        png = DOCS / "img" / "examples" / f"{script.stem}.png"
        if re.search(r"\bsave(?:fig)?\(", text):  # scripts that draw a figure
            assert png.exists(), f"run `python docs/make_figures.py {script.stem}` and commit {png}"
            if not runs:  # the page shows the committed figure, and uses it as thumbnail
                assert f".. image:: /img/examples/{png.name}" in doc
                assert f'sphinx_gallery_thumbnail_path = "img/examples/{png.name}"' in text
        if not runs:
            txt = DOCS / "img" / "examples" / f"{script.stem}.txt"
            assert txt.exists() and f".. literalinclude:: /img/examples/{txt.name}" in doc
    # a scenario family per built-in scenario, named in the script that walks through it
    families = " ".join(m.group(1) for d in docs.values()
                        if (m := re.search(r"\*Scenario family:\*(.*?)(?:\n\s*\n|$)", d, re.S)))
    from edsm_qp.compare import builtin_ds_scenarios
    from edsm_qp.guidance import list_scenarios

    for name in [*builtin_ds_scenarios(), *list_scenarios()]:
        assert f"``{name}``" in families, f"no example's scenario family names {name!r}"


def test_cli_reference_covers_every_subcommand():
    pytest.importorskip("sphinx")
    import cli_reference

    from edsm_qp.cli import build_parser

    parser = build_parser()
    subs = cli_reference.subcommands(parser)
    assert set(subs) == {"compare", "report", "sweep", "bench", "scenarios"}
    for sub in subs.values():
        text = cli_reference.help_text(sub)
        for action in sub._actions:
            for opt in action.option_strings:
                assert opt in text


def test_compare_tables_render_from_results():
    import make_tables

    def row(kind, scen, method, **kw):
        base = {"kind": kind, "scenario": scen, "method": method, "seed": 0, "status": "ok",
                "n_traj": 2, "collisions": 0, "min_clearance": 0.1}
        return base | kw

    data = {
        "meta": {"command": "edsm-qp compare", "wall_time_s": 1.5, "execution": "sequential",
                 "versions": {"python": "3"}},
        "rows": [
            row("ds", "s", "nominal", collisions=2, min_clearance=-0.5, t_median_us=5.0),
            row("ds", "s", "edsm", upper_violation=0.0, t_median_us=20.0),
            row("ds", "s", "dsm+qp", solver_failures=0, t_median_us=90.0),
            row("uav", "u", "pn+edsm", peak_overload_g=2.0, min_clearance=11.0),
        ],
    }
    text = make_tables.render(data, "test machine", "results.json")
    assert ".. |edsm-collisions| replace:: 0" in text
    assert ".. |nominal-collisions| replace:: 2" in text
    assert ".. |dsm-qp-t-median| replace:: 90" in text
    assert ".. |pn-edsm-peak-g| replace:: 2" in text
    assert "test machine" in text and ".. end of substitutions" in text
    # every substitution choosing.rst quotes is one the generator defines
    quoted = set(re.findall(r"\|([a-z0-9-]+)\|", (DOCS / "choosing.rst").read_text("utf-8")))
    defined = set(re.findall(r"^\.\. \|([a-z0-9-]+)\| replace::",
                             (DOCS / "generated" / "compare.rst").read_text("utf-8"), re.M))
    assert quoted <= defined, f"choosing.rst quotes undefined numbers: {quoted - defined}"


def test_licence_changelog_and_citation_exist():
    pyproject = (ROOT / "pyproject.toml").read_text(encoding="utf-8")
    assert 'license = { text = "MIT" }' in pyproject
    assert (ROOT / "LICENSE").read_text(encoding="utf-8").startswith("MIT License")
    version = re.search(r'^version = "([^"]+)"', pyproject, re.M).group(1)
    assert f"## [{version}]" in (ROOT / "CHANGELOG.md").read_text(encoding="utf-8")
    cff = (ROOT / "CITATION.cff").read_text(encoding="utf-8")
    assert "cff-version: 1.2.0" in cff and f"version: {version}" in cff
    assert "preferred-citation:" in cff and "Chinese Journal of Aeronautics" in cff


def test_readme_points_at_files_that_exist():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    assert "MATH.md" not in readme, "the README must not cite the internal design note"
    for target in re.findall(r"\]\(([^)#:]+)\)", readme):
        assert (ROOT / target).exists(), f"README links to a missing file: {target}"
