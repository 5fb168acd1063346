"""The paper as ``make paper`` built it, for the slow tests that check the paper's outputs.

``.ci/run`` runs ``make paper`` before the slow suite, so those tests read ``build/paper``
instead of computing the paper again: one CI run computes it once (``tools/paper_runs.py``
checks that). Where ``make paper`` has not run, each such test is skipped with one line that
says so; under CI (``CI`` set) it fails instead, so that no paper gate is ever skipped there.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from .conftest import ROOT

#: Where ``make paper`` writes (the Makefile's ``PAPER``), and its synthetic logs (``SYN``).
BUILD = ROOT / "build" / "paper"
SYNTHETIC = ROOT / "datasets" / "synthetic"


def built_paper() -> Path:
    """``build/paper`` once ``make paper`` has finished there (its gate ``check.txt`` written).

    Skips the calling test, or fails it under CI, when the paper has not been built.
    """
    if (BUILD / "check.txt").exists():
        return BUILD
    why = f"{BUILD.relative_to(ROOT)}: `make paper` has not run (run it first; .ci/run does)"
    if os.environ.get("CI"):
        pytest.fail(why)
    pytest.skip(why)
