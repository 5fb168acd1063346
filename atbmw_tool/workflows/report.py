"""The report stage: simulation logs and controller specs in, a report directory out."""

from __future__ import annotations

from pathlib import Path

from ..reports.build import ReportResult, build_report, report_index

__all__ = ["report_files", "index_file"]


def report_files(runs: list[Path], output: Path, *, controllers: list[Path] = (),
                 plant: Path | None = None, title: str = "atbmw report",
                 command: str | None = None) -> ReportResult:
    """Write ``output/report.md``, ``report.html`` and its figures (see :func:`build_report`).

    Parameters
    ----------
    runs : list of Path
        Simulation logs written by ``atbmw simulate``.
    output : Path
        The report directory.
    controllers : list of Path
        Controller specs for the margins section.
    plant : Path, optional
        The plant the loop margins are computed on.
    title : str
        Report title.
    command : str, optional
        The command line, for the provenance block.
    """
    return build_report(list(runs), output, controllers=list(controllers), plant=plant,
                        title=title, command=command)


def index_file(directory: Path) -> Path:
    """Write ``directory/index.html`` linking every table, figure and report under it.

    Parameters
    ----------
    directory : Path
        An existing directory.
    """
    return report_index(directory)
