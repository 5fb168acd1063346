"""The report stage: simulation logs and controller specs in, a report directory out."""

from __future__ import annotations

from pathlib import Path

from ..reports.build import ReportResult, build_report, report_index

__all__ = ["report_files", "index_file"]


def report_files(runs: list[Path], output: Path, *, controllers: list[Path] = (),
                 plant=None, title: str = "atbmw report", command: str | None = None,
                 **options) -> ReportResult:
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
    title : str
        Report title.
    command : str, optional
        The command line, for the provenance appendix.
    **options
        ``labels``, ``specs``, ``wind_tunnel``, ``sweep``, ``identified``, ``self_contained``,
        ``jobs``: see :func:`~atbmw_tool.reports.build.build_report`.
    """
    return build_report(list(runs), output, controllers=list(controllers), plant=plant,
                        title=title, command=command, **options)


def index_file(directory: Path) -> Path:
    """Write ``directory/index.html`` linking every table, figure and report under it.

    Parameters
    ----------
    directory : Path
        An existing directory.
    """
    return report_index(directory)
