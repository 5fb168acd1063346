"""Every shell example runs as written: the README's, the tutorials' and the ones in the
commands' ``--help``. ``make test`` runs the README's first block; the rest is in the slow
suite (``.ci/run`` runs it on every submission).

Each document's ``sh`` blocks run in order, with ``bash -e -o pipefail``, from the root of a
fresh temporary copy of the repository (so a block may use what an earlier one wrote, and
nothing lands in the checkout), with this checkout's ``.venv/bin`` first on ``PATH``; the
first block that fails fails the test, naming the file and line. The marker, on the line
right before a block's fence (documented in the README's "Documentation" section):

- ``<!-- shell-test: skip (why) -->``: not run (the install block, which would run this test
  suite inside itself; the cluster tutorial);
- ``<!-- shell-test: needs-emps -->``: run only where the EMPS data are (``$ATBMW_EMPS``, by
  default ``../shared/datasets/emps``), else skipped with a message;
- ``<!-- shell-test: needs-paper -->``: a block that reads ``build/paper`` (the paper that
  ``make paper`` built; the copy links it, read as it is, never computed again), run once
  ``make paper`` has run, else skipped with a message (failed under CI, which runs
  ``make paper`` first: ``tests/paper_build.py``).
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path
from typing import NamedTuple

import pytest

from atbmw_tool.cli import help_texts

from .conftest import EMPS_DIR, ROOT
from .paper_build import BUILD, built_paper

MARKER = re.compile(r"^<!--\s*shell-test:\s*(?P<kind>skip|needs-emps|needs-paper)\b(?P<why>[^>]*)-->\s*$")
TUTORIALS = sorted((ROOT / "docs" / "tutorials").glob("*.md"))
_IGNORE = shutil.ignore_patterns(".venv", "build", ".git", "__pycache__", "*.egg-info", "site",
                                 ".pytest_cache", ".hypothesis", "*.parquet", "*.stamp")


class Block(NamedTuple):
    """One fenced ``sh`` block: where it starts, its text and its marker (None, skip, needs-emps)."""

    path: Path
    line: int
    text: str
    marker: str | None


def shell_blocks(path: Path) -> list[Block]:
    """The ``sh`` blocks of a Markdown file, in order, each with the marker before its fence.

    Examples
    --------
    >>> import tempfile
    >>> p = Path(tempfile.mkdtemp()) / "x.md"
    >>> _ = p.write_text("a\\n```sh\\necho 1\\n```\\n<!-- shell-test: skip (no) -->\\n```sh\\nx\\n```\\n")
    >>> [(b.line, b.text, b.marker) for b in shell_blocks(p)]
    [(2, 'echo 1\\n', None), (6, 'x\\n', 'skip')]
    """
    lines = path.read_text().splitlines()
    out, i = [], 0
    while i < len(lines):
        if lines[i].strip() in ("```sh", "```bash", "```shell"):
            start, body = i, []
            i += 1
            while i < len(lines) and lines[i].strip() != "```":
                body.append(lines[i])
                i += 1
            before = lines[start - 1] if start else ""
            m = MARKER.match(before.strip())
            out.append(Block(path, start + 1, "\n".join(body) + "\n", m["kind"] if m else None))
        i += 1
    return out


def _copy(tmp: Path) -> Path:
    """A copy of the checkout to run examples in, sharing its .venv."""
    work = tmp / "repo"
    shutil.copytree(ROOT, work, ignore=_IGNORE, symlinks=True)
    (work / ".venv").symlink_to(ROOT / ".venv")
    return work


def _env() -> dict:
    env = dict(os.environ, PATH=f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}",
               NO_COLOR="1", COLUMNS="100")
    env.pop("ATBMW_EMPS", None)
    if (EMPS_DIR / "DATA_EMPS.mat").exists():
        env["ATBMW_EMPS"] = str(EMPS_DIR.resolve())
    return env


def run_blocks(blocks: list[Block], work: Path, **env_vars: str) -> list[str]:
    """Run the blocks in ``work``, in order (with ``env_vars`` added to the environment);
    return what was skipped, fail on the first error."""
    env, skipped = {**_env(), **env_vars}, []
    for b in blocks:
        where = f"{b.path.relative_to(ROOT)}:{b.line}"
        if b.marker == "skip":
            continue
        if b.marker == "needs-emps" and "ATBMW_EMPS" not in env:
            skipped.append(f"{where}: the EMPS data are absent ({EMPS_DIR}; set ATBMW_EMPS)")
            continue
        if b.marker == "needs-paper":
            if not (BUILD / "check.txt").exists():
                built_paper()  # fails under CI
                skipped.append(f"{where}: {BUILD.relative_to(ROOT)}: `make paper` has not run")
                continue
            link = work / "build" / "paper"
            if not link.exists():
                link.parent.mkdir(exist_ok=True)
                link.symlink_to(BUILD, target_is_directory=True)
        r = subprocess.run(["bash", "-e", "-o", "pipefail", "-c", b.text], cwd=work, env=env,
                           capture_output=True, text=True, timeout=900)
        assert r.returncode == 0, (f"{where}: the block exits {r.returncode}:\n{b.text}\n"
                                   f"stdout:\n{r.stdout[-2000:]}\nstderr:\n{r.stderr[-3000:]}")
    return skipped


def _run_document(path: Path, tmp_path: Path, **env_vars: str) -> None:
    blocks = shell_blocks(path)
    assert [b for b in blocks if b.marker != "skip"], f"{path}: no shell block to run"
    skipped = run_blocks(blocks, _copy(tmp_path), **env_vars)
    if skipped:
        if len(skipped) == len([b for b in blocks if b.marker != "skip"]):
            pytest.skip("; ".join(skipped))
        print("\n".join(skipped))


def test_markers_are_well_formed_and_documented():
    readme = (ROOT / "README.md").read_text()
    assert "<!-- shell-test: skip (why) -->" in readme and "<!-- shell-test: needs-emps -->" in readme
    assert "<!-- shell-test: needs-paper -->" in readme
    for path in [ROOT / "README.md", *TUTORIALS]:
        for n, line in enumerate(path.read_text().splitlines(), 1):
            if "shell-test" in line and "`" not in line:
                assert MARKER.match(line.strip()), f"{path.name}:{n}: a malformed marker: {line}"
    install = shell_blocks(ROOT / "README.md")[0]
    assert install.marker == "skip" and "make test" in install.text
    cluster = [b for b in shell_blocks(ROOT / "docs" / "tutorials" / "sweeps.md") if "--scheduler" in b.text]
    assert cluster and all(b.marker == "skip" for b in cluster)
    emps = [b for p in [ROOT / "README.md", *TUTORIALS] for b in shell_blocks(p) if "EMPS" in b.text]
    assert emps and all(b.marker == "needs-emps" for b in emps)


def test_readme_links_point_at_files():
    text = (ROOT / "README.md").read_text()
    for target in re.findall(r"\]\(([^)#]+)(?:#[^)]*)?\)", text):
        if not target.startswith(("http://", "https://")):
            assert (ROOT / target).exists(), f"README links to {target}, which does not exist"


def test_readme_first_quick_start_block_runs(tmp_path):
    """The README's first command block (design by targets, then check), as written: what a
    newcomer types first. The whole README runs in the slow suite."""
    first = next(b for b in shell_blocks(ROOT / "README.md") if b.marker is None)
    assert "atbmw design" in first.text and "atbmw check" in first.text, first.text
    assert run_blocks([first], _copy(tmp_path)) == []


@pytest.mark.slow  # the set-up's kernel warm-up, then the whole README as written: 50 s
def test_readme_shell_blocks_run_in_order(tmp_path):
    """The README's Quick start and "Your own actuator", as written, after the set-up's numba
    warm-up into an empty cache: they compile no kernel signature that it did not."""
    cache = tmp_path / "numba-cache"
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache)}
    warm = subprocess.run([sys.executable, "-m", "atbmw_tool.simulation.warm"], env=env,
                          capture_output=True, text=True, cwd=ROOT, timeout=900)
    assert warm.returncode == 0, warm.stderr
    warmed = sorted(p.name for p in cache.rglob("*.nbc"))
    assert warmed, "the warm-up cached nothing"
    _run_document(ROOT / "README.md", tmp_path, NUMBA_CACHE_DIR=str(cache))
    assert sorted(p.name for p in cache.rglob("*.nbc")) == warmed, \
        "a README command compiled a kernel signature that the set-up's warm-up does not"


@pytest.mark.slow  # every tutorial end to end: identification, searches, sweeps (minutes)
@pytest.mark.parametrize("path", TUTORIALS, ids=[p.stem for p in TUTORIALS])
def test_tutorial_shell_blocks_run_in_order(path, tmp_path):
    _run_document(path, tmp_path)


@pytest.mark.slow  # every command's examples, a sweep and an export compiled with cc (a minute)
def test_help_examples_run_in_order(tmp_path):
    work = _copy(tmp_path)
    blocks = [Block(ROOT / "atbmw_tool" / "cli" / "help_texts.py", 0,
                    "\n".join(help_texts.example_lines(c)) + "\n", None) for c in help_texts.HELP]
    blocks += [Block(ROOT / "atbmw_tool" / "cli" / "help_texts.py", 0,
                     "\n".join(help_texts.group_example_lines(g)) + "\n", None)
               for g in help_texts.GROUP_EXAMPLES]
    assert run_blocks(blocks, work) == []
