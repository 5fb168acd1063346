"""The wing section of a report: a wing run's morphing profile, its struts' tracking, and the
coupling study of ``atbmw wing sweep``.

* A log written by ``atbmw wing simulate`` (metadata ``kind: wing_simulation``) given among the
  runs is read as a :class:`WingRun`: per strut the columns ``NAME.r``, ``NAME.y``, ``NAME.u``,
  ``NAME.u_c``, ``NAME.d_e_hat`` and the profile's ``profile.NODE.dx|dy``. Its section draws
  the section's members displaced by the logged profile at a few instants (magnified), an
  animation of the whole run (GIF), every strut's tracking in small multiples, and a table of
  each strut's error norms and saturation.
* ``actuator="B"`` (``--actuator B``) also maps strut B's columns onto a plain run
  (:func:`strut_run`), which then gets the usual per-actuator section.
* ``--wing-sweep DIR``: the coupling study's table (the content of ``DIR/summary.md``) and a
  figure of the worst strut's NRTE against the coupling factor per controller set.

The wing spec is read from ``metadata.wing.path`` (relative to the current directory, as the
run recorded it) and must still have the recorded sha256: the drawing is of that wing.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import DataError
from ..simulation.metrics import tracking_metrics
from ..simulation.saturation import saturation_summary
from .figures import Column, Curve, Panel, kind_label, reduced
from .results import RunMetrics
from .runs import Run, file_sha256, load_run
from .tables import NA, Heading, Paragraph, Table, fmt
from .visual import GUIDE_COLOUR, OKABE_ITO, REFERENCE_COLOUR

__all__ = ["WING_KIND", "STUDY_KIND", "WingRun", "read_runs", "strut_run", "strut_rows",
           "wing_section", "read_study", "study_section", "shape_instants", "magnification",
           "study_table", "strut_colour", "wing_inputs"]

#: ``metadata.kind`` of a wing run's log and of a coupling study's summary.
WING_KIND = "wing_simulation"
STUDY_KIND = "wing_coupling_study"
#: Instants the profile is drawn at, and frames of the animation.
N_INSTANTS = 5
N_FRAMES = 48
_SIGNALS = ("r", "y", "u", "u_c", "d_e_hat")


#: Okabe-Ito without black (the skin) and yellow (too pale for a thin line).
_STRUT_COLOURS = tuple(c for c in OKABE_ITO if c not in ("#000000", "#F0E442"))
#: The coupling study's sets; the MIMO bound's is black.
_SET_COLOURS = ("#0072B2", "#E69F00", "#009E73", "#CC79A7", "#56B4E9", "#D55E00")


def strut_colour(k: int) -> str:
    """The colour of the ``k``-th strut (Okabe-Ito without black and yellow).

    Examples
    --------
    >>> strut_colour(0), strut_colour(6)
    ('#E69F00', '#E69F00')
    """
    return _STRUT_COLOURS[k % len(_STRUT_COLOURS)]


@dataclass(eq=False)
class WingRun:
    """A wing run's log: per strut its signals, the profile's node displacements, the wing."""

    path: Path
    sha256: str
    t: np.ndarray
    struts: tuple
    signals: dict  # strut -> {"r", "y", "u", "u_c", "d_e_hat"} arrays
    units: dict  # strut -> {signal: unit}
    limits: dict  # strut -> (lo, hi) or None
    profile: dict  # node -> (dx, dy) arrays [mm]
    wing: object  # atbmw_tool.wing.section.Wing
    wing_path: Path
    meta: dict

    @property
    def label(self) -> str:
        return self.path.name

    def controller(self, strut: str) -> dict:
        c = (self.meta.get("controllers") or {}).get(strut)
        return c if isinstance(c, dict) else {}

    def reference(self, strut: str) -> str:
        return str((self.meta.get("references") or {}).get(strut, "r = 0"))


# ----------------------------------------------------------------- reading

def read_runs(paths, actuator: str | None = None) -> tuple[list, list]:
    """``(wing runs, plain runs)`` of the logs ``paths``, each read once where it is a plain
    run; with ``actuator``, each wing run's strut ``actuator`` is also a plain run.

    Raises
    ------
    DataError
        A log is neither a simulation log nor a wing run, a wing run's wing spec moved or
        changed, or ``actuator`` names no strut of a wing run (or no wing run was given).
    """
    wings, plain = [], []
    for p in map(Path, paths):
        try:
            plain.append(load_run(p))
        except DataError:
            run = _wing_run(p)
            if run is None:
                raise
            wings.append(run)
    if actuator is not None:
        if not wings:
            raise DataError(f"--actuator {actuator} picks a strut of a wing run, and no run given "
                            "is one", field="--actuator",
                            hint="give a log written by 'atbmw wing simulate', or drop --actuator")
        plain += [strut_run(w, actuator) for w in wings]
    return wings, plain


def _wing_run(path: Path) -> WingRun | None:
    """The wing run in ``path``, or None when its metadata is not a wing run's."""
    from ..io.logs import read_log

    log = read_log(path)
    meta = log.metadata if isinstance(log.metadata, dict) else {}
    if meta.get("kind") != WING_KIND:
        return None
    struts = tuple(str(s) for s in meta.get("struts") or ())
    cols = {k: np.asarray(v, dtype=float) for k, v in log.columns.items()}
    missing = [f"{s}.{k}" for s in struts for k in ("r", "y", "u") if f"{s}.{k}" not in cols]
    if not struts or missing or "t" not in cols:
        what = missing[0] if missing else ("t" if struts else "struts")
        raise DataError(f"not a complete wing run: '{what}' is missing", source=str(path),
                        field=what, hint="give a log written by 'atbmw wing simulate'")
    wing, wing_path = _wing_spec(path, meta)
    t = log.time_seconds("t")[0]
    lims = (meta.get("options") or {}).get("u_limits") or [None] * len(struts)
    nodes = sorted({c.split(".")[1] for c in cols if c.startswith("profile.")},
                   key=lambda n: list(wing.truss.nodes).index(n) if n in wing.truss.nodes else 0)
    return WingRun(
        path=path, sha256=file_sha256(path), t=t, struts=struts,
        signals={s: {k: cols.get(f"{s}.{k}", np.zeros_like(t)) for k in _SIGNALS} for s in struts},
        units={s: {k: log.units.get(f"{s}.{k}") or NA for k in _SIGNALS} for s in struts},
        limits={s: (tuple(map(float, lim)) if lim is not None else None)
                for s, lim in zip(struts, lims)},
        profile={n: (cols[f"profile.{n}.dx"], cols[f"profile.{n}.dy"]) for n in nodes
                 if f"profile.{n}.dx" in cols and f"profile.{n}.dy" in cols},
        wing=wing, wing_path=wing_path, meta=meta)


def _wing_spec(path: Path, meta: dict):
    """The wing the run simulated: ``metadata.wing.path``, refused when missing or changed."""
    from ..io.convert import load

    rec = meta.get("wing") if isinstance(meta.get("wing"), dict) else {}
    spec, sha = rec.get("path"), rec.get("sha256")
    if not isinstance(spec, str) or not spec:
        raise DataError("the wing run records no wing spec", source=str(path), field="wing.path",
                        hint="simulate it again with 'atbmw wing simulate'")
    wing_path = Path(spec)
    if not wing_path.is_file():
        raise DataError(f"its wing spec {spec} is missing (metadata wing.path, relative to the "
                        "current directory)", source=str(path), field="wing.path",
                        hint="run the report from the directory the wing was simulated in")
    if file_sha256(wing_path) != sha:
        raise DataError(f"its wing spec {spec} changed since the run (sha256 differs from the "
                        "recorded one)", source=str(path), field="wing.sha256",
                        hint="restore that spec, or simulate the wing again")
    return load(wing_path, expect=("wing",)), wing_path


def strut_run(w: WingRun, name: str) -> Run:
    """Strut ``name``'s columns of a wing run as a plain run (``t, r, y, u, u_c, d_e_hat``),
    which the per-actuator section reads; ``actuator`` is the strut.

    Raises
    ------
    DataError
        ``name`` is no strut of the run.
    """
    if name not in w.struts:
        raise DataError(f"no strut {name!r} in this wing run", source=str(w.path),
                        field="--actuator", hint=f"the struts are {', '.join(w.struts)}")
    lim = w.limits.get(name)
    meta = {"actuator": name, "controller": w.controller(name),
            "plant": {"path": f"{w.wing_path.stem} strut {name}", "sha256": w.meta["wing"]["sha256"]},
            "reference": w.reference(name),
            "options": {"u_limits": list(lim) if lim is not None else None}}
    cols = {"t": w.t, **{k: w.signals[name][k] for k in _SIGNALS}}
    units = {"t": "s", **w.units[name]}
    return Run(path=w.path, label=f"{w.label} ({name})", sha256=w.sha256, columns=cols,
               units=units, meta=meta)


def wing_inputs(wings, study) -> list:
    """``(what, path, sha256)`` of the wing runs, their wing specs and the study's summary,
    for the provenance appendix."""
    out = []
    for w in wings:
        out += [("wing run", w.path, w.sha256), ("wing spec", w.wing_path, w.meta["wing"]["sha256"])]
    if study is not None:
        p = Path(study[0]) / "summary.json"
        out.append(("wing coupling study", p, file_sha256(p)))
    return out


# ----------------------------------------------------------------- tables

def strut_rows(w: WingRun) -> list[dict]:
    """Per strut: RMS and max |error| (e = y - r), max |u|, the saturated fraction and the
    wind-up verdict of :func:`~atbmw_tool.simulation.saturation.saturation_summary`."""
    rows = []
    for s in w.struts:
        sig = w.signals[s]
        e = sig["y"] - sig["r"]
        m = tracking_metrics(w.t, sig["y"], sig["r"])
        sat = saturation_summary(w.t, e, sig["u"], w.limits.get(s))
        kind = w.controller(s).get("kind")
        rows.append({"strut": s, "controller": kind_label(kind), "reference": w.reference(s),
                     "rms_error": m.rms_error, "max_error": float(np.max(np.abs(e))),
                     "iae": m.iae, "max_abs_u": float(np.max(np.abs(sig["u"]))),
                     "limits": w.limits.get(s), "saturated_fraction": sat.fraction,
                     "wound_up": sat.wound_up, "unit_y": w.units[s]["y"],
                     "unit_u": w.units[s]["u"]})
    return rows


def _strut_table(rows) -> Table:
    return Table(
        headers=("strut", "controller", "reference", "RMS error", "max |error|", "max |u|",
                 "saturation limits", "time saturated [%]", "winds up", "units (y, u)"),
        rows=tuple((r["strut"], r["controller"], r["reference"], fmt(r["rms_error"], ".4g"),
                    fmt(r["max_error"], ".4g"), fmt(r["max_abs_u"], ".4g"),
                    f"[{r['limits'][0]:g}, {r['limits'][1]:g}]" if r["limits"] else "none",
                    fmt(100 * r["saturated_fraction"], ".3g") if r["limits"] else NA,
                    "yes" if r["wound_up"] else "no", f"{r['unit_y']}, {r['unit_u']}")
                   for r in rows),
        caption="Per strut: the error norms (e = y - r), the peak effort, the time on a "
                "saturation limit and whether the loop winds up (saturated through the last part "
                "of the run while |e| grows).",
        numeric_columns=frozenset({3, 4, 5, 7}))


# ----------------------------------------------------------------- the profile

def shape_instants(t, D, n: int = N_INSTANTS) -> np.ndarray:
    """Indices of ``n`` instants at equal steps of the accumulated shape change.

    The accumulated change is the path length of the displacement vector ``D(t)``, so the
    instants crowd where the shape changes most; the first is the start, the last the end.
    A shape that never changes gives instants equally spaced in time.

    Parameters
    ----------
    t : (N,) array
    D : (N, k) array
        Every free node's displacement at each sample.
    n : int

    Returns
    -------
    (n,) int array, increasing (fewer when the run has fewer samples)

    Examples
    --------
    >>> import numpy as np
    >>> t = np.linspace(0, 4, 401)
    >>> D = np.minimum(t, 1.0)[:, None]   # moves in the first second only
    >>> t[shape_instants(t, D, 5)].round(2).tolist()
    [0.0, 0.25, 0.5, 0.75, 1.0]
    """
    D = np.asarray(D, dtype=float).reshape(len(t), -1)
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(D, axis=0), axis=1))])
    if s[-1] <= 0:
        idx = np.linspace(0, len(t) - 1, n).round().astype(int)
    else:
        idx = np.minimum(np.searchsorted(s, s[-1] * np.linspace(0.0, 1.0, n), side="left"),
                         len(t) - 1)
    return np.unique(idx)


def magnification(max_displacement: float, chord: float, share: float = 0.06) -> float:
    """A round factor (1, 2 or 5 times a power of ten, at least 1) that draws the largest
    displacement at about ``share`` of the chord.

    Examples
    --------
    >>> magnification(13.7, 591.0), magnification(0.3, 591.0), magnification(100.0, 591.0)
    (2.0, 100.0, 1.0)
    """
    if not max_displacement > 0:
        return 1.0
    raw = share * chord / max_displacement
    if raw <= 1:
        return 1.0
    e = 10.0 ** np.floor(np.log10(raw))
    return float(max(m * e for m in (1, 2, 5) if m * e <= raw))


def _geometry(w: WingRun) -> dict:
    """The section's nodes and members as plain data for the drawing functions."""
    truss = w.wing.truss
    names = list(truss.nodes)
    members = []
    for m in truss.members:
        kind = "strut" if m.stiffness is None else ("skin" if m.name.startswith("skin") else "passive")
        members.append((m.name, names.index(m.nodes[0]), names.index(m.nodes[1]), kind))
    return {"nodes": names, "xy": np.array([truss.nodes[n] for n in names], dtype=float),
            "members": members, "fixed": [names.index(n) for n in truss.fixed],
            "struts": list(w.struts)}


def _displacements(w: WingRun, names) -> np.ndarray:
    """``(N, nodes, 2)`` displacements [mm]; a node the log does not record stays put."""
    D = np.zeros((w.t.size, len(names), 2))
    for i, n in enumerate(names):
        if n in w.profile:
            D[:, i, 0], D[:, i, 1] = w.profile[n]
    return D


def _profile_figures(ctx, w: WingRun, stem: str) -> None:
    geo = _geometry(w)
    D = _displacements(w, geo["nodes"])
    xy = geo["xy"]
    chord = float(np.ptp(xy[:, 0])) or 1.0
    mag = magnification(float(np.max(np.linalg.norm(D, axis=2))), chord)
    step = max(1, w.t.size // 4000)  # the path length of a few thousand samples is enough
    idx = shape_instants(w.t[::step], D[::step].reshape(-1, D[0].size)) * step
    strokes = {s: w.signals[s]["y"] for s in w.struts}
    where = f"{w.label}, wing {w.wing_path.stem}"
    ctx.figure("wing", ctx.names.take("wing_profile", stem), "wing_figures.profile_figure",
               f"The wing section ({where}) at {len(idx)} instants chosen at equal steps of the "
               f"accumulated shape change, so they crowd where the shape changes most: the drawn "
               f"configuration in light grey and the members displaced by the logged profile, "
               f"displacements magnified x {mag:g} (a {chord:.0f} mm chord).",
               geometry=geo, t=w.t[idx], displacements=D[idx], magnification=mag,
               strokes={s: v[idx] for s, v in strokes.items()},
               title=f"Morphing profile, {where}")
    frames = np.linspace(0, w.t.size - 1, min(N_FRAMES, w.t.size)).round().astype(int)
    name = ctx.names.take("wing_animation", stem)[:-4] + ".gif"
    ctx.figure("wing", name, "wing_figures.profile_animation",
               f"Animation of the wing section over the run ({where}): {frames.size} frames "
               f"equally spaced in time, displacements magnified x {mag:g}.",
               geometry=geo, t=w.t[frames], displacements=D[frames], magnification=mag,
               limits=_limits_of(xy, D[idx], mag), title=f"{w.wing_path.stem}")


def _limits_of(xy, D, mag) -> tuple:
    """Axis limits that hold the drawn shapes at ``mag``."""
    pts = xy[None] + mag * D
    return (float(pts[..., 0].min()), float(pts[..., 0].max()),
            float(pts[..., 1].min()), float(pts[..., 1].max()))


def _tracking_figure(ctx, w: WingRun, stem: str) -> None:
    rows = []
    for k, s in enumerate(w.struts):
        sig, colour = w.signals[s], strut_colour(k)
        key = f"other:strut {s}"
        r = reduced(Curve("r(t)", w.t, sig["r"], {"color": REFERENCE_COLOUR, "lw": 0.9},
                          "reference", "ref"))
        y = reduced(Curve(f"y {s}", w.t, sig["y"], {"color": colour}, key))
        e = reduced(Curve(f"e {s}", w.t, sig["y"] - sig["r"], {"color": colour}, key))
        u = reduced(Curve(f"u {s}", w.t, sig["u"], {"color": colour}, key))
        lim = w.limits.get(s)
        hl = tuple((v, f"limit {v:g}") for v in lim) if lim else ()
        rows.append([Panel(f"strut {s}: r and y", (r, y), colour),
                     Panel(f"strut {s}: e = y - r", (e,), colour, hlines=((0.0, "zero"),)),
                     Panel(f"strut {s}: u", (u,), colour, hlines=hl)])
    s0 = w.struts[0]
    uy, uu = w.units[s0]["y"], w.units[s0]["u"]
    ctx.figure("wing", ctx.names.take("wing_tracking", stem), "time_figures.panels_figure",
               f"Every strut's tracking on the coupled wing ({w.label}): r(t) and y(t) (left), the "
               "error e = y - r on one shared scale (middle) and the effort u(t) with its "
               "saturation limits (right), one row per strut, one time axis.",
               rows=rows, columns=[Column(f"r, y [{uy}]"), Column(f"e [{uy}]"), Column(f"u [{uu}]")],
               x_label="time t [s]", title=f"Strut tracking, {w.label}",
               legend=[("r(t), the reference", {"color": REFERENCE_COLOUR, "lw": 0.9}),
                       ("limit", {"color": GUIDE_COLOUR, "ls": "--", "lw": 0.8})],
               size=(2.9, 1.05))


def wing_section(ctx, runs) -> list[RunMetrics]:
    """The wing section of every wing run; returns each strut's error norms."""
    ctx.figures.setdefault("wing", [])
    ctx.blocks.append(Heading("Wing", 2, "wing"))
    out = []
    for w in runs:
        stem = w.path.stem
        ctx.blocks.append(Heading(f"Wing run {w.label}", 3, f"wing-{stem}"))
        coupling = w.meta.get("coupling")
        ctx.blocks.append(Paragraph(
            f"The coupled wing {w.wing_path.stem} ({len(w.struts)} struts: "
            f"{', '.join(w.struts)}), coupling factor {fmt(coupling, 'g')}, simulated by atbmw "
            f"wing simulate over {w.t[-1] - w.t[0]:.4g} s."))
        _profile_figures(ctx, w, stem)
        _tracking_figure(ctx, w, stem)
        rows = strut_rows(w)
        ctx.blocks.append(_strut_table(rows))
        out += [RunMetrics(run=f"{w.label} \u00b7 strut {r['strut']}", controller=r["controller"],
                           plant=w.wing_path.stem, reference=r["reference"], role="wing strut",
                           unit=r["unit_y"], rms_error=r["rms_error"], max_error=r["max_error"],
                           iae=r["iae"], actuator=r["strut"]) for r in rows]
    return out


# ----------------------------------------------------------------- the coupling study

def read_study(directory) -> dict:
    """``DIR/summary.json`` of ``atbmw wing sweep``, refused unless it is a coupling study's."""
    d = Path(directory)
    p = d / "summary.json"
    if not p.is_file():
        raise DataError("summary.json is missing", source=str(d), field="--wing-sweep",
                        hint="give the output directory of 'atbmw wing sweep'")
    try:
        summary = json.loads(p.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise DataError(f"cannot read the summary ({exc})", source=str(p),
                        field="--wing-sweep") from None
    if not isinstance(summary, dict) or summary.get("kind") != STUDY_KIND \
            or not isinstance(summary.get("sets"), dict) or not summary["sets"]:
        raise DataError(f"not a coupling study's summary (kind is not {STUDY_KIND})",
                        source=str(p), field="kind", hint="give the output of 'atbmw wing sweep'")
    return summary


def _cell(r: dict) -> str:
    nom = "-" if r.get("nominal_nrte") is None else f"{r['nominal_nrte']:.3g}"
    p95 = "-" if r.get("p95_nrte") is None else f"{r['p95_nrte']:.3g}"
    extra = f", {r['unstable']} unstable" if r.get("unstable") else ""
    return f"{nom} ({p95}) / {100 * r['pass_fraction']:.0f} %{extra}"


def study_table(summary: dict) -> list[Table]:
    """The coupling table (one row per alpha: per set the worst strut's nominal NRTE, its p95
    over the draws, the pass rate) and each set's first failing and first unstable alpha:
    the content of ``summary.md``."""
    labels = list(summary["sets"])
    alphas = [r["alpha"] for r in summary["sets"][labels[0]]["rows"]]
    rows = tuple((f"{a:g}",) + tuple(_cell(summary["sets"][lb]["rows"][k]) for lb in labels)
                 for k, a in enumerate(alphas))

    def at(v):
        return "none on the grid" if v is None else f"{v:g}"

    main = Table(headers=("alpha",) + tuple(f"{lb}: worst NRTE [%] (p95) / pass" for lb in labels),
                 rows=rows, caption=f"Coupling study ({summary.get('gate')} on every strut): the "
                 "worst strut's NRTE at the nominal stiffnesses, its 95th percentile over the "
                 "draws in parentheses, and the share of draws that pass the gate.",
                 numeric_columns=frozenset({0}))
    first = Table(headers=("set", "first failing alpha", "first unstable alpha"),
                  rows=tuple((lb, at(s.get("fails_at")), at(s.get("unstable_at")))
                             for lb, s in summary["sets"].items()),
                  caption="Where each controller set first fails the gate and first goes unstable.")
    return [main, first]


def study_section(ctx, directory, summary: dict) -> None:
    """The coupling-study table and the figure of NRTE against alpha per controller set."""
    from ..io.option_text import parse_spec

    ctx.figures.setdefault("wing", [])
    ctx.blocks.append(Heading("Wing coupling study", 2, "wing-coupling-study"))
    gate = summary.get("gate")
    bound = parse_spec(gate).bound if isinstance(gate, str) and gate.startswith("nrte") else None
    sets = []
    for k, (lb, s) in enumerate(summary["sets"].items()):
        rows = s["rows"]

        def col(key, rows=rows):
            return np.array([np.nan if r.get(key) is None else float(r[key]) for r in rows])

        sets.append({"label": lb, "alpha": col("alpha"), "nominal": col("nominal_nrte"),
                     "p50": col("p50_nrte"), "p95": col("p95_nrte"),
                     "draws": int(max(r.get("draws") or 0 for r in rows)),
                     "fails_at": s.get("fails_at"), "bound": lb == "MIMO bound",
                     "colour": "#000000" if lb == "MIMO bound" else _SET_COLOURS[k % len(_SET_COLOURS)]})
    ctx.blocks.append(Paragraph(
        f"The coupling study of atbmw wing sweep ({Path(directory).name}): each controller set on "
        "the wing as the coupling stiffness between its struts is scaled by alpha, the gate "
        f"{gate} applied to every strut."))
    ctx.blocks += study_table(summary)
    ctx.figure("wing", ctx.names.take("wing_coupling_nrte"), "wing_figures.coupling_figure",
               "The worst strut's NRTE against the coupling factor alpha per controller set (the "
               "MIMO bound's set in black, dashed), the band up to the 95th percentile over the "
               "stiffness draws where there are draws, the gate as a horizontal line and each "
               "set's first failing alpha as a dotted vertical line.",
               sets=sets, gate=bound, title="Coupling study: NRTE against alpha")
