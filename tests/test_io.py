"""Spec files and logs: round trips, spec errors, YAML safety, kinds; time and column units,
CSV dialects and log formats by extension."""

import numpy as np
import pytest
import scipy.io

from atbmw_tool import design_uie_lqg, load, save
from atbmw_tool.errors import SpecError
from atbmw_tool.io.convert import load_spec
from atbmw_tool.io.logs import read_log, write_log
from atbmw_tool.io.yamlio import dump_yaml, read_yaml

from .conftest import MODEL, PAPER, invoke, ok
from .dc_motor_logs import dc_motor_logs

MODELS = PAPER / "models"
CONFIGS = PAPER / "configs"


def write(tmp_path, text, name="m.yaml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_model_round_trip(tmp_path):
    m = load(write(tmp_path, MODEL))
    assert m.A[1, 1] == -14.75 and m.output.unit == "mm"
    out = save(m, tmp_path / "again.yaml")
    m2 = load(out)
    np.testing.assert_array_equal(m.A, m2.A)
    np.testing.assert_array_equal(m.B, m2.B)


def test_controller_round_trip_is_exact(tmp_path):
    ctrl = design_uie_lqg(load(PAPER / "models" / "B_catI.yaml"),
                          load(PAPER / "configs" / "table_II_B.yaml"))
    p = save(ctrl, tmp_path / "c.yaml")
    back = load(p)
    for k in ("K_x", "K_w", "K_r", "L", "K_d"):
        np.testing.assert_array_equal(getattr(ctrl.gains, k), getattr(back.gains, k))
    np.testing.assert_array_equal(ctrl.checks.closed_loop_poles, back.checks.closed_loop_poles)
    assert back.filter.tau == 0.01
    # deterministic: saving twice gives the same bytes
    p2 = save(back, tmp_path / "c2.yaml")
    assert p.read_bytes() == p2.read_bytes()


@pytest.mark.parametrize("edit,field,match", [
    (("B: [[0.099], [11.36]]", "B: [[0.099], [11.36], [1]]"), "", "B must have 2 rows"),
    (("A: [[0, 1], [0.0006, -14.75]]", "A: [[0, 1], [0.0006]]"), "A", "ragged"),
    (("C: [[1, 0]]", "C: [[1, .nan]]"), "C.0.1", "finite number"),
    (("C: [[1, 0]]", "C: [[1, .inf]]"), "C.0.1", "finite number"),
    (("C: [[1, 0]]", "C: [[1, '0']]"), "C.0.1", "valid number"),
    (("C: [[1, 0]]", "C: [[1, 1e300]]"), "C.0.1", "less than or equal"),
    (("kind: state_space", "kind: state_space\ncolour: red"), "colour", "unknown key"),
    (("schema_version: 1", "schema_version: 2"), "schema_version", "unsupported schema_version 2"),
    (("input: {name: voltage, unit: V}\n", ""), "input", "Field required"),
])
def test_model_spec_errors_name_field(tmp_path, edit, field, match):
    p = write(tmp_path, MODEL.replace(*edit))
    with pytest.raises(SpecError, match=match) as info:
        load(p)
    assert info.value.source == str(p)
    if field:
        assert info.value.field == field
    assert "\n" not in info.value.one_line()


def test_yaml_safety(tmp_path):
    bomb = "a: &a [x, x]\nb: &b [*a, *a]\nc: [*b, *b]\n"
    with pytest.raises(SpecError, match="aliases are not allowed"):
        read_yaml(write(tmp_path, bomb))
    evil = "kind: !!python/object/apply:os.system ['echo hi']\n"
    with pytest.raises(SpecError, match="tag not allowed"):
        read_yaml(write(tmp_path, evil))
    with pytest.raises(SpecError, match="not valid YAML"):
        read_yaml(write(tmp_path, "a: [1, 2\n"))
    with pytest.raises(SpecError, match="empty"):
        read_yaml(write(tmp_path, ""))
    with pytest.raises(SpecError, match="mapping"):
        read_yaml(write(tmp_path, "- 1\n- 2\n"))
    with pytest.raises(SpecError, match="file not found"):
        read_yaml(tmp_path / "nope.yaml")
    p = tmp_path / "bin.yaml"
    p.write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(SpecError, match="not a text file"):
        read_yaml(p)


def test_kind_dispatch(tmp_path):
    with pytest.raises(SpecError, match="unknown kind 'banana'"):
        load(write(tmp_path, "kind: banana\n"))
    with pytest.raises(SpecError, match="missing 'kind'"):
        load(write(tmp_path, "schema_version: 1\n"))
    with pytest.raises(SpecError, match="expected 'state_space'"):
        load(PAPER / "configs" / "table_II_B.yaml", expect=("state_space",))
    kind, spec = load_spec(PAPER / "configs" / "table_II_B.yaml")
    assert kind == "design_config" and spec.uie.qd == 2e8


def test_design_config_forms(tmp_path):
    base = "schema_version: 1\nkind: design_config\n"
    cfg = load(write(tmp_path, base + "uie: {qd: [[1e9, 0], [0, 1e9]], filter: {tau: 0.02}}\n"))
    assert cfg.uie.make_filter(1.0).tau == 0.02
    with pytest.raises(SpecError, match="greater than 0") as info:
        load(write(tmp_path, base + "uie: {tau: 0}\n"))
    assert info.value.field == "uie.tau"
    with pytest.raises(SpecError, match="either uie.tau or uie.filter"):
        load(write(tmp_path, base + "uie: {tau: 0.01, filter: {tau: 0.02}}\n"))
    with pytest.raises(SpecError, match="give tau, or all of"):
        load(write(tmp_path, base + "uie: {filter: {A_f: [[-1]]}}\n"))
    with pytest.raises(SpecError, match="kalman.qn: .*qn is ragged: row 1 has 1 entries") as info:
        load(write(tmp_path, base + "kalman: {qn: [[1, 0], [0]]}\n"))


@pytest.mark.parametrize("weights, uie, lqi", [
    ("lqi: {q: [350.0, 0.0, 0.0009]}\nkalman: {qn: [5e4, 5e4]}\nuie: {qd: 2e8, tau: 0.01}",
     ["rd", "projection", "qd", "tau"], ["q", "r"]),
    ("lqi: {output_weight: 2.0}\nuie: {qd_ratio: 5.0, filter: {A_f: [[-50.0]], B_f: [[50.0]], "
     "C_f: [[1.0]]}}", ["rd", "projection", "qd_ratio", "filter"], ["r", "output_weight",
                                                                     "integral_ratio"]),
    ("uie: {projection: pinv}", ["rd", "projection", "qd_ratio", "tau_ratio"],
     ["r", "output_weight", "integral_ratio"]),
])
def test_design_config_writes_what_it_read(tmp_path, weights, uie, lqi):
    """The weights a controller spec records read back to the same config; a knob is written
    only where no explicit weight overrides it, and the projection as resolved."""
    cfg = load(write(tmp_path, f"schema_version: 1\nkind: design_config\n{weights}\n"))
    ctrl = design_uie_lqg(load(MODELS / "B_catI.yaml"), cfg)
    block = read_yaml(save(ctrl, tmp_path / "c.yaml"))["config"]
    assert list(block["uie"]) == uie and list(block["lqi"]) == lqi
    back = load(tmp_path / "c.yaml").config
    assert back.lqi.output_weight == cfg.lqi.output_weight and back.uie.tau == cfg.uie.tau
    assert repr(back.uie.filter) == repr(cfg.uie.filter)
    assert back.uie.resolved_projection == cfg.uie.resolved_projection
    assert save(load(tmp_path / "c.yaml"), tmp_path / "again.yaml").read_bytes() == \
        (tmp_path / "c.yaml").read_bytes()


def test_dump_is_deterministic_and_exact():
    data = {"x": 0.1 + 0.2, "y": [1e-5, 3.16e10], "m": np.eye(2)}
    text = dump_yaml(data)
    assert text == dump_yaml(data)
    import yaml

    back = yaml.safe_load(text)
    assert back["x"] == 0.1 + 0.2 and back["y"] == [1e-5, 3.16e10]


def test_an_alias_is_refused_naming_its_own_line(tmp_path):
    """libyaml shares the anchor's node: the message still names the alias's line."""
    from atbmw_tool.io.yamlio import read_yaml

    for text, line in (("a: &x 1\nb: *x\n", 2), ("base: &b {k: 1}\nother:\n  <<: *b\n", 3),
                       ("a: &x\n  - *x\n", 2)):
        p = tmp_path / "a.yaml"
        p.write_text(text)
        with pytest.raises(SpecError, match=rf"aliases are not allowed \(line {line}\)"):
            read_yaml(p)


# ----------------------------------------------------------------- time units, column units, CSV

@pytest.fixture(scope="module")
def dc_motor(tmp_path_factory):
    return dc_motor_logs(tmp_path_factory.mktemp("dc"))


def _model_numbers(path):
    m = load(path)
    return m.A, m.B, m.C, m.D


def test_time_in_ms_gives_the_same_model_as_seconds(dc_motor, tmp_path):
    """A `t [ms]` log: converted to seconds, recorded, and the model is identical."""
    ok("identify", dc_motor["s"], "-q", "-o", tmp_path / "s.yaml")
    r = ok("identify", dc_motor["ms"], "-q", "-o", tmp_path / "ms.yaml")
    assert "records no unit" not in r.output
    for a, b in zip(_model_numbers(tmp_path / "s.yaml"), _model_numbers(tmp_path / "ms.yaml")):
        np.testing.assert_array_equal(a, b)  # bit for bit: k / 1000 is what '0.001 k' reads as
    _, spec = load_spec(tmp_path / "ms.yaml")
    assert spec.identification["sample_time"] == pytest.approx(1e-3, rel=1e-12)
    assert spec.identification["estimation_log"]["time_unit"] == "ms"
    assert spec.provenance.conversions == [f"{dc_motor['ms']}: column 't' converted from ms to s "
                                           "(divided by 1000)"]
    _, s_spec = load_spec(tmp_path / "s.yaml")
    assert s_spec.provenance.conversions == []
    # a21 = 0 within its std for an integrating actuator, a22 ~ -1/0.02 s - lag: not -0.05
    m = load(tmp_path / "ms.yaml")
    assert -60 < m.A[1, 1] < -40


def test_semicolon_csv_with_decimal_comma(dc_motor, tmp_path):
    ok("identify", dc_motor["s"], "-q", "-o", tmp_path / "s.yaml")
    ok("identify", dc_motor["ms_semicolon"], "--decimal", ",", "-q", "-o", tmp_path / "sc.yaml")
    for a, b in zip(_model_numbers(tmp_path / "s.yaml"), _model_numbers(tmp_path / "sc.yaml")):
        np.testing.assert_array_equal(a, b)


def test_time_unit_flag_and_parquet_metadata(dc_motor, tmp_path):
    """`--time-unit ms` on a unitless log, and 'ms' in the Parquet metadata, both convert."""
    log = read_log(dc_motor["est"])
    t_ms = np.arange(log.n_rows, dtype=float)
    write_log(tmp_path / "nounit.parquet", {"t": t_ms, "u": log.column("u"), "y": log.column("y")},
              units={"u": "V", "y": "mm"})
    write_log(tmp_path / "meta.parquet", {"t": t_ms, "u": log.column("u"), "y": log.column("y")},
              units={"t": "ms", "u": "V", "y": "mm"})
    ok("identify", dc_motor["est"], "-q", "-o", tmp_path / "s.yaml")
    ok("identify", tmp_path / "nounit.parquet", "--time-unit", "ms", "-q", "-o", tmp_path / "f.yaml")
    ok("identify", tmp_path / "meta.parquet", "-q", "-o", tmp_path / "m.yaml")
    ref = _model_numbers(tmp_path / "s.yaml")
    for other in ("f.yaml", "m.yaml"):
        for a, b in zip(ref, _model_numbers(tmp_path / other)):
            np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-12)


def test_unitless_time_with_a_large_step_warns(dc_motor, tmp_path):
    log = read_log(dc_motor["est"])
    p = tmp_path / "ms_nounit.parquet"
    write_log(p, {"t": np.arange(log.n_rows, dtype=float), "u": log.column("u"),
                  "y": log.column("y")}, units={"u": "V", "y": "mm"})
    r = invoke("identify", p, "-q", "-o", tmp_path / "m.yaml")
    lines = [x for x in r.output.splitlines() if "records no unit" in x]
    assert len(lines) == 1 and lines[0].startswith("warning: "), r.output
    assert "steps by 1; read as seconds" in lines[0] and "--time-unit ms" in lines[0]


def test_column_units_in_names_for_every_format(tmp_path):
    """`u [V]`/`y [mm]` columns mean u and y with units in Parquet, CSV and .mat alike."""
    t = np.arange(5) * 1e-3
    cols = {"t [s]": t, "u [V]": np.ones(5), "y [mm]": np.arange(5.0)}
    write_log(tmp_path / "a.parquet", cols)
    (tmp_path / "a.csv").write_text("t [s]\tu [V]\ty [mm]\n" + "".join(
        f"{float(a)!r}\t1.0\t{float(b)!r}\n" for a, b in zip(t, range(5))))
    scipy.io.savemat(tmp_path / "a.mat", {k: v[:, None] for k, v in cols.items()})
    for name in ("a.parquet", "a.csv", "a.mat"):
        log = read_log(tmp_path / name)
        assert log.units == {"t": "s", "u": "V", "y": "mm"}, name
        np.testing.assert_array_equal(log.column("y"), np.arange(5.0))
        np.testing.assert_array_equal(log.column("y [mm]"), np.arange(5.0))
    # The name's unit agrees with the metadata's: accepted.
    write_log(tmp_path / "b.parquet", cols, units={"y [mm]": "mm"})
    assert read_log(tmp_path / "b.parquet").unit("y") == "mm"


# ----------------------------------------------------------------- formats by extension

def test_csv_simulation_log_round_trips_and_feeds_nrte_and_report(designs, tmp_path):
    ctrl = designs / "uie.yaml"
    for plant, name in (("B_catI", "g1"), ("B_catII", "g2")):
        for ext in ("csv", "parquet"):
            ok("simulate", ctrl, "-p", MODELS / f"{plant}.yaml", "-r", "step", "--duration", "1",
               "--u-limits", "-10", "10", "-o", tmp_path / f"{name}.{ext}")
    text = (tmp_path / "g1.csv").read_text()
    assert not text.startswith("PAR1") and "\nt [s],r [mm],y [mm]," in text
    assert '# atbmw kind: "simulation"' in text
    a, b = read_log(tmp_path / "g1.csv"), read_log(tmp_path / "g1.parquet")
    assert a.units == b.units and set(a.columns) == set(b.columns)
    for k in b.columns:
        np.testing.assert_array_equal(a.columns[k], b.columns[k])  # bit for bit
    meta_b = {k: v for k, v in b.metadata.items() if k != "units"}
    assert a.metadata == meta_b
    r_csv = ok("nrte", tmp_path / "g1.csv", tmp_path / "g2.csv").output
    r_pq = ok("nrte", tmp_path / "g1.parquet", tmp_path / "g2.parquet").output
    assert r_csv == r_pq
    rep = ok("report", tmp_path / "g1.csv", tmp_path / "g2.csv", "-o", tmp_path / "rep").output
    assert "figures" in rep
    md = (tmp_path / "rep" / "report.md").read_text()
    # paired by the metadata of the CSV comment block: one NRTE row, Group 1 on Cat I
    assert md.count("| uie | step | B Cat I | B Cat II |") == 1
