"""Units are checked, never guessed: the known set, the did-you-mean refusal through the CLI,
the warning on an implausible sample time, and ``at.identify`` refusing to run without units."""

from __future__ import annotations

import os
import re
import warnings

import numpy as np
import pytest
from typer.testing import CliRunner

import atbmw_tool as at
from atbmw_tool.cli.app import app
from atbmw_tool.errors import AtbmwWarning, DataError
from atbmw_tool.io.logs import Log, read_log, write_log
from atbmw_tool.io.units import UNITS, check_unit
from atbmw_tool.models import Signal
from atbmw_tool.workflows.identify import LogSelection, read_record

runner = CliRunner()

#: The units the tool must know, written out here rather than imported from the module.
EXPECTED = {
    "time": ["s", "ms", "us", "\u00b5s", "ns", "min"],
    "voltage": ["V", "mV", "kV"],
    "length": ["m", "mm", "um", "\u00b5m", "cm", "in", "ft"],
    "angle": ["rad", "deg", "mrad"],
    "force": ["N", "kN", "mN", "lbf"],
    "torque": ["N*m", "N\u00b7m", "Nm"],
    "current": ["A", "mA"],
    "pressure": ["Pa", "kPa", "bar", "psi"],
    "speed": ["mm/s", "m/s", "rad/s", "deg/s"],
    "dimensionless": ["1", "-", "%", "counts"],
}
ALL_EXPECTED = [u for units in EXPECTED.values() for u in units]

T = np.arange(2000) * 1e-3          # 2 s at 1 kHz, in seconds
U = np.sign(np.sin(7 * T))
Y = np.cumsum(U) * 1e-3


def invoke(*args):
    return runner.invoke(app, [str(a) for a in args])


def _csv(path, header: str, t=T) -> str:
    path.write_text(header + "\n" + "".join(f"{a!r},{b!r},{c!r}\n" for a, b, c in
                                            zip(t.tolist(), U.tolist(), Y.tolist())))
    return path


def _snapshot(d) -> dict:
    return {p: (os.stat(os.path.join(d, p)).st_size, os.stat(os.path.join(d, p)).st_mtime_ns)
            for p in os.listdir(d)}


def _refused(tmp_path, *args) -> str:
    """Run ``atbmw identify ARGS -o out.yaml``: exit 1, one line, nothing written; the line."""
    before = _snapshot(tmp_path)
    r = invoke("identify", *args, "-o", tmp_path / "out.yaml")
    assert r.exit_code == 1, r.output
    lines = r.output.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in r.output, r.output
    assert _snapshot(tmp_path) == before  # no model, no temporary file
    return lines[0]


# ----------------------------------------------------------------- the known set

@pytest.mark.parametrize("unit", ALL_EXPECTED)
def test_every_unit_of_the_set_is_accepted(unit, tmp_path):
    assert check_unit(unit, source="f.csv", field="y") == unit
    assert unit in UNITS
    # ... and as a log's column unit and an option's unit, where identify checks them
    log = read_log(_csv(tmp_path / "log.csv", f"t [s],u [V],y [{unit}]"))
    assert log.unit("y") == unit
    log.check_units({"--output-unit": ("y", None), "--input-unit": ("u", unit)})


@pytest.mark.parametrize("unit, suggestion", [("mmm", "'mm'"), ("v", "'V'"), ("MM", "'mm'"),
                                              ("kpa", "'kPa'"), ("degs", "'deg'"), ("sec", "'s'"),
                                              ("Volts", "'V'")])
def test_a_typo_is_refused_with_the_closest_known_unit(unit, suggestion):
    with pytest.raises(DataError) as exc:
        check_unit(unit, source="flap.csv", field="y")
    text = exc.value.one_line()
    assert text.startswith(f"flap.csv: y: unknown unit '{unit}' (did you mean ")
    assert suggestion in text.split("did you mean", 1)[1]
    assert "\n" not in text


def test_a_unit_far_from_every_known_one_gets_no_suggestion():
    with pytest.raises(DataError, match=r"unknown unit 'furlong' \(see .*UNITS"):
        check_unit("furlong", field="y")


# ----------------------------------------------------------------- through the CLI

def test_did_you_mean_refusal_of_a_log_header(tmp_path):
    flap = _csv(tmp_path / "flap.csv", "t [s],u [V],y [mmm]")
    line = _refused(tmp_path, flap)
    assert line == f"error: {flap}: y: unknown unit 'mmm' (did you mean 'mm'?)"


def test_input_unit_flag_refused(tmp_path):
    flap = _csv(tmp_path / "flap.csv", "t [s],u,y [mm]")
    line = _refused(tmp_path, flap, "--input-unit", "mmm")
    assert line == f"error: {flap}: --input-unit: unknown unit 'mmm' (did you mean 'mm'?)"


def test_output_unit_flag_refused_even_when_the_log_records_a_unit(tmp_path):
    flap = _csv(tmp_path / "flap.csv", "t [s],u [V],y [mm]")
    line = _refused(tmp_path, flap, "--output-unit", "mn")
    assert line.startswith(f"error: {flap}: --output-unit: unknown unit 'mn' (did you mean 'mN'")


def test_time_unit_flag_and_header_refused(tmp_path):
    flap = _csv(tmp_path / "flap.csv", "t,u [V],y [mm]")
    line = _refused(tmp_path, flap, "--time-unit", "mss")
    assert line.startswith(f"error: {flap}: --time-unit: unknown time unit 'mss' (did you mean 'ms'?")
    flap = _csv(tmp_path / "flap.csv", "t [mm],u [V],y [mm]")
    line = _refused(tmp_path, flap)
    assert line.startswith(f"error: {flap}: t: 'mm' is a length unit, not a time unit")


# ----------------------------------------------------------------- implausible sample times

def _record_warnings(path, **sel):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        t, *_ = read_record(path, LogSelection(**sel), warn_units=False)
    return t, [str(w.message) for w in caught if issubclass(w.category, AtbmwWarning)]


def test_ms_header_on_seconds_data_warns(tmp_path):
    flap = _csv(tmp_path / "flap.csv", "t [ms],u [V],y [mm]")   # the values are seconds
    t, msgs = _record_warnings(flap)
    assert np.diff(t)[0] == pytest.approx(1e-6, rel=1e-9)     # 1e-3 "ms" = 1 us
    rate = [m for m in msgs if "implausible" in m]
    assert len(rate) == 1 and "\n" not in rate[0], msgs
    assert rate[0].startswith(f"{flap}: time column t [ms]: dt = 1e-06 s over 0.002 s")
    assert "'t [ms]' on data in seconds?" in rate[0]


@pytest.mark.parametrize("header, t, sel", [
    ("t [s]", T, {}),                                   # seconds, labelled so
    ("t [ms]", np.arange(2000.0), {}),                  # true milliseconds
    ("t", np.arange(2000.0), {"time_unit": "ms"}),      # the same, unit from --time-unit
])
def test_plausible_records_do_not_warn(tmp_path, header, t, sel):
    flap = _csv(tmp_path / "flap.csv", f"{header},u [V],y [mm]", t=t)
    t_s, msgs = _record_warnings(flap, **sel)
    np.testing.assert_allclose(t_s, np.arange(2000) / 1000.0, rtol=0, atol=1e-15)
    assert not [m for m in msgs if "implausible" in m], msgs


def test_a_record_shorter_than_a_tenth_of_a_second_warns(tmp_path):
    t = np.arange(100) * 5e-4                         # 100 samples over 49.5 ms
    log = Log({"t": t, "u": U[:100]}, units={"t": "s"}, source="short.csv")
    with pytest.warns(AtbmwWarning, match=r"short\.csv: time column t \[s\]: dt = 0\.0005 s over "
                                          r"0\.0495 s.*log longer"):
        log.check_sampling(log.time_seconds("t")[0], "t", "s")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        log.check_sampling(T, "t", "s")        # 2 s at 1 kHz: plausible
        log.check_sampling(t[:99], "t", "s")   # too few samples to suspect the unit
        log.time_seconds("t")            # converting alone never warns


def test_a_refused_record_prints_its_error_alone(tmp_path):
    """A t [ms] header on seconds data with a dropout in y: the error, not also the warning."""
    flap = tmp_path / "flap.csv"
    flap.write_text("t [ms],u [V],y [mm]\n" + "".join(
        f"{a!r},{b!r},{'nan' if k == 7 else repr(c)}\n"
        for k, (a, b, c) in enumerate(zip(T.tolist(), U.tolist(), Y.tolist()))))
    line = _refused(tmp_path, flap)
    assert line.startswith(f"error: {flap}: y: column 'y' has NaN or Inf (first at row 7)")


def test_minutes_convert_exactly(tmp_path):
    log = Log({"t": np.arange(4.0)}, units={"t": "min"})
    t, conversion = log.time_seconds("t")
    assert t.tolist() == [0.0, 60.0, 120.0, 180.0] and conversion["unit"] == "min"


# ----------------------------------------------------------------- the API refuses to guess

def _api_record():
    return T[:1000], U[:1000], Y[:1000]


@pytest.mark.parametrize("fn", [at.identify, at.identify_friction])
def test_identify_without_units_refuses(fn):
    t, u, y = _api_record()
    name = fn.__name__
    with pytest.raises(DataError) as exc:
        fn(t, u, y)
    text = exc.value.one_line()
    assert "\n" not in text
    assert text.startswith(f"at.{name}: input_unit: missing")
    with pytest.raises(DataError, match=rf"^at\.{name}: output_unit: missing"):
        fn(t, u, y, input_unit="V")
    with pytest.raises(DataError, match=r"output_unit: unknown unit 'mmm' \(did you mean 'mm'\?\)"):
        fn(t, u, y, input_unit="V", output_unit="mmm")
    with pytest.raises(DataError, match=r"input_unit: .*says unit 'V', input_unit= says 'mV'"):
        fn(t, u, y, input=Signal("vir", "V"), input_unit="mV", output_unit="mm")
    with pytest.raises(DataError, match=r"input_unit: unknown unit 'volt'"):
        fn(t, u, y, input=Signal("vir", "volt"), output_unit="mm")


def test_identify_with_units_puts_them_on_the_model():
    t, u, y = _api_record()
    res = at.identify(t, u, y, input_unit="V", output_unit="mm", n_starts=1, max_nfev=3)
    assert res.model.input == Signal("u", "V") and res.model.output == Signal("y", "mm")
    res = at.identify(t, u, y, input=Signal("vir", "V"), output=Signal("qm", "m"),
                      n_starts=1, max_nfev=3)
    assert (res.model.input.name, res.model.output.unit) == ("vir", "m")


def test_identify_file_checks_the_selection_units(tmp_path):
    log = tmp_path / "log.parquet"
    write_log(log, {"t": T, "u": U, "y": Y}, units={"t": "s"})
    with pytest.raises(DataError, match=re.escape(f"{log}: --output-unit: unknown unit 'mmm'")):
        at.identify_file(log, tmp_path / "m.yaml", at.LogSelection(input_unit="V", output_unit="mmm"))
    assert not (tmp_path / "m.yaml").exists()
