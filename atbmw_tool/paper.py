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


@dataclass(frozen=True)
class Gate:
    """One checked value: regenerated against its reference, with a tolerance."""

    table: str
    item: str
    value: float
    reference: float
    tolerance: float
    relative: bool = False

    @property
    def deviation(self) -> float:
        d = self.value - self.reference
        return d / abs(self.reference) if self.relative else d

    @property
    def ok(self) -> bool:
        return bool(abs(self.deviation) <= self.tolerance)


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
        """A plain-text drift summary: the worst deviation of each table and item class."""
        groups: dict[tuple[str, str], list[Gate]] = {}
        for g in self.gates:
            key = (g.table, g.item.split("[")[0].split(" ")[-1])
            groups.setdefault(key, []).append(g)
        lines = [f"{'table':<14}{'quantity':<16}{'n':>4}{'worst deviation':>18}{'tolerance':>12}  ok"]
        for (tab, item), gs in groups.items():
            worst = max(gs, key=lambda g: abs(g.deviation) / g.tolerance)
            unit = " %" if worst.relative else ""
            scale = 100 if worst.relative else 1
            lines.append(f"{tab:<14}{item:<16}{len(gs):>4}"
                         f"{worst.deviation * scale:>16.4g}{unit:2}{worst.tolerance * scale:>10.4g}{unit:2}"
                         f"  {'yes' if all(g.ok for g in gs) else 'NO'}")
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
                        KD_REL_TOL if rel else GAIN_ABS_TOL, rel)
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


def run_paper(out_dir: str | Path, data_dir: str | Path | None = None,
              progress=None) -> PaperResult:
    """Regenerate every table under ``out_dir`` and return them with their gates."""
    data_dir = Path(data_dir) if data_dir else default_data_dir()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    (out / "controllers").mkdir(exist_ok=True)
    published = _published(data_dir)
    tables: list[Table] = []
    t2, ctrl2 = design_table("II", data_dir, published, out / "controllers")
    t5, _ = design_table("V", data_dir, published, out / "controllers")
    tables += [t2, t5, robustness_table(ctrl2, data_dir)]
    files: list[Path] = []
    for t in tables:
        files.append(write_text_atomic(out / f"{t.name}.csv", t.csv_text()))
        files.append(write_text_atomic(out / f"{t.name}.md", t.markdown()))
    return PaperResult(tables=tables, files=files)
