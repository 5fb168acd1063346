"""Short runs of every case of the closed-loop kernel, saved to one .npz (run as a script).

``python tests/kernel_cases.py OUT.npz`` -- run once normally and once with
``NUMBA_DISABLE_JIT=1`` (the pure-Python oracle), or with different ``NUMBA_NUM_THREADS``,
and compare the files (tests/test_kernel.py).
"""

from __future__ import annotations

import sys
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
PAPER = ROOT / "datasets" / "paper"


def cases() -> dict[str, np.ndarray]:
    import atbmw_tool as at
    from atbmw_tool.design.pid_tuning import tune_pid
    from atbmw_tool.io.convert import load
    from atbmw_tool.simulation.engine import simulate, simulate_batch
    from atbmw_tool.simulation.expressions import parse_expression
    from atbmw_tool.simulation.references import scenario

    def model(act, cat):
        return at.load(PAPER / "models" / f"{act}_cat{cat}.yaml")

    uie = at.design_uie_lqg(model("B", "I"), at.load(PAPER / "configs" / "table_II_B.yaml"))
    pid = tune_pid(model("B", "I")).controller
    plant = model("B", "II")
    t, r = scenario("chirp:2:1:5", duration=1.2)
    d = 0.3 * np.sin(7.0 * t)
    runs = {
        "lti": simulate(uie, plant, t, r, disturbance=d),
        "lqg": simulate(uie.without_uie(), plant, t, r),
        "saturation": simulate(uie, plant, t, r, u_limits=(-10.0, 10.0)),
        "quantization_noise": simulate(uie, plant, t, r, quantization=0.1, noise_std=0.02, seed=3),
        "pid_anti_windup": simulate(pid, plant, t, r, u_limits=(-5.0, 5.0)),
        "continuous_exact": simulate(uie, plant, t, r, mode="continuous"),
        "continuous_substeps": simulate(uie, plant, t, r, mode="continuous", u_limits=(-10.0, 10.0),
                                        substeps=3),
        "bumpless": simulate(uie.without_uie(), plant, t, r + 10.0, y0=10.0, u_limits=(-3.0, 3.0)),
    }
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the cylinder's near-uncontrollable design warning
        cyl = load(ROOT / "configs" / "pneumatic_cylinder.yaml", expect=("pneumatic_cylinder",))
        lin = cyl.linearize(cyl.initial_state())
        pn = at.design_uie_lqg(lin, load(ROOT / "configs" / "pneumatic_design.yaml",
                                         expect=("design_config",)))
    tp, rp = scenario("high-lift-pneumatic")
    n = 400
    runs["pneumatic"] = simulate(pn, cyl, tp[:n], rp[:n], substeps=4,
                                 disturbance=parse_expression("20*sin(3*t)"))
    out = {}
    for name, res in runs.items():
        for col, v in res.columns().items():
            out[f"{name}/{col}"] = v
        out[f"{name}/plant_states"] = res.plant_states
    rng = np.random.default_rng(5)
    plants = [plant.replace(A=plant.A * rng.uniform(0.8, 1.2), B=plant.B * rng.uniform(0.8, 1.2))
              for _ in range(6)]
    plants.append(plant.replace(A=[[0, 1], [400.0, 50.0]]))  # unstable: reported, not NaN'd silently
    batch = simulate_batch(uie, plants, t, r, u_limits=(-10.0, 10.0), quantization=0.1,
                           noise_std=0.02, seed=11)
    for key in ("rms_error", "max_error", "iae", "alpha_II", "nrte", "stable", "max_abs_u",
                "saturated_fraction", "wound_up"):
        out[f"batch/{key}"] = np.asarray(getattr(batch, key))
    return out


if __name__ == "__main__":
    np.savez(sys.argv[1], **cases())
