"""Regenerating the paper's tables, and the ``--check`` gate that fails when they drift.

Every table is written as CSV and Markdown under the output directory, each
regenerated value next to the printed one with its deviation. The gate compares
with these tolerances:

* K_x, K_w, K_r and L (Tables II and V): absolute deviation <= 0.011;
* K_d: relative deviation <= 0.5 %.
"""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .design import design_uie_lqg
from .errors import SpecError
from .io.atomic import write_text_atomic
from .io.convert import load, load_model, save
from .io.yamlio import read_yaml

__all__ = ["GAIN_ABS_TOL", "KD_REL_TOL", "Gate", "Table", "PaperResult", "run_paper",
           "default_data_dir"]

GAIN_ABS_TOL = 0.011
KD_REL_TOL = 0.005


def default_data_dir() -> Path:
    """``datasets/paper`` of the source checkout this package runs from."""
    return Path(__file__).resolve().parent.parent / "datasets" / "paper"


def default_config_dir() -> Path:
    """``configs`` of the source checkout (the pneumatic plant and its design weights)."""
    return Path(__file__).resolve().parent.parent / "configs"


#: Stages of ``run_paper``, in order.
STAGES = ("design", "robustness", "pid", "simulate", "identify")


@dataclass(frozen=True)
class Gate:
    """One checked value against its reference.

    ``mode`` is ``"abs"`` (``|value - reference| <= tolerance``), ``"rel"`` (the same relative
    to ``|reference|``), ``"at_most"`` (``value <= reference``) or ``"at_least"``
    (``value >= reference``).
    """

    table: str
    item: str
    value: float
    reference: float
    tolerance: float = 0.0
    mode: str = "abs"
    group: str | None = None  # drift-table row; by default the item without its actuator

    @property
    def relative(self) -> bool:
        return self.mode == "rel"

    @property
    def deviation(self) -> float:
        d = self.value - self.reference
        return d / abs(self.reference) if self.mode == "rel" else d

    @property
    def ok(self) -> bool:
        if self.mode == "at_most":
            return bool(self.value <= self.reference)
        if self.mode == "at_least":
            return bool(self.value >= self.reference)
        return bool(abs(self.deviation) <= self.tolerance)

    @property
    def score(self) -> float:
        """How close to failing: 1 is on the limit, above 1 fails."""
        if self.mode == "at_most":
            return self.value / self.reference if self.reference else float("inf")
        if self.mode == "at_least":
            return self.reference / self.value if self.value > 0 else float("inf")
        return abs(self.deviation) / self.tolerance if self.tolerance else float("inf")

    def describe(self) -> str:
        if self.mode in ("at_most", "at_least"):
            op = "<=" if self.mode == "at_most" else ">="
            return f"{self.value:.4g} (limit {op} {self.reference:.4g})"
        if self.mode == "rel":
            return f"{self.deviation * 100:+.4g} % (tolerance {self.tolerance * 100:.4g} %)"
        return f"{self.deviation:+.4g} (tolerance {self.tolerance:.4g})"


@dataclass
class Table:
    """A regenerated table: header, rows of cells, and the gates it contributes."""

    name: str
    title: str
    header: list[str]
    rows: list[list] = field(default_factory=list)
    gates: list[Gate] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    def csv_text(self) -> str:
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(self.header)
        for r in self.rows:
            w.writerow([_fmt(c) for c in r])
        return buf.getvalue()

    def gates_json(self) -> str:
        import json

        return json.dumps([{"table": g.table, "item": g.item, "value": g.value,
                            "reference": g.reference, "tolerance": g.tolerance, "mode": g.mode,
                            "group": g.group} for g in self.gates], indent=1) + "\n"

    @classmethod
    def from_gates_json(cls, name: str, text: str) -> "Table":
        import json

        return cls(name=name, title=name, header=[], gates=[Gate(**g) for g in json.loads(text)])

    def markdown(self) -> str:
        lines = [f"# {self.title}", "", "| " + " | ".join(self.header) + " |",
                 "|" + "---|" * len(self.header)]
        lines += ["| " + " | ".join(_fmt(c) for c in r) + " |" for r in self.rows]
        if self.notes:
            lines += [""] + [f"- {n}" for n in self.notes]
        return "\n".join(lines) + "\n"


def _fmt(c) -> str:
    if isinstance(c, bool):
        return "yes" if c else "NO"
    if isinstance(c, (float, np.floating)):
        c = float(c)
        if c == 0:
            return "0"
        if abs(c) >= 1e5 or abs(c) < 1e-3:
            return f"{c:.4e}"
        return f"{c:.6g}"
    return str(c)


@dataclass
class PaperResult:
    tables: list[Table]
    files: list[Path]

    @property
    def gates(self) -> list[Gate]:
        return [g for t in self.tables for g in t.gates]

    @property
    def failures(self) -> list[Gate]:
        return [g for g in self.gates if not g.ok]

    @property
    def success(self) -> bool:
        return not self.failures

    def drift_table(self) -> str:
        """A plain-text drift summary: the worst gate of each table and quantity."""
        groups: dict[tuple[str, str], list[Gate]] = {}
        for g in self.gates:
            key = g.group or g.item.split(" ", 1)[-1].split("[")[0]
            groups.setdefault((g.table, key), []).append(g)
        lines = [f"{'table':<22}{'quantity':<34}{'n':>3}  {'worst':<40} ok"]
        for (tab, item), gs in groups.items():
            worst = max(gs, key=lambda g: g.score)
            lines.append(f"{tab:<22}{item:<34}{len(gs):>3}  {worst.describe():<40} "
                         f"{'yes' if all(g.ok for g in gs) else 'NO'}")
        return "\n".join(lines)


# ----------------------------------------------------------------- Tables II and V

_TABLE_SOURCE = {"II": "I", "V": "II"}


def design_table(table: str, data_dir: Path, published: dict, controllers_out: Path | None):
    """Regenerate Table II (from Category I) or V (from Category II)."""
    cat = _TABLE_SOURCE[table]
    printed = published[f"table_{table}"]
    t = Table(name=f"table_{table}",
              title=f"Table {table}: UIE-integrated LQG gains designed on Category {cat} models",
              header=["actuator", "gain", "printed", "regenerated", "deviation", "tolerance", "ok"])
    controllers = {}
    for act in published["actuators"]:
        model = load_model(data_dir / "models" / f"{act}_cat{cat}.yaml")
        cfg_path = data_dir / "configs" / f"table_{table}_{act}.yaml"
        ctrl = design_uie_lqg(model, load(cfg_path, expect=("design_config",)))
        controllers[act] = ctrl
        g = ctrl.gains.as_dict()
        p = printed[act]
        items = [(f"K_x[{i + 1}]", g["K_x"][i], p["K_x"][i], False) for i in range(2)]
        items += [("K_w", g["K_w"], p["K_w"], False), ("K_r", g["K_r"], p["K_r"], False)]
        items += [(f"L[{i + 1}]", g["L"][i], p["L"][i], False) for i in range(2)]
        items += [("K_d", g["K_d"], p["K_d"], True)]
        for name, val, ref, rel in items:
            gate = Gate(f"table_{table}", f"{act} {name}", val, ref,
                        KD_REL_TOL if rel else GAIN_ABS_TOL, "rel" if rel else "abs")
            t.gates.append(gate)
            dev = f"{gate.deviation * 100:+.3f} %" if rel else f"{gate.deviation:+.4f}"
            tol = f"{KD_REL_TOL * 100:.1f} %" if rel else f"{GAIN_ABS_TOL}"
            t.rows.append([act, name, ref, val, dev, tol, gate.ok])
        if controllers_out is not None:
            save(ctrl, controllers_out / f"table_{table}_{act}.yaml",
                 name=f"uie_lqg_table_{table}_{act}",
                 description=f"UIE-LQG for actuator {act}, regenerated Table {table}")
    t.notes.append(f"Tolerances: K_x, K_w, K_r, L within {GAIN_ABS_TOL} absolute; "
                   f"K_d within {KD_REL_TOL * 100:.1f} % (Table I is printed rounded).")
    return t, controllers


def robustness_table(controllers: dict, data_dir: Path) -> Table:
    """Each Table II design checked against its actuator's Category II plant."""
    t = Table(name="robustness_table_II",
              title="Robustness: Table II designs (Category I) on the Category II plants",
              header=["actuator", "controller", "stable on plant", "max Re(pole)",
                      "small-gain (A.16) holds", "margin", "worst w [rad/s]", "M(s) stable"])
    for act, ctrl in controllers.items():
        plant = load_model(data_dir / "models" / f"{act}_catII.yaml")
        for label, c in (("UIE-LQG", ctrl), ("LQG (K_d = 0)", ctrl.without_uie())):
            r = c.check_against(plant)
            t.rows.append([act, label, r.stable, float(r.closed_loop_poles.real.max()),
                           r.small_gain_holds, r.margin, r.worst_frequency, r.m_stable])
    t.notes += [
        "margin = min over w of |1 + 1/(H P_n)| - |M|, with M = P/P_n - 1, on 4000 log-spaced "
        "points over 1e-3..1e4 rad/s, refined at the minimum.",
        "Both Table I categories have an open-loop pole in the right half-plane, so M(s) is "
        "unstable and (A.16) is only indicative; the closed-loop poles decide stability.",
    ]
    return t


def _published(data_dir: Path) -> dict:
    path = data_dir / "published.yaml"
    if not path.exists():
        raise SpecError("published values not found", source=str(path),
                        hint="run from a source checkout or pass --data DIR")
    return read_yaml(path)


class _Context:
    """What the stages share: directories, published values, and file-backed controllers."""

    def __init__(self, out: Path, data_dir: Path, config_dir: Path, synthetic_dir: Path | None):
        self.out, self.data_dir, self.config_dir = out, data_dir, config_dir
        self.synthetic_dir = synthetic_dir or data_dir.parent / "synthetic"
        self.published = _published(data_dir)
        self.controllers = out / "controllers"
        self.controllers.mkdir(parents=True, exist_ok=True)

    @property
    def actuators(self) -> list[str]:
        return list(self.published["actuators"])

    def controller(self, name: str, make):
        """Load ``controllers/NAME.yaml``, producing it with ``make()`` when missing."""
        path = self.controllers / f"{name}.yaml"
        if not path.exists():
            make()
        return load(path)


def _stage_design(ctx: _Context) -> list[Table]:
    t2, _ = design_table("II", ctx.data_dir, ctx.published, ctx.controllers)
    t5, _ = design_table("V", ctx.data_dir, ctx.published, ctx.controllers)
    return [t2, t5]


def _table_ii_controllers(ctx: _Context) -> dict:
    make = lambda: design_table("II", ctx.data_dir, ctx.published, ctx.controllers)  # noqa: E731
    return {a: ctx.controller(f"table_II_{a}", make) for a in ctx.actuators}


def _stage_robustness(ctx: _Context) -> list[Table]:
    return [robustness_table(_table_ii_controllers(ctx), ctx.data_dir)]


def _stage_pid(ctx: _Context) -> list[Table]:
    t3, _ = pid_table("III", ctx.data_dir, ctx.published, ctx.controllers)
    t6, _ = pid_table("VI", ctx.data_dir, ctx.published, ctx.controllers)
    return [t3, t6]


def _stage_simulate(ctx: _Context) -> list[Table]:
    make = lambda: pid_table("III", ctx.data_dir, ctx.published, ctx.controllers)  # noqa: E731
    ours = {a: ctx.controller(f"pid_table_III_{a}", make) for a in ctx.actuators}
    runs = ctx.out / "runs"
    runs.mkdir(exist_ok=True)
    iv = table_iv(_table_ii_controllers(ctx), ctx.data_dir, ctx.published,
                  extra={"PID (atbmw, Table III)": ours}, runs_out=runs)
    pn, _, _ = pneumatic_case(ctx.config_dir, runs_out=runs)
    return [iv, pn]


def _stage_identify(ctx: _Context) -> list[Table]:
    from .identify_paper import identified_tables

    return identified_tables(ctx)


_STAGE_FUNCS = {"design": ("Tables II and V", _stage_design),
                "robustness": ("robustness", _stage_robustness),
                "pid": ("Tables III and VI", _stage_pid),
                "simulate": ("Table IV, pneumatic", _stage_simulate),
                "identify": ("identified models", _stage_identify)}


def run_paper(out_dir: str | Path, data_dir: str | Path | None = None, config_dir=None,
              progress=None, stages: tuple[str, ...] = STAGES, synthetic_dir=None) -> PaperResult:
    """Regenerate the tables of ``stages`` under ``out_dir`` and return them with their gates.

    Stages exchange controllers through ``out_dir/controllers/*.yaml``, so each can run in
    its own process (the Makefile runs one per target); a missing input is produced on the
    way. Every table is written as CSV, Markdown and ``<name>.gates.json``.

    Parameters
    ----------
    data_dir : path, optional
        ``datasets/paper`` (models, configs, published values).
    config_dir : path, optional
        ``configs`` (the pneumatic cylinder and its design weights).
    progress : callable(stage_name, done, total), optional
        Called before each stage (the CLI draws a progress bar with it).
    stages : tuple of str
        A subset of :data:`STAGES`.
    synthetic_dir : path, optional
        Where the identify stage finds (or writes) the synthetic logs; ``datasets/synthetic``.
    """
    unknown = set(stages) - set(STAGES)
    if unknown:
        raise SpecError(f"unknown paper stage(s): {', '.join(sorted(unknown))}",
                        hint=f"stages are {', '.join(STAGES)}")
    ctx = _Context(Path(out_dir), Path(data_dir) if data_dir else default_data_dir(),
                   Path(config_dir) if config_dir else default_config_dir(),
                   Path(synthetic_dir) if synthetic_dir else None)
    plan = [k for k in STAGES if k in set(stages)]
    tables: list[Table] = []
    for i, key in enumerate(plan):
        name, fn = _STAGE_FUNCS[key]
        if progress is not None:
            progress(name, i, len(plan))
        tables += fn(ctx)
    if progress is not None:
        progress("done", len(plan), len(plan))
    files: list[Path] = []
    for t in tables:
        files.append(write_text_atomic(ctx.out / f"{t.name}.csv", t.csv_text()))
        files.append(write_text_atomic(ctx.out / f"{t.name}.md", t.markdown()))
        files.append(write_text_atomic(ctx.out / f"{t.name}.gates.json", t.gates_json()))
    return PaperResult(tables=tables, files=files)


def check_existing(out_dir: str | Path, stages: tuple[str, ...] = STAGES) -> PaperResult:
    """Gates of tables already regenerated under ``out_dir`` (by ``make``'s stage targets)."""
    out = Path(out_dir)
    tables = []
    for name in _TABLES_OF_STAGE_ORDER(stages):
        path = out / f"{name}.gates.json"
        if not path.exists():
            raise SpecError("regenerated table is missing", source=str(path),
                            hint="run the stage first (make paper) or drop --reuse")
        tables.append(Table.from_gates_json(name, path.read_text()))
    return PaperResult(tables=tables, files=[])


_STAGE_TABLES = {"design": ("table_II", "table_V"), "robustness": ("robustness_table_II",),
                 "pid": ("table_III", "table_VI"), "simulate": ("table_IV", "pneumatic_case"),
                 "identify": ("table_I_identified", "table_II_identified", "table_V_identified")}


def _TABLES_OF_STAGE_ORDER(stages):  # noqa: N802 - a small helper, named for what it returns
    return [t for k in STAGES if k in stages for t in _STAGE_TABLES[k]]


# ----------------------------------------------------------------- Table IV

#: Gate of Table IV: the UIE-LQG's NRTE (%) at most this, for every actuator ...
UIE_NRTE_MAX = 6.0
#: ... and every baseline (plain LQG, PID) at least this many times worse.
BASELINE_FACTOR = 5.0


def _pid_from_table(gains: dict):
    from .design.pid import PidController

    return PidController(K_P=gains["K_P"], K_I=gains["K_I"], K_D=gains["K_D"], N=gains["N"])


def _slug(label: str) -> str:
    """``"PID (paper Table III)"`` -> ``"pid_paper_table_iii"``: run and controller file names."""
    return "_".join("".join(ch if ch.isalnum() else " " for ch in label.lower()).split())


def write_run(path: Path, res, controller, controller_path: Path, plant_path: Path, *,
              reference: str, actuator: str | None, label: str, disturbance: str | None = None):
    """Write one simulation as a Parquet log like ``atbmw simulate`` does (saving the controller)."""
    from .io.convert import provenance, sha256_file
    from .io.logs import write_log
    from .simulate.engine import plant_units

    if not controller_path.exists():
        save(controller, controller_path, description=f"{label} for actuator {actuator}")
    plant = load(plant_path)
    u_unit, y_unit = plant_units(plant)
    d_unit = getattr(plant, "force_unit", u_unit)
    cols = res.columns()
    units = {"t": "s", "r": y_unit, "y": y_unit, "y_meas": y_unit, "u": u_unit, "u_c": u_unit,
             "d_e_hat": u_unit, "d": d_unit}
    units.update({k: "state" for k in cols if k.startswith("x_hat_")})
    meta = {"kind": "simulation", "label": label,
            "controller": {"path": str(controller_path), "sha256": sha256_file(controller_path),
                           "kind": getattr(controller, "kind", "pid")},
            "plant": {"path": str(plant_path), "sha256": sha256_file(plant_path)},
            "reference": reference, "actuator": actuator, "disturbance": disturbance, "seed": None,
            "options": res.info, "provenance": provenance([controller_path, plant_path], "atbmw paper")}
    write_log(path, cols, units=units, metadata=meta)


def table_iv(controllers: dict, data_dir: Path, published: dict, extra: dict | None = None,
             runs_out: Path | None = None) -> Table:
    """NRTE of eq. (17)-(18): Category I designs on Category I (Group 1) and II (Group 2).

    ``controllers`` maps actuator -> UIE-LQG (Table II); ``extra`` maps a row label to
    {actuator: controller} for further baselines (e.g. our tuned PIDs).
    """
    from .simulate.engine import simulate
    from .simulate.metrics import nrte
    from .simulate.references import scenario

    rows = {"UIE-LQG (Table II)": {a: c for a, c in controllers.items()},
            "LQG, K_d = 0 (Table II)": {a: c.without_uie() for a, c in controllers.items()},
            "PID (paper Table III)": {a: _pid_from_table(published["table_III"][a])
                                      for a in controllers}}
    rows.update(extra or {})
    printed = {"UIE-LQG (Table II)": published["table_IV_percent"]["uie_lqg_designed_on_category_I"],
               "PID (paper Table III)": published["table_IV_percent"]["pid_designed_on_category_I"]}
    acts = list(controllers)
    t = Table(name="table_IV", title="Table IV: NRTE (%) of Category I designs on Category II plants",
              header=["controller"] + [f"{a} [%]" for a in acts] + [f"{a} printed [%]" for a in acts])
    values: dict[str, dict[str, float]] = {}
    for label, ctrls in rows.items():
        values[label] = {}
        for a in acts:
            time, r = scenario("high-lift", actuator=a)
            ys = {}
            for cat in ("I", "II"):
                plant_path = data_dir / "models" / f"{a}_cat{cat}.yaml"
                res = simulate(ctrls[a], load_model(plant_path), time, r)
                ys[cat] = res.y
                if runs_out is not None:
                    write_run(runs_out / f"{a}_{_slug(label)}_cat{cat}.parquet", res, ctrls[a],
                              runs_out.parent / "controllers" / f"{_slug(label)}_{a}.yaml", plant_path,
                              reference="high-lift", actuator=a, label=label)
            values[label][a] = nrte(ys["I"], ys["II"], r)
        pr = printed.get(label, {})
        t.rows.append([label] + [values[label][a] for a in acts] + [pr.get(a, "-") for a in acts])
    uie = values["UIE-LQG (Table II)"]
    for a in acts:
        t.gates.append(Gate("table_IV", f"{a} UIE-LQG NRTE [%]", uie[a], UIE_NRTE_MAX,
                            mode="at_most"))
        for label in rows:
            if not label.startswith("UIE-LQG"):
                t.gates.append(Gate("table_IV", f"{a} {label.split(' (')[0]} / UIE-LQG",
                                    values[label][a] / uie[a], BASELINE_FACTOR, mode="at_least"))
    t.notes += [
        "NRTE = RMS(y_II - y_I) / RMS(y_I - r) x 100 (eq. 17-18), 1 ms sampling, the high-lift "
        "reference reconstructed from Fig. 4 (the paper prints no numbers for it, so values "
        "differ from the printed ones; the gate is the ordering).",
        f"Gate: UIE-LQG <= {UIE_NRTE_MAX:g} % for every actuator, and every baseline at least "
        f"{BASELINE_FACTOR:g}x worse.",
    ]
    return t




# ----------------------------------------------------------------- pneumatic case

#: The paper's lumped disturbance force on the pneumatic rod (Section IV), in N.
PAPER_FD = "4.29*t + 10*sqrt(t)*sin(0.1*cos(0.63*t)*t) + 10*cos(0.63*t)*sin((0.1*t + 1)*t)"
#: Gate: the PID's RMS tracking error at least this many times the UIE-LQG's.
PNEUMATIC_FACTOR = 3.0
PNEUMATIC_SUBSTEPS = 4


def pneumatic_case(config_dir: Path, runs_out: Path | None = None):  # noqa: C901
    """UIE-LQG against PID on the nonlinear cylinder under F_d, both designed on the linearization."""
    from .design.pid import tune_pid
    from .simulate.engine import simulate
    from .simulate.expressions import parse_expression
    from .simulate.references import scenario

    cyl = load(config_dir / "pneumatic_cylinder.yaml", expect=("pneumatic_cylinder",))
    lin = cyl.linearize(cyl.initial_state())
    uie = design_uie_lqg(lin, load(config_dir / "pneumatic_design.yaml", expect=("design_config",)))
    pid = tune_pid(lin).controller
    t, r = scenario("high-lift-pneumatic")
    fd = parse_expression(PAPER_FD)
    p = cyl.params
    table = Table(name="pneumatic_case",
                  title="Pneumatic cylinder (Section IV): tracking under the paper's F_d",
                  header=["controller", "RMS error [mm]", "max error [mm]", "min x [mm]", "max x [mm]",
                          "min p [Pa]", "max p [Pa]", "max |u| [V]"])
    runs = {}
    for label, ctrl in (("UIE-LQG", uie), ("PID", pid)):
        res = simulate(ctrl, cyl, t, r, disturbance=fd, substeps=PNEUMATIC_SUBSTEPS)
        runs[label] = res
        if runs_out is not None:
            write_run(runs_out / f"pneumatic_{_slug(label)}.parquet", res, ctrl,
                      runs_out.parent / "controllers" / f"pneumatic_{_slug(label)}.yaml",
                      config_dir / "pneumatic_cylinder.yaml", reference="high-lift-pneumatic",
                      actuator="B", label=f"pneumatic {label}", disturbance=PAPER_FD)
        e = res.y - res.r
        pressures = res.plant_states[:, 2:4]
        table.rows.append([label, float(np.sqrt(np.mean(e * e))), float(np.abs(e).max()),
                           float(res.y.min()), float(res.y.max()), float(pressures.min()),
                           float(pressures.max()), float(np.abs(res.u).max())])
        table.gates += [
            Gate("pneumatic_case", f"{label} stroke min [mm]", float(res.y.min()), 0.0, mode="at_least",
                 group=f"{label} stroke min"),
            Gate("pneumatic_case", f"{label} stroke max [mm]", float(res.y.max()), p.stroke * 1e3,
                 mode="at_most", group=f"{label} stroke max"),
            Gate("pneumatic_case", f"{label} pressure min [Pa]", float(pressures.min()),
                 p.atmospheric_pressure, mode="at_least", group=f"{label} pressure min"),
            Gate("pneumatic_case", f"{label} pressure max [Pa]", float(pressures.max()),
                 p.supply_pressure, mode="at_most", group=f"{label} pressure max"),
        ]
    rms = [row[1] for row in table.rows]
    table.gates.append(Gate("pneumatic_case", "PID / UIE-LQG RMS error", rms[1] / rms[0],
                            PNEUMATIC_FACTOR, mode="at_least", group="PID / UIE-LQG RMS error"))
    g = uie.gains.as_dict()
    table.notes += [
        f"Reference: 75 mm + 7.5 x the high-lift pattern of actuator B; F_d = {PAPER_FD} N.",
        "Both controllers designed on the linearization at half stroke, 3.3 bar in both chambers "
        "(configs/pneumatic_design.yaml; PID by atbmw's tuner at a 60 deg phase margin: "
        f"K_P = {pid.K_P:.4g}, K_I = {pid.K_I:.4g}, K_D = {pid.K_D:.4g}, N = {pid.N:.4g}).",
        f"UIE-LQG gains: K_x = {np.round(g['K_x'], 5).tolist()}, K_w = {g['K_w']:.4g}, "
        f"K_r = {g['K_r']:.4g}, K_d = {g['K_d']:.4g}, tau = {uie.filter.tau:g} s. The paper's gains "
        "use its unprinted cylinder parameters and other units, so they are not comparable.",
        f"RK4 with {PNEUMATIC_SUBSTEPS} sub-steps per 1 ms sample.",
    ]
    return table, runs, {"uie_lqg": uie, "pid": pid, "linearization": lin}


# ----------------------------------------------------------------- Tables III and VI

#: The tuner's phase margin must land within this of the 60 deg target (and not below it).
PM_TOL_DEG = 0.5


def pid_table(table: str, data_dir: Path, published: dict, controllers_out: Path | None = None):
    """Table III (Category I) or VI (Category II): our tuned PIDFs beside the paper's gains.

    Both are evaluated on the same model: phase margin, crossover, Ms and stability.
    """
    from .design.margins import loop_margins
    from .design.pid import tune_pid

    cat = {"III": "I", "VI": "II"}[table]
    printed = published[f"table_{table}"]
    t = Table(name=f"table_{table}",
              title=f"Table {table}: PIDF designed on Category {cat} models (60 deg target)",
              header=["actuator", "source", "K_P", "K_I", "K_D", "N", "PM [deg]", "wc [rad/s]", "Ms",
                      "stable"])
    tuned = {}
    for act in published["actuators"]:
        model = load_model(data_dir / "models" / f"{act}_cat{cat}.yaml")
        res = tune_pid(model)
        tuned[act] = res.controller
        ours = res.margins
        theirs = loop_margins(_pid_from_table(printed[act]), plant=model)
        g = res.controller
        p = printed[act]
        t.rows.append([act, "atbmw", g.K_P, g.K_I, g.K_D, g.N, ours.phase_margin,
                       ours.gain_crossover_frequency, ours.Ms, ours.stable])
        t.rows.append([act, "paper (printed gains)", p["K_P"], p["K_I"], p["K_D"], p["N"],
                       theirs.phase_margin, theirs.gain_crossover_frequency, theirs.Ms, theirs.stable])
        t.gates += [
            Gate(f"table_{table}", f"{act} tuned PM [deg]", ours.phase_margin, 60.0, PM_TOL_DEG,
                 group="tuned PM within 0.5 deg of 60"),
            Gate(f"table_{table}", f"{act} tuned PM >= 60", ours.phase_margin, 60.0 - 1e-9,
                 mode="at_least", group="tuned PM >= 60"),
            Gate(f"table_{table}", f"{act} tuned loop stable", float(ours.stable), 1.0,
                 mode="at_least", group="tuned loop stable"),
        ]
        if controllers_out is not None:
            save(res.controller, controllers_out / f"pid_table_{table}_{act}.yaml", nominal_model=model,
                 description=f"PIDF for actuator {act} tuned on Category {cat} (Table {table})")
    t.notes += [
        "atbmw: tune_pid without --wc (the largest crossover meeting 60 deg with Ms <= 2, capped by "
        "the model's fastest pole, twice its unstable pole and 0.1 pi/dt at dt = 1 ms; the remaining "
        "freedom goes to the largest K_I with Ms <= 2 and gain margins >= 6 dB).",
        "paper: the printed gains evaluated on the same model (MATLAB's PID tuner chose its own, "
        "unpublished crossover, about 9 rad/s).",
    ]
    return t, tuned
