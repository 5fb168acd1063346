"""Latency of the commands a user waits on, as a ratio to ``python -c "import numpy"``.

Each command runs as a user runs it (the ``atbmw`` console script in a fresh process, on
real files: actuator B's Table II design, its Category II plant, 3 s and 60 s runs, a
60,000-sample identification log) after one untimed round that warms the numba cache and
the file cache, with the package's byte code written as an installed wheel has it. The
rounds are interleaved (every command once per round, the baseline first), so a load
change hits all of them alike; each figure is the median of the rounds.
The goals are on wall time; the CPU time (user + system) is printed beside it because it
barely moves with the load, which tells a busy machine from a slow command.

Goals (load average below 1.5 on the 2 cores): stepinfo and nrte <= 2.5x; check and margins
<= 6x (about 1 s; they import scipy.linalg for the ZOH's matrix exponential and the QZ
zeros: correct numerics first, then their cost); simulate of 60 s at 1 kHz <= 11x (numba's
own start and one call of a cached kernel already take about 8x). The other commands,
identify included, are shown without a goal. Exit 0 when every goal holds.
``tests/test_import_budget.py`` holds the same goals, on CPU time and with a safety factor.

Run: ``python benchmarks/bench_cli_latency.py [--repeat 5] [--only stepinfo,check]``
"""

from __future__ import annotations

import argparse
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import PAPER, byte_compile_package, load_average  # noqa: E402

GOALS = {"stepinfo": 2.5, "nrte": 2.5, "check": 6.0, "margins": 6.0, "simulate": 11.0}
LOW_LOAD = 1.5


def atbmw() -> list[str]:
    exe = Path(sys.executable).with_name("atbmw")
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "atbmw_tool"]


def run(argv: list[str]) -> tuple[float, float]:
    """Wall and CPU (user + system) time of one run in seconds; a failing run stops the
    benchmark. CPU time barely depends on the load, so it tells a loaded machine's figures
    apart from a slow command."""
    c0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    p = subprocess.run(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    wall = time.perf_counter() - t0
    c1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    if p.returncode != 0:
        raise SystemExit(f"{' '.join(argv)} failed ({p.returncode}): {p.stderr.strip()}")
    return wall, (c1.ru_utime - c0.ru_utime) + (c1.ru_stime - c0.ru_stime)


def fixtures(d: Path) -> dict[str, Path]:
    """The files the commands read, made by the tool itself (untimed)."""
    import numpy as np

    from atbmw_tool.identification import prbs, synthetic_record
    from atbmw_tool.io.convert import load
    from atbmw_tool.io.logs import write_log

    models = PAPER / "models"
    f = {"ctrl": d / "B.yaml", "catI": models / "B_catI.yaml", "catII": models / "B_catII.yaml",
         "step": d / "step.parquet", "run_I": d / "run_I.parquet", "run_II": d / "run_II.parquet",
         "ident": d / "ident.parquet"}
    a = atbmw()
    run(a + ["design", str(f["catI"]), "--config", str(PAPER / "configs" / "table_II_B.yaml"),
             "-o", str(f["ctrl"])])
    run(a + ["simulate", str(f["ctrl"]), "--plant", str(f["catII"]), "-r", "step:5:0.5",
             "--duration", "3", "-o", str(f["step"])])
    for key, plant in (("run_I", f["catI"]), ("run_II", f["catII"])):
        run(a + ["simulate", str(f["ctrl"]), "--plant", str(plant), "-r", "high-lift",
                 "--actuator", "B", "-o", str(f[key])])
    model = load(f["catI"])
    t = np.arange(60_000) * 1e-3
    u = prbs(t.size, 1e-3, seed=1, drift_rate=max(0.0, float(np.max(model.poles.real))))
    y, _ = synthetic_record(model, t, u, snr_db=40, seed=2)
    write_log(f["ident"], {"t": t, "u": u, "y": y}, units={"t": "s", "u": "V", "y": "mm"})
    return f


def commands(f: dict[str, Path], d: Path) -> dict[str, list[str]]:
    a = atbmw()
    s = {k: str(v) for k, v in f.items()}
    return {
        "numpy": [sys.executable, "-c", "import numpy"],
        "--version": a + ["--version"],
        "--help": a + ["--help"],
        "stepinfo": a + ["stepinfo", s["step"]],
        "nrte": a + ["nrte", s["run_I"], s["run_II"]],
        "check": a + ["check", s["ctrl"], "--plant", s["catII"]],
        "margins": a + ["margins", s["ctrl"], "--plant", s["catII"]],
        "schema": a + ["schema", "-o", str(d / "schemas")],
        "export": a + ["export", s["ctrl"], "-o", str(d / "c")],
        "replay": a + ["replay", s["ctrl"], s["run_II"], "-o", str(d / "replay.parquet")],
        "simulate": a + ["simulate", s["ctrl"], "--plant", s["catII"], "-r", "high-lift",
                         "--actuator", "B", "--duration", "60", "-o", str(d / "sim.parquet")],
        "identify": a + ["identify", s["ident"], "--quiet", "-o", str(d / "identified.yaml")],
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--only", default="", help="comma-separated command names (numpy always runs)")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="atbmw-latency-") as tmp:
        d = Path(tmp)
        cmds = commands(fixtures(d), d)
        if args.only:
            keep = {"numpy", *args.only.split(",")}
            cmds = {k: v for k, v in cmds.items() if k in keep}
        load0 = load_average()
        byte_compile_package()
        for argv_ in cmds.values():  # warm: numba cache, file cache
            run(argv_)
        times: dict[str, list[tuple[float, float]]] = {k: [] for k in cmds}
        for _ in range(args.repeat):
            for k, argv_ in cmds.items():
                times[k].append(run(argv_))
        load1 = load_average()
    base = statistics.median(w for w, _ in times["numpy"])
    base_cpu = statistics.median(c for _, c in times["numpy"])
    print(f"command latency, median of {args.repeat} interleaved runs, warm numba cache; "
          f"load average {load0} -> {load1} (goals hold below {LOW_LOAD})")
    print(f"{'command':>10} {'wall [s]':>9} {'x numpy':>8} {'goal':>6}  {'result':<7}"
          f"{'cpu [s]':>8} {'x numpy':>8}")
    ok = True
    for k, ts in times.items():
        wall = statistics.median(w for w, _ in ts)
        cpu = statistics.median(c for _, c in ts)
        ratio = wall / base
        goal = GOALS.get(k)
        verdict = "" if goal is None else ("met" if ratio <= goal else "MISSED")
        ok &= goal is None or ratio <= goal
        print(f"{k:>10} {wall:>9.3f} {ratio:>7.2f}x {'' if goal is None else f'{goal:.1f}x':>6}  "
              f"{verdict:<7}{cpu:>8.3f} {cpu / base_cpu:>7.2f}x")
    print("goals:", "all met" if ok else "NOT all met")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
