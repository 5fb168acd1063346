"""The report stage: simulation logs and controller specs in, a report directory out
(``report_files``: :func:`~atbmw_tool.reports.build.build_report`), a sweep directory's own
report (``sweep_report_file``: :func:`~atbmw_tool.reports.sweep_report.build_sweep_report`),
and the index page of a directory of outputs (``index_file``:
:func:`~atbmw_tool.reports.index_page.report_index`)."""

from ..reports.build import build_report as report_files
from ..reports.index_page import report_index as index_file
from ..reports.sweep_report import build_sweep_report as sweep_report_file

__all__ = ["report_files", "index_file", "sweep_report_file"]
