"""The numbers a report shows, unformatted: one frozen dataclass per table row."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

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
    actuator: str | None = None
    small_gain_binding: str | None = None
    nyquist_encirclements: int | None = None
    open_loop_rhp_poles: int | None = None
    closed_loop_rhp_poles: int | None = None
    rise_time: float | None = None
    settling_time: float | None = None
    overshoot: float | None = None
    max_pole_radius: float | None = None


@dataclass(frozen=True)
class SummaryRow:
    """One row of the report's summary: an actuator's controller, its key numbers, its verdict.

    ``metrics`` holds the values the gates may name (the sweep's metric names: ``nrte`` in %,
    ``rms_error``, ``max_error``, ``max_abs_u``, ``saturated_fraction``, ``phase_margin``,
    ``gain_margin_db``, ``small_gain_margin``, ``max_pole_radius``); ``verdict`` is
    ``"pass"``, ``"FAIL"``, ``"not judged"`` (a gate's metric is missing) or ``"no gates"``.
    """

    actuator: str | None
    controller: str
    kind: str | None
    metrics: dict
    verdict: str
    failed: tuple = ()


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
    summary: tuple = ()
    friction: tuple = ()
