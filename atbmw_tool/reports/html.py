"""HTML rendering of report blocks: one self-contained page, CSS inlined, no JavaScript.

The page loads nothing from the network: its Content-Security-Policy allows only
images from the page's own location (``'self'``, ``file:``) and inline styles, and
blocks scripts, fonts and every other fetch, so a report opened offline looks the
same as online and cannot phone home.
"""

from __future__ import annotations

import html as _html
from urllib.parse import quote

from .tables import NA, Bullets, Code, Figure, Heading, Paragraph, Table, Toc

__all__ = ["CSS", "CSP", "page", "render_blocks", "esc", "href"]

#: Everything the page may load: its own images and its inline <style>.
CSP = "default-src 'none'; img-src 'self' file: data:; style-src 'unsafe-inline'"

#: The one stylesheet, inlined in every page (system fonts only: nothing to download).
CSS = """
:root { --fg: #1b1f24; --muted: #57606a; --line: #d0d7de; --head: #f3f5f7; --accent: #0b5cad; }
* { box-sizing: border-box; }
body { margin: 0 auto; max-width: 74rem; padding: 1.5rem 2rem 4rem; color: var(--fg);
       font: 15px/1.5 system-ui, -apple-system, "Segoe UI", Roboto, "DejaVu Sans", sans-serif; }
h1 { font-size: 1.8rem; border-bottom: 2px solid var(--line); padding-bottom: .3rem; }
h2 { font-size: 1.35rem; margin-top: 2.2rem; border-bottom: 1px solid var(--line); }
h3 { font-size: 1.1rem; margin-top: 1.6rem; }
a { color: var(--accent); }
code, pre { font: 13px/1.4 ui-monospace, "DejaVu Sans Mono", Menlo, Consolas, monospace; }
pre { background: var(--head); border: 1px solid var(--line); padding: .6rem .8rem;
      overflow-x: auto; white-space: pre-wrap; word-break: break-all; }
.table-wrap { overflow-x: auto; margin: .6rem 0 1.2rem; }
table { border-collapse: collapse; font-size: 13.5px; }
caption { caption-side: top; text-align: left; color: var(--muted); font-style: italic;
          padding-bottom: .3rem; }
th, td { border: 1px solid var(--line); padding: .25rem .55rem; vertical-align: top; }
th { background: var(--head); text-align: left; }
td.num { text-align: right; font-variant-numeric: tabular-nums; white-space: nowrap; }
td code { word-break: break-all; }
tbody tr:nth-child(even) { background: #fafbfc; }
figure { margin: 1rem 0 1.8rem; }
figure img { max-width: 100%; height: auto; border: 1px solid var(--line); background: #fff; }
figcaption { color: var(--muted); font-size: 13.5px; margin-top: .3rem; }
ul.files { columns: 2; }
.thumbs { display: flex; flex-wrap: wrap; gap: 1rem; }
.thumbs figure { width: 22rem; margin: 0; }
nav.toc ul { margin: .2rem 0; padding-left: 1.2rem; }
nav.toc > ul { columns: 2; }
.summary td.fail { color: #b31b1b; font-weight: 600; }
@media print { body { max-width: none; padding: 0; } a { color: inherit; } }
""".strip()


def esc(text) -> str:
    """HTML-escape text, quotes included (safe in attributes too)."""
    return _html.escape(str(text), quote=True)


def href(relative_posix: str) -> str:
    """A relative URL for a POSIX path: each segment percent-encoded, slashes kept."""
    return "/".join(quote(seg, safe="") for seg in relative_posix.split("/"))


def _table(t: Table) -> str:
    out = ['<div class="table-wrap"><table>']
    if t.caption:
        out.append(f"<caption>{esc(t.caption)}</caption>")
    out.append("<thead><tr>" + "".join(f'<th scope="col">{esc(h)}</th>' for h in t.headers)
               + "</tr></thead><tbody>")
    for row in t.rows:
        cells = []
        for i, c in enumerate(row):
            cls = ' class="num"' if i in t.numeric_columns else ""
            body = f"<code>{esc(c)}</code>" if i in t.code_columns and c != NA else esc(c)
            cells.append(f"<td{cls}>{body}</td>")
        out.append("<tr>" + "".join(cells) + "</tr>")
    out.append("</tbody></table></div>")
    return "\n".join(out)


def _toc(t: Toc) -> str:
    out, depth = ['<nav class="toc">'], 0
    for text, anchor, level in t.items:
        while depth < level:
            out.append("<ul>")
            depth += 1
        while depth > level:
            out.append("</ul>")
            depth -= 1
        out.append(f'<li><a href="#{esc(anchor)}">{esc(text)}</a></li>')
    out += ["</ul>"] * depth + ["</nav>"]
    return "".join(out)


def render_block(b, embed=None) -> str:
    """One block as HTML; ``embed(src)`` gives a figure's data URI (self-contained pages)."""
    if isinstance(b, Toc):
        return _toc(b)
    if isinstance(b, Heading):
        level = max(1, min(b.level, 6))
        anchor = f' id="{esc(b.anchor)}"' if b.anchor else ""
        return f"<h{level}{anchor}>{esc(b.text)}</h{level}>"
    if isinstance(b, Paragraph):
        return f"<p>{esc(b.text)}</p>"
    if isinstance(b, Bullets):
        return "<ul>" + "".join(f"<li>{esc(i)}</li>" for i in b.items) + "</ul>"
    if isinstance(b, Code):
        return f"<pre><code>{esc(b.text)}</code></pre>"
    if isinstance(b, Figure):
        src = embed(b.src) if embed is not None else href(b.src)
        return (f'<figure><img src="{esc(src)}" alt="{esc(b.alt or b.caption)}" '
                f'loading="eager"><figcaption>{esc(b.caption)}</figcaption></figure>')
    if isinstance(b, Table):
        return _table(b)
    raise TypeError(f"not a report block: {type(b).__name__}")


def render_blocks(blocks, embed=None) -> str:
    """All blocks as an HTML fragment, one per line (``embed``: see `render_block`)."""
    return "\n".join(render_block(b, embed) for b in blocks)


def page(title: str, body_html: str) -> str:
    """A complete HTML5 page around ``body_html``: charset, CSP, viewport, inline CSS."""
    return ("<!DOCTYPE html>\n"
            '<html lang="en">\n<head>\n<meta charset="utf-8">\n'
            f'<meta http-equiv="Content-Security-Policy" content="{esc(CSP)}">\n'
            '<meta name="viewport" content="width=device-width, initial-scale=1">\n'
            f"<title>{esc(title)}</title>\n<style>\n{CSS}\n</style>\n</head>\n<body>\n"
            f"{body_html}\n</body>\n</html>\n")
