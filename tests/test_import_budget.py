"""What each command costs at start, run as a user runs it: the ``atbmw`` console script on
real files, in a fresh process. Two kinds of check.

**Import bans** (structure): the modules a run imports are read from Python's own import log
(``-X importtime``, here through ``PYTHONPROFILEIMPORTTIME=1``), which names every module
imported by the process, lazy imports inside functions included, and who imported it. A
banned module (python-control, dask, matplotlib, numba, pandas, fmpy, a scipy subpackage) is
charged to the command when neither it nor a module that imported it is in the command's
allowance; a module pulled in by an allowed one (scipy.linalg by numba's start) is charged
to that one. The bans:

* No command imports python-control, dask or pandas (logs are read from their Arrow
  buffers), nor fmpy (``export --format fmu`` only reads its FMI headers); matplotlib only
  with ``--plot`` or in ``report``; numba only where the command runs a compiled loop
  (simulate, replay).
* scipy: the commands that only read logs or write schemas (``--help``, ``--version``,
  stepinfo, nrte, schema) import no scipy subpackage: none of their work is linear algebra,
  and the time budget would hardly see it (scipy.linalg adds about 1.5-1.9x of CPU to
  stepinfo's 2x, at the edge of its limit).
  The commands that compute on models (check, margins, export, simulate, replay, identify,
  report) may import any: their numerics (the ZOH's matrix exponential, QZ zeros, root
  finding) are scipy's where scipy's are the right ones, and correctness is never traded
  for import time. What that costs is held by the time budget below, not by a ban.

**Time budget**: the CPU time of stepinfo, nrte, check, margins and simulate of 60 s, as a
ratio to that of ``python -c "import numpy"`` measured in the same test, within the goals
of ``benchmarks/bench_cli_latency.py`` times a safety factor (see ``SAFETY``).

The console script building only the command it runs is tested in
``tests/test_cli_conventions.py``.
"""

from __future__ import annotations

import importlib.util
import os
import resource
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
#: In an allowance: any scipy subpackage (a command that computes on models).
ANY_SCIPY = "scipy"

#: (id, argv with {placeholders}, allowed heavy modules)
BUDGET = [
    ("help", ["--help"], ()),
    ("version", ["--version"], ()),
    ("stepinfo", ["stepinfo", "{step}"], ()),
    ("stepinfo-json", ["stepinfo", "{step}", "--json"], ()),
    ("nrte", ["nrte", "{run_I}", "{run_II}"], ()),
    ("schema", ["schema", "-o", "{tmp}/schemas"], ()),
    ("check", ["check", "{ctrl}", "--plant", "{catII}"], (ANY_SCIPY,)),
    ("check-pid", ["check", "{pid}", "--plant", "{catII}"], (ANY_SCIPY,)),
    ("margins", ["margins", "{ctrl}", "--plant", "{catII}"], (ANY_SCIPY,)),
    ("margins-plot", ["margins", "{ctrl}", "--plant", "{catII}", "--plot", "{tmp}/bode.png"],
     ("matplotlib", ANY_SCIPY)),
    ("export-c", ["export", "{ctrl}", "-o", "{tmp}/c"], (ANY_SCIPY,)),
    ("export-mat", ["export", "{ctrl}", "-o", "{tmp}/mat", "--format", "mat"], (ANY_SCIPY,)),
    # the FMU export finds fmpy's FMI headers without importing fmpy
    ("export-fmu", ["export", "{ctrl}", "-o", "{tmp}/fmu", "--format", "fmu"], (ANY_SCIPY,)),
    ("export-fmu-plant", ["export", "{catII}", "-o", "{tmp}/plant", "--format", "fmu", "--dt",
                          "0.001"], (ANY_SCIPY,)),
    ("replay", ["replay", "{ctrl}", "{run_II}", "-o", "{tmp}/replay.parquet"], JIT + (ANY_SCIPY,)),
    ("simulate", ["simulate", "{ctrl}", "--plant", "{catII}", "-r", "step", "--duration", "1",
                  "-o", "{tmp}/sim.parquet"], JIT + (ANY_SCIPY,)),
    ("identify", ["identify", "{ident}", "--quiet", "-o", "{tmp}/identified.yaml"], (ANY_SCIPY,)),
    # the report analyses the loops of the runs' controllers (margins, ZOH, robustness)
    ("report", ["report", "{run_I}", "-o", "{tmp}/report"], ("matplotlib", ANY_SCIPY)),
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
        if pkg.startswith("scipy.") and ANY_SCIPY in allowed:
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
        "import time:        1 |         36 | atbmw_tool.analysis.margins",
        "import time:       30 |         30 | scipy.signal",
        "import time:        2 |          2 |   control.iosys",
        "import time:        3 |          5 | control",
    ])
    names = dict(imported_modules(log))
    assert names["scipy.sparse._base"] == ["scipy.sparse", "scipy.optimize", "atbmw_tool.analysis.margins"]
    assert names["scipy.signal"] == []
    bad = charged(log, allowed=("scipy.optimize",))
    assert sorted(bad) == ["control", "scipy.signal"]
    assert charged(log, allowed=("scipy.optimize", "scipy.signal", "control")) == {}
    assert sorted(charged(log, allowed=(ANY_SCIPY,))) == ["control"]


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


def test_check_and_margins_import_neither_control_nor_dask(files):
    """The whole app (every command registered, as a script calling ``app([...])`` has it) runs
    check and then margins in one process: neither imports python-control or dask, and both
    succeed. scipy is theirs to import (the module's docstring)."""
    code = ("import sys\nfrom atbmw_tool.cli.app import app\ncodes = []\n"
            "for cmd in ('check', 'margins'):\n"
            "    try:\n        app([cmd, {c!r}, '--plant', {p!r}])\n"
            "    except SystemExit as exc:\n        codes.append(exc.code)\n"
            "bad = [m for m in ('control', 'dask', 'distributed') if m in sys.modules]\n"
            "print('CODES', codes, 'BAD', bad)\n").format(c=str(files["ctrl"]),
                                                         p=str(files["catII"]))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT,
                         timeout=120)
    assert "CODES [0, 0] BAD []" in out.stdout, out.stdout + out.stderr


# --------------------------------------------------------------------------- the time budget

def _benchmark(name: str):
    """A script of ``benchmarks/`` as a module: its goals and helpers are the ones used here."""
    path = ROOT / "benchmarks" / f"{name}.py"
    spec = importlib.util.spec_from_file_location(f"_atbmw_{name}", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


_LATENCY = _benchmark("bench_cli_latency")

#: The goals are ``bench_cli_latency.GOALS``: wall time as a ratio to ``python -c "import
#: numpy"``, the median of interleaved runs on a quiet machine. That benchmark holds them. This
#: test, in `make test`, holds the CPU time of the same commands, best of ``RUNS``, within
#: goal x ``SAFETY`` of the CPU time of the same numpy import measured in the same test.
#: Why a factor: the test runs beside the other pytest worker on CI's 2 cores. CPU time moves
#: far less with the load than wall time, but not to nothing (shared caches, the clock; the
#: numpy import's own CPU time ranged 0.08-0.21 s here with the load), and a CPU ratio is not
#: the wall ratio the goal is on (the numpy import starts BLAS threads: it can take more CPU
#: than wall). Measured on 2026-12-24, best of 3: check 6.0x, simulate 9.9-11.4x of CPU at load
#: 1-6 (lower at load 5 with two busy loops beside, 4.4x and 7.7x, the baseline inflating
#: most). So the goal itself is the benchmark's to hold; what this test catches is a whole
#: import or a slow first call, e.g. a simulate that compiles its kernel instead of loading it
#: from numba's cache (19-29x against 16.5x).
SAFETY = 1.5
RUNS = 3
TIMED = [
    ("stepinfo", ["stepinfo", "{step}"]),
    ("nrte", ["nrte", "{run_I}", "{run_II}"]),
    ("check", ["check", "{ctrl}", "--plant", "{catII}"]),
    ("margins", ["margins", "{ctrl}", "--plant", "{catII}"]),
    ("simulate", ["simulate", "{ctrl}", "--plant", "{catII}", "-r", "high-lift", "--actuator", "B",
                  "--duration", "60", "-o", "{tmp}/sim60.parquet"]),
]


def _cpu_seconds(argv: list[str]) -> float:
    """User + system CPU seconds of one run of ``argv``: this process's children's usage after
    it less before (this worker waits for no other child meanwhile)."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPROFILEIMPORTTIME"}
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    p = subprocess.run(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, env=env,
                       cwd=ROOT, timeout=300)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    assert p.returncode == 0, f"{' '.join(argv)}: {p.stderr}"
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


@pytest.fixture(scope="module")
def numpy_cpu() -> float:
    """CPU seconds of ``python -c "import numpy"``, best of ``RUNS``, with the package's byte code
    written as an installed wheel has it (the benchmark's helper)."""
    _LATENCY.byte_compile_package()
    return min(_cpu_seconds([sys.executable, "-c", "import numpy"]) for _ in range(RUNS))


def test_every_latency_goal_is_held_here():
    assert sorted(_LATENCY.GOALS) == sorted(name for name, _ in TIMED)


@pytest.mark.parametrize("name, argv", TIMED, ids=[t[0] for t in TIMED])
def test_command_cpu_time_stays_in_budget(files, numpy_cpu, name, argv):
    """The best of ``RUNS`` runs is within the goal times ``SAFETY``. The runs stop at the first
    one within it: the best of all ``RUNS`` could only be lower, so the verdict is the same and
    a command that holds its budget costs one run."""
    limit = _LATENCY.GOALS[name] * SAFETY
    cmd = _console_script() + [a.format(**{k: str(v) for k, v in files.items()}) for a in argv]
    runs = []
    while len(runs) < RUNS and (not runs or min(runs) > limit * numpy_cpu):
        runs.append(_cpu_seconds(cmd))
    best = min(runs)
    assert best <= limit * numpy_cpu, (
        f"atbmw {name}: {best:.3f} s of CPU, {best / numpy_cpu:.2f}x `import numpy` "
        f"({numpy_cpu:.3f} s), over {_LATENCY.GOALS[name]:g}x x {SAFETY:g} = {limit:.2f}x "
        f"(runs: {', '.join(f'{r:.3f}' for r in runs)} s); see which import or first call "
        f"grew with `PYTHONPROFILEIMPORTTIME=1 atbmw {name} ...`, then run "
        f"benchmarks/bench_cli_latency.py on a quiet machine")
