"""The option grammars: what each reads, and the one error style of what it refuses."""

from __future__ import annotations

import pytest

from atbmw_tool.errors import DataError
from atbmw_tool.io import option_text as ot
from atbmw_tool.models import StateSpaceModel

B = StateSpaceModel([[0, 1], [0.0006, -14.75]], [[0.099], [11.36]], [[1, 0]])


def test_each_grammar_reads_its_values():
    assert ot.parse_fix(["b1=0", " a21 = -2e-3 "]) == {"b1": 0.0, "a21": -0.002}
    assert ot.parse_labels(["B.yaml= UIE-LQG (ours) "]) == {"B.yaml": "UIE-LQG (ours)"}
    assert ot.parse_range(" 1e-3 : 5e-3 ", "--delay") == (0.001, 0.005)
    assert ot.parse_perturbation(" a22 = +-20 % ", B) == ot.parse_perturbation("a22=±20%", B)
    assert ot.parse_perturbation("A[2,1]=+/-10%", B).percent == 10.0
    spec = ot.parse_spec("phase_margin > 30")
    assert (spec.metric, spec.op, spec.bound) == ("phase_margin", ">", 30.0)
    loop = ot.parse_loop("pd:kp=160.18, kv=243.45, u_limits=-10:10", 2e-3)
    assert (loop.kp, loop.kv, loop.u_limits, loop.dt) == (160.18, 243.45, (-10.0, 10.0), 2e-3)
    assert ot.parse_loop("pd:kp=1,kv=2", 1e-3).u_limits is None
    assert ot.parse_friction_terms("viscous, coulomb,stribeck=0.5") == (
        ("viscous", "coulomb", "stribeck"), 0.5)
    assert ot.parse_physical("gtau = 35.15") == 35.15


BAD = [
    (lambda: ot.parse_fix(["b1"]), "--fix", "b1", "NAME=VALUE"),
    (lambda: ot.parse_fix(["b1=x"]), "--fix", "b1=x", "NAME=VALUE with VALUE a number"),
    (lambda: ot.parse_labels(["B.yaml="]), "--label", "B.yaml=", "KEY=TEXT"),
    (lambda: ot.parse_range("0.005", "--extra-lag"), "--extra-lag", "0.005", "MIN:MAX in seconds"),
    (lambda: ot.parse_range("0.005:0.001", "--delay"), "--delay", "0.005:0.001",
     "MIN:MAX with 0 < MIN <= MAX (seconds)"),
    (lambda: ot.parse_range("0:inf", "--delay"), "--delay", "0:inf", "MIN:MAX in seconds"),
    (lambda: ot.parse_friction_terms("coulomb,stribeck"), "--friction", "coulomb,stribeck",
     "stribeck=V_ST with V_ST > 0"),
    (lambda: ot.parse_perturbation("a22=20", B), "--perturb", "a22=20", "NAME=±P%"),
    (lambda: ot.parse_perturbation("a22=±0%", B), "--perturb", "a22=±0%",
     "NAME=±P% with P a positive percentage"),
    (lambda: ot.parse_spec("nrte=6"), "--spec", "nrte=6", "METRIC OP NUMBER"),
    (lambda: ot.parse_spec("bandwidth>=3"), "--spec", "bandwidth>=3",
     "a metric the sweep records, not 'bandwidth'"),
    (lambda: ot.parse_loop("pi:kp=1,kv=1", 1e-3), "--loop", "pi:kp=1,kv=1",
     "pd:kp=K,kv=K[,u_limits=LO:HI]"),
    (lambda: ot.parse_loop("pd:kp=1", 1e-3), "--loop", "pd:kp=1", "pd:kp=K,kv=K[,u_limits=LO:HI]"),
    (lambda: ot.parse_loop("pd:kp=1,kv=1,kp=2", 1e-3), "--loop", "kp=1,kv=1,kp=2",
     "pd:kp=K,kv=K[,u_limits=LO:HI] (each item once)"),
    (lambda: ot.parse_loop("pd:kp=1,kv=1,u_limits=5:-5", 1e-3), "--loop",
     "pd:kp=1,kv=1,u_limits=5:-5", "pd:kp=K,kv=K[,u_limits=LO:HI] with LO < HI"),
    (lambda: ot.parse_friction_terms("coulomb,magic"), "--friction", "coulomb,magic",
     "a list of coulomb"),
    (lambda: ot.parse_friction_terms("stribeck=2"), "--friction", "stribeck=2",
     "coulomb with stribeck"),
    (lambda: ot.parse_friction_terms("coulomb,stribeck=-1"), "--friction", "coulomb,stribeck=-1",
     "stribeck=V_ST with V_ST > 0"),
    (lambda: ot.parse_physical("gtau=-3"), "--physical", "gtau=-3", "gtau=G with G > 0"),
    (lambda: ot.parse_physical("g=3"), "--physical", "g=3", "gtau=G (force per input unit)"),
]


@pytest.mark.parametrize("call, option, text, expected", BAD)
def test_every_refusal_names_the_option_quotes_the_text_and_says_what_was_expected(
        call, option, text, expected):
    with pytest.raises(DataError) as exc:
        call()
    assert exc.value.field == option
    line = exc.value.one_line()
    assert line.startswith(f"{option}: {text!r}: expected {expected}"), line
    assert "\n" not in line
