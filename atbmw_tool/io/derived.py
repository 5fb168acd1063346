"""Spec blocks derived from the numerics' frozen dataclasses, and their generic conversion.

:func:`spec_model` builds a block's pydantic model from :func:`dataclasses.fields` (their
order and defaults); :func:`from_spec` and :func:`to_spec` read and write it with the same
field forms, so a block, its reading and its writing have one definition.

Field metadata read here: ``spec`` (a form of :data:`FORMS`; else the annotation decides),
``choices`` (allowed strings), ``description``, ``unless`` (fields whose value leaves this
one unwritten: a knob beside the explicit weight that overrides it), ``written_as`` (the
attribute written instead, e.g. a resolved default), ``flag_before``/``flag_after`` (a
boolean attribute recorded beside the field), ``order`` (the keys a nested block begins
with) and ``block`` (the spec block of a field, when a dataclass is split over blocks).
"""

from __future__ import annotations

import dataclasses
import math
import typing
from typing import Annotated, Any, Callable, Literal, Union

import numpy as np
import pydantic
from pydantic import AfterValidator, Field

from .spec_types import (MAX_ABS, Complex, Matrix, Number, PositiveNumber, Strict,
                         rectangular_weight)

__all__ = ["FORMS", "spec_model", "from_spec", "to_spec", "documented_fields"]


def _weight(x):
    return x.tolist() if isinstance(x, np.ndarray) else float(x)


def _ravel(a) -> list[float]:
    return np.asarray(a).ravel().tolist()


class Form(typing.NamedTuple):
    """How a field is written in a spec: its spec type, and the two conversions."""

    annotation: Any
    read: Callable = lambda v: v  # spec value -> dataclass argument
    write: Callable = lambda v: v  # dataclass value -> spec value
    optional: bool = False  # None (not given) is the spec's default, whatever the dataclass's
    none: Any = None  # the dataclass argument of a null


Weight = Union[Number, list[Number], Matrix]
Checked = AfterValidator(rectangular_weight)
NonEmpty = Annotated[list[Number], Field(min_length=1)]

#: Spec forms of dataclass fields, by the name their ``metadata["spec"]`` gives.
FORMS: dict[str, Form] = {
    "complex": Form(list[Complex], lambda v: np.array([complex(a, b) for a, b in v], dtype=complex),
                    lambda z: [[float(np.real(x)), float(np.imag(x))] for x in np.atleast_1d(z)]),
    "condition": Form(Number | None, none=math.inf,
                      write=lambda x: float(x) if np.isfinite(x) and abs(x) <= MAX_ABS else None),
    "row": Form(NonEmpty, lambda v: [v], _ravel),
    "column": Form(NonEmpty, lambda v: np.array(v).reshape(-1, 1), _ravel),
    "scalar": Form(Number, lambda v: [[v]], lambda a: _ravel(a)[0]),
    "matrix": Form(Matrix | None, np.array, lambda a: np.asarray(a).tolist(), optional=True),
    "diagonal": Form(Annotated[list[Number] | Matrix | None, Checked], write=_weight),
    "weight": Form(Annotated[Weight | None, Checked], write=_weight),
    "scalar_or_matrix": Form(Annotated[Number | Matrix, Checked], write=_weight),
    "positive": Form(PositiveNumber | None, write=float, optional=True),
}

_PLAIN = {float: Number, bool: bool, str: str, dict: dict[str, Number]}
#: Each dataclass's derived model, for the fields that hold one.
_MODELS: dict[type, type] = {}


def _annotation(tp, choices):
    """The spec type of a dataclass annotation (numbers bounded, nested dataclasses derived)."""
    args = [a for a in typing.get_args(tp) if a is not type(None)]
    if args and len(args) < len(typing.get_args(tp)):  # X | None
        return _annotation(args[0], choices) | None
    if choices:
        return Literal[tuple(choices)]
    return _MODELS[tp] if dataclasses.is_dataclass(tp) else _PLAIN[tp]


def _fields(cls, block: str | None):
    return [f for f in dataclasses.fields(cls) if f.metadata.get("block") == block]


def documented_fields(cls) -> dict[str, str]:
    """The descriptions of a class's numpydoc ``Parameters``/``Attributes`` entries, by name
    (an entry ``a, b : float`` describes both), one line each.

    Examples
    --------
    >>> class Gain:
    ...     '''A gain.
    ...
    ...     Parameters
    ...     ----------
    ...     k : float
    ...         The gain,
    ...         in V/mm.
    ...     label : str
    ...     '''
    >>> documented_fields(Gain)
    {'k': 'The gain, in V/mm.', 'label': ''}
    """
    import inspect
    import re

    lines = inspect.cleandoc(cls.__doc__ or "").splitlines() + [""]
    out: dict[str, str] = {}
    names: list[str] = []
    in_section = False
    for i, line in enumerate(lines[:-1]):
        if re.fullmatch(r"-{3,}", lines[i + 1].strip()):
            in_section = line.strip() in ("Parameters", "Attributes")
            names = []
        elif not in_section or re.fullmatch(r"-{3,}", line.strip()):
            continue
        elif line and not line.startswith(" "):
            names = [n.strip() for n in line.split(" : ")[0].split(",") if n.strip()]
            out.update({n: out.get(n, "") for n in names})
        elif line.strip():
            for n in names:
                out[n] = f"{out[n]} {line.strip()}".strip()
    return out


def _flag(documented: dict, name: str):
    """A required boolean recorded beside a field, described as the class documents it."""
    return Field(..., description=documented[name]) if documented.get(name) else ...


def _default(f: dataclasses.Field, form: Form | None, required: bool, documented: dict):
    text = f.metadata.get("description") or documented.get(f.name)
    info = {"description": text} if text else {}
    if required:
        return Field(..., **info)
    if (form and form.optional) or f.default is None:
        return Field(None, **info)
    if f.default is not dataclasses.MISSING:
        return Field(f.default, **info)
    if f.default_factory is not dataclasses.MISSING:
        return Field(default_factory=_MODELS.get(f.default_factory, f.default_factory), **info)
    return Field(..., **info)


def spec_model(cls, name: str, doc: str, *, block: str | None = None, required: bool = False,
               build: Callable | None = None, validators: dict | None = None) -> type[Strict]:
    """A :class:`Strict` pydantic model of the fields of the dataclass ``cls``.

    Parameters
    ----------
    cls : dataclass type
    name, doc : str
        The model's name and docstring (its JSON Schema title and description).
    block : str, optional
        Only the fields whose ``metadata["block"]`` is ``block`` (default: those with none).
    required : bool
        Every field required (a record the tool writes in full), whatever its default.
    build : callable, optional
        Makes the object from the read fields (default: ``cls``).
    validators : dict, optional
        Pydantic validators of the model (``field_validator``/``model_validator`` objects).

    Returns
    -------
    type
        The model; ``__dataclass__`` is ``cls``.

    Examples
    --------
    >>> import dataclasses
    >>> @dataclasses.dataclass(frozen=True)
    ... class Gain:
    ...     k: float
    ...     label: str = "u"
    >>> spec = spec_model(Gain, "GainSpec", "A gain.")
    >>> spec(k=2.0), from_spec(spec(k=2.0)), to_spec(Gain(3.0))
    (GainSpec(k=2.0, label='u'), Gain(k=2.0, label='u'), {'k': 3.0, 'label': 'u'})
    """
    hints = typing.get_type_hints(cls)
    documented = documented_fields(cls)  # a field's description, unless its metadata has one
    spec_fields: dict[str, Any] = {}
    for f in _fields(cls, block):
        meta = f.metadata
        form = FORMS.get(meta.get("spec"))
        if meta.get("flag_before"):
            spec_fields[meta["flag_before"]] = (bool, _flag(documented, meta["flag_before"]))
        spec_fields[f.name] = (form.annotation if form else
                               _annotation(hints[f.name], meta.get("choices")),
                               _default(f, form, required, documented))
        if meta.get("flag_after"):
            spec_fields[meta["flag_after"]] = (bool, _flag(documented, meta["flag_after"]))
    model = pydantic.create_model(name, __doc__=doc, __base__=Strict, __module__=__name__,
                                  __validators__=validators or {}, **spec_fields)
    model.__dataclass__, model.__block__, model.__build__ = cls, block, build or cls
    _MODELS.setdefault(cls, model)
    return model


def _read(f: dataclasses.Field, value):
    form = FORMS.get(f.metadata.get("spec"))
    if value is None:
        return form.none if form else None
    if isinstance(value, pydantic.BaseModel):
        return from_spec(value)
    return form.read(value) if form else value


def from_spec(spec: pydantic.BaseModel, **extra):
    """The dataclass of a derived block (null fields take the dataclass's defaults).

    Parameters
    ----------
    spec : pydantic model made by :func:`spec_model`
    **extra
        More arguments of the dataclass (the fields of its other blocks).

    Examples
    --------
    >>> from atbmw_tool.io.specs import FilterSpec
    >>> from_spec(FilterSpec(tau=0.01)).A_f.tolist()
    [[-100.0]]
    """
    cls = type(spec)
    args = {f.name: _read(f, getattr(spec, f.name))
            for f in _fields(cls.__dataclass__, cls.__block__)}
    return cls.__build__(**{k: v for k, v in args.items() if v is not None}, **extra)


def to_spec(obj, block: str | None = None, order: tuple[str, ...] = ()) -> dict:
    """The spec block of a dataclass: plain values in the block's field order.

    A null field is left out, and so is one whose ``unless`` fields are set.

    Parameters
    ----------
    obj : dataclass instance
    block : str, optional
        The fields of this block only (see :func:`spec_model`).
    order : tuple of str
        Keys written first, in this order (the rest follow in field order).

    Examples
    --------
    >>> from atbmw_tool.synthesis import LqiWeights
    >>> to_spec(LqiWeights(q=[1.0, 0.0, 2.0])), to_spec(LqiWeights())
    ({'q': [1.0, 0.0, 2.0], 'r': 1.0}, {'r': 1.0, 'output_weight': 0.25, 'integral_ratio': 0.1})
    """
    out: dict[str, Any] = {}
    for f in _fields(type(obj), block):
        meta, form = f.metadata, FORMS.get(f.metadata.get("spec"))
        if meta.get("flag_before"):
            out[meta["flag_before"]] = bool(getattr(obj, meta["flag_before"]))
        value = getattr(obj, meta.get("written_as", f.name))
        if value is not None and all(getattr(obj, k) is None for k in meta.get("unless", ())):
            nested = dataclasses.is_dataclass(value)
            out[f.name] = (to_spec(value, order=meta.get("order", ())) if nested
                           else form.write(value) if form else value)
        if meta.get("flag_after"):
            out[meta["flag_after"]] = bool(getattr(obj, meta["flag_after"]))
    return {**{k: out.pop(k) for k in order if k in out}, **out}
