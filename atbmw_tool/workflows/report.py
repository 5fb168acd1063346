"""The report stage: simulation logs and controller specs in, a report directory out
(``report_files``: :func:`~atbmw_tool.reports.build.build_report`), and the index page of a
directory of outputs (``index_file``: :func:`~atbmw_tool.reports.index_page.report_index`)."""

from ..reports.build import build_report as report_files
from ..reports.index_page import report_index as index_file

__all__ = ["report_files", "index_file"]
