"""Table IV (NRTE of the Category I designs on the Category II plants) and the pneumatic case
(UIE-LQG against PID on the nonlinear cylinder), with the runs written as ``atbmw simulate``'s logs.
"""

from __future__ import annotations
from pathlib import Path
import numpy as np
from .. import RunRecord, RunSources, design_uie_lqg, load, load_model, save
from .gates import Gate, Table
from .pid_tables import pid_from_printed_gains


#: Gate of Table IV: the UIE-LQG's NRTE (%) at most this, for every actuator ...
UIE_NRTE_MAX = 6.0


#: ... and every baseline (plain LQG, PID) at least this many times worse.
BASELINE_FACTOR = 5.0


def slug(label: str) -> str:
    """``"PID (paper Table III)"`` -> ``"pid_paper_table_iii"``: run and controller file names."""
    return "_".join("".join(ch if ch.isalnum() else " " for ch in label.lower()).split())


def high_lift_runs(ctrl, plant_i, plant_ii, actuator: str):
    """``ctrl``'s runs of ``actuator``'s high-lift reference on the Group 1 and Group 2 plants."""
    from .. import scenario, simulate

    t, r = scenario("high-lift", actuator=actuator)
    return simulate(ctrl, plant_i, t, r), simulate(ctrl, plant_ii, t, r)


def write_run(path: Path, res, controller, sources, run, *, controller_name: str | None = None):
    """Write one simulation as a Parquet log like ``atbmw simulate`` does (saving the controller).

    ``sources`` are the :class:`~atbmw_tool.workflows.simulate.RunSources` (controller and
    plant spec paths), ``run`` its :class:`~atbmw_tool.workflows.simulate.RunRecord` (with the
    ``label`` reports name it by). The controller is saved (when its file is missing) with the
    spec ``name`` ``controller_name`` (default: the label), which names it in reports.
    """
    from .. import write_simulation_log

    name = controller_name or run.label
    if not sources.controller.exists():
        save(controller, sources.controller, name=name,
             description=f"{name} for actuator {run.actuator}")
    write_simulation_log(path, res, (controller, load(sources.plant)), sources, run,
                         "atbmw paper")


def table_iv(controllers: dict, data_dir: Path, published: dict, extra: dict | None = None,
             runs_out: Path | None = None) -> Table:
    """NRTE of eq. (17)-(18): Category I designs on Category I (Group 1) and II (Group 2).

    ``controllers`` maps actuator -> UIE-LQG (Table II); ``extra`` maps a row label to
    {actuator: controller} for further baselines (e.g. our tuned PIDs).
    """
    from .. import nrte

    rows = {"UIE-LQG (Table II)": {a: c for a, c in controllers.items()},
            "LQG, K_d = 0 (Table II)": {a: c.without_uie() for a, c in controllers.items()},
            "PID (paper Table III)": {a: pid_from_printed_gains(published["table_III"][a])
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
            paths = {cat: data_dir / "models" / f"{a}_cat{cat}.yaml" for cat in ("I", "II")}
            runs = dict(zip(paths, high_lift_runs(ctrls[a], *map(load_model, paths.values()), a)))
            for cat, res in runs.items():
                if runs_out is not None:
                    write_run(runs_out / f"{a}_{slug(label)}_cat{cat}.parquet", res, ctrls[a],
                              RunSources(runs_out.parent / "controllers" / f"{slug(label)}_{a}.yaml",
                                         paths[cat]),
                              RunRecord("high-lift", actuator=a, label=label))
            values[label][a] = nrte(runs["I"], runs["II"]).nrte_percent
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


#: The paper's lumped disturbance force on the pneumatic rod (Section IV), in N.
PAPER_FD = "4.29*t + 10*sqrt(t)*sin(0.1*cos(0.63*t)*t) + 10*cos(0.63*t)*sin((0.1*t + 1)*t)"


#: Gate: the PID's RMS tracking error at least this many times the UIE-LQG's.
PNEUMATIC_FACTOR = 3.0


PNEUMATIC_SUBSTEPS = 4


def pneumatic_case(config_dir: Path, runs_out: Path | None = None) -> Table:
    """UIE-LQG against PID on the nonlinear cylinder under F_d, both designed on the linearization."""
    from .. import parse_expression, scenario, simulate, tune_pid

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
    for label, ctrl in (("UIE-LQG", uie), ("PID", pid)):
        res = simulate(ctrl, cyl, t, r, disturbance=fd, substeps=PNEUMATIC_SUBSTEPS)
        if runs_out is not None:
            write_run(runs_out / f"pneumatic_{slug(label)}.parquet", res, ctrl,
                      RunSources(runs_out.parent / "controllers" / f"pneumatic_{slug(label)}.yaml",
                                 config_dir / "pneumatic_cylinder.yaml"),
                      RunRecord("high-lift-pneumatic", actuator="pneumatic", disturbance=PAPER_FD,
                                label=f"pneumatic {label}"),
                      controller_name=f"{label}, pneumatic case")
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
    return table

