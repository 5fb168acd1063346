"""CLI: tune-pid and design --kind pid (the margins command is in test_margins.py)."""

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
