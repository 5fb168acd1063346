"""The import budget of each command, run as a user runs it: the ``atbmw`` console script on
real files, in a fresh process.

The modules a run imports are read from Python's own import log (``-X importtime``, here
through ``PYTHONPROFILEIMPORTTIME=1``), which names every module imported by the process,
lazy imports inside functions included, and who imported it. A heavy module (python-control,
dask, matplotlib, numba, pandas, a scipy subpackage) is charged to the command when neither
it nor a module that imported it is in the command's allowance; a scipy subpackage pulled in
by an allowed one (scipy.sparse by scipy.optimize) is charged to that one.

The budget: ``--help``, ``--version``, stepinfo, nrte, schema, check, margins, export and
replay never import python-control or dask; no command imports fmpy (``export --format fmu``
only reads its FMI headers); matplotlib only with ``--plot`` or in ``report``;
numba only where the command runs a compiled loop (simulate, replay); a scipy subpackage
only where a function of the command calls into it: none for check, margins, simulate,
replay and the C and FMU exports (their ZOH, zeros and margin refinements are numpy's).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from atbmw_tool.cli.app import app

from .conftest import PAPER, ROOT

HEAVY = ("control", "dask", "distributed", "matplotlib", "numba", "llvmlite", "pandas", "fmpy")
SCIPY = ("scipy.constants", "scipy.fft", "scipy.integrate", "scipy.interpolate", "scipy.io",
         "scipy.linalg", "scipy.ndimage", "scipy.optimize", "scipy.signal", "scipy.sparse",
         "scipy.spatial", "scipy.special", "scipy.stats")
JIT = ("numba", "llvmlite")

#: (id, argv with {placeholders}, allowed heavy modules)
BUDGET = [
    ("help", ["--help"], ()),
    ("version", ["--version"], ()),
    ("stepinfo", ["stepinfo", "{step}"], ()),
    ("stepinfo-json", ["stepinfo", "{step}", "--json"], ()),
    ("nrte", ["nrte", "{run_I}", "{run_II}"], ()),
    ("schema", ["schema", "-o", "{tmp}/schemas"], ()),
    ("check", ["check", "{ctrl}", "--plant", "{catII}"], ()),
    ("check-pid", ["check", "{pid}", "--plant", "{catII}"], ()),
    ("margins", ["margins", "{ctrl}", "--plant", "{catII}"], ()),
    ("margins-plot", ["margins", "{ctrl}", "--plant", "{catII}", "--plot", "{tmp}/bode.png"],
     ("matplotlib",)),
    ("export-c", ["export", "{ctrl}", "-o", "{tmp}/c"], ()),
    ("export-mat", ["export", "{ctrl}", "-o", "{tmp}/mat", "--format", "mat"],
     ("scipy.io",)),
    # the FMU export finds fmpy's FMI headers without importing fmpy
    ("export-fmu", ["export", "{ctrl}", "-o", "{tmp}/fmu", "--format", "fmu"], ()),
    ("export-fmu-plant", ["export", "{catII}", "-o", "{tmp}/plant", "--format", "fmu", "--dt",
                          "0.001"], ()),
    ("replay", ["replay", "{ctrl}", "{run_II}", "-o", "{tmp}/replay.parquet"],
     JIT),
    ("simulate", ["simulate", "{ctrl}", "--plant", "{catII}", "-r", "step", "--duration", "1",
                  "-o", "{tmp}/sim.parquet"], JIT),
    # the fit: least_squares, LAPACK's banded solve for its recursions, the normal quantile
    ("identify", ["identify", "{ident}", "--quiet", "-o", "{tmp}/identified.yaml"],
     ("scipy.linalg", "scipy.optimize", "scipy.special")),
    ("report", ["report", "{run_I}", "-o", "{tmp}/report"], ("matplotlib",)),
]


def _console_script() -> list[str]:
    exe = Path(sys.executable).with_name("atbmw")
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "atbmw_tool"]


@pytest.fixture(scope="module")
def files(tmp_path_factory) -> dict:
    """A designed controller, a PID, step and high-lift runs and an identification log."""
    d = tmp_path_factory.mktemp("budget")
    runner = CliRunner()
    models = PAPER / "models"
    f = {"tmp": d, "ctrl": d / "B.yaml", "pid": d / "pid.yaml", "catII": models / "B_catII.yaml",
         "step": d / "step.parquet", "run_I": d / "run_I.parquet", "run_II": d / "run_II.parquet",
         "ident": d / "ident.parquet"}
    steps = [["design", str(models / "B_catI.yaml"), "--config", str(PAPER / "configs" / "table_II_B.yaml"),
              "-o", str(f["ctrl"])],
             ["tune-pid", str(models / "B_catI.yaml"), "-o", str(f["pid"])],
             ["simulate", str(f["ctrl"]), "--plant", str(f["catII"]), "-r", "step:5:0.5",
              "--duration", "3", "-o", str(f["step"])],
             ["simulate", str(f["ctrl"]), "--plant", str(models / "B_catI.yaml"), "-r", "high-lift",
              "--actuator", "B", "--duration", "10", "-o", str(f["run_I"])],
             ["simulate", str(f["ctrl"]), "--plant", str(f["catII"]), "-r", "high-lift",
              "--actuator", "B", "--duration", "10", "-o", str(f["run_II"])]]
    for argv in steps:
        r = runner.invoke(app, argv)
        assert r.exit_code == 0, (argv, r.output)
    from atbmw_tool.identification import prbs, synthetic_record
    from atbmw_tool.io.convert import load
    from atbmw_tool.io.logs import write_log

    model = load(models / "B_catI.yaml")
    t = np.arange(10_000) * 1e-3
    u = prbs(t.size, 1e-3, seed=1)
    y, _ = synthetic_record(model, t, u, snr_db=40, seed=2)
    write_log(f["ident"], {"t": t, "u": u, "y": y}, units={"t": "s", "u": "V", "y": "mm"})
    yield f
    shutil.rmtree(d, ignore_errors=True)


def imported_modules(stderr: str) -> list[tuple[str, list[str]]]:
    """``(module, importers outermost last)`` from ``-X importtime`` lines, in import order.

    The log is a post-order walk: a module's line follows those of the modules it imported,
    indented one level deeper, so a module's importer is the first later line one level up.
    """
    rows = []
    for line in stderr.splitlines():
        if not line.startswith("import time:") or "cumulative" in line:
            continue
        name = line.split("|")[2].rstrip()
        rows.append((len(name) - len(name.lstrip()), name.strip()))
    parent: dict[int, int | None] = {}
    open_at: dict[int, int] = {}
    for i in range(len(rows) - 1, -1, -1):
        depth = rows[i][0]
        parent[i] = open_at.get(depth - 2)
        open_at[depth] = i
    out = []
    for i, (_, name) in enumerate(rows):
        chain, j = [], parent[i]
        while j is not None:
            chain.append(rows[j][1])
            j = parent[j]
        out.append((name, chain))
    return out


def _package(name: str) -> str | None:
    """The heavy package ``name`` belongs to (``scipy.signal`` for ``scipy.signal._ltisys``)."""
    top = name.split(".")[0]
    if top in HEAVY:
        return top
    if top == "scipy" and "." in name:
        sub = ".".join(name.split(".")[:2])
        return sub if sub in SCIPY else None
    return None


def charged(stderr: str, allowed) -> dict[str, str]:
    """Heavy packages imported outside the allowance, each with its importer chain (a heavy
    package imported by another heavy package is that one's)."""
    bad = {}
    for name, chain in imported_modules(stderr):
        pkg = _package(name)
        if pkg is None or pkg in allowed or pkg in bad:
            continue
        if any(_package(m) is not None for m in chain):
            continue  # charged to the outermost heavy importer (reported, or allowed)
        bad[pkg] = " <- ".join([name] + chain) or name
    return bad


def test_charging_rules_on_a_recorded_log():
    """An allowed package's own imports are its; a lazy import at run time is the command's."""
    log = "\n".join([
        "import time: self [us] | cumulative | imported package",
        "import time:        5 |          5 |       scipy.sparse._base",
        "import time:       10 |         15 |     scipy.sparse",
        "import time:       20 |         35 |   scipy.optimize",
        "import time:        1 |         36 | atbmw_tool.design.margins",
        "import time:       30 |         30 | scipy.signal",
        "import time:        2 |          2 |   control.iosys",
        "import time:        3 |          5 | control",
    ])
    names = dict(imported_modules(log))
    assert names["scipy.sparse._base"] == ["scipy.sparse", "scipy.optimize", "atbmw_tool.design.margins"]
    assert names["scipy.signal"] == []
    bad = charged(log, allowed=("scipy.optimize",))
    assert sorted(bad) == ["control", "scipy.signal"]
    assert charged(log, allowed=("scipy.optimize", "scipy.signal", "control")) == {}


@pytest.mark.parametrize("name, argv, allowed", BUDGET, ids=[b[0] for b in BUDGET])
def test_command_imports_stay_in_budget(files, name, argv, allowed):
    args = [a.format(**{k: str(v) for k, v in files.items()}) for a in argv]
    env = {**os.environ, "PYTHONPROFILEIMPORTTIME": "1"}
    p = subprocess.run(_console_script() + args, capture_output=True, text=True, env=env, cwd=ROOT,
                       timeout=300)
    own = "\n".join(ln for ln in p.stderr.splitlines() if not ln.startswith("import time:"))
    assert p.returncode == 0, own
    assert any(m == "atbmw_tool.cli.app" for m, _ in imported_modules(p.stderr)), "no import log"
    bad = charged(p.stderr, allowed)
    assert not bad, f"atbmw {' '.join(argv)} imports " + "; ".join(bad.values())
