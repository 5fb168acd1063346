"""Modules the commands use, imported on first attribute access so the CLI starts fast."""

from __future__ import annotations

import importlib
from types import ModuleType


class _Lazy(ModuleType):
    def __init__(self, name: str):
        super().__init__(name)
        self._target = name
        self._module = None

    def __getattr__(self, attr):
        if self._module is None:
            self._module = importlib.import_module(self._target)
        return getattr(self._module, attr)


wf_design = _Lazy("atbmw_tool.workflows.design")
wf_tune = _Lazy("atbmw_tool.workflows.tune")
wf_simulate = _Lazy("atbmw_tool.workflows.simulate")
wf_identify = _Lazy("atbmw_tool.workflows.identify")
wf_identify_friction = _Lazy("atbmw_tool.workflows.identify_friction")
wf_datasets = _Lazy("atbmw_tool.workflows.datasets")
wf_report = _Lazy("atbmw_tool.workflows.report")
json_output = _Lazy("atbmw_tool.workflows.json_output")
