"""atbmw sweep on Dask: scale, 1 -> 2 worker speed-up, peak memory, margins cost per plant.

Actuator B's Table II UIE-LQG on B_catI perturbed by ±20 % in a21, a22, b1, b2 (uniform,
seed 1), tracking a 10 s chirp at 1 kHz, with the default row (no margins). Measured in the
same run:

* speed-up: N_SPEEDUP plants (default N) on an embedded LocalCluster with 1 worker (the
  baseline) and with 2 workers, after a warm-up that fills the kernel's on-disk cache; the
  cluster start-up (about 2 s) is in both; target >= 1.6x;
* scale: N plants (default 100,000, i.e. 10^9 samples) with 2 workers; target <= 120 s;
* peak memory: the resident set of this process and all its descendants (the Dask
  scheduler, nannies and workers), polled from /proc every 0.2 s, at N/10 and at N;
  target <= 2 GB and independent of N;
* --margins: the extra cost per plant of the batched margins in the sweep, against one
  `sampled_margins` plus one `check_robustness` per plant on 20 plants (the per-plant
  baseline, what `atbmw check` computes);
* margins alone (in this process, no cluster): `batch_margins` on 256 plants in the sweep's
  groups of `MARGIN_GROUP`, sampled (the default, what the sweep records) and continuous,
  against `sampled_margins` alone per plant on 20 plants (the baseline).

Usage: python benchmarks/bench_sweep.py [N] [N_SPEEDUP], or python benchmarks/bench_sweep.py
margins for the last item only. The progress lines (plants/s, ETA) are what the CLI's
progress bar shows on a terminal.
"""

from __future__ import annotations

import os
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import PAPER  # noqa: E402

import atbmw_tool as at  # noqa: E402
from atbmw_tool.options import SweepOptions  # noqa: E402
from atbmw_tool.workflows.sweep import sweep_file  # noqa: E402

PERTURB = ["a21=±20%", "a22=±20%", "b1=±20%", "b2=±20%"]


def _tree_rss(root: int) -> int:
    """Resident bytes of ``root`` and every descendant (Linux /proc)."""
    total, todo, seen = 0, [root], set()
    while todo:
        pid = todo.pop()
        if pid in seen:
            continue
        seen.add(pid)
        try:
            with open(f"/proc/{pid}/status") as fh:
                for line in fh:
                    if line.startswith("VmRSS:"):
                        total += int(line.split()[1]) * 1024
            for task in os.listdir(f"/proc/{pid}/task"):
                with open(f"/proc/{pid}/task/{task}/children") as fh:
                    todo += [int(c) for c in fh.read().split()]
        except (OSError, ValueError):
            continue
    return total


class PeakMemory:
    def __enter__(self):
        self.peak, self._stop = 0, threading.Event()
        self._thread = threading.Thread(target=self._poll, daemon=True)
        self._thread.start()
        return self

    def _poll(self):
        while not self._stop.is_set():
            self.peak = max(self.peak, _tree_rss(os.getpid()))
            self._stop.wait(0.2)

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join()


def progress_printer(label: str):
    last = [0.0]

    def show(done, total, elapsed):
        if elapsed - last[0] >= 10 or done == total:
            last[0] = elapsed
            rate = done / elapsed if elapsed > 0 else 0.0
            eta = (total - done) / rate if rate > 0 else float("nan")
            print(f"  [{label}] {done:,}/{total:,} plants, {rate:,.0f} plants/s, ETA {eta:.0f} s",
                  flush=True)

    return show


def run(ctrl, out, n, workers, margins=False, label=""):
    with PeakMemory() as mem:
        t0 = time.perf_counter()
        res = sweep_file(ctrl, PAPER / "models" / "B_catI.yaml", out, SweepOptions(
            seed=1, reference="chirp", duration=10.0, n=n, perturb=tuple(PERTURB),
            specs=("nrte<=6",), workers=workers, margins=margins),
            progress=progress_printer(label))
        wall = time.perf_counter() - t0
    return res, wall, mem.peak


def per_plant_margins_baseline(ctrl_obj, plants, robustness=True) -> float:
    """Seconds per plant of ``sampled_margins`` (and ``check_robustness``) one plant at a time."""
    from atbmw_tool.analysis.robustness import check_robustness
    from atbmw_tool.analysis.sampled import sampled_margins

    t0 = time.perf_counter()
    for p in plants:
        sampled_margins(ctrl_obj, p)
        if robustness:
            check_robustness(ctrl_obj, p)
    return (time.perf_counter() - t0) / len(plants)


def _plants(model, n):
    from atbmw_tool.io.option_text import parse_perturbation
    from atbmw_tool.sweeps.sampling import SamplingPlan, sample_plants

    plan = SamplingPlan(model, perturbations=tuple(parse_perturbation(p, model) for p in PERTURB),
                        seed=1)
    return sample_plants(plan, np.arange(n))[0]


def margins_cost(model, ctrl_obj, n=256) -> None:
    """Per-plant cost of ``batch_margins`` (sampled and continuous), in the sweep's groups of
    ``MARGIN_GROUP`` plants, against the baseline."""
    from atbmw_tool.sweeps.loops import batch_margins
    from atbmw_tool.workflows.sweep import MARGIN_GROUP

    plants = _plants(model, n)
    batch_margins(ctrl_obj, model, plants[:16])      # warm-up (imports, caches)
    per_plant_margins_baseline(ctrl_obj, plants[:2], robustness=False)
    base = per_plant_margins_baseline(ctrl_obj, plants[:20], robustness=False)
    for continuous in (False, True):
        t0 = time.perf_counter()
        for a in range(0, n, MARGIN_GROUP):
            batch_margins(ctrl_obj, model, plants[a:a + MARGIN_GROUP], continuous=continuous)
        per = (time.perf_counter() - t0) / n
        print(f"batch_margins ({'continuous' if continuous else 'sampled'}, with the small-gain "
              f"gap), {n} plants in groups of {MARGIN_GROUP}: {1e3 * per:.2f} ms per plant against "
              f"{1e3 * base:.2f} ms per plant for sampled_margins one plant at a time: "
              f"{base / per:.1f}x")


def main() -> None:
    model = at.load(PAPER / "models" / "B_catI.yaml")
    ctrl_obj = at.design_uie_lqg(model, at.load(PAPER / "configs" / "table_II_B.yaml"))
    if sys.argv[1:] == ["margins"]:
        margins_cost(model, ctrl_obj)
        return
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 100_000
    n_speed = int(sys.argv[2]) if len(sys.argv) > 2 else n
    tmp = Path(tempfile.mkdtemp(prefix="bench_sweep_"))
    ctrl = tmp / "ctrl_B.yaml"
    at.save(ctrl_obj, ctrl)
    kernel = "compiled kernel" if "saturated_fraction" in at.simulate_batch.__doc__ else "numpy loop"
    print(f"simulate_batch: {kernel}; {os.cpu_count()} cores (shared: figures are under load)")

    # Warm-up: the compiled kernel's on-disk cache, so neither timed run pays the compilation.
    run(ctrl, tmp / "warm", 20, 1, label="warm-up")
    r1, w1, m1 = run(ctrl, tmp / "w1", n_speed, 1, label="1 worker")
    r2, w2, m2 = run(ctrl, tmp / "w2", n_speed, 2, label="2 workers")
    print(f"speed-up, {n_speed:,} plants x 10 s: 1 worker {w1:.1f} s ({n_speed / w1:,.0f} plants/s), "
          f"2 workers {w2:.1f} s ({n_speed / w2:,.0f} plants/s): {w1 / w2:.2f}x (target >= 1.6x)")

    rs, ws, ms = run(ctrl, tmp / "small", max(1, n // 10), 2, label="N/10")
    rn, wn, mn = run(ctrl, tmp / "scale", n, 2, label="N")
    samples = n * 10_001
    print(f"scale: {n:,} plants x 10 s at 1 kHz ({samples:.3g} samples) in {wn:.1f} s, task CPU "
          f"{rn.summary['timing']['task_cpu_seconds']:.1f} s "
          f"({n / wn:,.0f} plants/s; target <= 120 s for 100,000); yield nrte<=6 "
          f"{100 * rn.summary['yield']['nrte<=6']:.2f} %, worst NRTE "
          f"{rn.summary['worst']['nrte']['value']:.3g} %")
    print(f"peak memory (process tree): N/10 = {n // 10:,}: {ms / 1e9:.2f} GB, N = {n:,}: "
          f"{mn / 1e9:.2f} GB (ratio {mn / ms:.2f}; target <= 2 GB, independent of N); "
          f"speed-up runs {m1 / 1e9:.2f} / {m2 / 1e9:.2f} GB")

    n_m = min(n_speed, 2000)
    rm, wm, _ = run(ctrl, tmp / "margins", n_m, 2, margins=True, label="margins")
    per = rm.summary["timing"]["margins_seconds_per_plant"]
    base = per_plant_margins_baseline(ctrl_obj, _plants(model, 20))
    print(f"--margins: {1e3 * per:.3f} ms per plant batched (worker CPU) against "
          f"{1e3 * base:.1f} ms per plant for sampled_margins + check_robustness: {base / per:.0f}x")
    margins_cost(model, ctrl_obj)

if __name__ == "__main__":
    main()
