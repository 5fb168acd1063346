"""Every small option grammar of the command line, read in one place with one error style.

An option whose value is a little language is parsed here: ``--fix NAME=VALUE``,
``--label KEY=TEXT``, ``--perturb NAME=±P%``, ``--extra-lag``/``--delay MIN:MAX``,
``--spec 'METRIC OP NUMBER'``, ``--loop pd:kp=K,kv=K[,u_limits=LO:HI]``,
``--friction coulomb[,viscous][,offset][,stribeck=V_ST]`` and ``--physical gtau=G``. Text that
does not follow its grammar is refused with one error, which names the option as its field,
quotes the text and says what was expected::

    error: --perturb: 'a22=20': expected NAME=±P% (e.g. --perturb a22=±20%)

A well-formed value that means nothing (a parameter the model does not have, a metric a
sweep does not record, ``LO >= HI``) is refused in the same style. What a value means beyond
its text is checked where it is used (a perturbation that would flip the plant's gain sign:
:func:`atbmw_tool.sweeps.sampling.perturbation`).
"""

from __future__ import annotations

import math
import re

from ..errors import UsageError

__all__ = ["refuse", "number", "parse_fix", "parse_labels", "parse_named", "parse_named_limits",
           "parse_range", "parse_perturbation",
           "parse_spec", "parse_loop", "parse_friction_terms", "parse_physical"]

_NUMBER = r"[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?"
_PERTURB = re.compile(r"^\s*([A-Za-z][A-Za-z0-9_]*(?:\.[a-z_]+|\[[^\]]*\])?)\s*=\s*"
                      r"(?:±|\+-|\+/-)\s*((?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?)\s*%\s*$")
_SPEC = re.compile(rf"^\s*([a-z_]+)\s*(<=|>=|<|>)\s*({_NUMBER})\s*%?\s*$")


def refuse(option: str, text, expected: str, hint: str | None = None) -> UsageError:
    """The error of an option value that does not follow its grammar (or means nothing): a
    :class:`~atbmw_tool.errors.UsageError`, on which the CLI exits 2.

    Parameters
    ----------
    option : str
        The option, e.g. ``"--perturb"``: the error's field.
    text : str
        The value as given, quoted in the message.
    expected : str
        What the value should be, after "expected".
    hint : str, optional
        An example or the allowed names.

    Returns
    -------
    UsageError

    Examples
    --------
    >>> refuse("--fix", "b1", "NAME=VALUE", "e.g. --fix b1=0").one_line()
    "--fix: 'b1': expected NAME=VALUE (e.g. --fix b1=0)"
    """
    return UsageError(f"{str(text)!r}: expected {expected}", field=option, hint=hint)


def number(text, option: str, what: str, hint: str | None = None, *, given=None) -> float:
    """``text`` as a finite float, else :func:`refuse` quoting ``given`` (the option's whole
    value; ``text`` by default) and saying ``what`` was expected.

    Examples
    --------
    >>> number(" 2.5", "--physical", "a number")
    2.5
    """
    try:
        value = float(text)
    except (TypeError, ValueError):
        value = math.nan
    if not math.isfinite(value):
        raise refuse(option, text if given is None else given, what, hint) from None
    return value


def _pairs(items, option: str, form: str, hint: str) -> dict[str, str]:
    """``["K=V", ...]`` -> ``{K: V}``, keys and values stripped and non-empty."""
    out: dict[str, str] = {}
    for item in items or ():
        key, sep, value = str(item).partition("=")
        if not sep or not key.strip() or not value.strip():
            raise refuse(option, item, form, hint)
        out[key.strip()] = value.strip()
    return out


def parse_fix(items) -> dict[str, float]:
    """``--fix``: ``["b1=0", "a21=0"]`` -> ``{"b1": 0.0, "a21": 0.0}``.

    Examples
    --------
    >>> parse_fix(["b1=0", " a21 = 1e-3"])
    {'b1': 0.0, 'a21': 0.001}
    """
    hint = "e.g. --fix b1=0"
    pairs = _pairs(items, "--fix", "NAME=VALUE", hint)
    return {k: number(v, "--fix", "NAME=VALUE with VALUE a number", hint, given=f"{k}={v}")
            for k, v in pairs.items()}


def parse_labels(items) -> dict[str, str]:
    """``--label``: ``["B.yaml=UIE-LQG", ...]`` -> ``{"B.yaml": "UIE-LQG"}``.

    Examples
    --------
    >>> parse_labels(["uie.yaml=UIE-LQG (ours)"])
    {'uie.yaml': 'UIE-LQG (ours)'}
    """
    return _pairs(items, "--label", "KEY=TEXT",
                  "KEY is a controller's file name, stem or spec name, e.g. "
                  "--label B_uie.yaml='UIE-LQG (ours)'")


def parse_named(items, option: str, what: str, example: str) -> dict[str, str]:
    """A repeatable ``NAME=VALUE`` option (``--controller B=B.yaml``) -> ``{NAME: VALUE}``;
    a name given twice is refused.

    Examples
    --------
    >>> parse_named(["B=B.yaml", "L=L.yaml"], "--controller", "NAME=CTRL.yaml", "B=B.yaml")
    {'B': 'B.yaml', 'L': 'L.yaml'}
    """
    hint = f"e.g. {option} {example}"
    names = [str(item).partition("=")[0].strip() for item in items or ()]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise refuse(option, f"{twice[0]}=...", f"{what}, each NAME once", hint)
    return _pairs(items, option, what, hint)


def parse_named_limits(items) -> dict[str, tuple[float, float]]:
    """``--u-limits NAME=LO:HI`` (repeatable) -> ``{NAME: (LO, HI)}``.

    Examples
    --------
    >>> parse_named_limits(["B=-10:10"])
    {'B': (-10.0, 10.0)}
    """
    form, hint = "NAME=LO:HI in input units", "e.g. --u-limits B=-10:10"
    return {name: _bounds(text, "--u-limits", form, hint, given=f"{name}={text}")
            for name, text in parse_named(items, "--u-limits", form, "B=-10:10").items()}


def _bounds(text: str, option: str, form: str, hint: str, given: str) -> tuple[float, float]:
    """``"LO:HI"`` -> ``(LO, HI)``, two numbers; else :func:`refuse` quoting ``given``."""
    lo, sep, hi = str(text).partition(":")
    if not sep:
        raise refuse(option, given, form, hint)
    return tuple(number(x, option, form, hint, given=given) for x in (lo, hi))


def parse_range(text, option: str) -> tuple[float, float]:
    """``--extra-lag``/``--delay``: ``"LO:HI"`` -> ``(LO, HI)``, ``0 < LO <= HI`` seconds.

    Examples
    --------
    >>> parse_range("0.001:0.005", "--extra-lag")
    (0.001, 0.005)
    """
    hint = f"e.g. {option} 0.001:0.005"
    lo, hi = _bounds(text, option, "MIN:MAX in seconds", hint, given=text)
    if not 0 < lo <= hi:
        raise refuse(option, text, "MIN:MAX with 0 < MIN <= MAX (seconds)", hint)
    return lo, hi


def parse_perturbation(text, model):
    """``--perturb``: ``NAME=±P%`` (or ``+-P%``) of an entry of ``model``, checked against it.

    Examples
    --------
    >>> from atbmw_tool.models import StateSpaceModel
    >>> m = StateSpaceModel([[0, 1], [0.0006, -14.75]], [[0.099], [11.36]], [[1, 0]])
    >>> parse_perturbation("a22=+-20%", m)
    Perturbation(name='a22', matrix='A', row=1, col=1, percent=20.0)
    """
    from ..sweeps.sampling import perturbation

    m = _PERTURB.match(str(text))
    if m is None:
        raise refuse("--perturb", text, "NAME=±P%",
                     "e.g. --perturb a22=±20% or --perturb 'A[2,1]=+-10%'")
    percent = float(m.group(2))
    if not (math.isfinite(percent) and percent > 0):
        raise refuse("--perturb", text, "NAME=±P% with P a positive percentage")
    return perturbation(m.group(1), percent, model)


def parse_spec(text):
    """``--spec``: ``METRIC OP NUMBER`` (an optional trailing ``%``) -> a sweep Spec.

    Examples
    --------
    >>> parse_spec("nrte <= 5")
    Spec(metric='nrte', op='<=', bound=5.0, text='nrte <= 5', kind=None)
    """
    from ..sweeps.summary import METRICS, Spec

    names = f"METRIC one of {', '.join(METRICS)}"
    m = _SPEC.match(str(text))
    if m is None:
        raise refuse("--spec", text, "METRIC OP NUMBER",
                     f"e.g. 'nrte<=5'; OP is <=, <, >= or >; {names}")
    metric, op, bound = m.group(1), m.group(2), float(m.group(3))
    if metric not in METRICS:
        raise refuse("--spec", text, f"a metric the sweep records, not {metric!r}", names)
    if not math.isfinite(bound):
        raise refuse("--spec", text, "a finite bound")
    return Spec(metric=metric, op=op, bound=bound, text=str(text))


def _items(text, option: str, form: str, hint: str) -> dict[str, str | None]:
    """``"a,b=1,c"`` -> ``{"a": None, "b": "1", "c": None}``; an empty or repeated item is refused."""
    out: dict[str, str | None] = {}
    for item in str(text).split(","):
        key, eq, value = item.strip().partition("=")
        key = key.strip()
        if not key or key in out:
            raise refuse(option, text, form + " (each item once)", hint)
        out[key] = value.strip() if eq else None
    return out


def parse_loop(text, dt: float):
    """``--loop``: ``pd:kp=K,kv=K[,u_limits=LO:HI]`` -> a KnownLoop at the record's ``dt``.

    Examples
    --------
    >>> parse_loop("pd:kp=160.18,kv=243.45,u_limits=-10:10", 1e-3).u_limits
    (-10.0, 10.0)
    """
    from ..identification.known_loop import KnownLoop

    form, hint = "pd:kp=K,kv=K[,u_limits=LO:HI]", "e.g. --loop pd:kp=160.18,kv=243.45,u_limits=-10:10"
    kind, sep, rest = str(text).partition(":")
    if kind.strip() != "pd" or not sep:
        raise refuse("--loop", text, form, hint)
    vals = _items(rest, "--loop", form, hint)
    if set(vals) - {"kp", "kv", "u_limits"} or vals.get("kp") is None or vals.get("kv") is None:
        raise refuse("--loop", text, form, hint)
    limits = vals.get("u_limits")
    if "u_limits" in vals:
        limits = _bounds(limits or "", "--loop", f"{form} with LO, HI numbers", hint, given=text)
        if not limits[0] < limits[1]:
            raise refuse("--loop", text, f"{form} with LO < HI", hint)
    kp, kv = (number(vals[k], "--loop", f"{form} with K numbers", hint, given=text)
              for k in ("kp", "kv"))
    return KnownLoop(kp=kp, kv=kv, u_limits=limits, dt=float(dt))


def parse_friction_terms(text) -> tuple[tuple[str, ...], float | None]:
    """``--friction``: ``"coulomb,viscous,offset,stribeck=V_ST"`` -> ``(terms, v_st or None)``.

    Examples
    --------
    >>> parse_friction_terms("coulomb,offset")
    (('coulomb', 'offset'), None)
    >>> parse_friction_terms("coulomb,stribeck=2.5")
    (('coulomb', 'stribeck'), 2.5)
    """
    from ..friction import FRICTION_TERMS

    form = "a list of " + ", ".join(t + ("=V_ST" if t == "stribeck" else "") for t in FRICTION_TERMS)
    hint = "e.g. --friction coulomb,stribeck=2.5 (V_ST: output units per second)"
    vals = _items(text, "--friction", form, hint)
    if set(vals) - set(FRICTION_TERMS) or any(v is not None for k, v in vals.items()
                                              if k != "stribeck"):
        raise refuse("--friction", text, form, hint)
    v_st = None
    if "stribeck" in vals:
        v_st = number(vals["stribeck"], "--friction", "stribeck=V_ST with V_ST > 0 (the static "
                      "level F_s is estimated)", hint, given=text)
        if not v_st > 0:
            raise refuse("--friction", text, "stribeck=V_ST with V_ST > 0", hint)
        if "coulomb" not in vals:
            raise refuse("--friction", text, "coulomb with stribeck (the Stribeck term decays "
                         "to the Coulomb level)", hint)
    return tuple(vals), v_st


def parse_physical(text) -> float:
    """``--physical``: ``gtau=G`` -> ``G`` (force per input unit, > 0).

    Examples
    --------
    >>> parse_physical("gtau=35.15")
    35.15
    """
    hint = "e.g. --physical gtau=35.15"
    key, eq, value = str(text).partition("=")
    if key.strip() != "gtau" or not eq:
        raise refuse("--physical", text, "gtau=G (force per input unit)", hint)
    g = number(value, "--physical", "gtau=G with G a number", hint, given=text)
    if not g > 0:
        raise refuse("--physical", text, "gtau=G with G > 0", hint)
    return g
