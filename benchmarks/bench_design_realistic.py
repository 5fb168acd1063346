"""Design by targets on the realistic set: wall time per design (ratio-free: design has no peer).

The 24 actuators of ``tests/realistic_actuators.py`` (fixed seed), each with
``--bandwidth W --phase-margin 45 --gain-margin 6 --robust-to TRUE`` at dt = 1 ms, for
``--kind uie-lqg`` and ``--kind pid``: median and maximum wall time per design, the counts
met and refused (with the binding target), and the load average of the machine before and
after, and the CPU time per design (the search runs on one thread, so on an idle core it is
the wall time). Targets: median <= 3 s and no design over 10 s at low load (load average
below 1.5 on 2 cores); on a loaded machine the times scale with the load and the verdict
says so.

``--seed K`` runs another draw of the same generator (the counts then vary: the set is
realistic, not tuned). ``--noise`` adds a noise bound to every design: measurement noise
of 0.1 % of the output range and at most 5 % of the input range of ``u`` rms (the ranges
are assumed: ``tests.realistic_actuators.noise_targets``).
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from atbmw_tool.tuning.targets import DesignTargets, design_to_targets  # noqa: E402
from tests.realistic_actuators import SEED, noise_targets, realistic_set  # noqa: E402

MEDIAN_TARGET, MAX_TARGET, LOW_LOAD = 3.0, 10.0, 1.5


def run(kind: str, cases, noise: bool = False) -> tuple[list, list, dict, dict]:
    times, cpu, met, refused = [], [], {}, {}
    for c in cases:
        t = DesignTargets(bandwidth=c.bandwidth, phase_margin=45.0, gain_margin=6.0,
                          **(noise_targets(c) if noise else {}))
        t0, c0 = time.perf_counter(), time.process_time()
        res = design_to_targets(c.nominal, t, kind=kind, robust_to={"true": c.true})
        times.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
        (met if res.success else refused)[c.name] = (res.controller.kind if res.success
                                                     else res.binding)
    return times, cpu, met, refused


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=SEED)
    ap.add_argument("--kind", action="append", choices=["uie-lqg", "lqg", "pid"])
    ap.add_argument("--noise", action="store_true", help="add the noise bound to every design")
    args = ap.parse_args()
    cases = realistic_set(seed=args.seed)
    ok = True
    for kind in args.kind or ["uie-lqg", "pid"]:
        load0 = os.getloadavg()[0]
        times, cpu, met, refused = run(kind, cases, args.noise)
        load1 = os.getloadavg()[0]
        med, mx = statistics.median(times), max(times)
        low = max(load0, load1) < LOW_LOAD
        verdict = ("meets" if med <= MEDIAN_TARGET and mx <= MAX_TARGET else "MISSES") + \
            (" the targets" if low else f" the targets under load (not at low load: "
                                        f"load average {load0:.1f} -> {load1:.1f})")
        honest = (f" ({sum(k == 'uie_lqg' for k in met.values())} as uie_lqg)"
                  if kind == "uie-lqg" else "")
        print(f"{kind}: {len(met)}/{len(cases)} met{honest}, refused {refused}")
        print(f"  median {med:.2f} s, max {mx:.2f} s per design (targets <= {MEDIAN_TARGET:g} s, "
              f"<= {MAX_TARGET:g} s); load average {load0:.2f} -> {load1:.2f} on "
              f"{os.cpu_count()} cores: {verdict}")
        # one thread (BLAS is limited to one in the search): CPU time is what the wall time
        # would be on an idle core
        print(f"  CPU time per design: median {statistics.median(cpu):.2f} s, max {max(cpu):.2f} s")
        ok &= (med <= MEDIAN_TARGET and mx <= MAX_TARGET) or not low
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
