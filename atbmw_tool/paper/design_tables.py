"""Regenerating the paper's tables, and the ``--check`` gate that fails when they drift.

Every table is written as CSV and Markdown under the output directory, each
regenerated value next to the printed one with its deviation. The gate compares
with these tolerances:

* K_x, K_w, K_r and L (Tables II and V): absolute deviation <= 0.011;
* K_d: relative deviation <= 0.5 %.
"""

from __future__ import annotations
from pathlib import Path
from .. import check, design_uie_lqg, load, load_model, save
from .gates import GAIN_ABS_TOL, KD_REL_TOL, Gate, Table


_TABLE_SOURCE = {"II": "I", "V": "II"}


def design_table(table: str, data_dir: Path, published: dict,
                 controllers_out: Path | None) -> Table:
    """Regenerate Table II (from Category I) or V (from Category II)."""
    cat = _TABLE_SOURCE[table]
    printed = published[f"table_{table}"]
    t = Table(name=f"table_{table}",
              title=f"Table {table}: UIE-integrated LQG gains designed on Category {cat} models",
              header=["actuator", "gain", "printed", "regenerated", "deviation", "tolerance", "ok"])
    for act in published["actuators"]:
        model = load_model(data_dir / "models" / f"{act}_cat{cat}.yaml")
        cfg_path = data_dir / "configs" / f"table_{table}_{act}.yaml"
        ctrl = design_uie_lqg(model, load(cfg_path, expect=("design_config",)))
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
    return t


def robustness_table(controllers: dict, data_dir: Path) -> Table:
    """Each Table II design checked against its actuator's Category II plant."""
    t = Table(name="robustness_table_II",
              title="Robustness: Table II designs (Category I) on the Category II plants",
              header=["actuator", "controller", "stable on plant", "max Re(pole)",
                      "small-gain (A.16) holds", "margin", "worst w [rad/s]", "M(s) stable"])
    for act, ctrl in controllers.items():
        plant = load_model(data_dir / "models" / f"{act}_catII.yaml")
        for label, c in (("UIE-LQG", ctrl), ("LQG (K_d = 0)", ctrl.without_uie())):
            r = check(c, plant).robustness
            t.rows.append([act, label, r.stable, float(r.closed_loop_poles.real.max()),
                           r.small_gain_holds, r.margin, r.worst_frequency, r.m_stable])
    t.notes += [
        "margin = infimum over w in [0, inf) of |1 + 1/(H P_n)| - |M|, with M = P/P_n - 1: the "
        "w -> 0 limit in closed form where it binds (worst w = 0), else the lowest interior "
        "minimum of a log grid (4000 points over 1e-3..1e4 rad/s, extended two decades beyond "
        "every pole and zero of H, P_n and P), refined.",
        "Both Table I categories have an open-loop pole in the right half-plane, so M(s) is "
        "unstable and (A.16) is only indicative; the closed-loop poles decide stability.",
    ]
    return t

