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

from atbmw_tool.reports.build import build_report, report_index
from atbmw_tool.reports.html import CSP

from .conftest import PAPER
from .test_report import simulate_inputs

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
    inputs = simulate_inputs(tmp_path_factory.mktemp("inputs"))
    out = tmp_path_factory.mktemp("report") / "out"
    return build_report(inputs["runs"], out, controllers=[inputs["uie"], inputs["lqg"], inputs["pid"]],
                        plant=PAPER / "models" / "B_catII.yaml", command="atbmw report")


def test_report_renders_without_console_errors(browser, built, tmp_path):
    res = _run(browser, built.html.resolve().as_uri(), tmp_path / "profile")
    assert res.returncode == 0, res.stderr[-2000:]
    dom = res.stdout
    assert "<h1>atbmw report</h1>" in dom and dom.count("<img ") == len(built.figures)
    bad = [line for line in _console(res.stderr) if any(e in line for e in CONSOLE_ERRORS)]
    assert not bad, bad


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
