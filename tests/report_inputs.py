"""Inputs for report tests: a small wind-tunnel directory and a small sweep, made by the CLI.

The wind-tunnel directory has the layout of ``atbmw paper --stage wind-tunnel``'s output
(``table_VII.csv``, ``table_VIII.csv``, ``runs/wind_tunnel_case2_B_test_<X>_group_<g>.parquet``)
with short Case 2 runs simulated by ``atbmw simulate --scenario wind-tunnel``; its tables
hold made-up numbers in the paper stage's columns (the report only reads them).
"""

from __future__ import annotations

from pathlib import Path

from typer.testing import CliRunner

from atbmw_tool.cli.app import app

from .conftest import PAPER

runner = CliRunner()
ACTS = ("B", "L", "M", "N", "O")


def _invoke(*args):
    r = runner.invoke(app, [str(a) for a in args])
    assert r.exit_code == 0, r.output
    return r


def wind_tunnel_dir(dest: Path, uie: Path, pid: Path, *, duration: float = 3.0) -> Path:
    """Tables VII and VIII and six Case 2 runs (Tests A and B: ``uie``, Test C: ``pid``)."""
    runs = dest / "runs"
    runs.mkdir(parents=True, exist_ok=True)
    for test, ctrl in (("A", uie), ("B", uie), ("C", pid)):
        for group, wind in ((1, "--no-wind"), (2, "--wind")):
            _invoke("simulate", ctrl, "--plant", PAPER / "models" / "B_catII.yaml", "-r", "case2",
                    "--actuator", "B", "--scenario", "wind-tunnel", wind, "--duration", duration,
                    "-o", runs / f"wind_tunnel_case2_B_test_{test}_group_{group}.parquet")
    head = (["test"] + [f"{a} [%]" for a in ACTS] + [f"{a} printed [%]" for a in ACTS]
            + [f"{a} RMS error [mm]" for a in ACTS])
    tests = ("Test A: UIE-LQG (Table II, actuator dynamics)", "Test B: UIE-LQG (Table V, wing dynamics)",
             "Test C: PID (Table VI, printed gains)")
    for name, scale in (("table_VII", 1.0), ("table_VIII", 10.0)):
        lines = [",".join(head)]
        for k, test in enumerate(tests):
            vals = [f"{scale * (k + 1) * (i + 2):g}" for i in range(5)]
            lines.append(",".join([f'"{test}"'] + vals + vals + ["0.03"] * 5))
        (dest / f"{name}.csv").write_text("\n".join(lines) + "\n")
        (dest / f"{name}.md").write_text(f"# {name}\n\n- Gate: made up for a test.\n")
    return dest


def small_sweep(dest: Path, controller: Path, *, n: int = 12) -> Path:
    """A sweep of ``n`` perturbed B Category I plants (one local worker)."""
    from atbmw_tool.options import SweepOptions
    from atbmw_tool.workflows.sweep import sweep_file

    sweep_file(controller, PAPER / "models" / "B_catI.yaml", dest, SweepOptions(
        seed=3, workers=1, chunk=n, margins=True, reference="step", duration=1.0, n=n,
        perturb=("a22=±20%", "b2=±20%"), specs=("nrte<=6",)))
    return dest
