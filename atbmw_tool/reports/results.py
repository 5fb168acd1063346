"""The numbers a report shows, unformatted: one frozen dataclass per table row."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

__all__ = ["RunMetrics", "PairMetrics", "ControllerMetrics", "ReportResult"]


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


@dataclass(frozen=True)
class ControllerMetrics:
    """Loop margins of a controller on the plant, and the small-gain test when it applies."""

    controller: str
    kind: str
    plant: str
    gain_margin_db: float
    phase_crossover_frequency: float
    phase_margin: float
    gain_crossover_frequency: float
    delay_margin: float
    delay_margin_frequency: float
    Ms: float
    Mt: float
    bandwidth: float
    stable: bool
    small_gain_margin: float | None = None
    small_gain_frequency: float | None = None
    small_gain_holds: bool | None = None
    m_stable: bool | None = None


@dataclass(frozen=True)
class ReportResult:
    """What :func:`build_report` wrote and computed.

    Attributes
    ----------
    markdown, html : Path
        ``out_dir/report.md`` and ``out_dir/report.html``.
    figures : tuple of Path
        Every PNG written, in report order.
    figures_by_kind : dict
        ``"tracking" | "rtd" | "d_e_hat" | "u_c" | "bode" | "small_gain"`` -> tuple of Path.
    runs, pairs, controllers : tuples of RunMetrics, PairMetrics, ControllerMetrics
        The numbers in the tables, unformatted.
    notes : tuple of str
        Why something was left out (unpaired runs, skipped figures).
    steps : tuple of (str, StepMetrics)
        Step metrics of every step of every run whose reference has steps.
    friction : tuple of FrictionComparison
        UIE-LQG against LQG on friction plants (:mod:`.friction_section`).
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
    friction: tuple = ()
