"""The HTML report in a real browser: headless Chromium loads every figure, logs no error.

Chromium is driven from the command line only (no driver, no DevTools client):

* ``--dump-dom`` of ``report.html`` itself, with the console logged to stderr, catches
  script errors and Content-Security-Policy refusals (an image blocked by the page's own
  policy is reported as "Refused to load");
* a small check page written next to the report loads the same images under the same
  image policy and writes each ``naturalWidth`` into the DOM from an inline script, which
  ``--dump-dom`` then returns after ``--virtual-time-budget`` lets the loads finish. A
  missing or corrupt PNG has ``naturalWidth == 0``.

Skipped when no Chromium is installed (``apt-get install chromium chromium-driver``).
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from html.parser import HTMLParser
from pathlib import Path

import pytest

from atbmw_tool.options import ReportOptions
from atbmw_tool.reports.build import build_report, report_index
from atbmw_tool.reports.html import CSP

from .conftest import PAPER
from .report_inputs import wind_tunnel_dir
from .test_report import ABSOLUTE, invoke, simulate_inputs

# Builds reports and drives a headless Chromium over them: about 8 s on CI's machine.
pytestmark = pytest.mark.slow

CONSOLE_ERRORS = ("Uncaught", "Failed to load", "Refused to", "net::ERR_", "Not allowed to load",
                  "Content Security Policy")


def _chromium() -> str | None:
    for name in ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable"):
        found = shutil.which(name)
        if found:
            return found
    return "/usr/bin/chromium" if os.access("/usr/bin/chromium", os.X_OK) else None


def _run(browser: str, url: str, profile: Path) -> subprocess.CompletedProcess:
    args = [browser, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
            "--no-first-run", "--disable-background-networking", "--disable-component-update",
            "--disable-sync", "--disable-dev-shm-usage", "--disable-extensions",
            f"--user-data-dir={profile}", "--enable-logging=stderr", "--v=0",
            "--virtual-time-budget=5000", "--run-all-compositor-stages-before-draw",
            "--dump-dom", url]
    return subprocess.run(args, capture_output=True, text=True, timeout=120,
                          env={**os.environ, "HOME": str(profile)})


def _console(stderr: str) -> list[str]:
    """The page's console messages (Chromium's own D-Bus/GPU chatter is not the page's)."""
    return [line for line in stderr.splitlines() if ":CONSOLE" in line]


class _Srcs(HTMLParser):
    def __init__(self):
        super().__init__()
        self.srcs = []

    def handle_starttag(self, tag, attrs):
        if tag == "img":
            self.srcs.append(dict(attrs)["src"])


@pytest.fixture(scope="module")
def browser(tmp_path_factory):
    exe = _chromium()
    if exe is None:
        pytest.skip("chromium not installed: apt-get install chromium chromium-driver")
    probe = _run(exe, "about:blank", tmp_path_factory.mktemp("probe"))
    if probe.returncode != 0 or "<html" not in probe.stdout:
        tail = " | ".join(probe.stderr.strip().splitlines()[-3:])
        pytest.skip(f"chromium is installed but cannot start headless here: {tail[:300]}")
    return exe


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """Actuators B (three controllers) and L (one), each on its Category II plant, the wind tunnel."""
    d = tmp_path_factory.mktemp("inputs")
    inputs = simulate_inputs(d)
    invoke("design", PAPER / "models" / "L_catI.yaml", "--config", PAPER / "configs" / "table_II_L.yaml",
           "-o", d / "L.yaml")
    l_runs = []
    for cat in ("I", "II"):
        l_runs.append(d / f"L_cat{cat}.parquet")
        invoke("simulate", d / "L.yaml", "--plant", PAPER / "models" / f"L_cat{cat}.yaml", "-r",
               "high-lift", "--actuator", "L", "--duration", 20, "-o", l_runs[-1])
    wind = wind_tunnel_dir(tmp_path_factory.mktemp("wind"), inputs["uie"], inputs["pid"])
    out = tmp_path_factory.mktemp("report") / "out"
    return build_report(inputs["runs"] + l_runs, out,
                        controllers=[inputs["uie"], inputs["lqg"], inputs["pid"], d / "L.yaml"],
                        plant=[PAPER / "models" / "B_catII.yaml", PAPER / "models" / "L_catII.yaml"],
                        options=ReportOptions(specs=["nrte<=6"], wind_tunnel=wind),
                        command="atbmw report")


class _Dom(HTMLParser):
    """The rendered page's headings, ids, links and images, in document order."""

    def __init__(self):
        super().__init__()
        self.events, self.ids, self.links, self._h = [], set(), [], None
        self.text = []

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if "id" in a:
            self.ids.add(a["id"])
            self.events.append(("id", a["id"]))
        if tag == "img":
            self.events.append(("img", a.get("src", "")))
        if tag == "a" and a.get("href", "").startswith("#"):
            self.links.append(a["href"][1:])
        if tag in ("h1", "h2", "h3"):
            self._h = tag

    def handle_data(self, data):
        self.text.append(data)
        if self._h:
            self.events.append((self._h, data.strip()))
            self._h = None


@pytest.fixture(scope="module")
def dom(browser, built, tmp_path_factory):
    res = _run(browser, built.html.resolve().as_uri(), tmp_path_factory.mktemp("profile"))
    assert res.returncode == 0, res.stderr[-2000:]
    return res


def test_report_renders_without_console_errors(dom, built):
    page = dom.stdout
    assert "<h1>atbmw report</h1>" in page and page.count("<img ") == len(built.figures)
    bad = [line for line in _console(dom.stderr) if any(e in line for e in CONSOLE_ERRORS)]
    assert not bad, bad


def test_rendered_page_reads_top_down(dom):
    """Summary before the first figure; contents that resolve; a section per actuator; the wind
    tunnel; no absolute path anywhere on the page."""
    p = _Dom()
    p.feed(dom.stdout)
    order = [e for e in p.events]
    first_img = next(i for i, e in enumerate(order) if e[0] == "img")
    summary = order.index(("id", "summary"))
    assert summary < first_img
    assert order.index(("id", "contents")) < first_img
    assert p.links and not set(p.links) - p.ids, set(p.links) - p.ids
    h2 = [text for tag, text in order if tag == "h2"]
    assert "Actuator B" in h2 and "Actuator L" in h2 and "Wind tunnel" in h2
    assert h2.index("Actuator B") < h2.index("Actuator L") < h2.index("Wind tunnel")
    assert {"actuator-b", "actuator-l", "wind-tunnel", "provenance"} <= set(p.links)
    assert not ABSOLUTE.search(dom.stdout), ABSOLUTE.search(dom.stdout)
    text = " ".join(p.text)
    assert "Table VII" in text and "Table VIII" in text


def test_every_image_loads(browser, built, tmp_path):
    parser = _Srcs()
    parser.feed(built.html.read_text())
    assert len(parser.srcs) == len(built.figures)
    imgs = "\n".join(f'<img src="{s}" alt="">' for s in parser.srcs)
    # Same image policy as the report; only the inline check script is allowed in addition.
    check = built.html.parent / "_browser_check.html"
    check.write_text(f"""<!DOCTYPE html>
<html><head><meta charset="utf-8">
<meta http-equiv="Content-Security-Policy" content="{CSP}; script-src 'unsafe-inline'">
</head><body>
{imgs}
<ul id="out"></ul>
<script>
window.addEventListener("load", function () {{
  var out = document.getElementById("out");
  for (var i = 0; i < document.images.length; i++) {{
    var img = document.images[i], li = document.createElement("li");
    li.setAttribute("data-src", img.getAttribute("src"));
    li.setAttribute("data-width", String(img.naturalWidth));
    out.appendChild(li);
  }}
  document.body.setAttribute("data-done", "yes");
}});
</script></body></html>
""")
    try:
        res = _run(browser, check.resolve().as_uri(), tmp_path / "profile")
    finally:
        check.unlink()
    assert res.returncode == 0, res.stderr[-2000:]
    assert 'data-done="yes"' in res.stdout, res.stdout[-2000:]
    widths = dict(re.findall(r'data-src="([^"]+)" data-width="(\d+)"', res.stdout))
    assert sorted(widths) == sorted(parser.srcs)
    zero = [src for src, w in widths.items() if int(w) == 0]
    assert not zero, f"images that did not load: {zero}"
    bad = [line for line in _console(res.stderr) if any(e in line for e in CONSOLE_ERRORS)]
    assert not bad, bad


def test_index_page_renders(browser, built, tmp_path):
    root = built.html.parent.parent
    (root / "table.csv").write_text("a,b\n1,2\n")
    index = report_index(root)
    res = _run(browser, index.resolve().as_uri(), tmp_path / "profile")
    assert res.returncode == 0, res.stderr[-2000:]
    assert "<td class=\"num\">2</td>" in res.stdout and "out/report.html" in res.stdout
    bad = [line for line in _console(res.stderr) if any(e in line for e in CONSOLE_ERRORS)]
    assert not bad, bad
