"""Logs of a DC motor actuator, for the identify and log-reading tests: one record written as
Parquet (estimation and validation halves) and as CSV in seconds, in milliseconds and in a
semicolon dialect with a decimal comma."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import scipy.signal as sig

from atbmw_tool.io.logs import write_log


def dc_motor_logs(d: Path) -> dict:
    """A DC motor actuator: 40/(s (0.02 s + 1)) mm/V behind a 3 ms lag, friction and noise.

    10 s at 1 kHz for estimation and 10 s for validation, PRBS with a 20 ms hold.
    """
    rng = np.random.default_rng(3)
    dt, n = 1e-3, 20_000
    t = np.arange(n) * dt
    u = np.repeat(rng.choice([-1.0, 1.0], n // 20), 20)
    den = np.polymul([0.02, 1.0, 0.0], [0.003, 1.0])
    Ad, Bd, Cd, Dd, _ = sig.cont2discrete(sig.tf2ss([40.0], den), dt, method="zoh")
    u_eff = np.where(np.abs(u) > 0.05, u - 0.05 * np.sign(u), 0.0)  # Coulomb friction
    y = sig.dlsim((Ad, Bd, Cd, Dd, dt), u_eff)[1].ravel() + 0.01 * rng.standard_normal(n)
    h = n // 2
    paths = {"est": d / "est.parquet", "val": d / "val.parquet", "dir": d}
    write_log(paths["est"], {"t": t[:h], "u": u[:h], "y": y[:h]}, units={"t": "s", "u": "V", "y": "mm"})
    write_log(paths["val"], {"t": t[h:] - t[h], "u": u[h:], "y": y[h:] - y[h]},
              units={"t": "s", "u": "V", "y": "mm"})
    rows = list(zip(range(h), u[:h], y[:h]))
    (d / "ms.csv").write_text("t [ms],u [V],y [mm]\n" + "".join(
        f"{k},{float(a)!r},{float(b)!r}\n" for k, a, b in rows))
    (d / "s.csv").write_text("t [s],u [V],y [mm]\n" + "".join(
        f"{k / 1000!r},{float(a)!r},{float(b)!r}\n" for k, a, b in rows))
    (d / "ms_semicolon.csv").write_text("t [ms];u [V];y [mm]\n" + "".join(
        f"{k};{float(a)!r};{float(b)!r}\n".replace(".", ",") for k, a, b in rows))
    paths.update(ms=d / "ms.csv", s=d / "s.csv", ms_semicolon=d / "ms_semicolon.csv")
    return paths
