"""atbmw check's two figures of the linear sampled loop, the step overshoot (r -> y) and the rms
of u that white measurement noise causes, their gates (--overshoot, --u-noise-rms, with the
noise std from --noise-std or the spec), and the report's noise table and its note.

The figures are checked against tests/sampled_oracle.py (python-control's closed loop and a
plain numpy loop), on the own actuator of tests/own_actuator.py."""

from __future__ import annotations

import json
import re

import pytest
from typer.testing import CliRunner

import atbmw_tool as at
from atbmw_tool.cli.app import app
from atbmw_tool.errors import DesignError
from atbmw_tool.io.convert import load, save
from atbmw_tool.io.yamlio import read_yaml, write_yaml
from atbmw_tool.options import ReportOptions
from atbmw_tool.synthesis.pid import PidController

from .own_actuator import NOISE_STD, designed, plants, write_plants
from .sampled_oracle import noise_to_u_rms, step_overshoot

runner = CliRunner()


@pytest.fixture(scope="module")
def files(tmp_path_factory, own_actuator_dir):
    """The acceptance PID (designed for noise 0.02 mm, at most 0.3 V rms), a PID designed by
    bandwidth alone (no noise std recorded; 54 % overshoot on the true plant), the plants."""
    d = tmp_path_factory.mktemp("check_noise")
    res, noisy = designed(own_actuator_dir, "pid")
    assert res.exit_code == 0, res.output
    paths = write_plants(d)
    plain = d / "plain.yaml"
    r = runner.invoke(app, ["design", str(paths["nominal"]), "--bandwidth", "15", "--kind", "pid",
                            "-o", str(plain)])
    assert r.exit_code == 0, r.output
    return {"noisy": noisy, "plain": plain, **paths}


def _check(*args):
    return runner.invoke(app, ["check", *map(str, args)])


def _json(*args):
    r = _check(*args, "--json")
    assert r.exit_code in (0, 1), r.output
    return r, json.loads(r.stdout)


def test_the_recorded_noise_std_gives_the_rms_of_u_as_the_oracle(files):
    ctrl, (_, true) = load(files["noisy"]), plants()
    want = noise_to_u_rms(ctrl, true, ctrl.dt, NOISE_STD)
    _, out = _json(files["noisy"], "-p", files["true"])
    assert out["noise"]["noise_std"] == NOISE_STD
    assert out["noise"]["source"] == "recorded in the spec"
    assert out["noise"]["u_noise_rms"] == pytest.approx(want, rel=1e-6)
    assert out["noise"]["gain"] == pytest.approx(want / NOISE_STD, rel=1e-6)
    assert (out["noise"]["input_unit"], out["noise"]["output_unit"]) == ("V", "mm")
    r = _check(files["noisy"], "-p", files["true"])
    assert r.exit_code == 0, r.output
    m = re.search(r"^u noise rms: (\S+) V \(noise std 0\.02 mm, recorded in the spec; (\S+) V per "
                  r"mm, sampled loop n -> u\)$", r.output, re.M)
    assert m, r.output
    assert float(m.group(1)) == pytest.approx(want, rel=1e-3)  # printed to 4 digits
    assert float(m.group(2)) == pytest.approx(want / NOISE_STD, rel=1e-3)
    assert 0.1 < want < 0.3  # designed for at most 0.3 V rms


def test_noise_std_option_overrides_the_spec_and_the_api_agrees(files):
    ctrl, (nominal, _) = load(files["noisy"]), plants()
    want = noise_to_u_rms(ctrl, nominal, ctrl.dt, 0.05)
    _, out = _json(files["noisy"], "-p", files["nominal"], "--noise-std", 0.05)
    assert out["noise"]["source"] == "--noise-std"
    assert out["noise"]["u_noise_rms"] == pytest.approx(want, rel=1e-6)
    res = at.check(files["noisy"], files["nominal"], noise_std=0.05)
    assert res.u_noise_rms == pytest.approx(want, rel=1e-6)
    assert res.noise_source == "--noise-std"
    # objects carry no recorded std: the gain per unit noise only
    obj = at.check(ctrl, nominal)
    assert obj.noise_std is None and obj.u_noise_rms is None
    assert obj.noise_gain == pytest.approx(want / 0.05, rel=1e-6)


def test_without_a_noise_std_the_gain_per_unit_noise_and_the_overshoot_are_printed(files):
    ctrl, (nominal, true) = load(files["plain"]), plants()
    gain = noise_to_u_rms(ctrl, true, ctrl.dt, 1.0)
    overshoot = step_overshoot(ctrl, true, ctrl.dt)
    assert overshoot > 20.0  # a real overshoot to compare, not a zero
    _, out = _json(files["plain"], "-p", files["true"])
    assert out["noise"]["noise_std"] is None and out["noise"]["u_noise_rms"] is None
    assert out["noise"]["source"] is None
    assert out["noise"]["gain"] == pytest.approx(gain, rel=1e-6)
    assert out["overshoot"] == pytest.approx(overshoot, abs=0.05)
    r = _check(files["plain"], "-p", files["true"])
    m = re.search(r"^overshoot: (\S+) % \(linear sampled loop, r -> y\)$", r.output, re.M)
    assert m and float(m.group(1)) == pytest.approx(overshoot, abs=0.05), r.output
    m = re.search(r"^u noise rms per unit noise: (\S+) V per mm \(of noise std", r.output, re.M)
    assert m and float(m.group(1)) == pytest.approx(gain, rel=1e-3), r.output
    # the nominal plant: another loop, another overshoot
    _, out = _json(files["plain"], "-p", files["nominal"])
    assert out["overshoot"] == pytest.approx(step_overshoot(ctrl, nominal, ctrl.dt), abs=0.05)


def test_u_noise_rms_gate_fails_below_the_figure_and_passes_above(files):
    ctrl, (_, true) = load(files["noisy"]), plants()
    rms = noise_to_u_rms(ctrl, true, ctrl.dt, NOISE_STD)
    r = _check(files["noisy"], "-p", files["true"], "--u-noise-rms", round(0.9 * rms, 4))
    assert r.exit_code == 1, r.output
    assert f"check fails: u noise rms {rms:.4g} V (gate <= {round(0.9 * rms, 4):g} V)" in r.output
    assert "FAILS" in r.output
    r = _check(files["noisy"], "-p", files["true"], "--u-noise-rms", 0.3)
    assert r.exit_code == 0, r.output
    assert re.search(r"^u noise rms: .*\(gate <= 0\.3 V\): ok$", r.output, re.M), r.output
    # a larger noise std on the command line makes the same bound fail
    r = _check(files["noisy"], "-p", files["true"], "--u-noise-rms", 0.3, "--noise-std", 0.05)
    assert r.exit_code == 1 and "check fails: u noise rms" in r.output, r.output
    r, out = _json(files["noisy"], "-p", files["true"], "--u-noise-rms", 0.1)
    assert r.exit_code == 1 and not out["success"]
    gate = next(g for g in out["gates"] if g["name"] == "u noise rms")
    assert gate["passed"] is False and gate["requirement"] == "<= 0.1 V"


def test_u_noise_rms_without_any_noise_std_is_a_usage_error(files):
    r = _check(files["plain"], "-p", files["true"], "--u-noise-rms", 0.3)
    assert r.exit_code == 2, r.output
    assert "--noise-std" in r.output and "--u-noise-rms" in r.output
    with pytest.raises(DesignError, match="noise std"):
        at.check(files["plain"], files["true"], u_noise_rms=0.3)
    r = _check(files["plain"], "-p", files["true"], "--u-noise-rms", 3, "--noise-std", 0.02)
    assert r.exit_code == 0, r.output  # 0.02 x 1.22 V per mm


def test_overshoot_gate_names_what_failed(files):
    ctrl, (_, true) = load(files["plain"]), plants()
    overshoot = step_overshoot(ctrl, true, ctrl.dt)
    r = _check(files["plain"], "-p", files["true"], "--overshoot", 10)
    assert r.exit_code == 1, r.output
    m = re.search(r"check fails: overshoot (\S+) % \(gate <= 10 %\) on the sampled loop", r.output)
    assert m and float(m.group(1)) == pytest.approx(overshoot, abs=0.05), r.output
    r = _check(files["plain"], "-p", files["true"], "--overshoot", 60)
    assert r.exit_code == 0, r.output
    assert re.search(r"^overshoot: \S+ % \(linear sampled loop, r -> y\) \(gate <= 60 %\): ok$",
                     r.output, re.M), r.output
    assert _check(files["plain"], "-p", files["true"], "--overshoot", -1).exit_code == 1


def test_the_help_tells_the_linear_overshoot_from_the_recovery_one():
    r = runner.invoke(app, ["check", "--help"], terminal_width=200)
    text = " ".join(r.output.split())
    assert "linear sampled loop's step r -> y (saturated steps: --max-overshoot)" in text
    assert "of the saturated steps (25); the linear loop's is --overshoot" in text


def _pid_spec(path, limits, noise_std):
    """The acceptance PID's gains with ``limits``, and a recorded design noise std."""
    ctrl = PidController(K_P=1.101608, K_I=8.888048, K_D=0.01140123, N=500.0, form="pidf",
                         b=0.3, c=0.0, dt=0.001, u_limits=limits)
    save(ctrl, path)
    spec = read_yaml(path)
    spec["spec"] = {"targets": {"noise_std": noise_std}}
    write_yaml(path, spec)
    return load(path)


def test_report_shows_the_noise_rms_and_notes_it_above_a_tenth_of_the_range(tmp_path):
    from atbmw_tool.reports.build import build_report

    paths = write_plants(tmp_path)
    _, true = plants()
    tight = _pid_spec(tmp_path / "tight.yaml", (-1.0, 1.0), 0.05)
    wide = _pid_spec(tmp_path / "wide.yaml", (-12.0, 12.0), 0.05)
    rms = noise_to_u_rms(tight, true, 0.001, 0.05)
    assert 0.1 * 2.0 < rms < 0.1 * 24.0  # above a tenth of [-1, 1], below one of [-12, 12]
    assert noise_to_u_rms(wide, true, 0.001, 0.05) == pytest.approx(rms, rel=1e-12)
    res = build_report([], tmp_path / "out", controllers=[tmp_path / "tight.yaml",
                                                           tmp_path / "wide.yaml"],
                       plant=paths["true"], options=ReportOptions(jobs=1))
    noted = [n for n in res.notes if "measurement noise" in n]
    assert len(noted) == 1, res.notes
    assert "[-1, 1] V" in noted[0] and f"{rms:.4g} V rms" in noted[0]
    assert f"{100 * rms / 2.0:.3g} %" in noted[0]
    md = res.markdown.read_text()
    assert md.count(f"{rms:.4g} V") >= 2  # both controllers' rows
    assert "0.05 mm (the controller spec)" in md
