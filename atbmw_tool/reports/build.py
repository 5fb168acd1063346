"""``atbmw report``: simulation logs and controller specs in, a Markdown + HTML report out.

This is a presentation layer: every number comes from the tool's own numerics
(`atbmw_tool.simulation.metrics`, `loop_margins`,
`nyquist`, `check_robustness`,
`sampled_step`); here they are arranged and drawn.

The report reads top-down:

1. a title block: what was run, when (the inputs' date), on what;
2. the summary: one row per actuator and controller, its key metric, its verdict against
   the gates given with ``specs`` (``--spec``);
3. the contents, and an overview figure;
4. a section per actuator (in the order its runs were given): tracking, un-modelled
   dynamics (NRTE, Figs. 6-8), control effort, loop margins (Bode and Nyquist), the
   small-gain test (A.16), the rms of u that measurement noise causes, step responses;
5. identification, the wind tunnel (Tables VII and VIII, Figs. 10-13) and the sweep, where
   given; notes; and an appendix with the provenance, the only place that names files
   (relative to the report).

Output layout (``out_dir``)::

    report.md           Markdown (GitHub-flavoured), figures linked by relative path
    report.html         one page, inline CSS, no JavaScript; figures linked, or embedded as
                        data URIs with ``self_contained`` (then the page alone is the report)
    figures/*.png       one PNG per figure
    figures/captions.json   what each figure shows (for the index page)

Runs with and without un-modelled dynamics are paired as `atbmw_tool.reports.runs`
describes; controllers are named as `atbmw_tool.reports.naming` describes.
Everything written is deterministic: the same inputs give the same files.
"""

from __future__ import annotations

import base64
import json
import os
from dataclasses import dataclass, replace
from pathlib import Path

from ..errors import DataError
from ..io.atomic import check_output_dir, write_text_atomic
from ..io.option_text import parse_labels, parse_spec
from ..options import ReportOptions
from .analysis import PlantInput, analyse_loops
from .extra_sections import (check_wind_tunnel_dir, identification_section, load_identified,
                             sweep_section, wind_tunnel_section)
from .front import contents, inputs_date, overview_figure, summary_rows, summary_section, title_block
from .html import page, render_blocks
from .index_page import report_index
from .loop_sections import margins_section, noise_section, robustness_section, step_section
from .naming import resolve_controllers
from .provenance import provenance_section
from .render import FigurePool
from .results import ControllerMetrics, PairMetrics, ReportResult, RunMetrics, SummaryRow
from .runs import REQUIRED_COLUMNS, file_sha256, load_controller, load_run, pair_runs, ref_groups
from .sections import (ReportContext, actuator_title, anchor, effort_section, pair_rows,
                       tracking_section, unmodelled_section)
from .tables import Bullets, Heading, to_markdown
from .visual import visual_language

__all__ = ["build_report", "report_index", "ReportResult", "RunMetrics", "PairMetrics",
           "ControllerMetrics", "SummaryRow", "REQUIRED_COLUMNS"]


def _make_out_dirs(out: Path) -> None:
    try:
        out.mkdir(exist_ok=True)
        (out / "figures").mkdir(exist_ok=True)
    except OSError as exc:
        raise DataError(f"cannot create the report directory ({exc.strerror})", source=str(out)) from None


def _distinct_inputs(runs, controllers, out_dir, others: bool) -> tuple[list[Path], list[Path]]:
    """The run and controller paths, refused when empty or when a file is given twice."""
    run_paths = [Path(p) for p in runs]
    ctrl_paths = [Path(p) for p in controllers]
    if not run_paths and not ctrl_paths and not others:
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


def _plants(plant) -> list[PlantInput]:
    from ..io.convert import load_model

    paths = [] if plant is None else ([plant] if isinstance(plant, (str, Path)) else list(plant))
    return [PlantInput(path=Path(p), model=load_model(p), sha256=file_sha256(Path(p))) for p in paths]


#: The controller kinds a report's gate may name (``uie_lqg: nrte<=6``).
GATE_KINDS = ("uie_lqg", "lqg", "pid")


def _specs(specs) -> list:
    """The report's gates: ``METRIC OP NUMBER``, optionally after ``KIND:`` (the rows it judges)."""
    from dataclasses import replace

    out = []
    for s in specs or ():
        if hasattr(s, "passes"):
            out.append(s)
            continue
        head, sep, rest = str(s).partition(":")
        kind = head.strip().replace("-", "_")
        if sep and kind in GATE_KINDS:
            out.append(replace(parse_spec(rest), kind=kind, text=str(s).strip()))
        else:
            out.append(parse_spec(s))
    return out


def _wind_runs(wind: Path | None) -> tuple[list, dict]:
    """The Case 2 runs of a wind-tunnel directory (for naming) and ``{test: [runs]}``."""
    if wind is None:
        return [], {}
    from .wind_tunnel_figures import CASE2_RUN

    out, by_test = [], {}
    for test in "ABC":
        for g in (1, 2):
            p = wind / "runs" / CASE2_RUN.format(test=test, group=g)
            if p.is_file():
                run = load_run(p)
                out.append(run)
                by_test.setdefault(test, []).append(run)
    return out, by_test


def _actuators(runs, loops) -> list:
    acts = list(dict.fromkeys(r.actuator for r in runs))
    for a in loops:
        if a.actuator not in acts:
            acts.append(a.actuator)
    return acts


def _loop_actuator(a) -> str | None:
    for r in a.ref.runs:
        if r.plant_sha == a.plant.sha256:
            return r.actuator
    return a.ref.actuators[0] if a.ref.actuators else None


def _actuator_section(ctx, act, runs, pairs, loops, out) -> None:
    """One actuator: tracking, un-modelled dynamics, effort, margins, robustness, steps."""
    mine = [r for r in runs if r.actuator == act]
    my_pairs = [p for p in pairs if p.g1.actuator == act]
    my_loops = [a for a in loops if a.actuator == act]
    ctx.blocks.append(Heading(actuator_title(act), 2, anchor("actuator", act or "runs")))
    groups = ref_groups(mine)
    prs = pair_rows(ctx, my_pairs)
    by_ref = {}
    for p, row in zip(my_pairs, prs):
        by_ref[ctx.ref(p.g1).ident] = max(by_ref.get(ctx.ref(p.g1).ident, float("-inf")),
                                          row.nrte_percent)
    if mine:
        out["runs"] += tracking_section(ctx, act, groups, by_ref)
        unmodelled_section(ctx, act, groups, my_pairs, prs)
        out["pairs"] += prs
        out["effort"] += [{**e, "actuator": act} for e in effort_section(ctx, act, groups)]
    if my_loops:
        out["loops"] += margins_section(ctx, act, my_loops)
        robustness_section(ctx, act, my_loops)
        noise_section(ctx, act, my_loops)
    out["steps"] += step_section(ctx, act, mine, my_loops)


def build_report(runs: list[Path], out_dir: Path, *, controllers: list[Path] = (),
                 plant=None, options: ReportOptions = ReportOptions(),
                 command: str | None = None) -> ReportResult:
    """Write ``report.md``, ``report.html`` and ``figures/*.png`` into ``out_dir``.

    Parameters
    ----------
    runs : list of Path
        Simulation logs written by ``atbmw simulate`` (columns ``t, r, y, u``; ``u_c`` and
        ``d_e_hat`` are drawn when present), grouped into sections by the actuator they record.
    out_dir : Path
        Created if missing; its parent must exist.
    controllers : list of Path, optional
        Controller specs (``uie_lqg``, ``lqg``, ``pid``): their loops are analysed on ``plant``.
    plant : Path or list of Path, optional
        ``state_space`` model specs the loops are analysed on (see
        `atbmw_tool.reports.analysis` for which controller goes with which plant).
    options : ReportOptions
        The title, labels, gates, the wind-tunnel, sweep and identification sections, and
        how the figures are drawn and embedded.
    command : str, optional
        The command line that built the report, for the provenance appendix.

    Returns
    -------
    ReportResult

    Raises
    ------
    DataError
        A log is unreadable or not a simulation log (names the file and the column), a
        directory is not what it should be, a ``--spec`` or ``--label`` is malformed, or there
        is nothing to report.
    SpecError, DesignError
        A controller or plant spec is invalid, or margins cannot be computed on it.
    """
    o = options
    others = bool(o.wind_tunnel or o.sweep or o.identified or o.wing_sweep)
    run_paths, ctrl_paths = _distinct_inputs(runs, controllers, out_dir, others)
    out = check_output_dir(out_dir, "report")  # before any work
    # The drawing processes start first: they get ready while the inputs are read.
    with FigurePool(o.jobs, expected=len(run_paths) + 2 * len(ctrl_paths) + 3) as pool:
        inp = _read_inputs(run_paths, ctrl_paths, plant=plant, options=o)
        _make_out_dirs(out)
        return _build(out, inp, title=o.title, command=command, pool=pool,
                      self_contained=o.self_contained)


@dataclass(eq=False)
class _Inputs:
    """Everything a report reads, validated before any file is written."""

    paths: list
    runs: list
    refs: dict
    run_ref: dict
    pairs: list
    loops: list
    plants: list
    notes: list
    gates: list
    wind: Path | None
    wind_runs: list
    wind_by_test: dict
    sweep: Path | None
    sweep_data: tuple | None
    models: list
    wings: tuple = ()  # wing runs (atbmw_tool.reports.wing_section.WingRun)
    study: tuple | None = None  # (directory, summary) of a wing coupling study


def _read_inputs(run_paths, ctrl_paths, *, plant, options: ReportOptions) -> _Inputs:
    wind_tunnel, sweep = options.wind_tunnel, options.sweep
    gates = _specs(options.specs)
    labels = options.labels
    label_map = labels if isinstance(labels, dict) else parse_labels(labels)
    from .wing_section import read_runs, read_study

    wings, loaded = read_runs(run_paths, options.actuator)
    study = (Path(options.wing_sweep), read_study(options.wing_sweep)) \
        if options.wing_sweep is not None else None
    ctrls = [load_controller(p) for p in ctrl_paths]
    plants = _plants(plant)
    wind = check_wind_tunnel_dir(wind_tunnel) if wind_tunnel is not None else None
    wind_runs, wind_by_test = _wind_runs(wind)
    sweep_data = _sweep(sweep) if sweep is not None else None
    models = load_identified(options.identified)
    notes: list = []
    refs, run_ref = resolve_controllers(loaded + wind_runs, ctrls, label_map)
    pairs = pair_runs(loaded, {c.sha256: c for c in ctrls}, notes,
                      name=lambda r: f"{run_ref[id(r)].label} \u00b7 {ReportContext.plant(r)}")
    if ctrls and not plants:
        notes.append("Controllers were given without --plant, so no loop is analysed "
                     "(margins, Nyquist, small gain, step response).")
    # Margins first: a controller they fail on stops the build before any file is written.
    loops = [replace(a, actuator=_loop_actuator(a))
             for a in analyse_loops(refs.values(), plants, notes)]
    return _Inputs(paths=run_paths + ctrl_paths + [p.path for p in plants], runs=loaded,
                   refs=refs, run_ref=run_ref, pairs=pairs, loops=loops, plants=plants,
                   notes=notes, gates=gates, wind=wind, wind_runs=wind_runs,
                   wind_by_test=wind_by_test, sweep=Path(sweep) if sweep is not None else None,
                   sweep_data=sweep_data, models=models, wings=tuple(wings), study=study)


def _sections(ctx, inp: _Inputs, acts, rows, out, command) -> list:
    """The body: actuators, identification, wind tunnel, sweep, notes, provenance."""
    if inp.wings:
        from .wing_section import wing_section

        rows["runs"] += wing_section(ctx, inp.wings)
    for act in acts:
        _actuator_section(ctx, act, inp.runs, inp.pairs, inp.loops, rows)
    from .friction_section import friction_section

    rows["friction"] = friction_section(ctx, inp.runs)
    if inp.models:
        identification_section(ctx, inp.models)
    if inp.wind is not None:
        wind_tunnel_section(ctx, inp.wind, {t: inp.run_ref[id(rs[0])]
                                            for t, rs in inp.wind_by_test.items()})
    if inp.sweep_data is not None:
        sweep_section(ctx, inp.sweep, *inp.sweep_data)
    if inp.study is not None:
        from .wing_section import study_section

        study_section(ctx, *inp.study)
    if ctx.notes:
        ctx.blocks += [Heading("Notes", 2, "notes"), Bullets(tuple(ctx.notes))]
    extra = [("wind tunnel", p.path, p.sha256) for p in inp.wind_runs]
    extra += [("identified model", p, file_sha256(p)) for p, _ in inp.models]
    from .wing_section import wing_inputs

    extra += wing_inputs(inp.wings, inp.study)
    ctx.blocks += provenance_section(out, runs=inp.runs, refs=list(inp.refs.values()),
                                     run_ref=inp.run_ref, plants=inp.plants, extra=extra,
                                     command=command)
    body, ctx.blocks = ctx.blocks, []
    return body


def _build(out: Path, inp: _Inputs, *, title, command, pool, self_contained) -> ReportResult:
    """The sections in reading order, with the figures drawn by ``pool`` meanwhile."""
    vl = visual_language([(r.kind, r.label) for r in inp.refs.values()],
                         [ReportContext.plant(r) for r in inp.runs + inp.wind_runs]
                         + [p.label for p in inp.plants],
                         [r.actuator for r in inp.runs if r.actuator])
    ctx = ReportContext(fig_dir=out / "figures", vl=vl, run_ref=inp.run_ref, notes=inp.notes,
                        pool=pool)
    acts = _actuators(inp.runs, inp.loops)
    rows = {"runs": [], "pairs": [], "effort": [], "loops": [], "steps": [], "friction": []}
    body = _sections(ctx, inp, acts, rows, out, command)
    order = [(act, ref) for act in acts for ref in _refs_in(ctx, inp.refs, act, inp.runs, inp.loops)]
    summary = summary_rows(order, runs_rows=rows["runs"], pair_rows=rows["pairs"],
                           effort_rows=rows["effort"], loop_rows=rows["loops"], specs=inp.gates)
    overview_figure(ctx, summary, inp.gates)
    front = title_block(title, runs=inp.runs, refs=list(inp.refs.values()), plants=inp.plants,
                        actuators=acts, references={r.reference for r in inp.runs},
                        extras=_extras_text(inp.wind, inp.sweep_data, inp.models)
                        + _wing_extras(inp),
                        date=inputs_date(inp.paths))
    front += summary_section(summary, inp.gates)
    blocks = front + contents(_headings(ctx.blocks + body)) + ctx.blocks + body
    pool.finish()
    return _write(out, title, blocks, ctx, rows, summary, self_contained)


def _refs_in(ctx, refs, act, runs, loops) -> list:
    present = {ctx.ref(r).ident for r in runs if r.actuator == act}
    present |= {a.ref.ident for a in loops if a.actuator == act}
    order = [k for k, _ in ctx.vl.colours]
    chosen = [r for r in refs.values() if r.ident in present]
    return sorted(chosen, key=lambda r: order.index(r.key) if r.key in order else len(order))


def _headings(blocks) -> list:
    return [(b.text, b.anchor, b.level - 1) for b in blocks
            if isinstance(b, Heading) and b.anchor and b.level in (2, 3)]


def _extras_text(wind, sweep_data, models) -> list:
    out = []
    if models:
        out.append(f"identification of {len(models)} model(s)")
    if wind is not None:
        out.append("the wind tunnel: Tables VII and VIII, Case 2")
    if sweep_data is not None:
        out.append(f"a sweep of {sweep_data[0]['n']} plants")
    return out


def _wing_extras(inp: _Inputs) -> list:
    out = [f"a wing run of {len(w.struts)} struts ({w.label})" for w in inp.wings]
    if inp.study is not None:
        out.append(f"a wing coupling study of {len(inp.study[1]['sets'])} controller set(s)")
    return out


def _sweep(directory) -> tuple[dict, dict]:
    from ..io.sweep_parts import read_rows, read_summary

    summary = read_summary(directory)
    rows = read_rows(directory)
    if rows["id"].size != summary.get("n"):
        raise DataError(f"{rows['id'].size} rows for the summary's {summary.get('n')} plants",
                        source=str(Path(directory) / "runs"), field="--sweep",
                        hint="rerun the sweep with --resume")
    return summary, rows


def _write(out: Path, title: str, blocks, ctx, rows, summary, self_contained: bool) -> ReportResult:
    embed = None
    if self_contained:
        def embed(src: str) -> str:
            data = base64.b64encode((out / src).read_bytes()).decode("ascii")
            mime = "image/gif" if src.endswith(".gif") else "image/png"
            return f"data:{mime};base64,{data}"
    captions = {b.src.split("/", 1)[1]: b.caption for b in blocks if hasattr(b, "src")}
    write_text_atomic(out / "figures" / "captions.json", json.dumps(captions, indent=1, sort_keys=True) + "\n")
    md_path = write_text_atomic(out / "report.md", to_markdown(blocks))
    html_path = write_text_atomic(out / "report.html", page(title, render_blocks(blocks, embed)))
    all_figs = tuple(p for k in ctx.figures for p in ctx.figures[k])
    return ReportResult(markdown=md_path, html=html_path, figures=all_figs,
                        figures_by_kind={k: tuple(v) for k, v in ctx.figures.items()},
                        runs=tuple(rows["runs"]), steps=tuple(rows["steps"]), pairs=tuple(rows["pairs"]),
                        controllers=tuple(rows["loops"]), notes=tuple(ctx.notes),
                        summary=tuple(summary), friction=tuple(rows["friction"]))

