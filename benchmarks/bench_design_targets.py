"""Design by targets: wall time per design, and the batched loop figures against loop_margins.

1. ``design_to_targets`` on actuator B (Category I) with bandwidth 12 rad/s, PM 45, GM 6 dB,
   Ms 2 and an effort target, robust to three plants (Category II and two perturbed
   copies). Target: <= 5 s.
2. The same targets on the identified EMPS model with ``--robust-to identified`` (200
   covariance samples). Target: <= 30 s. (Skipped when the EMPS data is absent.)
3. The search's evaluator: figures of 40 candidate controllers on 4 plants by
   ``target_eval.evaluate`` (vectorized over frequency, candidates and plants) against the baseline of
   ``loop_margins`` per candidate and plant (the exact, per-crossing refinement). Prints
   the ratio.
Times are the best of a few runs; this machine is shared, so they are measured under load.
"""

from __future__ import annotations

import os
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import PAPER, ROOT, best_of  # noqa: E402

import atbmw_tool as at  # noqa: E402
from atbmw_tool.synthesis import DesignConfig, KalmanWeights, LqiWeights, UieWeights
from atbmw_tool.analysis import loop_margins  # noqa: E402
from atbmw_tool.tuning.target_eval import AnalysisPlant, ControllerStack, PlantSet, evaluate  # noqa: E402
from atbmw_tool.tuning.targets import DesignTargets, design_to_targets  # noqa: E402

EMPS = Path(os.environ.get("ATBMW_EMPS") or ROOT.parent / "shared" / "datasets" / "emps") / "DATA_EMPS.mat"


def perturbed(m, scale_a, scale_b):
    A, B = m.A.copy(), m.B.copy()
    A[1, 1] *= scale_a
    B *= scale_b
    return m.replace(A=A, B=B)


def main() -> int:
    ok = True
    m1 = at.load(PAPER / "models" / "B_catI.yaml")
    robust = {"B_catII": at.load(PAPER / "models" / "B_catII.yaml"),
              "slow": perturbed(m1, 0.8, 0.9), "fast": perturbed(m1, 1.2, 1.1)}
    t = DesignTargets(bandwidth=12.0, phase_margin=45, gain_margin=6, max_sensitivity=2,
                      u_max=30.0, step=1.0)
    res = None

    def run():
        nonlocal res
        res = design_to_targets(m1, t, robust_to=robust)

    sec = best_of(run, repeat=3)
    print(f"1. nominal + 3 robust-to plants: {sec:.2f} s per design (target <= 5 s); "
          f"{res.evaluations} candidates; success {res.success}")
    ok &= sec <= 5.0 and res.success

    if EMPS.exists():
        from typer.testing import CliRunner

        from atbmw_tool.cli.app import app

        with tempfile.TemporaryDirectory() as d:
            model = Path(d) / "emps.yaml"
            r = CliRunner().invoke(app, ["identify", str(EMPS), "--input", "vir", "--y", "qm",
                                         "--input-unit", "V", "--output-unit", "m", "--fix", "a21=0",
                                         "--fix", "b1=0", "-o", str(model)])
            assert r.exit_code == 0, r.output
            t0 = time.perf_counter()
            r = CliRunner().invoke(app, ["design", str(model), "--bandwidth", "20", "--gain-margin",
                                         "6", "--u-max", "10", "--step", "0.01", "--robust-to",
                                         "identified", "--force", "-o", str(Path(d) / "c.yaml")])
            sec = time.perf_counter() - t0
        print(f"2. EMPS, --robust-to identified (200 samples): {sec:.2f} s (target <= 30 s); "
              f"exit {r.exit_code}")
        ok &= sec <= 30.0 and r.exit_code == 0
    else:
        print("2. EMPS data not found: skipped")

    plants = [m1] + list(robust.values())
    ctrls = [at.design_uie_lqg(m1, DesignConfig(
        lqi=LqiWeights(output_weight=ow), kalman=KalmanWeights(noise_ratio=nr),
        uie=UieWeights(qd_ratio=qd, tau_ratio=0.1), frequency=12.0))
        for ow in (0.3, 0.6) for nr in (30, 300, 3000, 30000) for qd in (1, 10, 100, 1e3, 1e4)]
    pset = PlantSet([AnalysisPlant(str(j), p) for j, p in enumerate(plants)], 1e-3, 12.0,
                    sampled=False)
    batched = best_of(lambda: evaluate(ControllerStack.of(ctrls, 1e-3), pset), repeat=3)
    exact = best_of(lambda: [loop_margins(c, plant=p) for c in ctrls for p in plants], repeat=1)
    print(f"3. {len(ctrls)} candidates x {len(plants)} plants: evaluate {batched:.3f} s, "
          f"loop_margins (baseline) {exact:.3f} s, ratio {exact / batched:.1f}x")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
