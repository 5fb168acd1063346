from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
PAPER = ROOT / "datasets" / "paper"
SHARED = ROOT.parent / "shared"


@pytest.fixture
def paper_dir() -> Path:
    return PAPER


@pytest.fixture
def rng():
    return np.random.default_rng(20261212)


def companion(a21, a22, b1, b2, **kw):
    from atbmw_tool.models import StateSpaceModel

    return StateSpaceModel(A=[[0, 1], [a21, a22]], B=[[b1], [b2]], C=[[1, 0]], **kw)
