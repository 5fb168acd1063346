"""The report's friction section: a UIE-LQG against a plain LQG on a plant with friction.

The paper's claim is that the UIE cancels un-modelled dynamics; friction is one it names.
Runs on a plant whose log records a ``friction`` law (``atbmw simulate --plant`` of a spec
with a ``friction`` block) are grouped by plant and reference; where a group holds a
``uie_lqg`` run and an ``lqg`` run, the table gives both RMS tracking errors and their
ratio (UIE-LQG over LQG: below 1 when the UIE helps). Both controllers should come from the
linear model with the same targets (``atbmw design --kind lqg`` and ``--kind uie-lqg``);
`atbmw_tool.workflows.friction_compare.compare_on_friction` does that in one call.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .runs import Run
from .tables import Heading, Paragraph, Table, fmt

__all__ = ["FrictionComparison", "friction_section", "run_friction"]


@dataclass(frozen=True)
class FrictionComparison:
    """RMS tracking errors of a UIE-LQG and an LQG run on one friction plant and reference."""

    plant: str
    reference: str
    friction: str
    unit: str
    rms_uie_lqg: float
    rms_lqg: float
    ratio: float


def run_friction(run: Run) -> dict | None:
    """The friction law a run's plant had (from its log's metadata), or None."""
    opts = run.meta.get("options") if isinstance(run.meta, dict) else None
    law = opts.get("friction") if isinstance(opts, dict) else None
    return law if isinstance(law, dict) else None


def _rms(run: Run) -> float:
    e = np.asarray(run.r, dtype=float) - np.asarray(run.y, dtype=float)
    return float(np.sqrt(np.mean(e * e)))


def _describe(law: dict) -> str:
    return ", ".join(f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}" for k, v in law.items())


def friction_section(ctx, runs: list[Run]) -> list[FrictionComparison]:
    """Add the table when friction runs of both kinds exist (nothing otherwise)."""
    groups: dict = {}
    for run in runs:
        law = run_friction(run)
        if law is not None and run.controller_kind in ("uie_lqg", "lqg"):
            key = (run.plant_sha, run.reference)
            groups.setdefault(key, {"law": law, "runs": {}})["runs"].setdefault(
                run.controller_kind, run)
    rows = []
    for g in groups.values():
        uie, lqg = g["runs"].get("uie_lqg"), g["runs"].get("lqg")
        if uie is None or lqg is None:
            continue
        a, b = _rms(uie), _rms(lqg)
        rows.append(FrictionComparison(plant=uie.plant_name, reference=uie.reference,
                                       friction=_describe(g["law"]), unit=uie.units.get("y") or "",
                                       rms_uie_lqg=a, rms_lqg=b, ratio=a / b if b else float("inf")))
    if not rows:
        return []
    ctx.blocks.append(Heading("UIE against friction", 2, "friction"))
    ctx.blocks.append(Paragraph(
        "A UIE-LQG and a plain LQG on a plant with friction the design did not model (both "
        "designed from the linear part, with the same targets): the RMS tracking error "
        "sqrt(mean((r - y)^2)) of each, and their ratio (below 1: the unknown-input estimator "
        "cancels part of the friction, the paper's claim for un-modelled dynamics)."))
    ctx.blocks.append(Table(
        headers=("plant", "reference", "friction", "unit", "RMS UIE-LQG", "RMS LQG", "ratio"),
        rows=tuple((r.plant, r.reference, r.friction, r.unit, fmt(r.rms_uie_lqg, ".6g"),
                    fmt(r.rms_lqg, ".6g"), fmt(r.ratio, ".4f")) for r in rows)))
    return rows
