"""CLI: tune-pid, design --kind pid, margins (with the Bode plot)."""

import pytest
from typer.testing import CliRunner

from atbmw_tool import load
from atbmw_tool.cli.app import app

from .conftest import PAPER

runner = CliRunner()


def invoke(*args):
    return runner.invoke(app, [str(a) for a in args])


def test_tune_pid_writes_spec_with_margins(tmp_path):
    out = tmp_path / "pid.yaml"
    r = invoke("tune-pid", PAPER / "models" / "M_catI.yaml", "-o", out)
    assert r.exit_code == 0, r.output
    pid = load(out)
    assert pid.kind == "pid" and pid.form == "pidf"
    text = out.read_text()
    assert "phase_margin: 60.0" in text or "phase_margin: 59.99" in text
    assert "nominal_model:" in text and "sha256" in text
    # the same through `design --kind pid`
    out2 = tmp_path / "pid2.yaml"
    assert invoke("design", PAPER / "models" / "M_catI.yaml", "--kind", "pid", "-o", out2).exit_code == 0
    assert load(out2).K_P == pytest.approx(pid.K_P, rel=1e-12)


def test_tune_pid_pi_at_given_wc(tmp_path):
    out = tmp_path / "pi.yaml"
    r = invoke("tune-pid", PAPER / "models" / "B_catI.yaml", "--form", "pi", "--wc", "5", "-o", out)
    assert r.exit_code == 0, r.output
    assert "at 5 rad/s" in r.output
    assert load(out).K_D == 0


@pytest.mark.parametrize("args,match", [
    (["--phase-margin", "0"], "phase_margin"),
    (["--phase-margin", "90"], "phase_margin"),
    (["--phase-margin", "-5"], "phase_margin"),
    (["--wc", "-1"], "wc must be positive"),
])
def test_tune_pid_bad_input(tmp_path, args, match):
    out = tmp_path / "pid.yaml"
    r = invoke("tune-pid", PAPER / "models" / "B_catI.yaml", *args, "-o", out)
    assert r.exit_code == 1 and match in r.output and r.output.startswith("error: ")
    assert not out.exists()


def test_tune_pid_no_io_path(tmp_path):
    m = tmp_path / "m.yaml"
    m.write_text((PAPER / "models" / "B_catI.yaml").read_text()
                 .replace("B: [[0.099], [11.36]]", "B: [[0.0], [0.0]]"))
    r = invoke("tune-pid", m, "-o", tmp_path / "pid.yaml")
    assert r.exit_code == 1 and "error:" in r.output
    assert not (tmp_path / "pid.yaml").exists()


def test_margins_on_paper_pid_and_uie(tmp_path):
    pid = tmp_path / "pid.yaml"
    pid.write_text("schema_version: 1\nkind: pid\ngains: {K_P: 10.57, K_I: 0.80, K_D: 0.26, N: 18.43}\n")
    png = tmp_path / "bode.png"
    r = invoke("margins", pid, "--plant", PAPER / "models" / "B_catI.yaml", "--plot", png)
    assert r.exit_code == 0, r.output
    pm = float(r.output.split("phase margin:")[1].split("deg")[0])
    assert 69.0 <= pm <= 73.0  # design-weights.md: the printed gains give 69-73 deg
    assert png.stat().st_size > 10_000 and png.read_bytes()[:4] == b"\x89PNG"
    ctrl = tmp_path / "c.yaml"
    invoke("design", PAPER / "models" / "B_catI.yaml", "--config", PAPER / "configs" / "table_II_B.yaml", "-o", ctrl)
    r = invoke("margins", ctrl, "--plant", PAPER / "models" / "B_catII.yaml")
    assert r.exit_code == 0 and "stable:        yes" in r.output
