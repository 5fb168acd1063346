"""First runs: ``atbmw simulate`` of 60 s at 1 kHz with an empty numba cache, after the
install-time warm-up, and warm, as a ratio to ``python -c "import numpy"``.

* **cold**: an empty cache directory (``NUMBA_CACHE_DIR``), as after ``pip install`` alone:
  the run compiles the LTI kernel (while ``simulate`` reads its inputs, a thread starts
  loading or compiling it);
* **installed**: the same directory after ``python -m atbmw_tool.simulation.warm``, which
  ``make`` runs as part of installing (``make paper``, ``make test``); the first run loads
  the cache;
* **warm**: the next run.

Each case is measured ``--repeat`` times (median), the cold one on a fresh directory each
time. The install-time warm-up's own duration is printed too. Goals (load average below 1.5
on 2 cores): cold <= 2 s wall; installed <= 5x the numpy import. Exit 0 when both hold.

Run: ``python benchmarks/bench_cold_start.py [--repeat 3]``
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import PAPER, byte_compile_package, load_average  # noqa: E402
from bench_cli_latency import atbmw, run  # noqa: E402

COLD_GOAL_S = 2.0
INSTALLED_GOAL = 5.0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)
    a = atbmw()
    models = PAPER / "models"
    with tempfile.TemporaryDirectory(prefix="atbmw-cold-") as tmp:
        d = Path(tmp)
        ctrl = d / "B.yaml"
        run(a + ["design", str(models / "B_catI.yaml"), "--config", str(PAPER / "configs" / "table_II_B.yaml"),
                 "-o", str(ctrl)])
        sim = a + ["simulate", str(ctrl), "--plant", str(models / "B_catII.yaml"), "-r", "high-lift",
                   "--actuator", "B", "-o", str(d / "run.parquet")]
        warm_up = [sys.executable, "-m", "atbmw_tool.simulation.warm"]
        env0 = dict(os.environ)
        byte_compile_package()  # pip writes it when it installs the package
        times = {"numpy": [], "cold": [], "install warm-up": [], "installed": [], "warm": []}
        load0 = load_average()
        for i in range(args.repeat):
            cache = d / f"cache{i}"
            os.environ["NUMBA_CACHE_DIR"] = str(cache)
            try:
                times["numpy"].append(run([sys.executable, "-c", "import numpy"]))
                times["cold"].append(run(sim))
                shutil.rmtree(cache)
                times["install warm-up"].append(run(warm_up))
                times["installed"].append(run(sim))
                times["warm"].append(run(sim))
            finally:
                os.environ.clear()
                os.environ.update(env0)
        load1 = load_average()
    base = statistics.median(w for w, _ in times["numpy"])
    print(f"first runs of atbmw simulate (60 s at 1 kHz), median of {args.repeat}; load average "
          f"{load0} -> {load1} (goals hold below 1.5)")
    print(f"{'case':>16} {'wall [s]':>9} {'cpu [s]':>8} {'x numpy':>8}  goal")
    ok = True
    for k, ts in times.items():
        wall = statistics.median(w for w, _ in ts)
        cpu = statistics.median(c for _, c in ts)
        goal = ""
        if k == "cold":
            goal = f"<= {COLD_GOAL_S:g} s: " + ("met" if wall <= COLD_GOAL_S else "MISSED")
            ok &= wall <= COLD_GOAL_S
        elif k == "installed":
            goal = f"<= {INSTALLED_GOAL:g}x: " + ("met" if wall / base <= INSTALLED_GOAL else "MISSED")
            ok &= wall / base <= INSTALLED_GOAL
        print(f"{k:>16} {wall:>9.3f} {cpu:>8.3f} {wall / base:>7.2f}x  {goal}")
    print("goals:", "all met" if ok else "NOT all met")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
