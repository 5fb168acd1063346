"""Tables III and VI: the PIDFs tuned to 60 deg on the Category I and II models, beside the
paper's printed gains evaluated on the same models.
"""

from __future__ import annotations
from pathlib import Path
from .. import load_model, save
from .gates import Gate, Table


#: The tuner's phase margin must land within this of the 60 deg target (and not below it).
PM_TOL_DEG = 0.5


def pid_from_printed_gains(gains: dict):
    """A :class:`PidController` from a printed row of Table III or VI."""
    from .. import PidController

    return PidController(K_P=gains["K_P"], K_I=gains["K_I"], K_D=gains["K_D"], N=gains["N"])


def pid_table(table: str, data_dir: Path, published: dict, controllers_out: Path | None = None
              ) -> Table:
    """Table III (Category I) or VI (Category II): our tuned PIDFs beside the paper's gains.

    Both are evaluated on the same model: phase margin, crossover, Ms and stability.
    """
    from .. import margins, tune_pid

    cat = {"III": "I", "VI": "II"}[table]
    printed = published[f"table_{table}"]
    t = Table(name=f"table_{table}",
              title=f"Table {table}: PIDF designed on Category {cat} models (60 deg target)",
              header=["actuator", "source", "K_P", "K_I", "K_D", "N", "PM [deg]", "wc [rad/s]", "Ms",
                      "stable"])
    for act in published["actuators"]:
        model = load_model(data_dir / "models" / f"{act}_cat{cat}.yaml")
        res = tune_pid(model)
        ours = res.margins
        theirs = margins(pid_from_printed_gains(printed[act]), model, continuous=True)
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
        "Every margin of this table is the continuous loop's (loop_margins, margins(..., "
        "continuous=True)): the paper states its 60 deg target on the continuous loop, and "
        "tune_pid tunes on it; the sampled loop that runs is judged by check.",
        "atbmw: tune_pid without --wc (the largest crossover meeting 60 deg with Ms <= 2, capped by "
        "the model's fastest pole, twice its unstable pole and 0.1 pi/dt at dt = 1 ms; the remaining "
        "freedom goes to the largest K_I with Ms <= 2 and gain margins >= 6 dB).",
        "paper: the printed gains evaluated on the same model (MATLAB's PID tuner chose its own, "
        "unpublished crossover, about 9 rad/s).",
    ]
    return t

