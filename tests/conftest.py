import os
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
PAPER = ROOT / "datasets" / "paper"
SHARED = ROOT.parent / "shared"
#: The EMPS benchmark's data (nonlinearbenchmark.org): never in the repository. $ATBMW_EMPS names
#: the folder holding DATA_EMPS.mat; by default ../shared/datasets/emps next to the checkout.
EMPS_DIR = Path(os.environ.get("ATBMW_EMPS") or SHARED / "datasets" / "emps")

#: A Category I-like model spec and a design config, as YAML text for the CLI and io tests.
MODEL = """\
schema_version: 1
kind: state_space
A: [[0, 1], [0.0006, -14.75]]
B: [[0.099], [11.36]]
C: [[1, 0]]
D: [[0]]
input: {name: voltage, unit: V}
output: {name: displacement, unit: mm}
"""
CONFIG = """\
schema_version: 1
kind: design_config
lqi: {q: [350, 0, 9e-4], r: 1}
kalman: {qn: [5e4, 5e4], rn: 1}
uie: {qd: 2e8, rd: 1, tau: 0.01}
"""


@pytest.fixture
def paper_dir() -> Path:
    return PAPER


@pytest.fixture
def rng():
    return np.random.default_rng(20261212)


def companion(a21, a22, b1, b2, **kw):
    from atbmw_tool.models import StateSpaceModel

    return StateSpaceModel(A=[[0, 1], [a21, a22]], B=[[b1], [b2]], C=[[1, 0]], **kw)
