"""The blocks of a report document (headings, text, tables, figures) and their Markdown form.

A report is built once as a list of blocks and rendered twice, to Markdown here and to
HTML in `atbmw_tool.reports.html`, so both always say the same thing. Every value
in a block is already a string: numbers are formatted by `fmt` at build time, so
the two renderings cannot disagree on rounding.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import DataError

__all__ = ["Heading", "Paragraph", "Table", "Figure", "Code", "Bullets", "Toc", "fmt", "fmt_at",
           "to_markdown", "md_escape", "csv_table", "github_slug"]

#: Placeholder shown for a value that does not exist (NaN, missing).
NA = "n/a"


@dataclass(frozen=True)
class Heading:
    """A section heading; ``level`` 1 is the title."""

    text: str
    level: int = 2
    anchor: str | None = None


@dataclass(frozen=True)
class Paragraph:
    """Plain text (escaped on rendering, no markup)."""

    text: str


@dataclass(frozen=True)
class Bullets:
    """A bullet list of plain-text items."""

    items: tuple[str, ...]


@dataclass(frozen=True)
class Code:
    """Preformatted text, e.g. a command line."""

    text: str


@dataclass(frozen=True)
class Toc:
    """A table of contents: ``(text, anchor, level)`` entries linking to headings."""

    items: tuple[tuple[str, str, int], ...]


@dataclass(frozen=True)
class Figure:
    """An image file, referenced by a path relative to the report (POSIX separators)."""

    src: str
    caption: str
    alt: str = ""


@dataclass(frozen=True)
class Table:
    """A table of preformatted cells.

    Parameters
    ----------
    headers : tuple of str
    rows : tuple of tuple of str
        Each row has one cell per header.
    caption : str, optional
        Shown above the table.
    code_columns : frozenset of int
        Columns rendered as inline code (paths, hashes).
    numeric_columns : frozenset of int
        Columns right-aligned.
    """

    headers: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]
    caption: str | None = None
    code_columns: frozenset[int] = field(default_factory=frozenset)
    numeric_columns: frozenset[int] = field(default_factory=frozenset)

    def __post_init__(self):
        for i, row in enumerate(self.rows):
            if len(row) != len(self.headers):
                raise ValueError(f"table row {i} has {len(row)} cells for {len(self.headers)} headers")


# ----------------------------------------------------------------- number formatting

def fmt(x, spec: str = ".4g") -> str:
    """Format a number for a table: ``inf``/``-inf``, ``n/a`` for NaN or None, no ``-0``."""
    if x is None:
        return NA
    if isinstance(x, bool):
        return "yes" if x else "no"
    x = float(x)
    if math.isnan(x):
        return NA
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    text = format(x, spec)
    # "-0", "-0.000": a sign on a zero is noise from rounding.
    if float(text) == 0.0:
        text = text.lstrip("-")
    return text


def fmt_at(value, frequency, spec: str = ".4g", unit: str = "") -> str:
    """``"<value><unit> @ <w> rad/s"``, or just the value when the frequency does not exist."""
    v = fmt(value, spec)
    if unit and v != NA:
        v += f" {unit}"
    if frequency is None or not math.isfinite(float(frequency)):
        return v
    return f"{v} @ {fmt(frequency, '.4g')} rad/s"


# ----------------------------------------------------------------- Markdown

_MD_SPECIAL = set("\\`*_[]<>|#")


def md_escape(text: str) -> str:
    """Escape the characters that Markdown would read as markup; newlines become spaces."""
    text = " ".join(str(text).split())
    return "".join("\\" + c if c in _MD_SPECIAL else c for c in text)


def _md_code(text: str) -> str:
    text = " ".join(str(text).split())
    # A backtick inside needs a longer fence and padding (CommonMark code spans).
    ticks = 1
    while "`" * ticks in text:
        ticks += 1
    fence = "`" * ticks
    pad = " " if text.startswith("`") or text.endswith("`") else ""
    # A pipe would still end a table cell even inside a code span (GFM).
    return f"{fence}{pad}{text}{pad}{fence}".replace("|", "\\|")


def _md_table(t: Table) -> str:
    def cell(i, text):
        return _md_code(text) if i in t.code_columns and text != NA else md_escape(text)

    lines = []
    if t.caption:
        lines += [f"*{md_escape(t.caption)}*", ""]
    lines.append("| " + " | ".join(md_escape(h) for h in t.headers) + " |")
    lines.append("|" + "|".join("---:" if i in t.numeric_columns else "---"
                                for i in range(len(t.headers))) + "|")
    for row in t.rows:
        lines.append("| " + " | ".join(cell(i, c) for i, c in enumerate(row)) + " |")
    return "\n".join(lines)


def github_slug(text: str) -> str:
    """The anchor GitHub gives a Markdown heading: lower case, punctuation dropped, spaces to -.

    Examples
    --------
    >>> github_slug("Actuator B: tracking (Fig. 5)")
    'actuator-b-tracking-fig-5'
    """
    import re

    return re.sub(r"[^\w\- ]", "", text.strip().lower()).replace(" ", "-")


def _md_block(b) -> str:
    if isinstance(b, Toc):
        return "\n".join(f"{'  ' * (lvl - 1)}- [{md_escape(text)}](#{github_slug(text)})"
                         for text, _, lvl in b.items)
    if isinstance(b, Heading):
        return "#" * max(1, min(b.level, 6)) + " " + md_escape(b.text)
    if isinstance(b, Paragraph):
        return md_escape(b.text)
    if isinstance(b, Bullets):
        return "\n".join(f"- {md_escape(item)}" for item in b.items)
    if isinstance(b, Code):
        fence = "```"
        while fence in b.text:
            fence += "`"
        return f"{fence}text\n{b.text}\n{fence}"
    if isinstance(b, Figure):
        # Markdown image syntax: the alt text is escaped like any text, the URL has no spaces.
        return f"![{md_escape(b.alt or b.caption)}]({b.src.replace(' ', '%20')})\n\n*{md_escape(b.caption)}*"
    if isinstance(b, Table):
        return _md_table(b)
    raise TypeError(f"not a report block: {type(b).__name__}")


def to_markdown(blocks) -> str:
    """Render blocks as GitHub-flavoured Markdown, one blank line between blocks."""
    return "\n\n".join(_md_block(b) for b in blocks) + "\n"


# ----------------------------------------------------------------- CSV files as tables

#: Larger CSV files are linked, not rendered, by the index page.
MAX_CSV_BYTES = 2_000_000


def csv_table(path: str | Path, *, max_rows: int = 200, caption: str | None = None) -> Table:
    """Read a CSV file (header row first) as a `Table` of its cells, unchanged.

    Rows beyond ``max_rows`` are dropped and counted in the caption. Short rows are
    padded and long rows cut to the header's width, so a ragged file still renders.

    Raises
    ------
    DataError
        The file is too large, not UTF-8, not CSV, or has no header.
    """
    p = Path(path)
    src = str(path)
    try:
        size = p.stat().st_size
    except OSError as exc:
        raise DataError(f"cannot read the file ({exc.strerror})", source=src) from None
    if size > MAX_CSV_BYTES:
        raise DataError(f"CSV file is {size} bytes, larger than {MAX_CSV_BYTES} to render", source=src)
    try:
        with open(p, newline="", encoding="utf-8") as fh:
            rows = list(csv.reader(fh))
    except (UnicodeDecodeError, csv.Error) as exc:
        raise DataError(f"not a readable CSV file ({str(exc).splitlines()[0][:120]})",
                        source=src) from None
    if not rows or not rows[0]:
        raise DataError("CSV file has no header row", source=src)
    headers = tuple(rows[0])
    width = len(headers)
    body = rows[1:]
    dropped = max(0, len(body) - max_rows)
    cells = tuple(tuple((list(r) + [""] * width)[:width]) for r in body[:max_rows])
    numeric = frozenset(i for i in range(width)
                        if cells and all(_is_number(r[i]) or r[i] == "" for r in cells))
    note = caption or ""
    if dropped:
        note = f"{note} ({dropped} more rows not shown)".strip()
    return Table(headers=headers, rows=cells, caption=note or None, numeric_columns=numeric)


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True
