"""The own actuator of the design-target trials, and its designs by targets through the CLI.

Nominal 40/(s (0.02 s + 1)) mm/V as a ``state_space`` spec; the true plant adds a 3 ms
delay (Pade, order 2) and a 150 rad/s drive pole (python-control builds both). The designs
are the acceptance command of the noise and overshoot targets: bandwidth 15 rad/s, PM 45
deg, robust to the true plant, 0.02 mm of measurement noise with at most 0.3 V rms of u,
10 % overshoot, +-12 V and the recovery of 200 mm steps.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from typer.testing import CliRunner

KINDS = ("uie-lqg", "lqg", "pid")
NOISE_STD = 0.02
U_NOISE_RMS = 0.3
OVERSHOOT = 10.0
DESIGN_ARGS = ("--bandwidth", 15, "--phase-margin", 45, "--noise-std", NOISE_STD,
               "--overshoot", OVERSHOOT, "--u-limits", -12, 12, "--max-step", 200)


def plants():
    """``(nominal, true)`` as ``StateSpaceModel`` objects, V -> mm."""
    import control

    from atbmw_tool.models import Signal, StateSpaceModel

    nominal = control.ss([[0.0, 1.0], [0.0, -50.0]], [[0.0], [2000.0]], [[1.0, 0.0]], [[0.0]])
    num, den = control.pade(0.003, 2)
    true = control.series(control.ss(control.tf(num, den)), control.ss(-150.0, 150.0, 1.0, 0.0),
                          nominal)  # u -> delay -> drive lag -> lead screw
    V, MM = Signal("voltage", "V"), Signal("position", "mm")
    return tuple(StateSpaceModel(A=s.A, B=s.B, C=s.C, input=V, output=MM)
                 for s in (nominal, true))


def write_plants(directory: Path) -> dict:
    """The two plant specs in ``directory``: name -> path."""
    from atbmw_tool.io.convert import save

    paths = {"nominal": directory / "nominal.yaml", "true": directory / "true.yaml"}
    for model, path in zip(plants(), paths.values()):
        save(model, path)
    return paths


def design(directory: Path, kind: str, *extra, u_noise_rms: float = U_NOISE_RMS):
    """Run the acceptance design command; returns ``(result, output path)``."""
    from atbmw_tool.cli.app import app

    paths = write_plants(directory)
    out = directory / f"{kind}{'_' + str(u_noise_rms) if u_noise_rms != U_NOISE_RMS else ''}.yaml"
    args = ["design", paths["nominal"], *DESIGN_ARGS, "--u-noise-rms", u_noise_rms,
            "--robust-to", paths["true"], "--kind", kind, "-o", out, *extra]
    return CliRunner().invoke(app, [str(a) for a in args]), out


@dataclass(frozen=True)
class Designed:
    """What a design command printed and returned (a cached result reads the same)."""

    exit_code: int
    output: str


def designed(root: Path, kind: str, *, u_noise_rms: float = U_NOISE_RMS):
    """:func:`design` once per test run: the first test process to ask designs into ``root``
    (shared by the run's workers, under a lock), the others read its spec and output.
    Returns ``(Designed, output path)``; the directory also holds the plant specs."""
    import fcntl
    import json

    root.mkdir(parents=True, exist_ok=True)
    with open(root / ".lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        stem = f"{kind}{'_' + str(u_noise_rms) if u_noise_rms != U_NOISE_RMS else ''}"
        record = root / f"{stem}.result.json"
        if not record.exists():
            r, _ = design(root, kind, u_noise_rms=u_noise_rms)
            record.write_text(json.dumps({"exit_code": r.exit_code, "output": r.output}))
        return Designed(**json.loads(record.read_text())), root / f"{stem}.yaml"
