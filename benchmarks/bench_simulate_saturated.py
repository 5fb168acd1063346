"""Saturated and quantized run, 600 s: the compiled kernel against a plain numpy loop.

The UIE-LQG of Table II (actuator B, designed on Category I) on its Category II plant at
1 kHz, the high-lift reference repeated for 600 s, with the actuator limited to +-2.2 V (the
unlimited run asks for up to 57 V at the reference's fast segments, so about 40 % of the
samples are saturated) and the sensor quantized to 0.1 mm. The baseline, measured in
the same run, is the straightforward per-sample loop in numpy written below (controller and
ZOH plant matrices, one matrix-vector product each per sample). Prints both times, the
ratio and the largest deviation between the two. Target: ratio >= 100. The two loops sum
the controller's products in different orders (numpy's matrix product against the kernel's
loops), and a clipped, quantized loop is not continuous in its state: rounding is amplified
by the loop until, after minutes, one sample lands on the other side of a quantization step
and the two runs part (here near 140 s, with 40 % of the samples saturated and the
anti-windup active). So the deviation is checked over the first period of the reference
(60 s, at 1e-6; measured 1e-11) and the time where the runs first part by more than 1e-9
is printed.
"""

from __future__ import annotations

import sys
import time

import numpy as np

sys.path.insert(0, str(__import__("pathlib").Path(__file__).resolve().parent))
from _common import PAPER, best_of  # noqa: E402

import atbmw_tool as at  # noqa: E402
from atbmw_tool.lti.discretize import zoh  # noqa: E402
from atbmw_tool.simulation.engine import SimulationOptions, simulate  # noqa: E402
from atbmw_tool.simulation.references import high_lift  # noqa: E402


def numpy_loop(controller, plant, r, dt, u_limits, q):
    """Per sample: y = C x; y_m = q round(y / q); controller; sat(u), fed back to the
    controller's anti-windup input as u_s - u; ZOH plant step."""
    k = controller.as_lti(dt)
    Ad, Bd = zoh(plant.A, plant.B, dt)
    Bd = Bd[:, 0]
    Cp = plant.C[0]
    lo, hi = u_limits
    x = np.zeros(plant.n_states)
    xi = np.zeros(k.A.shape[0])
    y_out = np.empty(r.size)
    u_out = np.empty(r.size)
    aw = k.B.shape[1] == 3  # the anti-windup input u_s - u (no direct term)
    for i in range(r.size):
        y = Cp @ x
        ym = q * np.round(y / q)
        o = k.C @ xi + k.D[:, :2] @ np.array([r[i], ym])
        u = min(max(o[0], lo), hi)
        y_out[i], u_out[i] = y, u
        inputs = np.array([r[i], ym, u - o[0]]) if aw else np.array([r[i], ym])
        xi = k.A @ xi + k.B @ inputs
        x = Ad @ x + Bd * u
    return y_out, u_out


def main() -> int:
    ctrl = at.design_uie_lqg(at.load(PAPER / "models" / "B_catI.yaml"),
                             at.load(PAPER / "configs" / "table_II_B.yaml"))
    plant = at.load(PAPER / "models" / "B_catII.yaml")
    dt, limits, q = 1e-3, (-2.2, 2.2), 0.1
    n = 600_001
    t = np.arange(n) * dt
    r = high_lift(t % 60.0, "B")
    run = lambda: simulate(ctrl, plant, t, r, options=SimulationOptions(dt=dt, u_limits=limits, quantization=q))  # noqa: E731
    ours = best_of(run, repeat=5)
    res = run()
    t0 = time.perf_counter()
    y, u = numpy_loop(ctrl, plant, r, dt, limits, q)
    theirs = time.perf_counter() - t0
    period = 60_000  # samples of one period of the reference
    dev_y = np.abs(res.y - y)[:period].max() / np.abs(y).max()
    dev_u = np.abs(res.u - u)[:period].max() / np.abs(u).max()
    apart = np.abs(res.u - u) > 1e-9
    parted = f"{np.argmax(apart) * dt:.1f} s" if apart.any() else "never"
    sat = np.mean(np.abs(res.u) == limits[1])
    ratio = theirs / ours
    print(f"600 s at 1 kHz ({n} samples), |u| <= {limits[1]} V (saturated {100 * sat:.2f} % of the samples), "
          f"quantization {q} mm")
    print(f"kernel: {ours:.4f} s ({ours / n * 1e9:.0f} ns/sample)   numpy loop: {theirs:.2f} s "
          f"({theirs / n * 1e6:.1f} us/sample)   ratio {ratio:.0f}x")
    print(f"max relative deviation over the first 60 s: y {dev_y:.2e}, u {dev_u:.2e}; "
          f"the runs first part by more than 1e-9 at {parted}")
    ok = ratio >= 100 and max(dev_y, dev_u) <= 1e-6
    print("target: ratio >= 100x (deviation over 60 s <= 1e-6) ->", "met" if ok else "NOT met")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
