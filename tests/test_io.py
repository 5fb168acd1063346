import numpy as np
import pytest

from atbmw_tool import design_uie_lqg, load, save
from atbmw_tool.errors import SpecError
from atbmw_tool.io.convert import load_spec
from atbmw_tool.io.yamlio import dump_yaml, read_yaml

from .conftest import MODEL, PAPER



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
