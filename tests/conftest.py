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


# ----------------------------------------------------------------- the CLI, and designs from it

def invoke(*args):
    """``atbmw ARGS...`` through Typer's CliRunner (each argument as a string)."""
    from typer.testing import CliRunner

    from atbmw_tool.cli.app import app

    return CliRunner().invoke(app, [str(a) for a in args])


def ok(*args):
    """:func:`invoke`, asserting exit code 0."""
    r = invoke(*args)
    assert r.exit_code == 0, r.output
    return r


def design_table_ii(directory: Path) -> Path:
    """``directory/NAME.yaml`` for every actuator: its UIE-LQG from its Category I model and
    Table II's weights, through the CLI (the prototype wing's struts)."""
    for n in "BLMNO":
        ok("design", PAPER / "models" / f"{n}_catI.yaml", "--config",
           PAPER / "configs" / f"table_II_{n}.yaml", "-o", directory / f"{n}.yaml", "-q")
    return directory


def design_table_ii_b(directory: Path) -> Path:
    """``directory/b.yaml``: actuator B's UIE-LQG from its Category I model and Table II's weights."""
    ctrl = directory / "b.yaml"
    ok("design", PAPER / "models" / "B_catI.yaml", "--config", PAPER / "configs" / "table_II_B.yaml",
       "-o", ctrl)
    return ctrl


@pytest.fixture(scope="module")
def designs(tmp_path_factory):
    """A directory with B's Table II UIE-LQG (``uie.yaml``) and its tuned PIDF (``pid.yaml``)."""
    d = tmp_path_factory.mktemp("designs")
    ok("design", PAPER / "models" / "B_catI.yaml", "--config", PAPER / "configs" / "table_II_B.yaml",
       "-o", d / "uie.yaml")
    ok("tune-pid", PAPER / "models" / "B_catI.yaml", "-o", d / "pid.yaml")
    return d


@pytest.fixture(scope="session")
def own_actuator_dir(tmp_path_factory, testrun_uid) -> Path:
    """A directory this test run's workers share for the own actuator's designs
    (:func:`tests.own_actuator.designed`): each is designed once per run."""
    return tmp_path_factory.getbasetemp().parent / f"own_actuator_{testrun_uid}"


# ----------------------------------------------------------------- the suite's time budget
#: `make test` must take at most this many seconds of wall time on CI's machine (2 cores) at
#: load 1.5 or less, numba cache cold (docs/testing.md).
SUITE_BUDGET_S = 240
#: A test (setup + call + teardown) over this many CPU seconds (its process and the children
#: it waited for) goes to the slow suite (`@pytest.mark.slow`, .ci/run's last step) unless it
#: is made cheaper.
TEST_BUDGET_S = 15.0

_timing = {"start": None, "wall": {}, "cpu": {}}


def pytest_sessionstart(session):
    import time

    _timing["start"] = time.monotonic()


def _cpu_seconds() -> float:
    import resource

    own, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


_STARTED = pytest.StashKey[tuple[float, float]]()


@pytest.hookimpl(tryfirst=True)
def pytest_runtest_setup(item):
    import time

    item.stash[_STARTED] = (time.monotonic(), _cpu_seconds())


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    """The teardown report carries the test's CPU seconds (setup to teardown, its process and
    the children it waited for) to the controller under xdist; with
    ATBMW_TEST_PROFILE=FILE the test's wall and CPU seconds are also appended to FILE (both
    workers append to the same file), a profile that a shared machine's load hardly changes."""
    import os
    import time

    outcome = yield
    if call.when != "teardown" or _STARTED not in item.stash:
        return
    wall0, cpu0 = item.stash[_STARTED]
    cpu = _cpu_seconds() - cpu0
    outcome.get_result().user_properties.append(("cpu_s", cpu))
    path = os.environ.get("ATBMW_TEST_PROFILE")
    if path:
        with open(path, "a", encoding="utf-8") as fh:
            fh.write(f"{time.monotonic() - wall0:.3f}\t{cpu:.3f}\t{item.nodeid}\n")


def pytest_runtest_logreport(report):
    wall = _timing["wall"]
    wall[report.nodeid] = wall.get(report.nodeid, 0.0) + report.duration
    for key, value in report.user_properties:
        if key == "cpu_s":
            _timing["cpu"][report.nodeid] = value


def pytest_terminal_summary(terminalreporter, exitstatus, config):
    """After a default run (`make test`): name the tests over their CPU budget, and when the
    whole run is over its budget, say so and name the ten slowest."""
    import os
    import time

    if _timing["start"] is None:
        return
    tr = terminalreporter
    if config.getoption("markexpr") == "slow":
        _slow_seconds_per_file(tr)
        return
    if config.getoption("markexpr") != "not slow":
        return
    heavy = sorted(((c, n) for n, c in _timing["cpu"].items() if c > TEST_BUDGET_S), reverse=True)
    if heavy:
        tr.write_sep("-", f"{len(heavy)} test(s) over {TEST_BUDGET_S:g} CPU-s: mark them "
                          "@pytest.mark.slow or make them cheaper (docs/testing.md)")
        for cpu, nodeid in heavy:
            tr.write_line(f"{cpu:7.1f} CPU-s  {nodeid}")
    wall = time.monotonic() - _timing["start"]
    if config.args_source != pytest.Config.ArgsSource.TESTPATHS or wall <= SUITE_BUDGET_S:
        return
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    slowest = sorted(_timing["wall"].items(), key=lambda kv: -kv[1])[:10]
    tr.write_sep("-", f"make test took {wall:.0f} s, over its {SUITE_BUDGET_S} s budget on CI's "
                      f"machine (load here: {load:.1f} on {os.cpu_count()} cores; see docs/testing.md)")
    tr.write_line("the slowest (wall s, CPU s):")
    for nodeid, seconds in slowest:
        tr.write_line(f"{seconds:7.1f} s {_timing['cpu'].get(nodeid, float('nan')):7.1f} CPU-s  {nodeid}")


def _slow_seconds_per_file(tr) -> None:
    """The slow suite's wall seconds per test file: each capability's slow tests must stay
    within 90 s of it (docs/testing.md)."""
    per_file: dict[str, float] = {}
    for nodeid, seconds in _timing["wall"].items():
        name = nodeid.split("::")[0]
        per_file[name] = per_file.get(name, 0.0) + seconds
    tr.write_sep("-", f"slow suite: {sum(per_file.values()):.0f} s of tests, per file")
    for name, seconds in sorted(per_file.items(), key=lambda kv: -kv[1]):
        tr.write_line(f"{seconds:7.1f} s  {name}")
