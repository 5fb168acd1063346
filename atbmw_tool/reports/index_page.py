"""The index page of an output directory: its tables in the paper's order, its figures, reports.

Tables (CSV files) come in the paper's order, Tables I to VIII (a regenerated or identified
variant right after its table), then the project's own tables, then any other CSV file by
path. Each has a one-line caption, what it shows (the title of its Markdown twin, or the
file name) and its gate (the ``Gate``/``Tolerances`` note of the Markdown twin, and whether
the gates in ``NAME.gates.json`` hold). Figures are captioned by what they show, from the
``captions.json`` a report writes next to its figures (a copy elsewhere, by its file name).
"""

from __future__ import annotations

import json
import os
import re
from pathlib import Path

from .._version import __version__
from ..errors import DataError
from ..io.atomic import write_text_atomic
from .html import esc, href, page, render_block
from .tables import csv_table

__all__ = ["report_index", "table_order"]

_FIGURE_SUFFIXES = {".png", ".svg", ".jpg", ".jpeg", ".gif", ".webp"}
_ROMAN = {"I": 1, "II": 2, "III": 3, "IV": 4, "V": 5, "VI": 6, "VII": 7, "VIII": 8}
#: The project's own tables, after the paper's, in this order.
OWN_TABLES = ("robustness_table_II", "pneumatic_case", "table_spec_design", "table_sweep")


def table_order(stem: str) -> tuple:
    """Sort key of a table: the paper's I ... VIII, then the project's own, then the rest.

    Examples
    --------
    >>> sorted(["table_IV", "table_II_identified", "table_I_identified", "table_II", "zz"],
    ...        key=table_order)
    ['table_I_identified', 'table_II', 'table_II_identified', 'table_IV', 'zz']
    """
    m = re.fullmatch(r"table_(I|II|III|IV|V|VI|VII|VIII)(_.+)?", stem)
    if m:
        return (0, _ROMAN[m.group(1)], 1 if m.group(2) else 0, stem)
    if stem in OWN_TABLES:
        return (1, OWN_TABLES.index(stem), 0, stem)
    return (2, 0, 0, stem)


def _walk_files(root: Path) -> list[Path]:
    out = []
    # os.walk without following links: a symlink loop cannot hang the index.
    for dirpath, dirnames, filenames in os.walk(root, followlinks=False):
        dirnames[:] = sorted(d for d in dirnames if not d.startswith("."))
        for f in filenames:
            if not f.startswith("."):
                out.append(Path(dirpath) / f)
    return sorted(out, key=lambda p: p.relative_to(root).as_posix())


def _gates_status(path: Path) -> str:
    if not path.is_file():
        return ""
    try:
        gates = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return "gates file unreadable"
    ok = 0
    for g in gates:
        v, ref, tol, mode = g.get("value"), g.get("reference"), g.get("tolerance", 0), g.get("mode")
        try:
            if mode == "at_most":
                ok += v <= ref
            elif mode == "at_least":
                ok += v >= ref
            else:
                dev = (v - ref) / abs(ref) if mode == "rel" else v - ref
                ok += abs(dev) <= tol
        except TypeError:
            continue
    return f"{ok} of {len(gates)} gates hold" if gates else ""


def _caption(csv_path: Path) -> tuple[str, str]:
    """``(what it shows, its gate)`` of a table, from its Markdown twin and gates file."""
    md = csv_path.with_suffix(".md")
    title, gate = csv_path.stem, ""
    if md.is_file():
        lines = md.read_text(encoding="utf-8").splitlines()
        heads = [ln[2:].strip() for ln in lines if ln.startswith("# ")]
        title = heads[0] if heads else title
        notes = [ln[2:].strip() for ln in lines
                 if ln.startswith(("- Gate", "- Tolerances", "- Both Table I categories"))]
        gate = " ".join(notes)
    status = _gates_status(csv_path.with_name(csv_path.stem + ".gates.json"))
    if not gate:
        gate = "Gate: none (information only)." if not status else "Gate:"
    return title, f"{gate} {f'({status})' if status else ''}".strip()


def _captions(root: Path, files: list[Path]) -> tuple[dict, dict]:
    by_rel, by_name = {}, {}
    for f in files:
        if f.name != "captions.json":
            continue
        try:
            data = json.loads(f.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            continue
        for name, text in data.items():
            by_rel[(f.parent / name).relative_to(root).as_posix()] = str(text)
            by_name.setdefault(name, str(text))
    return by_rel, by_name


def _tables_html(root: Path, tables: list[Path]) -> list[str]:
    parts = ['<h2 id="tables">Tables</h2>']
    for p in sorted(tables, key=lambda q: table_order(q.stem) + (q.relative_to(root).as_posix(),)):
        rel = p.relative_to(root).as_posix()
        what, gate = _caption(p)
        parts.append(f'<h3><a href="{esc(href(rel))}">{esc(what)}</a></h3>')
        parts.append(f"<p>{esc(gate)} <small>({esc(rel)})</small></p>")
        try:
            parts.append(render_block(csv_table(p)))
        except DataError as exc:
            parts.append(f"<p>(not rendered: {esc(exc.message)})</p>")
    return parts


def report_index(paper_dir: Path, *, title: str = "atbmw outputs") -> Path:
    """Write ``paper_dir/index.html`` linking every table, figure and report found under it.

    CSV files are rendered as HTML tables (up to 200 rows each) in the paper's order
    (`table_order`), each with its caption and gate; Markdown tables are linked;
    figures (PNG, SVG, JPEG, GIF, WebP) are thumbnails captioned by what they show; HTML
    pages and ``report.md`` files are listed as reports. Hidden files and folders
    (``.name``) are ignored, so the page is deterministic.

    Parameters
    ----------
    paper_dir : Path
        An existing directory, e.g. the output of ``atbmw paper``.
    title : str

    Returns
    -------
    Path
        ``paper_dir/index.html``.
    """
    root = Path(paper_dir)
    if not root.is_dir():
        raise DataError("not an existing directory" if not root.exists() else "not a directory",
                        source=str(root), hint="give the output directory of 'atbmw paper'")
    index = root / "index.html"
    files = _walk_files(root)
    tables, markdown, figures, reports = [], [], [], []
    for p in files:
        rel = p.relative_to(root).as_posix()
        suffix = p.suffix.lower()
        if p == index:
            continue
        if suffix == ".csv":
            tables.append(p)
        elif suffix == ".md":
            (reports if p.name.lower() == "report.md" else markdown).append(rel)
        elif suffix in _FIGURE_SUFFIXES:
            figures.append(rel)
        elif suffix in (".html", ".htm"):
            reports.append(rel)
    by_rel, by_name = _captions(root, files)
    parts = [f"<h1>{esc(title)}</h1>",
             f"<p>{len(tables)} CSV table(s), {len(markdown)} Markdown table(s), "
             f"{len(figures)} figure(s), {len(reports)} report(s) under this directory.</p>"]
    if reports:
        parts.append('<h2 id="reports">Reports</h2>')
        parts.append("<ul>" + "".join(f'<li><a href="{esc(href(rel))}">{esc(rel)}</a></li>'
                                      for rel in reports) + "</ul>")
    if tables:
        parts += _tables_html(root, tables)
    if markdown:
        parts.append("<h3>Markdown</h3>")
        parts.append('<ul class="files">' + "".join(
            f'<li><a href="{esc(href(rel))}">{esc(rel)}</a></li>' for rel in markdown) + "</ul>")
    if figures:
        parts.append('<h2 id="figures">Figures</h2><div class="thumbs">')
        for rel in figures:
            cap = by_rel.get(rel) or by_name.get(Path(rel).name) or Path(rel).stem.replace("_", " ")
            parts.append(f'<figure><a href="{esc(href(rel))}"><img src="{esc(href(rel))}" '
                         f'alt="{esc(cap)}"></a><figcaption>{esc(cap)}</figcaption></figure>')
        parts.append("</div>")
    if not (tables or markdown or figures or reports):
        parts.append("<p>No tables, figures or reports were found.</p>")
    parts.append(f"<p><small>atbmw_tool {esc(__version__)}</small></p>")
    return write_text_atomic(index, page(title, "\n".join(parts)))
