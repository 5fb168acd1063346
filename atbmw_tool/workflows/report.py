"""The report stage: simulation logs and controller specs in, a report directory out."""

from __future__ import annotations

from pathlib import Path

from ..options import ReportOptions
from ..reports.build import ReportResult, build_report, report_index

__all__ = ["report_files", "index_file"]


def report_files(runs: list[Path], output: Path, *, controllers: list[Path] = (),
                 plant=None, options: ReportOptions = ReportOptions(),
                 command: str | None = None) -> ReportResult:
    """Write ``output/report.md``, ``report.html`` and its figures (see :func:`build_report`).

    Parameters
    ----------
    runs : list of Path
        Simulation logs written by ``atbmw simulate``.
    output : Path
        The report directory.
    controllers : list of Path
        Controller specs for the loop analysis.
    plant : Path or list of Path, optional
        The plants the loops are analysed on.
    options : ReportOptions
        The title, labels, gates, extra sections, embedding and drawing processes.
    command : str, optional
        The command line, for the provenance appendix.
    """
    return build_report(list(runs), output, controllers=list(controllers), plant=plant,
                        options=options, command=command)


def index_file(directory: Path) -> Path:
    """Write ``directory/index.html`` linking every table, figure and report under it.

    Parameters
    ----------
    directory : Path
        An existing directory.
    """
    return report_index(directory)
