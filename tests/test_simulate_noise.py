"""`atbmw simulate --noise-std`: the std of u at rest, measured on the log and predicted.

The designs are the own actuator's by targets (0.02 mm of noise, at most 0.3 V rms of u;
tests/own_actuator.py), run on the true plant: a 200 mm step at +-12 V, 0.02 mm of noise
and 0.005 mm of quantization. The references are independent of atbmw's loop algebra: the
std of ``u`` is numpy's over the log's last 1000 samples (1 s at 1 ms), the prediction is
tests/sampled_oracle.py's ``noise_to_u_rms`` (python-control's closed loop, its impulse
response summed in a numpy loop) for white noise of variance ``0.02**2 + 0.005**2 / 12``.

The runs last 10 s, so that every kind is at rest in the last second: the LQG's noise gain
is small (1.6 mV of u), and 5 s after the step its slow closed-loop pole still leaves a
settling tail of 1.8 mV std in u (the line then says "not yet at rest"; tested with 5 s).
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from typer.testing import CliRunner

import atbmw_tool as at
from atbmw_tool.cli.app import app
from atbmw_tool.io.logs import read_log

from .own_actuator import KINDS, designed, plants
from .sampled_oracle import noise_to_u_rms

runner = CliRunner()
NOISE, QUANT, STEP = 0.02, 0.005, 200.0
SIGMA = math.sqrt(NOISE ** 2 + QUANT ** 2 / 12)
REST = 1000  # samples of the last second at dt = 1 ms
LINE = re.compile(r"u std at rest \(last 1 s, r constant\): measured (\S+) V, predicted (\S+) V "
                  r"\(noise 0\.02 mm, quantization 0\.005 mm; linear sampled loop")


@pytest.fixture(scope="module")
def own(tmp_path_factory, own_actuator_dir):
    """The three designs, the true plant and the true plant with 0.25 V of Coulomb friction."""
    d = tmp_path_factory.mktemp("noise")
    paths = {}
    for kind in KINDS:
        r, paths[kind] = designed(own_actuator_dir, kind)
        assert r.exit_code == 0, r.output
    paths["true"] = own_actuator_dir / "true.yaml"
    paths["friction"] = d / "friction.yaml"
    paths["friction"].write_text(paths["true"].read_text()
                                 + "friction: {coulomb: 0.25, smoothing: 0.5}\n")
    return d, paths


def _run(own, kind, plant, name, *, noise=True, duration=10):
    d, p = own
    extra = ("--noise-std", NOISE, "--quantization", QUANT, "--seed", 1) if noise else ()
    r = runner.invoke(app, [str(a) for a in (
        "simulate", p[kind], "--plant", p[plant], "-r", f"step:{STEP:g}:0.5", "--duration", duration,
        "--u-limits", -12, 12, *extra, "-o", d / name)])
    assert r.exit_code == 0, r.output
    return r.output, read_log(d / name)


def _oracle(own, kind):
    ctrl = at.load(own[1][kind])
    return noise_to_u_rms(ctrl, plants()[1], float(ctrl.dt), SIGMA)


@pytest.mark.parametrize("kind", KINDS)
def test_u_std_at_rest_matches_the_sampled_loop(own, kind):
    out, log = _run(own, kind, "true", f"{kind}.parquet")
    _, clean = _run(own, kind, "true", f"{kind}_clean.parquet", noise=False)
    u, u_clean = log.column("u")[-REST:], clean.column("u")[-REST:]
    measured, tail, oracle = float(np.std(u)), float(np.std(u_clean)), _oracle(own, kind)
    why = f"{kind}: measured {measured:.4g} V, oracle {oracle:.4g} V, tail without noise {tail:.3g} V"
    assert measured <= 0.35, why
    assert abs(measured / oracle - 1) <= 0.2, why
    assert abs(np.std(u - u_clean) / oracle - 1) <= 0.2, why  # the noise-caused part
    # the printed figures: numpy's std to 4 significant digits, python-control's to 1e-3
    m = LINE.search(out)
    assert m, out
    assert float(m.group(1)) == float(f"{measured:.4g}"), out
    assert float(m.group(2)) == pytest.approx(oracle, rel=1e-3), out
    assert "not yet at rest" not in out and tail < 0.5 * oracle, out
    block = log.metadata["noise_at_rest"]
    assert block["measured_u_std"] == pytest.approx(measured, rel=1e-12)
    assert block["predicted_u_std"] == pytest.approx(oracle, rel=1e-3)
    assert (block["noise_std"], block["quantization"]) == (NOISE, QUANT)
    # the 200 mm step at +-12 V: within 2 % from 2.5 s after it, overshoot <= 25 %
    t, y, r = log.column("t"), log.column("y"), log.column("r")
    assert np.abs(y - r)[t >= 3.0].max() <= 0.02 * STEP, why
    assert 100 * (y.max() - STEP) / STEP <= 25.0, why


def test_a_settling_tail_is_named_not_hidden(own):
    """5 s after the step the LQG's u still drifts: the line says so."""
    out, _ = _run(own, "lqg", "true", "lqg_5s.parquet", duration=5)
    assert "not yet at rest: settling or hunting" in out, out


def test_u_std_is_not_measured_while_r_changes(own):
    d, p = own
    r = runner.invoke(app, [str(a) for a in (
        "simulate", p["pid"], "--plant", p["true"], "-r", "chirp:1", "--duration", 2,
        "--noise-std", NOISE, "--seed", 1, "-o", d / "chirp.csv")])
    assert r.exit_code == 0, r.output
    oracle = noise_to_u_rms(at.load(p["pid"]), plants()[1], 1e-3, NOISE)
    m = re.search(r"u std at rest: not measured \(r changes in the last 1 s\), predicted (\S+) V "
                  r"\(noise 0\.02 mm, no quantization; linear sampled loop\)", r.output)
    assert m, r.output
    assert float(m.group(1)) == pytest.approx(oracle, rel=1e-3)
    assert read_log(d / "chirp.csv").metadata["noise_at_rest"]["measured_u_std"] is None


def test_without_noise_there_is_no_line(own):
    out, log = _run(own, "pid", "true", "quiet.parquet", noise=False)
    assert "u std at rest" not in out and "noise_at_rest" not in log.metadata


@pytest.mark.parametrize("kind", KINDS)
def test_friction_the_prediction_is_the_linear_loops(own, kind):
    out, log = _run(own, kind, "friction", f"{kind}_friction.parquet")
    m = re.search(r"u std at rest \(last 1 s, r constant\): measured (\S+) V, predicted (\S+) V "
                  r"\(noise 0\.02 mm, quantization 0\.005 mm; linear sampled loop; friction not "
                  r"included: hunting and limit cycles are not predicted", out)
    assert m, out
    assert float(m.group(2)) == pytest.approx(_oracle(own, kind), rel=1e-3), out
    y, u = log.column("y")[-REST:], log.column("u")[-REST:]
    hunting = (f"{kind} with 0.25 V Coulomb friction, last 1 s: y peak-to-peak {np.ptp(y):.3g} mm, "
               f"u peak-to-peak {np.ptp(u):.3g} V, u std {np.std(u):.3g} V "
               f"(printed {m.group(1)} V, predicted {m.group(2)} V)")
    assert float(m.group(1)) == float(f"{np.std(u):.4g}"), hunting
    assert np.ptp(y) <= 1.0 and np.abs(y - STEP).max() <= 0.02 * STEP, hunting
