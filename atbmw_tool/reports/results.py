"""The numbers a report shows, unformatted: one frozen dataclass per table row."""

from __future__ import annotations

from dataclasses import dataclass, fields
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..models import html_repr, short_repr

if TYPE_CHECKING:
    from ..analysis.margins import MarginsResult
    from ..analysis.nyquist import NyquistResult
    from ..analysis.robustness import RobustnessResult
    from ..simulation.step_metrics import StepMetrics

__all__ = ["RunMetrics", "PairMetrics", "ControllerMetrics", "ReportResult", "SummaryRow"]


@dataclass(frozen=True)
class RunMetrics:
    """Error norms of one run (``e = y - r``), in the output unit ``unit``."""

    run: str
    controller: str
    plant: str
    reference: str
    role: str
    unit: str
    rms_error: float
    max_error: float
    iae: float
    actuator: str | None = None


@dataclass(frozen=True)
class PairMetrics:
    """eq. (17)-(18) for one Group 1 / Group 2 pair of runs."""

    controller: str
    reference: str
    group1: str
    group2: str
    rule: str
    unit: str
    alpha_I: float
    alpha_II: float
    nrte_percent: float
    actuator: str | None = None


@dataclass(frozen=True)
class ControllerMetrics:
    """The analysis of one controller's loop on one plant, as the report's tables show it.

    Attributes
    ----------
    controller, kind, plant : str
        The controller's label and kind, and the plant's label.
    margins : MarginsResult
        The loop broken at the plant input: the sampled loop that runs (the controller at
        its ``dt``, the plant by exact ZOH), as ``atbmw check`` judges it.
    robustness : RobustnessResult or None
        The small-gain test (A.16) on the continuous loop; None for a PID or a delayed plant.
    nyquist : NyquistResult or None
        python-control's Nyquist count of the continuous loop, for an open-loop unstable plant.
    step : StepMetrics or None
        stepinfo of the sampled unit step (None when the loop is unstable).
    max_pole_radius : float
        Spectral radius of the sampled closed loop.
    actuator : str or None
    """

    controller: str
    kind: str
    plant: str
    margins: MarginsResult
    robustness: RobustnessResult | None = None
    nyquist: NyquistResult | None = None
    step: StepMetrics | None = None
    max_pole_radius: float | None = None
    actuator: str | None = None

    def as_dict(self) -> dict:
        """Plain data: the labels, the margins' `as_dict`, and the scalar
        fields of the small-gain test, the Nyquist count and the step metrics (None where
        there is none)."""
        return {"controller": self.controller, "kind": self.kind, "plant": self.plant,
                "actuator": self.actuator, "max_pole_radius": self.max_pole_radius,
                "margins": self.margins.as_dict(), "robustness": _scalars(self.robustness),
                "nyquist": _scalars(self.nyquist), "step": _scalars(self.step)}


def _scalars(result) -> dict | None:
    """The fields of a result dataclass that are not arrays, as Python scalars."""
    if result is None:
        return None
    out = {}
    for f in fields(result):
        v = getattr(result, f.name)
        if not isinstance(v, np.ndarray):
            out[f.name] = v.item() if isinstance(v, np.generic) else v
    return out


@dataclass(frozen=True)
class SummaryRow:
    """One row of the report's summary: an actuator's controller, its key numbers, its verdict.

    ``metrics`` holds the values the gates may name (the sweep's metric names: ``nrte`` in %,
    ``rms_error``, ``max_error``, ``max_abs_u``, ``saturated_fraction``, ``phase_margin``,
    ``gain_margin_db``, ``small_gain_margin``, ``max_pole_radius``); ``verdict`` is
    ``"pass"``, ``"FAIL"``, ``"not judged"`` (a gate's metric is missing), ``"no gates"``, or
    ``"baseline: ..."`` (a rival beside the UIE-LQG that no gate names, with its ratio to it).
    """

    actuator: str | None
    controller: str
    kind: str | None
    metrics: dict
    verdict: str
    failed: tuple = ()


@dataclass(frozen=True)
class ReportResult:
    """What `build_report` wrote and computed.

    Attributes
    ----------
    markdown, html : Path
        ``out_dir/report.md`` and ``out_dir/report.html``.
    figures : tuple of Path
        Every PNG written, in report order.
    figures_by_kind : dict
        Kind (``"overview"``, ``"tracking"``, ``"rtd"``, ``"uie"``, ``"u"``, ``"loop"``,
        ``"small_gain"``, ``"step"``, ``"wind_tunnel"``, ``"sweep"``) -> tuple of Path.
    runs, pairs, controllers : tuples of RunMetrics, PairMetrics, ControllerMetrics
        The numbers in the tables, unformatted.
    notes : tuple of str
        Why something was left out (unpaired runs, skipped figures).
    steps : tuple of (str, StepMetrics)
        Step metrics of every step of every run whose reference has steps, by run name.
    summary : tuple of SummaryRow
        The summary table, one row per actuator and controller.
    friction : tuple of FrictionComparison
        UIE-LQG against LQG on friction plants (`.friction_section`).
    """

    markdown: Path
    html: Path
    figures: tuple[Path, ...]
    figures_by_kind: dict
    runs: tuple[RunMetrics, ...]
    pairs: tuple[PairMetrics, ...]
    controllers: tuple[ControllerMetrics, ...]
    notes: tuple[str, ...] = ()
    steps: tuple = ()
    summary: tuple = ()
    friction: tuple = ()

    def _summary(self) -> dict:
        verdicts = [r.verdict for r in self.summary]
        return {"kind": "report", "html": str(self.html), "figures": str(len(self.figures)),
                "summary rows": f"{len(verdicts)} ({sum(v == 'FAIL' for v in verdicts)} FAIL)"}

    __repr__ = short_repr
    _repr_html_ = html_repr
