"""The documentation site builds strictly (no broken link, no page outside the nav), and its
generated reference covers every API name, every command and every spec kind."""

import importlib.util
import json
import os
import subprocess
import sys

import pytest

import atbmw_tool

from .conftest import ROOT

_spec = importlib.util.spec_from_file_location("docs_reference", ROOT / "tools" / "docs_reference.py")
docs_reference = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(docs_reference)

needs_mkdocs = pytest.mark.skipif(
    importlib.util.find_spec("mkdocs") is None or importlib.util.find_spec("mkdocstrings") is None,
    reason="the docs extra is not installed (pip install -e '.[docs]'; make test installs it)")


@needs_mkdocs
def test_one_api_page_builds_strictly_with_the_sites_configuration(tmp_path):
    """The site's theme, plugins and extensions, strict, on one page: ``at.simulate``'s API
    reference, rendered from its docstring. The whole site builds in the slow suite."""
    import yaml

    config = yaml.safe_load((ROOT / "mkdocs.yml").read_text())
    docs = tmp_path / "docs"
    docs.mkdir()
    (docs / "index.md").write_text("# Python API\n\n" + docs_reference.api_block("simulate"))
    config.update(docs_dir=str(docs), site_dir=str(tmp_path / "site"), nav=[{"API": "index.md"}])
    config.pop("hooks")
    config.pop("extra_css")
    python = config["plugins"][1]["mkdocstrings"]["handlers"]["python"]
    python["paths"] = [str(ROOT)]
    python["options"]["extensions"] = [str(ROOT / e) for e in python["options"]["extensions"]]
    (tmp_path / "mkdocs.yml").write_text(yaml.safe_dump(config, sort_keys=False))
    env = dict(os.environ, NO_MKDOCS_2_WARNING="1")
    res = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "-f",
                          str(tmp_path / "mkdocs.yml")], cwd=tmp_path, capture_output=True,
                         text=True, env=env)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    page = (tmp_path / "site" / "index.html").read_text()
    assert 'id="atbmw_tool.simulate"' in page and 'id="at.simulate"' in page
    assert "Parameters" in page and "Examples" in page


@needs_mkdocs
@pytest.mark.slow  # the whole site: every API name and command page (10 s)
def test_the_site_builds_strictly(tmp_path):
    env = dict(os.environ, NO_MKDOCS_2_WARNING="1")
    res = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir",
                          str(tmp_path / "site")], cwd=ROOT, capture_output=True, text=True, env=env)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    api = "".join(p.read_text() for p in (tmp_path / "site" / "reference" / "api").glob("*/index.html"))
    for name in atbmw_tool.__all__:
        if name != "__version__":
            assert api.count(f'id="atbmw_tool.{name}"') == 1, name
    for command, _ in docs_reference._commands():
        page = tmp_path / "site" / "reference" / "commands" / command.replace(" ", "-") / "index.html"
        assert f"Usage: atbmw {command}" in page.read_text(), command


def test_every_command_has_a_generated_page_with_its_help():
    pages = docs_reference.command_pages()
    import typer

    from atbmw_tool.cli.app import app

    group = typer.main.get_command(app)
    for name, cmd in group.commands.items():
        subs = getattr(cmd, "commands", None) or {None: cmd}
        for sub in subs:
            command = name if sub is None else f"{name} {sub}"
            text = pages[f"reference/commands/{command.replace(' ', '-')}.md"]
            assert f"Usage: atbmw {command} [OPTIONS]" in text
    assert "| [`atbmw simulate`](simulate.md) |" in pages["reference/commands/index.md"]


def test_spec_pages_follow_the_committed_json_schemas():
    from atbmw_tool.io.plant_specs import spec_classes

    pages = docs_reference.spec_pages()
    for name, cls in spec_classes().items():
        committed = json.loads((ROOT / "configs" / "schemas" / f"{name}.schema.json").read_text())
        generated = cls.model_json_schema()
        committed.pop("$schema"), committed.pop("title")
        generated.pop("title", None)
        assert committed == generated, f"configs/schemas/{name}.schema.json is stale: run make schema"
        page = pages[f"reference/specs/{name}.md"]
        for key in generated.get("properties", {}):
            assert f"| `{key}` |" in page, (name, key)
    actuators = pages["reference/specs/actuators.md"]
    assert "## SimulateBlock" in actuators and "| `u_limits` |" in actuators


def test_the_api_pages_list_every_public_name():
    pages = docs_reference.api_pages()
    text = "".join(t for p, t in pages.items() if p.startswith("reference/api/"))
    names = [n for n in atbmw_tool.__all__ if n != "__version__"]
    for name in names:
        assert text.count(f"::: atbmw_tool.{name}\n") == 1, name
    assert text.count(":::") == len(names)
