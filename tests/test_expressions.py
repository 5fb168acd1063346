"""The whitelisting expression parser: values, precedence, rejections, and fuzzing."""

import ast
import dataclasses
import os
import re
import warnings
from pathlib import Path
from typing import Callable, NamedTuple

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from atbmw_tool.errors import ExpressionError
from atbmw_tool.simulation import expressions as ex
from atbmw_tool.simulation.expressions import (ALLOWED_FUNCTIONS, MAX_EXPRESSION_LENGTH,
                                             MAX_NESTING_DEPTH, Expression, parse_expression)

# ATBMW_FUZZ_EXAMPLES=20000 for a long fuzzing run; the default keeps the file at a few seconds.
FUZZ = settings(max_examples=int(os.environ.get("ATBMW_FUZZ_EXAMPLES", "300")), deadline=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
T = np.linspace(-3, 3, 13)  # includes 0 and negative times, so NaN/Inf paths are exercised


def test_paper_disturbance_matches_numpy():
    text = "4.29*t + 10*sqrt(t)*sin(0.1*cos(0.63*t)*t) + 10*cos(0.63*t)*sin((0.1*t + 1)*t)"
    t = np.linspace(0, 60, 601)
    expected = (4.29 * t + 10 * np.sqrt(t) * np.sin(0.1 * np.cos(0.63 * t) * t)
                + 10 * np.cos(0.63 * t) * np.sin((0.1 * t + 1) * t))
    expr = parse_expression(text)
    got = expr.evaluate(t)
    assert got.dtype == np.float64 and got.shape == t.shape
    np.testing.assert_allclose(got, expected, rtol=1e-12)
    np.testing.assert_array_equal(expr(t), got)


@pytest.mark.parametrize("text, value", [
    ("2**3**2", 512.0), ("-2**2", -4.0), ("(-2)**2", 4.0), ("2**-1", 0.5), ("-2**-2", -0.25),
    ("1-2-3", -4.0), ("8/4/2", 1.0), ("2*3+4*5", 26.0), ("2+3*4", 14.0), ("(2+3)*4", 20.0),
    ("--3", 3.0), ("+-+3", -3.0), ("2*-3", -6.0), ("1 - -1", 2.0), ("10/2*5", 25.0),
    ("3", 3.0), (".5", 0.5), ("0.5", 0.5), ("5.", 5.0), ("1e-3", 1e-3), ("2.5E+4", 2.5e4),
    ("1e0", 1.0), ("pi", np.pi), ("2*pi", 2 * np.pi), ("max(1, 2, -3)", 2.0),
    ("min(1, 2, -3)", -3.0), ("abs(-2)", 2.0), ("exp(log(3))", 3.0), ("sqrt(16)", 4.0),
    ("\t1 +\n 2\r", 3.0), ("1e-999", 0.0),
])
def test_closed_form_values_and_constant_shape(text, value):
    t = np.linspace(0, 1, 7)
    got = parse_expression(text)(t)
    assert got.shape == t.shape and got.dtype == np.float64
    np.testing.assert_allclose(got, value, rtol=1e-15)


def test_functions_of_t_and_shapes():
    t = np.array([0.0, 1.5, 3.0])
    np.testing.assert_array_equal(parse_expression("min(t, 1, 2)")(t), [0.0, 1.0, 1.0])
    np.testing.assert_array_equal(parse_expression("max(t, 1, 2)")(t), [2.0, 2.0, 3.0])
    np.testing.assert_array_equal(parse_expression("max(-t, t - 2)")(t), [0.0, -0.5, 1.0])
    np.testing.assert_allclose(parse_expression("tan(t) * cos(t)")(t), np.sin(t), atol=1e-15)
    assert parse_expression("3")(2.0).shape == ()
    assert parse_expression("t")(np.zeros((2, 3))).shape == (2, 3)
    assert parse_expression("1")(np.arange(4)).dtype == np.float64  # integer t is fine
    out = parse_expression("3")(t)
    out[0] = 7  # a writable copy, not a broadcast view
    assert set(ALLOWED_FUNCTIONS) == {"sin", "cos", "tan", "exp", "log", "sqrt", "abs",
                                      "min", "max"}


@pytest.mark.parametrize("text, message", [
    ("__import__('os')", re.escape("at column 1: name '__import__' is not allowed (allowed: t, pi, "
                                   "sin, cos, tan, exp, log, sqrt, abs, min, max)") + "$"),
    ("os.system('ls')", "at column 1: name 'os' is not allowed"),
    ("t.real", "at column 2: unexpected character '.'"),
    ("sin(t).real", "at column 7: unexpected character '.'"),
    ("2*e", "at column 3: name 'e' is not allowed"),
    ("x", "at column 1: name 'x' is not allowed"),
    ("t + exp2(t)", "at column 5: name 'exp2' is not allowed"),
    ("lambda: 1", "at column 1: name 'lambda' is not allowed"),
    ("T", "at column 1: name 'T' is not allowed"),
    ("sin(t", "at column 6: expected '\\)'"),
    ("max(t, 1", "at column 9: expected ',' or '\\)'"),
    ("(t", "at column 3: expected '\\)'"),
    ("3 +", "at column 4: unexpected end of expression"),
    ("sin(t, t)", "at column 1: sin takes exactly 1 argument, got 2"),
    ("sin()", "at column 1: sin takes exactly 1 argument, got 0"),
    ("1 + max(t)", "at column 5: max takes at least 2 arguments, got 1"),
    ("min(t,)", "at column 7: unexpected '\\)'"),
    ("sin t", "at column 5: expected '\\(' after sin"),
    ("2 3", "at column 3: unexpected number '3'"),
    ("t t", "at column 3: unexpected name 't'"),
    ("t(1)", "at column 2: unexpected '\\('"),
    ("()", "at column 2: unexpected '\\)'"),
    (")", "at column 1: unexpected '\\)'"),
    ("t[0]", "at column 2: unexpected character '\\['"),
    ("t; 1", "at column 2: unexpected character ';'"),
    ("'t'", "at column 1: unexpected character \"'\""),
    ('"t"', "at column 1: unexpected character '\"'"),
    ("t @ t", "at column 3: unexpected character '@'"),
    ("$t", "at column 1: unexpected character '\\$'"),
    ("t % 2", "at column 3: unexpected character '%'"),
    ("t // 2", "at column 4: unexpected '/'"),
    ("2^3", "at column 2: unexpected character '\\^' \\(use \\*\\* for powers\\)"),
    ("t == 1", "at column 3: unexpected character '='"),
    ("2*té", "at column 4: unexpected character 'é' \\(U\\+00E9, only ASCII is allowed\\)"),
    ("t\u00a0+ 1", "at column 2: unexpected character '\\\\xa0'"),
    ("\u0663", "at column 1: unexpected character"),  # Arabic-Indic digit three
    ("1_000", "at column 1: malformed number '1_000'"),
    ("0x1f", "at column 1: malformed number '0x1f'"),
    ("1j", "at column 1: malformed number '1j'"),
    ("2t", "at column 1: malformed number '2t'"),
    ("1 + 2e", "at column 5: malformed number '2e'"),
    ("1.2.3", "at column 1: malformed number '1.2.3'"),
    ("1e999", "at column 1: number '1e999' is too large for a float"),
    ("1" * 400, "at column 1: number '1{400}' is too large"),
    ("", "expression is empty"),
    (" \t\n", "expression is empty"),
])
def test_rejections_point_at_the_column(text, message):
    with pytest.raises(ExpressionError, match=f"^{message}") as info:
        parse_expression(text)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize("value", [3, None, b"t", ["t"], 1.5])
def test_non_string_is_rejected(value):
    with pytest.raises(ExpressionError, match="expression must be a string, got"):
        parse_expression(value)


def test_length_cap():
    assert MAX_EXPRESSION_LENGTH == 500
    longest = "+".join(["t"] * 250)  # 499 characters, a 249-deep left-leaning tree
    assert len(longest) == 499
    np.testing.assert_array_equal(parse_expression(longest)(T), 250 * T)
    np.testing.assert_array_equal(parse_expression(longest + " ")(T), 250 * T)
    with pytest.raises(ExpressionError, match="expression is 501 characters long, more than the "
                                              "maximum of 500"):
        parse_expression(longest + "+t")


@pytest.mark.parametrize("open_, close, offset", [("(", ")", 0), ("sin(", ")", 3), ("-", "", 0),
                                                  ("2**", "", 1)])
def test_nesting_cap(open_, close, offset):
    n = MAX_NESTING_DEPTH
    assert parse_expression(open_ * n + "1" + close * n)(0.0).shape == ()
    column = len(open_) * n + offset + 1  # the first token one level too deep
    with pytest.raises(ExpressionError, match=f"^at column {column}: expression is nested more "
                                              f"than {n} levels deep"):
        parse_expression(open_ * (n + 1) + "1" + close * (n + 1))


def test_evaluate_names_the_first_non_finite_time():
    t = np.linspace(0, 2, 5)
    with pytest.raises(ExpressionError, match=r"^expression gives a non-finite value at t = 0 s "
                                              r"\(log of a non-positive number\?\)$"):
        parse_expression("log(t)").evaluate(t)
    with pytest.raises(ExpressionError, match=r"at t = 0 s \(division by zero\?\)"):
        parse_expression("1/t").evaluate(np.linspace(-1, 1, 5))
    with pytest.raises(ExpressionError, match=r"at t = 1.5 s \(division by zero\?\)"):
        parse_expression("2 + 1/(t - 1.5)").evaluate(t)
    with pytest.raises(ExpressionError, match=r"at t = 0 s \(sqrt of a negative number\?\)"):
        parse_expression("sqrt(t - 1)").evaluate(t)
    with pytest.raises(ExpressionError, match=r"at t = 1000 s \(exp overflows\?\)"):
        parse_expression("sin(exp(t))").evaluate([1.0, 1000.0])
    with pytest.raises(ExpressionError, match=r"at t = -1 s \(fractional power"):
        parse_expression("t**0.5").evaluate([-1.0])
    with pytest.raises(ExpressionError, match=r"at t = 2 s \(overflow\?\)"):
        parse_expression("1e300*10**(100*t)").evaluate([0.0, 2.0])
    with pytest.raises(ExpressionError, match=r"at t = nan s \(t itself is not finite\)"):
        parse_expression("0*t").evaluate([1.0, np.nan])
    # the plain call returns NaN/Inf without raising or warning
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        got = parse_expression("log(t)")(t)
    assert got[0] == -np.inf and np.isfinite(got[1:]).all()
    np.testing.assert_array_equal(parse_expression("log(t + 1)").evaluate(t), np.log(t + 1))


@pytest.mark.parametrize("bad", [["a"], 1j, [[1.0], [2.0, 3.0]], np.array([1j])])
def test_bad_time_argument(bad):
    with pytest.raises(ExpressionError, match="t must be a real number or array"):
        parse_expression("t")(bad)


def test_expression_is_a_frozen_value():
    a, b = parse_expression("sin(t)"), Expression("sin(t)")
    assert a == b and hash(a) == hash(b) and repr(a) == "Expression(text='sin(t)')"
    with pytest.raises(dataclasses.FrozenInstanceError):
        a.text = "t"
    with pytest.raises(ExpressionError, match="name 'os'"):
        Expression("os")


def test_source_uses_no_eval_and_no_ast():
    tree = ast.parse(Path(ex.__file__).read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name):
            assert node.func.id not in {"eval", "exec", "compile", "__import__"}, node.func.id
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            names = [a.name for a in node.names] + [getattr(node, "module", None) or ""]
            assert not {"ast", "builtins", "importlib"} & set(names), names


# --- property tests -------------------------------------------------------------------------

_COLUMN = re.compile(r"^at column (\d+): ")
GRAMMAR_ALPHABET = "t pi sincoexlgqrtabmx()+-*/.,0123456789eE_"


def _parses_or_rejects_cleanly(text: str) -> None:
    try:
        expr = parse_expression(text)
    except ExpressionError as err:
        message = str(err)
        assert "\n" not in message and "\r" not in message
        m = _COLUMN.match(message)
        if m:
            assert 1 <= int(m.group(1)) <= len(text) + 1
        else:
            assert message.startswith("expression ")
        return
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # evaluating never warns, whatever the values
        out = expr(T)
    assert out.shape == T.shape and out.dtype == np.float64


@FUZZ
@given(st.text())
def test_any_text_parses_or_raises_expression_error(text):
    _parses_or_rejects_cleanly(text)


@FUZZ
@given(st.text(alphabet=GRAMMAR_ALPHABET, max_size=80))
def test_grammar_alphabet_text_parses_or_raises_expression_error(text):
    _parses_or_rejects_cleanly(text)


TOKENS = ["t", "pi", "sin", "log", "min", "max", "(", ")", ",", "+", "-", "*", "/", "**", "1",
          ".5", "2e3", " ", "e", "."]


@FUZZ
@given(st.lists(st.sampled_from(TOKENS), max_size=40).map("".join))
def test_token_soup_parses_or_raises_expression_error(text):
    _parses_or_rejects_cleanly(text)


class Gen(NamedTuple):
    """A generated expression: its text, binding strength, a numpy evaluator and its height."""

    text: str
    prec: int
    fn: Callable[[np.ndarray], np.ndarray]
    height: int


SUM, PRODUCT, UNARY, POWER, ATOM = range(1, 6)
NUMBERS = st.from_regex(r"(?:[0-9]{1,4}(?:\.[0-9]{0,3})?|\.[0-9]{1,3})(?:[eE][+-]?[0-9]{1,2})?",
                        fullmatch=True)
SPACE = st.sampled_from(["", "", " ", "  "])
ONE_ARG = {"sin": np.sin, "cos": np.cos, "tan": np.tan, "exp": np.exp, "log": np.log,
           "sqrt": np.sqrt, "abs": np.abs}


def _operand(g: Gen, min_prec: int) -> str:
    """Parenthesize only where the grammar needs it, so precedence is exercised."""
    return g.text if g.prec >= min_prec else f"({g.text})"


def _binary(op, a, b, s1, s2):
    fns = {"+": lambda x, y: x + y, "-": lambda x, y: x - y, "*": lambda x, y: x * y,
           "/": lambda x, y: x / y, "**": lambda x, y: x ** y}
    # (prec, left operand's minimum, right operand's minimum): left-associative except **
    prec, lmin, rmin = {"+": (SUM, SUM, PRODUCT), "-": (SUM, SUM, PRODUCT),
                        "*": (PRODUCT, PRODUCT, UNARY), "/": (PRODUCT, PRODUCT, UNARY),
                        "**": (POWER, ATOM, UNARY)}[op]
    f = fns[op]
    return Gen(f"{_operand(a, lmin)}{s1}{op}{s2}{_operand(b, rmin)}", prec,
               lambda t: f(a.fn(t), b.fn(t)), 1 + max(a.height, b.height))


def _unary(op, a, s):
    sign = -1.0 if op == "-" else 1.0
    return Gen(f"{op}{s}{_operand(a, UNARY)}", UNARY, lambda t: sign * a.fn(t), 1 + a.height)


def _call(name, args, s):
    if name in ONE_ARG:
        args = args[:1]

        def fn(t):
            return ONE_ARG[name](args[0].fn(t))
    else:
        reduce = np.min if name == "min" else np.max

        def fn(t):
            return reduce(np.stack(np.broadcast_arrays(*(g.fn(t) for g in args))), axis=0)
    text = f"{name}{s}({s}" + f"{s},{s}".join(g.text for g in args) + f"{s})"
    return Gen(text, ATOM, fn, 1 + max(g.height for g in args))


LEAVES = st.one_of(
    NUMBERS.map(lambda s: Gen(s, ATOM, lambda t, v=np.float64(s): v, 0)),
    st.just(Gen("t", ATOM, lambda t: t, 0)),
    st.just(Gen("pi", ATOM, lambda t: np.float64(np.pi), 0)),
)


def _extend(children):
    return st.one_of(
        st.builds(_binary, st.sampled_from(["+", "-", "*", "/", "**"]), children, children,
                  SPACE, SPACE),
        st.builds(_unary, st.sampled_from("+-"), children, SPACE),
        st.builds(_call, st.sampled_from(ALLOWED_FUNCTIONS), st.lists(children, min_size=2,
                                                                      max_size=4), SPACE),
        children.map(lambda g: Gen(f"({g.text})", ATOM, g.fn, g.height + 1)),  # redundant parens
    )


EXPRESSIONS = st.recursive(LEAVES, _extend, max_leaves=25)


@FUZZ
@given(EXPRESSIONS)
def test_generated_expressions_parse_and_match_numpy(g):
    # each level adds at most one nesting level plus one pair of parentheses
    assume(len(g.text) <= MAX_EXPRESSION_LENGTH and 2 * g.height <= MAX_NESTING_DEPTH)
    expr = parse_expression(g.text)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        got = expr(T)
    with np.errstate(all="ignore"):
        expected = np.broadcast_to(g.fn(T), T.shape)
    assert np.allclose(got, expected, equal_nan=True), g.text
