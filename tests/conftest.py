import os
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
PAPER = ROOT / "datasets" / "paper"
SHARED = ROOT.parent / "shared"

# Progress lines go to stderr once work has run 2 s, so a slow machine would add lines to the
# outputs tests compare: off for the whole session (the progress tests turn it back on).
os.environ.setdefault("ATBMW_PROGRESS", "off")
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


# ----------------------------------------------------------------- the suite's time budget
#: `make test` must take at most this many seconds of wall time on CI's machine (2 cores) at
#: load about 1: the guide's "under about 10 minutes" (docs/testing.md).
SUITE_BUDGET_S = 600
#: A test (setup + call + teardown) longer than this on CI's machine goes to the slow suite
#: (`@pytest.mark.slow`, run by .ci/run's last step) unless it is made cheaper.
TEST_BUDGET_S = 15.0

_timing = {"start": None, "tests": {}}


def pytest_sessionstart(session):
    import time

    _timing["start"] = time.monotonic()


def pytest_runtest_logreport(report):
    _timing["tests"][report.nodeid] = _timing["tests"].get(report.nodeid, 0.0) + report.duration


def _cpu_seconds() -> float:
    import resource

    own, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_protocol(item, nextitem):
    """With ATBMW_TEST_PROFILE=FILE: each test's wall and CPU seconds (this process and the
    children it waited for), a profile that a shared machine's load hardly changes."""
    import os
    import time

    path = os.environ.get("ATBMW_TEST_PROFILE")
    if not path:
        yield
        return
    wall, cpu = time.monotonic(), _cpu_seconds()
    yield
    with open(path, "a", encoding="utf-8") as fh:
        fh.write(f"{time.monotonic() - wall:.3f}\t{_cpu_seconds() - cpu:.3f}\t{item.nodeid}\n")


def pytest_terminal_summary(terminalreporter, exitstatus, config):
    """After a whole default run (`make test`) over its budget: say so and name the slowest."""
    import os
    import time

    if _timing["start"] is None or config.args_source != pytest.Config.ArgsSource.TESTPATHS:
        return
    if config.getoption("markexpr") != "not slow":
        return
    wall = time.monotonic() - _timing["start"]
    if wall <= SUITE_BUDGET_S:
        return
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    slowest = sorted(_timing["tests"].items(), key=lambda kv: -kv[1])[:10]
    tr = terminalreporter
    tr.write_sep("-", f"make test took {wall:.0f} s, over its {SUITE_BUDGET_S} s budget on CI's "
                      f"machine (load here: {load:.1f} on {os.cpu_count()} cores; see docs/testing.md)")
    tr.write_line(f"the slowest (over {TEST_BUDGET_S:g} s on a quiet CI machine, a test goes to "
                  "@pytest.mark.slow or is made cheaper):")
    for nodeid, seconds in slowest:
        tr.write_line(f"{seconds:7.1f} s  {nodeid}")
