"""``table_spec_design``: design by targets on the paper's actuators, against the paper's weights.

For each actuator the UIE-LQG is designed from the Category I model alone with the
targets ``--bandwidth`` = the Category I bandwidth of the paper-weight (Table II)
design and ``--phase-margin 45``. Both designs then run the high-lift reference on
Category I (Group 1) and Category II (Group 2); the gate is the spec design's NRTE
at most :data:`NRTE_FACTOR` times the paper-weight design's, with the loop on the
Category II plant stable. The table lists the knobs found beside the paper's weights.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .. import DesignTargets, design_to_targets, design_uie_lqg, load, margins, save
from .gates import Gate, Table
from .simulation_tables import high_lift_runs

__all__ = ["spec_design_table", "NRTE_FACTOR", "SPEC_PHASE_MARGIN"]

#: Gate: the spec design's NRTE at most this many times the paper-weight design's.
NRTE_FACTOR = 1.5
SPEC_PHASE_MARGIN = 45.0


def _nrte(ctrl, cat_i, cat_ii, actuator: str) -> tuple[float, bool]:
    from .. import nrte

    run_i, run_ii = high_lift_runs(ctrl, cat_i, cat_ii, actuator)
    finite = bool(np.all(np.isfinite(run_ii.y)))
    return (nrte(run_i, run_ii).nrte_percent if finite else float("inf")), finite


def _paper_weights(cfg_path: Path) -> str:
    cfg = load(cfg_path, expect=("design_config",))
    q = np.asarray(cfg.lqi.q).ravel()
    return f"q1 {q[0]:g}, q_w {q[-1]:g}, qn {np.asarray(cfg.kalman.qn).ravel()[0]:g}, " \
           f"qd {float(np.asarray(cfg.uie.qd).ravel()[0]):g}, tau {cfg.uie.tau:g}"


def spec_design_table(data_dir: Path, actuators, controllers_dir: Path | None = None) -> Table:
    """The spec-driven designs of every actuator, their NRTE and the weights found.

    Parameters
    ----------
    data_dir : Path
        ``datasets/paper`` (models and Table II configs).
    actuators : sequence of str
        e.g. ``["B", "L", "M", "N", "O"]``.
    controllers_dir : Path, optional
        Where to save ``spec_design_<A>.yaml`` (with its ``spec`` block).

    Returns
    -------
    Table
    """
    t = Table(name="table_spec_design",
              title="Design by targets (Cat I model, bandwidth of the paper design, PM >= 45 deg) "
                    "against the paper's weights: NRTE (%) of high-lift on Category II",
              header=["actuator", "bandwidth target [rad/s]", "achieved [rad/s]", "PM [deg]",
                      "NRTE paper [%]", "NRTE spec [%]", "ratio", "Cat II stable",
                      "weights found", "paper weights"])
    for a in actuators:
        cat_i = load(data_dir / "models" / f"{a}_catI.yaml", expect=("state_space",))
        cat_ii = load(data_dir / "models" / f"{a}_catII.yaml", expect=("state_space",))
        cfg_path = data_dir / "configs" / f"table_II_{a}.yaml"
        paper = design_uie_lqg(cat_i, load(cfg_path, expect=("design_config",)))
        bw = margins(paper, cat_i, continuous=True).bandwidth
        res = design_to_targets(cat_i, DesignTargets(bandwidth=float(bw),
                                                     phase_margin=SPEC_PHASE_MARGIN))
        if controllers_dir is not None and res.success:
            save(res.controller, controllers_dir / f"spec_design_{a}.yaml", spec=res.spec_block(),
                 description=f"actuator {a}, designed by targets ({res.objective})")
        nrte_paper, _ = _nrte(paper, cat_i, cat_ii, a)
        nrte_spec, finite = _nrte(res.controller, cat_i, cat_ii, a)
        stable_ii = bool(margins(res.controller, cat_ii, continuous=True).stable) and finite
        w = res.weights
        found = (f"output_weight {w['output_weight']:.3g}, integral_ratio {w['integral_ratio']:g}, "
                 f"noise_ratio {w['noise_ratio']:g}, qd_ratio {w.get('qd_ratio', 0):.3g}, "
                 f"tau_ratio {w.get('tau_ratio', 0):g} (w0 {w['frequency']:.4g} rad/s); "
                 f"K_d {float(res.controller.gains.K_d[0, 0]):.4g}")
        nom = res.achieved["nominal"]
        ratio = nrte_spec / nrte_paper
        t.rows.append([a, float(bw), nom.get("bandwidth", float("nan")),
                       nom.get("phase_margin", float("nan")), nrte_paper, nrte_spec, ratio,
                       "yes" if stable_ii else "NO", found, _paper_weights(cfg_path)])
        t.gates.append(Gate("table_spec_design", f"{a} targets met", float(res.success), 1.0,
                            mode="at_least"))
        t.gates.append(Gate("table_spec_design", f"{a} NRTE spec / paper", ratio, NRTE_FACTOR,
                            mode="at_most"))
        t.gates.append(Gate("table_spec_design", f"{a} Cat II loop stable", float(stable_ii), 1.0,
                            mode="at_least"))
    t.notes += [
        "Spec design: atbmw design MODEL_catI --bandwidth <bandwidth of the Table II design on "
        "Cat I> --phase-margin 45; the weights are the invariant knobs of "
        "atbmw_tool.synthesis.config (frequency w0 = the bandwidth target).",
        f"Gate: targets met, NRTE (eq. 17-18, high-lift at 1 ms) at most {NRTE_FACTOR:g}x the "
        "paper-weight design's, and the loop on Category II stable.",
    ]
    return t
