"""ns per NAME_step call of the exported C controller, double and float, against Python.

The UIE-LQG of Table II (actuator B, designed on Category I), exported with saturation,
compiled with ``-std=c99 -Wall -Wextra -Werror -pedantic -O2`` (float also with
``-Wconversion -Wdouble-promotion``) and called in a loop on the C side over the
(r, y_meas) of a 60 s saturated, quantized run on Category II. The baseline, measured in
the same run, is the same controller stepped in Python (``atbmw_tool.deploy.replay``, the
simulator's per-sample arithmetic). Also prints each export's deviation from simulate.
Target: well under the 1 ms sample time (a firmware budget); ratio printed for reference.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import PAPER, best_of  # noqa: E402

import atbmw_tool as at  # noqa: E402
from atbmw_tool.deploy.realization import discrete_controller  # noqa: E402
from atbmw_tool.deploy.replay import run_controller  # noqa: E402
from atbmw_tool.simulation.references import scenario  # noqa: E402
from atbmw_tool.workflows.cbuild import compile_controller, find_cc  # noqa: E402

LIMITS = (-2.0, 2.0)


def main() -> int:
    if find_cc() is None:
        print("no C compiler (cc, gcc, clang): install gcc")
        return 1
    ctrl = at.design_uie_lqg(at.load(PAPER / "models" / "B_catI.yaml"),
                             at.load(PAPER / "configs" / "table_II_B.yaml"))
    plant = at.load(PAPER / "models" / "B_catII.yaml")
    t, r = scenario("high-lift", actuator="B")
    run = at.simulate(ctrl, plant, t, r, u_limits=LIMITS, quantization=0.01)
    n = run.r.size
    k = discrete_controller(ctrl, u_limits=LIMITS)
    python_s = best_of(lambda: run_controller(k, run.r, run.y_meas), repeat=3)
    python_ns = python_s / n * 1e9
    print(f"{n} samples per pass; Python step (baseline): {python_ns:,.0f} ns")
    print(f"{'precision':>9} {'ns/step':>8} {'vs Python':>10} {'max|du|/max|u|':>15}")
    repeat = 50
    with tempfile.TemporaryDirectory() as d:
        for precision in ("double", "float"):
            name = f"b_{precision}"
            at.export(ctrl, "c", d, precision=precision, name=name, u_limits=LIMITS)
            lib = compile_controller(d, name, precision)
            u, _, _ = lib.run(run.r, run.y_meas)
            dev = np.abs(u - run.u).max() / np.abs(run.u).max()
            secs = best_of(lambda: lib.bench(run.r, run.y_meas, repeat), repeat=5)
            ns = secs / (n * repeat) * 1e9
            print(f"{precision:>9} {ns:>8.1f} {python_ns / ns:>9.0f}x {dev:>15.3g}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
