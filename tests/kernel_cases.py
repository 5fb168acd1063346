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
    from atbmw_tool.tuning.pid_tuning import tune_pid
    from atbmw_tool.io.convert import load
    from atbmw_tool.simulation.engine import SimulationOptions, StartState, simulate, simulate_batch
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
        "saturation": simulate(uie, plant, t, r, options=SimulationOptions(u_limits=(-10.0, 10.0))),
        "quantization_noise": simulate(uie, plant, t, r, options=SimulationOptions(quantization=0.1, noise_std=0.02, seed=3)),
        "pid_anti_windup": simulate(pid, plant, t, r, options=SimulationOptions(u_limits=(-5.0, 5.0))),
        "continuous_exact": simulate(uie, plant, t, r, options=SimulationOptions(mode="continuous")),
        "continuous_substeps": simulate(uie, plant, t, r, options=SimulationOptions(mode="continuous", u_limits=(-10.0, 10.0), substeps=3)),
        "bumpless": simulate(uie.without_uie(), plant, t, r + 10.0, options=SimulationOptions(u_limits=(-3.0, 3.0)), start=StartState(y0=10.0)),
    }
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the cylinder's near-uncontrollable design warning
        cyl = load(ROOT / "configs" / "pneumatic_cylinder.yaml", expect=("pneumatic_cylinder",))
        lin = cyl.linearize(cyl.initial_state())
        pn = at.design_uie_lqg(lin, load(ROOT / "configs" / "pneumatic_design.yaml",
                                         expect=("design_config",)))
    tp, rp = scenario("high-lift-pneumatic")
    n = 400
    runs["pneumatic"] = simulate(pn, cyl, tp[:n], rp[:n], disturbance=parse_expression("20*sin(3*t)"), options=SimulationOptions(substeps=4))
    out = {}
    for name, res in runs.items():
        for col, v in res.columns().items():
            out[f"{name}/{col}"] = v
        out[f"{name}/plant_states"] = res.plant_states
    out.update(friction_cases())
    rng = np.random.default_rng(5)
    plants = [plant.replace(A=plant.A * rng.uniform(0.8, 1.2), B=plant.B * rng.uniform(0.8, 1.2))
              for _ in range(6)]
    plants.append(plant.replace(A=[[0, 1], [400.0, 50.0]]))  # unstable: reported, not NaN'd silently
    batch = simulate_batch(uie, plants, t, r, options=SimulationOptions(u_limits=(-10.0, 10.0), quantization=0.1, noise_std=0.02, seed=11))
    for key in ("rms_error", "max_error", "iae", "alpha_II", "nrte", "stable", "max_abs_u",
                "saturated_fraction", "wound_up"):
        out[f"batch/{key}"] = np.asarray(getattr(batch, key))
    return out


def friction_cases() -> dict[str, np.ndarray]:
    """The lead-screw actuator 40/(s (0.02 s + 1)) mm/V with Coulomb, Stribeck, viscous and
    offset friction: a 10 s closed-loop run (step, then a 0.5 Hz triangle) under saturation
    with an input disturbance, and a batch of four friction plants with quantization."""
    import atbmw_tool as at
    from atbmw_tool.friction import Friction
    from atbmw_tool.simulation.engine import SimulationOptions, StartState, simulate, simulate_batch

    linear = at.StateSpaceModel(A=[[0, 1], [0, -50]], B=[[0], [2000]], C=[[1, 0]])
    law = Friction(coulomb=0.25, viscous=0.002, offset=0.03, smoothing=0.5, static=0.32,
                   stribeck_velocity=3.0)
    plant = linear.replace(friction=law)
    ctrl = at.design_uie_lqg(linear)
    t = np.arange(10000) * 1e-3
    tri = 5.0 * (2 / np.pi) * np.arcsin(np.sin(np.pi * (t - 3.0)))
    r = np.where(t < 1.0, 0.0, 5.0) + np.where(t >= 3.0, tri, 0.0)
    run = simulate(ctrl, plant, t, r, disturbance=0.05 * np.sin(2.0 * t), options=SimulationOptions(u_limits=(-4.0, 4.0)))
    out = {f"friction/{col}": v for col, v in run.columns().items()}
    out["friction/plant_states"] = run.plant_states
    plants = [plant.replace(friction=law.scaled(coulomb=f)) for f in (0.8, 1.0, 1.2)]
    plants.append(linear.replace(A=[[0, 1], [0, -40]]))  # no friction: F = 0, the same RK4
    n = 1200
    batch = simulate_batch(ctrl, plants, t[:n], r[:n], options=SimulationOptions(u_limits=(-4.0, 4.0), quantization=0.01))
    for key in ("rms_error", "max_error", "iae", "alpha_II", "max_abs_u", "saturated_fraction"):
        out[f"friction_batch/{key}"] = np.asarray(getattr(batch, key))
    return out


if __name__ == "__main__":
    np.savez(sys.argv[1], **cases())
