"""``atbmw report``: simulation logs and controller specs in, a Markdown + HTML report out.

This is a presentation layer: every number comes from the tool's own numerics
(:mod:`atbmw_tool.simulation.metrics`, :func:`~atbmw_tool.design.margins.loop_margins`,
:func:`~atbmw_tool.design.robustness.check_robustness`); here they are only arranged,
formatted and drawn.

Output layout (``out_dir``)::

    report.md          Markdown (GitHub-flavoured), figures linked by relative path
    report.html        one self-contained page: inline CSS, no JavaScript, no external URL
    figures/*.png      one PNG per figure, referenced as ``figures/NAME.png`` by both

The figures are separate PNG files referenced by relative path (not base64-embedded):
the directory opens offline in any browser, the Markdown renders on any forge, and each
figure can be reused on its own. Copy the directory as a whole.

Runs with and without un-modelled dynamics
------------------------------------------
Runs are paired when they share the controller (its sha256 recorded in the log), the
reference and the actuator, and differ in plant. Within such a set the Group 1 run
(nominal plant, "without un-modelled dynamics") is chosen by the first rule that
applies:

1. its plant's sha256 is one of the inputs recorded in the provenance of the controller
   spec, i.e. the controller was designed from that very file (only when the controller
   file is given with ``controllers``);
2. exactly one of the runs has a plant file named ``*catI*`` (not ``*catII*``), the
   paper's Category I (nominal) models;
3. otherwise, the first of them in the order given.

Every other run of the set is a Group 2 run paired with it, provided both are on the
same time grid and track the same reference (a note in the report says why not
otherwise). ``RTD(t) = y_II(t) - y_I(t)``; ``alpha_I``, ``alpha_II`` and NRTE follow
eq. (17)-(18).

Everything written is deterministic: no timestamps, inputs named as given, PNGs without
a software tag. Building twice from the same inputs gives identical files.
"""

from __future__ import annotations

import os
from pathlib import Path

from .._version import __version__
from ..errors import DataError
from ..io.atomic import check_output_dir, write_text_atomic
from .html import esc, href, page, render_block, render_blocks
from .results import ControllerMetrics, PairMetrics, ReportResult, RunMetrics
from .runs import (REQUIRED_COLUMNS, disambiguate_labels, file_sha256, load_controller, load_run,
                   pair_runs, ref_groups)
from .styles import run_styles
from .sections import (ReportContext, controller_numbers, margins_section, provenance_section,
                       step_section, tracking_section, unmodelled_section)
from .tables import Bullets, Heading, Paragraph, csv_table, to_markdown

__all__ = ["build_report", "report_index", "ReportResult", "RunMetrics", "PairMetrics",
           "ControllerMetrics", "REQUIRED_COLUMNS"]

_FIGURE_SUFFIXES = {".png", ".svg", ".jpg", ".jpeg", ".gif", ".webp"}


def _make_out_dirs(out: Path) -> None:
    try:
        out.mkdir(exist_ok=True)
        (out / "figures").mkdir(exist_ok=True)
    except OSError as exc:
        raise DataError(f"cannot create the report directory ({exc.strerror})", source=str(out)) from None


def build_report(runs: list[Path], out_dir: Path, *, controllers: list[Path] = (),
                 plant: Path | None = None, title: str = "atbmw report",
                 command: str | None = None) -> ReportResult:
    """Write ``report.md``, ``report.html`` and ``figures/*.png`` into ``out_dir``.

    Parameters
    ----------
    runs : list of Path
        Simulation logs written by ``atbmw simulate`` (columns ``t, r, y, u``; ``u_c``
        and ``d_e_hat`` are drawn when present). Order matters only for the fallback
        Group 1 rule (see the module docstring).
    out_dir : Path
        Created if missing; its parent must exist.
    controllers : list of Path, optional
        Controller specs (``uie_lqg``, ``lqg``, ``pid``). With ``plant``, each gets a
        Bode plot with its margins and a margins table row; UIE-LQG and LQG controllers
        also get the small-gain curve of (A.16). They also settle which run of a pair has
        the nominal plant.
    plant : Path, optional
        A ``state_space`` model spec: the plant the loop margins are computed on.
    title : str
        Report title.
    command : str, optional
        The command line that built the report, shown in the provenance block.

    Returns
    -------
    ReportResult

    Raises
    ------
    DataError
        A log is unreadable or not a simulation log (names the file and the column), the
        output directory's parent is missing, or there is nothing to report.
    SpecError, DesignError
        A controller or plant spec is invalid, or margins cannot be computed on it.

    Figures
    -------
    Per reference (and actuator): tracking ``r, y`` and ``e = y - r`` (Figs. 5, 11-13);
    when pairs exist, ``RTD(t)`` (Fig. 6), and for UIE-LQG runs ``d_e_hat(t)`` (Fig. 7)
    and ``u_c(t)`` (Fig. 8). Per controller on ``plant``: Bode with margins and, for
    UIE-LQG/LQG, the small-gain curve.
    """
    run_paths, ctrl_paths = _distinct_inputs(runs, controllers, out_dir)
    out = check_output_dir(out_dir, "report")  # before any work
    loaded = [load_run(p) for p in run_paths]
    disambiguate_labels(loaded)
    ctrls = [load_controller(p) for p in ctrl_paths]
    plant_model, plant_sha, numbers = None, None, {}
    if plant is not None:
        from ..io.convert import load_model

        plant_model = load_model(plant)
        plant_sha = file_sha256(Path(plant))
        # Margins first: a controller they fail on stops the build before any file is written.
        numbers = {id(c): controller_numbers(c, plant_model, Path(plant)) for c in ctrls}
    # Every input is read and validated before anything is created on disk.
    _make_out_dirs(out)
    by_sha = {}
    for c in ctrls:
        by_sha.setdefault(c.sha256, c)

    ctx = ReportContext(fig_dir=out / "figures")
    ctx.styles, ctx.colours = run_styles(loaded, ctrls)
    pairs = pair_runs(loaded, by_sha, ctx.notes)
    ctx.blocks += [Heading(title, 1), Paragraph(
        f"{len(loaded)} run(s), {len(pairs)} pair(s) with/without un-modelled dynamics, "
        f"{len(ctrls)} controller(s)" + (f" on plant {Path(plant).name}." if plant else "."))]
    groups = ref_groups(loaded)
    run_rows = tracking_section(ctx, loaded, groups)
    step_rows = step_section(ctx, loaded)
    pair_rows = unmodelled_section(ctx, loaded, groups, pairs)
    from .friction_section import friction_section

    friction_rows = friction_section(ctx, loaded)
    ctrl_rows = margins_section(ctx, ctrls, plant, numbers)
    if ctx.notes:
        ctx.blocks += [Heading("Notes", 2, "notes"), Bullets(tuple(ctx.notes))]
    ctx.blocks += provenance_section(loaded, ctrls, plant, plant_sha, command)

    md_path = write_text_atomic(out / "report.md", to_markdown(ctx.blocks))
    html_path = write_text_atomic(out / "report.html", page(title, render_blocks(ctx.blocks)))
    all_figs = tuple(p for k in ctx.figures for p in ctx.figures[k])
    return ReportResult(markdown=md_path, html=html_path, figures=all_figs,
                        figures_by_kind={k: tuple(v) for k, v in ctx.figures.items()},
                        runs=tuple(run_rows), steps=tuple(step_rows), pairs=tuple(pair_rows), controllers=tuple(ctrl_rows),
                        notes=tuple(ctx.notes), friction=tuple(friction_rows))


def _distinct_inputs(runs, controllers, out_dir) -> tuple[list[Path], list[Path]]:
    """The run and controller paths, refused when empty or when a file is given twice."""
    run_paths = [Path(p) for p in runs]
    ctrl_paths = [Path(p) for p in controllers]
    if not run_paths and not ctrl_paths:
        raise DataError("nothing to report: give at least one run or a controller with a plant",
                        source=str(out_dir))
    for group, what in ((run_paths, "run"), (ctrl_paths, "controller")):
        seen = set()
        for p in group:
            key = os.path.normpath(str(p))
            if key in seen:
                raise DataError(f"{what} given twice", source=str(p), hint="give each file once")
            seen.add(key)
    return run_paths, ctrl_paths


# ----------------------------------------------------------------- the index page

def _walk_files(root: Path) -> list[Path]:
    out = []
    # os.walk without following links: a symlink loop cannot hang the index.
    for dirpath, dirnames, filenames in os.walk(root, followlinks=False):
        dirnames[:] = sorted(d for d in dirnames if not d.startswith("."))
        for f in filenames:
            if not f.startswith("."):
                out.append(Path(dirpath) / f)
    return sorted(out, key=lambda p: p.relative_to(root).as_posix())


def report_index(paper_dir: Path, *, title: str = "atbmw outputs") -> Path:
    """Write ``paper_dir/index.html`` linking every table, figure and report found under it.

    CSV files are rendered as HTML tables (up to 200 rows each) and linked; Markdown
    tables are linked; figures (PNG, SVG, JPEG, GIF, WebP) are shown as thumbnails
    linking to the full image; HTML pages and ``report.md`` files are listed as reports.
    Hidden files and folders (``.name``) are ignored. Entries are sorted by their path
    relative to ``paper_dir``, so the page is deterministic.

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
    tables, markdown, figures, reports = [], [], [], []
    for p in _walk_files(root):
        rel = p.relative_to(root).as_posix()
        suffix = p.suffix.lower()
        if p == index:
            continue
        if suffix == ".csv":
            tables.append((rel, p))
        elif suffix == ".md":
            (reports if p.name.lower() == "report.md" else markdown).append(rel)
        elif suffix in _FIGURE_SUFFIXES:
            figures.append(rel)
        elif suffix in (".html", ".htm"):
            reports.append(rel)

    parts = [f"<h1>{esc(title)}</h1>",
             f"<p>{len(tables)} CSV table(s), {len(markdown)} Markdown table(s), "
             f"{len(figures)} figure(s), {len(reports)} report(s) under this directory.</p>"]
    if tables or markdown:
        parts.append('<h2 id="tables">Tables</h2>')
        for rel, p in tables:
            parts.append(f'<h3><a href="{esc(href(rel))}">{esc(rel)}</a></h3>')
            try:
                parts.append(render_block(csv_table(p)))
            except DataError as exc:
                parts.append(f"<p>(not rendered: {esc(exc.message)})</p>")
        if markdown:
            parts.append("<h3>Markdown</h3>")
            parts.append('<ul class="files">' + "".join(
                f'<li><a href="{esc(href(rel))}">{esc(rel)}</a></li>' for rel in markdown) + "</ul>")
    if figures:
        parts.append('<h2 id="figures">Figures</h2><div class="thumbs">')
        for rel in figures:
            parts.append(f'<figure><a href="{esc(href(rel))}"><img src="{esc(href(rel))}" '
                         f'alt="{esc(rel)}"></a><figcaption>{esc(rel)}</figcaption></figure>')
        parts.append("</div>")
    if reports:
        parts.append('<h2 id="reports">Reports</h2>')
        parts.append("<ul>" + "".join(f'<li><a href="{esc(href(rel))}">{esc(rel)}</a></li>'
                                      for rel in reports) + "</ul>")
    if not (tables or markdown or figures or reports):
        parts.append("<p>No tables, figures or reports were found.</p>")
    parts.append(f"<p><small>atbmw_tool {esc(__version__)}</small></p>")
    return write_text_atomic(index, page(title, "\n".join(parts)))
