"""Whitelisting parser for disturbance and reference expressions of time.

Users type expressions such as
``4.29*t + 10*sqrt(t)*sin(0.1*cos(0.63*t)*t) + 10*cos(0.63*t)*sin((0.1*t + 1)*t)``.
They are never handed to ``eval``, ``exec``, ``compile`` or the ``ast`` module: a small
tokenizer and recursive-descent parser accept exactly this grammar and nothing else::

    sum     := product (('+' | '-') product)*
    product := unary (('*' | '/') unary)*
    unary   := ('+' | '-') unary | power
    power   := primary ('**' unary)?          # right-associative, -2**2 == -4 as in Python
    primary := NUMBER | 't' | 'pi' | FUNCTION '(' sum (',' sum)* ')' | '(' sum ')'
    NUMBER  := 3 | 0.5 | .5 | 1e-3 | 2.5E+4   # no underscores, hex or complex

``FUNCTION`` is one of :data:`ALLOWED_FUNCTIONS`; ``min`` and ``max`` take two or more
arguments, the others exactly one. The parsed tree is evaluated with numpy ufuncs, vectorized
over the time array, with floating-point warnings silenced (NaN and Inf are results, and
:meth:`Expression.evaluate` turns them into an error).
"""

from __future__ import annotations

import functools
import math
import re
import string
from collections.abc import Iterator
from dataclasses import dataclass, field

import numpy as np

from ..errors import ExpressionError

__all__ = ["ALLOWED_FUNCTIONS", "MAX_EXPRESSION_LENGTH", "MAX_NESTING_DEPTH", "Expression",
           "parse_expression"]

MAX_EXPRESSION_LENGTH: int = 500
"""Longest accepted expression, in characters."""

MAX_NESTING_DEPTH: int = 50
"""Deepest accepted nesting of parentheses, calls, signs and exponents.

Bounds the parser's recursion, so no input can raise ``RecursionError``."""

_ONE_ARG_FUNCTIONS = {"sin": np.sin, "cos": np.cos, "tan": np.tan, "exp": np.exp,
                      "log": np.log, "sqrt": np.sqrt, "abs": np.abs}
_MANY_ARG_FUNCTIONS = {"min": np.minimum, "max": np.maximum}

ALLOWED_FUNCTIONS: tuple[str, ...] = (*_ONE_ARG_FUNCTIONS, *_MANY_ARG_FUNCTIONS)
"""Names of the functions an expression may call."""

_ALLOWED_NAMES = ", ".join(("t", "pi", *ALLOWED_FUNCTIONS))
_BINARY_OPS = {"+": np.add, "-": np.subtract, "*": np.multiply, "/": np.divide, "**": np.power}
_UNARY_OPS = {"+": np.positive, "-": np.negative}


# --- the tree -------------------------------------------------------------------------------

@dataclass(frozen=True)
class Num:
    """A number literal, or the constant ``pi``."""

    value: float


@dataclass(frozen=True)
class Var:
    """The time variable ``t``."""


@dataclass(frozen=True)
class Unary:
    """A sign, ``+x`` or ``-x``."""

    op: str
    operand: "Node"


@dataclass(frozen=True)
class BinOp:
    """A binary operation, ``op`` one of ``+ - * / **``."""

    op: str
    left: "Node"
    right: "Node"


@dataclass(frozen=True)
class Call:
    """A call of one of :data:`ALLOWED_FUNCTIONS`."""

    name: str
    args: tuple["Node", ...]


Node = Num | Var | Unary | BinOp | Call


# --- tokenizer ------------------------------------------------------------------------------

# Explicit ASCII sets: str.isdigit/isalpha would let in Unicode digits and letters.
_DIGITS = frozenset(string.digits)
_NAME_START = frozenset(string.ascii_letters + "_")
_NAME_CHARS = _NAME_START | _DIGITS
_GLUED_TO_NUMBER = _NAME_CHARS | {"."}
_WHITESPACE = frozenset(" \t\r\n")
_NUMBER = re.compile(r"(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")
_PUNCTUATION = frozenset("+-*/(),")


@dataclass(frozen=True)
class _Token:
    kind: str  # "number", "name", "end", or the operator / punctuation itself
    text: str
    column: int  # 1-based
    value: float = 0.0


def _error(column: int, message: str, hint: str | None = None) -> ExpressionError:
    return ExpressionError(f"at column {column}: {message}", hint=hint)


def _describe_char(ch: str) -> str:
    if ord(ch) > 127:
        return f"unexpected character {ch!r} (U+{ord(ch):04X}, only ASCII is allowed)"
    return f"unexpected character {ch!r}"  # repr keeps control characters on one line


def _tokenize(text: str) -> Iterator[_Token]:
    """Yield tokens lazily, so errors come out left to right (the name in
    ``__import__('os')`` is reported before the quote)."""
    i, n = 0, len(text)
    while i < n:
        ch = text[i]
        column = i + 1
        if ch in _WHITESPACE:
            i += 1
        elif ch in _DIGITS or (ch == "." and text[i + 1:i + 2] in _DIGITS):
            end = _NUMBER.match(text, i).end()
            if end < n and text[end] in _GLUED_TO_NUMBER:
                # `2e`, `1.2.3`, `1_000`, `0x1f`, `2t`: report the whole run, not its tail
                stop = end
                while stop < n and text[stop] in _GLUED_TO_NUMBER:
                    stop += 1
                raise _error(column, f"malformed number {text[i:stop]!r}",
                             hint="numbers look like 3, 0.5, .5, 1e-3; write 2*t for a product")
            value = float(text[i:end])
            if not math.isfinite(value):
                raise _error(column, f"number {text[i:end]!r} is too large for a float")
            yield _Token("number", text[i:end], column, value)
            i = end
        elif ch in _NAME_START:
            end = i + 1
            while end < n and text[end] in _NAME_CHARS:
                end += 1
            yield _Token("name", text[i:end], column)
            i = end
        elif text.startswith("**", i):
            yield _Token("**", "**", column)
            i += 2
        elif ch in _PUNCTUATION:
            yield _Token(ch, ch, column)
            i += 1
        else:
            raise _error(column, _describe_char(ch),
                         hint="use ** for powers" if ch == "^" else None)
    yield _Token("end", "", n + 1)


# --- parser ---------------------------------------------------------------------------------

def _describe(tok: _Token) -> str:
    if tok.kind == "end":
        return "end of expression"
    if tok.kind in ("number", "name"):
        return f"{tok.kind} {tok.text!r}"
    return repr(tok.text)


class _Parser:
    """Recursive descent over the token list, one method per grammar rule."""

    def __init__(self, tokens: Iterator[_Token]) -> None:
        self._tokens = tokens
        self._current: _Token | None = None  # pulled only when needed, see _tokenize
        self._depth = 0

    def parse(self) -> Node:
        node = self._sum()
        tok = self._peek()
        if tok.kind != "end":
            raise _error(tok.column, f"unexpected {_describe(tok)}",
                         hint="expected an operator or the end of the expression")
        return node

    def _peek(self) -> _Token:
        if self._current is None:
            self._current = next(self._tokens)
        return self._current

    def _next(self) -> _Token:
        tok = self._peek()
        if tok.kind != "end":  # the end token stays, so reading past the end is safe
            self._current = None
        return tok

    def _nested(self, tok: _Token, parse):
        """``parse()`` one level deeper than ``tok``'s, refused beyond :data:`MAX_NESTING_DEPTH`."""
        self._depth += 1
        if self._depth > MAX_NESTING_DEPTH:
            raise _error(tok.column, f"expression is nested more than {MAX_NESTING_DEPTH} "
                         "levels deep (parentheses, calls, signs and exponents)")
        node = parse()
        self._depth -= 1
        return node

    def _chain(self, ops: tuple[str, str], operand) -> Node:
        """``operand (op operand)*`` grouped to the left, ``op`` one of ``ops``."""
        node = operand()
        while self._peek().kind in ops:
            op = self._next().kind
            node = BinOp(op, node, operand())
        return node

    def _sum(self) -> Node:
        return self._chain(("+", "-"), self._product)

    def _product(self) -> Node:
        return self._chain(("*", "/"), self._unary)

    def _unary(self) -> Node:
        tok = self._peek()
        if tok.kind not in ("+", "-"):
            return self._power()
        self._next()
        return Unary(tok.kind, self._nested(tok, self._unary))

    def _power(self) -> Node:
        base = self._primary()
        tok = self._peek()
        if tok.kind != "**":
            return base
        self._next()
        # the exponent is a unary, so 2**-1 works and 2**3**2 groups to the right
        return BinOp("**", base, self._nested(tok, self._unary))

    def _primary(self) -> Node:
        tok = self._next()
        if tok.kind == "number":
            return Num(tok.value)
        if tok.kind == "name":
            if tok.text == "t":
                return Var()
            if tok.text == "pi":
                return Num(math.pi)
            if tok.text in ALLOWED_FUNCTIONS:
                return self._call(tok)
            raise _error(tok.column,
                         f"name {tok.text!r} is not allowed (allowed: {_ALLOWED_NAMES})")
        if tok.kind == "(":
            node = self._nested(tok, self._sum)
            self._close(tok, "')'", comma_ok=False)
            return node
        raise _error(tok.column, f"unexpected {_describe(tok)}",
                     hint="expected a number, t, pi, a function call or '('")

    def _close(self, opening: _Token, expected: str, *, comma_ok: bool) -> _Token:
        """Consume the ')' (or, between arguments, the ',') after an operand."""
        tok = self._next()
        if tok.kind != ")" and not (comma_ok and tok.kind == ","):
            raise _error(tok.column, f"expected {expected} but found {_describe(tok)}",
                         hint=f"to close the '(' at column {opening.column}")
        return tok

    def _call(self, name: _Token) -> Call:
        opening = self._next()
        if opening.kind != "(":
            raise _error(opening.column, f"expected '(' after {name.text} but found "
                         f"{_describe(opening)}", hint=f"functions are called like {name.text}(t)")
        args: list[Node] = []

        def arguments():
            if self._peek().kind == ")":
                return self._next()
            # commas are accepted after sin's argument too, so sin(t, t) gets the clearer
            # arity error below; the message still says what is right for sin
            expected = "')'" if name.text in _ONE_ARG_FUNCTIONS else "',' or ')'"
            args.append(self._sum())
            while self._close(opening, expected, comma_ok=True).kind == ",":
                args.append(self._sum())

        self._nested(opening, arguments)
        if name.text in _ONE_ARG_FUNCTIONS and len(args) != 1:
            raise _error(name.column, f"{name.text} takes exactly 1 argument, got {len(args)}")
        if name.text in _MANY_ARG_FUNCTIONS and len(args) < 2:
            raise _error(name.column, f"{name.text} takes at least 2 arguments, got {len(args)}")
        return Call(name.text, tuple(args))


# --- evaluation -----------------------------------------------------------------------------

def _eval(node: Node, t: np.ndarray, trace: list[Node] | None = None):
    """Evaluate ``node`` at ``t`` (caller silences numpy warnings).

    With ``trace``, the innermost node whose value is not finite is appended to it: children
    are evaluated first, so the first one found is where NaN/Inf appeared.
    """
    match node:
        case Num(value):
            result = np.float64(value)
        case Var():
            result = t
        case Unary(op, operand):
            result = _UNARY_OPS[op](_eval(operand, t, trace))
        case BinOp(op, left, right):
            result = _BINARY_OPS[op](_eval(left, t, trace), _eval(right, t, trace))
        case Call(name, args):
            values = [_eval(a, t, trace) for a in args]
            if name in _MANY_ARG_FUNCTIONS:
                result = functools.reduce(_MANY_ARG_FUNCTIONS[name], values)
            else:
                result = _ONE_ARG_FUNCTIONS[name](values[0])
    if trace is not None and not trace and not np.all(np.isfinite(result)):
        trace.append(node)
    return result


def _guess_cause(node: Node | None) -> str:
    match node:
        case Call("log", _):
            return "log of a non-positive number?"
        case Call("sqrt", _):
            return "sqrt of a negative number?"
        case Call("exp", _):
            return "exp overflows?"
        case BinOp("/", _, _):
            return "division by zero?"
        case BinOp("**", _, _):
            return "fractional power of a negative number, negative power of zero, or overflow?"
        case Var():
            return "t itself is not finite"
    return "overflow?"


def _as_time(t) -> np.ndarray:
    try:
        arr = np.asarray(t)
    except (TypeError, ValueError) as exc:  # ragged lists and the like
        raise ExpressionError(f"t must be a real number or array: {exc}") from None
    if arr.dtype.kind not in "iuf":
        raise ExpressionError(f"t must be a real number or array, got dtype {arr.dtype}")
    return arr.astype(np.float64, copy=False)


@dataclass(frozen=True)
class Expression:
    """A parsed, whitelisted expression of time ``t`` in seconds.

    Build it with :func:`parse_expression` (or ``Expression(text)``, which parses the same way).

    Parameters
    ----------
    text : str
        The expression as the user typed it.

    Raises
    ------
    ExpressionError
        If ``text`` is not in the grammar described in this module.
    """

    text: str
    _tree: Node = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_tree", _parse(self.text))

    def __call__(self, t) -> np.ndarray:
        """Evaluate at every time in ``t``; NaN and Inf are returned as they are.

        Parameters
        ----------
        t : float or array_like of float
            Times in seconds, usually a 1-D array.

        Returns
        -------
        numpy.ndarray
            float64 array of ``t``'s shape (also for a constant expression such as ``3``).
        """
        t = _as_time(t)
        with np.errstate(all="ignore"):
            value = _eval(self._tree, t)
        return np.array(np.broadcast_to(value, t.shape), dtype=np.float64)

    def evaluate(self, t) -> np.ndarray:
        """Like calling the expression, but every value must be finite.

        Parameters
        ----------
        t : float or array_like of float
            Times in seconds, usually a 1-D array.

        Returns
        -------
        numpy.ndarray
            float64 array of ``t``'s shape.

        Raises
        ------
        ExpressionError
            If a value is NaN or Inf; the message names the first such time and a likely cause.
        """
        values = self(t)
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size == 0:
            return values
        t_bad = np.broadcast_to(_as_time(t), values.shape).ravel()[bad[0]]
        trace: list[Node] = []
        with np.errstate(all="ignore"):  # re-run at that one time to find where it went wrong
            _eval(self._tree, t_bad, trace)
        cause = _guess_cause(trace[0] if trace else None)
        raise ExpressionError(
            f"expression gives a non-finite value at t = {t_bad:.10g} s ({cause})")


def _parse(text) -> Node:
    if not isinstance(text, str):
        raise ExpressionError(f"expression must be a string, got {type(text).__name__}")
    if len(text) > MAX_EXPRESSION_LENGTH:
        raise ExpressionError(f"expression is {len(text)} characters long, more than the "
                              f"maximum of {MAX_EXPRESSION_LENGTH}")
    if all(ch in _WHITESPACE for ch in text):
        raise ExpressionError("expression is empty", hint="write e.g. 0 or sin(t)")
    return _Parser(_tokenize(text)).parse()


def parse_expression(text: str) -> Expression:
    """Parse a whitelisted expression of time ``t``.

    Parameters
    ----------
    text : str
        At most ``MAX_EXPRESSION_LENGTH`` characters in the grammar of this module, e.g.
        ``"4.29*t + 10*sqrt(t)*sin(0.1*cos(0.63*t)*t)"``.

    Returns
    -------
    Expression
        Callable on a time array.

    Raises
    ------
    ExpressionError
        For any text outside the grammar, with a one-line message giving the 1-based column of
        the offending character and what is allowed there. No other exception is raised.

    Examples
    --------
    >>> import numpy as np, atbmw_tool as at
    >>> fd = at.parse_expression("4.29*t + 10*cos(0.63*t)")
    >>> fd(np.array([0.0, 1.0])).round(3).tolist()
    [10.0, 12.37]
    """
    return Expression(text)
