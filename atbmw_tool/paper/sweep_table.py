"""``table_sweep``: actuator B's Table II design over ±20 % of its Category I parameters.

A sweep of :data:`N_PLANTS` plants (a21, a22, b1, b2 each uniform within ±20 % of Table I,
seed :data:`SEED`) tracking the high-lift reference, run by ``atbmw sweep``'s engine (an
embedded Dask LocalCluster with one worker). The paper checks the design on one Category II
plant; this table gives its yield against the Table IV bound (NRTE <= 6 %) across the box,
and the worst NRTE.

Gates (assumptions, the paper prints no sweep): every plant of the box meets the Table IV
bound (the worst NRTE <= 6 %), the Clopper-Pearson 95 % upper bound on the failure probability
is at most 1.5 % (0 failures in 300 plants give 0.99 %), and the worst plant's row is
reproduced by an independent single-run ``simulate`` (relative deviation <= 1e-6).
"""

from __future__ import annotations

import shutil
from pathlib import Path

from .. import load
from .gates import Gate, Table
from .simulation_tables import UIE_NRTE_MAX, high_lift_runs

__all__ = ["sweep_table", "N_PLANTS", "SEED", "PERTURBATIONS"]

N_PLANTS = 300
SEED = 2026
PERTURBATIONS = ("a21=±20%", "a22=±20%", "b1=±20%", "b2=±20%")
#: Gate on the one-sided 95 % Clopper-Pearson upper bound of the failure probability.
FAILURE_BOUND_MAX = 0.015


def _reproduce_worst(controller, plan_columns, worst: dict, data_dir: Path) -> float:
    """NRTE of the worst plant by an independent ``simulate`` of the nominal and that plant."""
    import numpy as np

    from .. import nrte

    nominal = load(data_dir / "models" / "B_catI.yaml")
    A, B = np.array(nominal.A), np.array(nominal.B)
    for col in plan_columns:
        mat, idx = col[0], tuple(int(i) - 1 for i in col[2:-1].split(","))
        (A if mat == "A" else B)[idx] = worst["parameters"][col]
    runs = high_lift_runs(controller, controller.nominal_model, nominal.replace(A=A, B=B), "B")
    return nrte(*runs).nrte_percent


def sweep_table(controller_path: Path, data_dir: Path, out_dir: Path,
                n_plants: int = N_PLANTS) -> Table:
    """Run the sweep into ``out_dir/sweep_table_II_B`` and tabulate it with its gates.

    Parameters
    ----------
    controller_path : Path
        Table II design of actuator B (``controllers/table_II_B.yaml``).
    data_dir : Path
        ``datasets/paper``.
    out_dir : Path
        The paper's output directory.
    n_plants : int

    Returns
    -------
    Table

    Examples
    --------
    >>> sweep_table  # doctest: +ELLIPSIS
    <function sweep_table at ...>
    """
    from .. import sweep

    target = Path(out_dir) / "sweep_table_II_B"
    if target.exists():  # the paper's own output: regenerated whole
        shutil.rmtree(target)
    # One worker: the Makefile runs this stage beside another, and each extra worker is a
    # spawned process (and its nanny) importing numpy, numba and the kernels again, ~3.5 s of
    # CPU for 300 runs of about 5 ms each. The parts are the same with any number of workers.
    res = sweep(controller_path, data_dir / "models" / "B_catI.yaml", target, seed=SEED,
                reference="high-lift", actuator="B", n=n_plants, perturb=PERTURBATIONS,
                specs=(f"nrte<={UIE_NRTE_MAX:g}",), chunk=max(1, n_plants // 4), workers=1)
    s = res.summary
    worst = s["worst"]["nrte"]
    columns = list(worst["parameters"])
    again = _reproduce_worst(load(controller_path), columns, worst, data_dir)
    spec = f"nrte<={UIE_NRTE_MAX:g}"
    q = s["quantiles"]["nrte"]
    t = Table(name="table_sweep",
              title="Sweep: Table II design of actuator B over ±20 % of its Category I parameters",
              header=["plants", "failures", f"yield NRTE <= {UIE_NRTE_MAX:g} % [%]",
                      "failure probability <= (95 %) [%]", "NRTE p50 [%]", "NRTE p95 [%]",
                      "NRTE p99 [%]", "worst NRTE [%]", "worst plant"] + columns)
    t.rows.append([s["n"], s["failures"], 100 * s["yield"][spec],
                   100 * s["failure_probability_upper"], q["p50"], q["p95"], q["p99"],
                   worst["value"], worst["id"]] + [worst["parameters"][c] for c in columns])
    t.gates += [Gate("table_sweep", "worst NRTE [%]", worst["value"], UIE_NRTE_MAX, mode="at_most",
                     group="sweep: worst NRTE [%]"),
                Gate("table_sweep", "failure probability bound", s["failure_probability_upper"],
                     FAILURE_BOUND_MAX, mode="at_most", group="sweep: failure probability bound"),
                Gate("table_sweep", "worst NRTE by an independent simulate [%]", worst["value"],
                     again, tolerance=1e-6, mode="rel", group="sweep: worst row re-simulated")]
    t.notes += [
        f"{s['n']} plants, a21, a22, b1, b2 uniform within ±20 % of Table I (B, Category I), "
        f"seed {SEED}; the high-lift reference (Fig. 4 reconstruction), 1 ms sampling; "
        "NRTE against the run on the nominal model (eq. 17-18).",
        f"Sweep directory: {target.name}/ (runs/part-*.parquet, summary.json, summary.md).",
        f"Gates: worst NRTE <= {UIE_NRTE_MAX:g} % (the Table IV bound, assumed to hold across the "
        f"box), Clopper-Pearson bound <= {100 * FAILURE_BOUND_MAX:g} %, and the worst row "
        "reproduced by a single-run simulate within 1e-6.",
    ]
    return t
