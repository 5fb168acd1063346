"""The built documentation site reads as documentation: no raw Sphinx role, every API
parameter described once and on its own, every spec field described, every spec page with a
YAML example that validates, every public name on exactly one API page.

The site is built once (``mkdocs build --strict`` into a temporary directory, about 12 s) for
the checks of the rendered HTML, in the slow suite; the checks of the generated Markdown
(the examples validate, the pages cover every name and command) run in ``make test``.
``ATBMW_DOCS_SHOTS=DIR`` also writes screenshots of three pages at 1400 px (headless
Chromium) into DIR: ``make docs`` leaves the site in build/site, and
``ATBMW_DOCS_SHOTS=build/docs-shots pytest -m slow tests/test_docs_site.py`` the pictures.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from html.parser import HTMLParser
from pathlib import Path

import pytest

import atbmw_tool

from .conftest import ROOT
from .test_docs import docs_reference, needs_mkdocs  # the generator, loaded once

ROLES = re.compile(r":(func|class|meth|mod|attr|data|obj|exc):`?")


# ----------------------------------------------------------------- reading the HTML

class _ApiPage(HTMLParser):
    """The documented objects of an API page: per heading id, its text, and the rows of its
    Parameters/Attributes tables as ``(section, name, description)``."""

    def __init__(self):
        super().__init__()
        self.objects: dict[str, dict] = {}
        self._obj = None
        self._section = None
        self._cell = None        # "name" / "desc" while inside such a cell
        self._row = None
        self._td = 0
        self._skip = 0           # inside <pre>
        self._title = False
        self.text = []

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        cls = a.get("class") or ""
        if tag in ("h2", "h3", "h4", "h5") and "doc-heading" in cls:
            self._obj = a["id"]
            self.objects[self._obj] = {"rows": [], "text": []}
            self._section = None
        elif tag == "span" and "doc-section-title" in cls:
            self._title, self._section = True, ""
        elif tag == "tr" and "doc-section-item" in cls:
            self._row, self._td = ["", ""], 0
        elif tag == "td" and self._row is not None:
            self._td += 1
            self._cell = "name" if self._td == 1 else "desc" if self._td == 3 and \
                self._section != "Attributes" else None
        elif tag == "div" and "doc-md-description" in cls and self._row is not None:
            self._cell = "desc"
        elif tag == "pre":
            self._skip += 1

    def handle_endtag(self, tag):
        if tag == "tr" and self._row is not None:
            if self._obj and self._section in ("Parameters", "Other Parameters", "Attributes"):
                self.objects[self._obj]["rows"].append((self._section, *map(str.strip, self._row)))
            self._row = None
        elif tag == "td":
            self._cell = None
        elif tag == "pre":
            self._skip -= 1
        elif tag == "span" and self._title:
            self._title = False

    def handle_data(self, data):
        if self._title:
            self._section += data.strip().rstrip(":")
        if self._row is not None and self._cell == "name":
            self._row[0] += data
        elif self._row is not None and self._cell == "desc":
            self._row[1] += data
        if not self._skip:
            self.text.append(data)
            if self._obj:
                self.objects[self._obj]["text"].append(data)


def api_problems(html: str) -> set[tuple[str, str]]:
    """``(object id, what)`` of every raw role, empty parameter description and description
    shared by two parameters of one object, on one rendered API page."""
    page = _ApiPage()
    page.feed(html)
    found = set()
    for obj, info in page.objects.items():
        for m in ROLES.finditer("".join(info["text"])):
            found.add((obj, f":{m.group(1)}:"))
        by_desc: dict[str, list[str]] = {}
        for section, name, desc in info["rows"]:
            desc = " ".join(desc.split())
            if not desc and section != "Attributes":
                found.add((obj, f"empty:{name}"))
            elif desc:
                by_desc.setdefault(desc, []).append(name)
        found |= {(obj, "same:" + ",".join(names)) for names in by_desc.values() if len(names) > 1}
    return found


class _Text(HTMLParser):
    """The text of a page outside ``<pre>`` blocks."""

    def __init__(self):
        super().__init__()
        self.text, self._pre = [], 0

    def handle_starttag(self, tag, attrs):
        self._pre += tag == "pre"

    def handle_endtag(self, tag):
        self._pre -= tag == "pre"

    def handle_data(self, data):
        if not self._pre:
            self.text.append(data)


def _text(html: str) -> str:
    parser = _Text()
    parser.feed(html)
    return "".join(parser.text)


# ----------------------------------------------------------------- the generated Markdown

def test_every_public_name_is_on_exactly_one_api_page():
    pages = docs_reference.api_pages()
    names = [n for n in atbmw_tool.__all__ if n != "__version__"]
    stages = {p: t for p, t in pages.items() if p.startswith("reference/api/")}
    assert len(stages) == 9, sorted(stages)
    for name in names:
        where = [p for p, text in stages.items() if f"\n::: atbmw_tool.{name}\n" in text]
        assert len(where) == 1, (name, where)
        assert f'heading: "at.{name}"' in stages[where[0]] and f"{{#at.{name}}}" in stages[where[0]]
    assert sum(t.count(":::") for t in stages.values()) == len(names)
    index = pages["reference/api.md"]
    assert all(f"[`at.{n}`](api/" in index for n in names)


def test_command_pages_have_usage_options_examples_and_exit_status():
    pages = docs_reference.command_pages()
    simulate = pages["reference/commands/simulate.md"]
    headings = re.findall(r"^## (.+)$", simulate, re.M)
    assert headings[:4] == ["Usage", "Options", "Examples", "Exit status"], headings
    assert "| `-p`, `--plant` |" in simulate or "| `--plant`, `-p` |" in simulate
    assert "| `--u-limits` | `LO HI` |" in simulate
    assert "| `--noise-std` | `STD` | `0.0` |" in simulate
    assert "| `CONTROLLER.yaml` | argument | **required** |" in simulate
    assert "| `130` |" in simulate and "```sh\n# " in simulate
    for path, text in pages.items():
        for block in re.findall(r"```sh\n(.*?)```", text, re.S):
            long = [ln for ln in block.splitlines() if len(ln) > docs_reference.EXAMPLE_WIDTH]
            assert not long, (path, long)
    wing = pages["reference/commands/wing.md"]
    assert "## Commands" in wing and "(wing-simulate.md)" in wing and "## Examples" in wing


def test_every_spec_page_has_a_yaml_example_that_validates(tmp_path):
    from atbmw_tool.io.plant_specs import spec_classes

    pages = docs_reference.spec_pages()
    for kind, cls in spec_classes().items():
        page = pages[f"reference/specs/{kind}.md"]
        examples = re.findall(r"## Example\n.*?```yaml\n(.*?)```", page, re.S)
        assert len(examples) == 1, kind
        path = tmp_path / f"{kind}.yaml"
        path.write_text(examples[0])
        if kind == "actuators":  # the project file of atbmw init has its own reader
            from atbmw_tool.workflows.init import load_actuators

            spec = load_actuators(path)
        else:
            _, spec = atbmw_tool.load_spec(path)
        assert isinstance(spec, cls), (kind, type(spec))
        assert spec.model_dump(exclude_unset=True), kind


def test_every_spec_field_has_a_description():
    from atbmw_tool.io.plant_specs import spec_classes

    missing = []
    for kind, cls in spec_classes().items():
        schema = cls.model_json_schema()
        for owner in [schema, *schema.get("$defs", {}).values()]:
            for key, prop in owner.get("properties", {}).items():
                if not (prop.get("description") or "").strip():
                    missing.append(f"{kind}: {owner.get('title')}.{key}")
    assert not missing, missing


def test_the_problem_finder_finds_each_problem():
    """The checks below can fail: a role, an empty and a shared description are each found."""
    row = ('<tr class="doc-section-item"><td><code>{}</code></td><td>float</td><td>'
           '<div class="doc-md-description">{}</div></td><td>required</td></tr>')
    html = ('<h2 id="f" class="doc doc-heading">f</h2><p>See :func:<code>g</code>.</p>'
            '<p><span class="doc-section-title">Parameters:</span></p><table><tbody>'
            + row.format("a", "<p>Two.</p>") + row.format("b", "<p>Two.</p>")
            + row.format("c", "") + "</tbody></table>")
    assert api_problems(html) == {("f", ":func:"), ("f", "same:a,b"), ("f", "empty:c")}


# ----------------------------------------------------------------- the built site

@pytest.fixture(scope="module")
def site(tmp_path_factory):
    out = tmp_path_factory.mktemp("site")
    env = dict(os.environ, NO_MKDOCS_2_WARNING="1")
    res = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir",
                          str(out)], cwd=ROOT, capture_output=True, text=True, env=env)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    return out


@needs_mkdocs
@pytest.mark.slow  # builds the whole site (12 s)
def test_the_api_pages_render_no_role_and_every_parameter_once(site):
    found = set()
    for page in sorted((site / "reference" / "api").glob("*/index.html")):
        found |= api_problems(page.read_text())
    assert not found, sorted(found)
    simulate = (site / "reference" / "api" / "simulate" / "index.html").read_text()
    assert 'id="at.simulate"' in simulate and 'id="atbmw_tool.simulate"' in simulate
    assert 'id="atbmw_tool.api_runs.simulate"' not in simulate


@needs_mkdocs
@pytest.mark.slow  # shares the site of the test above
def test_no_page_renders_a_raw_role_and_spec_pages_are_complete(site):
    raw = []
    for page in sorted(site.rglob("index.html")):
        if "reference/api/" in page.as_posix():  # checked per object above
            continue
        raw += [(page.relative_to(site).as_posix(), m.group(0))
                for m in ROLES.finditer(_text(page.read_text()))]
    assert not raw, raw
    for kind in docs_reference.spec_pages():
        if kind.endswith("index.md") or not kind.startswith("reference/specs/"):
            continue
        html = (site / kind[:-3] / "index.html").read_text()
        example = html.split('id="example"', 1)[-1]
        assert '<div class="highlight"><pre>' in example, kind
        assert '<span class="nt">schema_version</span>' in example, kind
        for row in re.findall(r"<tr>\s*<td><code>.*?</tr>", html, re.S):
            cells = re.findall(r"<td>(.*?)</td>", row, re.S)
            assert len(cells) == 5 and cells[4].strip(), (kind, row[:200])
    commands = (site / "reference" / "commands" / "simulate" / "index.html").read_text()
    for section in ("usage", "options", "examples", "exit-status"):
        assert f'href="#{section}"' in commands, section


def _chromium() -> str | None:
    for name in ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable"):
        if shutil.which(name):
            return shutil.which(name)
    return None


@needs_mkdocs
@pytest.mark.slow  # three headless Chromium screenshots (about 6 s)
def test_screenshots_of_three_reference_pages(site, tmp_path):
    """Screenshots at 1400 px, into ``ATBMW_DOCS_SHOTS`` (a temporary directory without)."""
    exe = _chromium()
    if exe is None:
        pytest.skip("chromium not installed: apt-get install chromium")
    shots = Path(os.environ.get("ATBMW_DOCS_SHOTS") or tmp_path / "shots")
    shots.mkdir(parents=True, exist_ok=True)
    pages = {"command-simulate": "reference/commands/simulate", "api-simulate":
             "reference/api/simulate", "spec-model": "reference/specs/model"}
    for name, page in pages.items():
        out = (shots / f"{name}.png").resolve()
        res = subprocess.run(
            [exe, "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
             f"--user-data-dir={tmp_path / 'profile'}", "--window-size=1400,2400",
             f"--screenshot={out}", (site / page / "index.html").as_uri()],
            capture_output=True, text=True, timeout=120,
            env={**os.environ, "HOME": str(tmp_path)})
        if res.returncode != 0 and not out.exists():
            pytest.skip(f"chromium cannot start headless here: {res.stderr[-300:]}")
        assert out.stat().st_size > 20_000, name
