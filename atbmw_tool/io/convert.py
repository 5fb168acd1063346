"""Conversion between pydantic specs and the numerics' dataclasses, and ``load``/``save``."""

from __future__ import annotations

import hashlib
import types
import typing
from functools import lru_cache
from pathlib import Path
from typing import Callable

import numpy as np
import pydantic

from .._version import __version__
from ..synthesis.config import DesignConfig
from ..synthesis.controller import UieLqgController
from ..errors import AtbmwError, SpecError
from ..models import Signal, StateSpaceModel
from . import specs as S
from .derived import from_spec, to_spec
from .yamlio import plain, read_yaml, write_yaml

__all__ = ["load", "save", "load_model", "model_from_spec", "spec_from_model",
           "config_from_spec", "controller_from_spec", "spec_from_controller", "sha256_file",
           "provenance", "validation_message", "register_kind"]


def sha256_file(path: str | Path) -> str:
    """The sha256 hex digest of a file (the one file-hash helper of the tool).

    Parameters
    ----------
    path : str or Path

    Examples
    --------
    >>> import tempfile, pathlib
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "x.txt"; _ = p.write_bytes(b"abc")
    >>> sha256_file(p)[:16]
    'ba7816bf8f01cfea'
    """
    with open(path, "rb") as fh:
        return hashlib.file_digest(fh, "sha256").hexdigest()


@lru_cache(maxsize=1)  # once per process: each lookup walks the installed packages
def dependency_versions() -> dict[str, str]:
    from importlib import metadata

    out = {}
    for pkg in ("numpy", "scipy", "control", "pandas", "pyarrow", "pydantic"):
        try:
            out[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:  # pragma: no cover
            out[pkg] = "unknown"
    return out


def provenance(inputs: list[str | Path] = (), command: str | None = None,
               conversions: list[str] | None = None) -> dict:
    """A provenance block: tool and dependency versions, input paths and their sha256.

    Parameters
    ----------
    inputs : sequence of str or Path
        Files the output was made from.
    command : str, optional
        The command line, as typed.
    conversions : list of str, optional
        Every explicit conversion made on the inputs (e.g. a time column read in ms and
        divided by 1000); written only when there is one.

    Returns
    -------
    dict
        ``{"tool_version", "command", "inputs": [{"path", "sha256"}], "dependencies"}``.

    Examples
    --------
    >>> import atbmw_tool as at
    >>> block = at.provenance(command="atbmw design B.yaml -o C.yaml")
    >>> sorted(block), block["inputs"]
    (['command', 'dependencies', 'inputs', 'tool_version'], [])
    """
    out = {"tool_version": __version__, "command": command,
           "inputs": [{"path": str(p), "sha256": sha256_file(p)} for p in inputs],
           "dependencies": dict(dependency_versions())}
    return {**out, "conversions": list(conversions)} if conversions else out


def _fields_at(cls, path) -> list[str]:
    """The field names of the (nested) pydantic model reached from ``cls`` along ``path``.

    The path follows model fields, list items (int keys) and the values of dict-valued
    fields (any key, e.g. an actuator's name in ``actuators.yaml``).
    """
    current = [cls]  # annotations reached so far
    for key in path:
        nxt = []
        for a in (member for c in current for member in _unwrapped(c)):
            args = typing.get_args(a)
            if isinstance(a, type) and issubclass(a, pydantic.BaseModel):
                if isinstance(key, str) and key in a.model_fields:
                    nxt.append(a.model_fields[key].annotation)
            elif typing.get_origin(a) is dict and len(args) == 2:
                nxt.append(args[1])
            elif typing.get_origin(a) in (list, tuple) and isinstance(key, int) and args:
                nxt.append(args[0])
        current = nxt
    return list(dict.fromkeys(n for c in current for m in _model_types(c) for n in m.model_fields))


def _unwrapped(annotation) -> list:
    """The members of an Optional/Union annotation (the annotation itself otherwise)."""
    if typing.get_origin(annotation) in (typing.Union, types.UnionType):
        return [m for a in typing.get_args(annotation) for m in _unwrapped(a)]
    return [annotation]


def _model_types(annotation) -> list:
    """The pydantic model classes inside an annotation (Optional, Union, list[...])."""
    if isinstance(annotation, type) and issubclass(annotation, pydantic.BaseModel):
        return [annotation]
    return [m for a in typing.get_args(annotation) for m in _model_types(a)]


def did_you_mean(key: str, candidates) -> str:
    """`` (did you mean `q`?)`` for the closest candidate (difflib), or ``""``.

    Parameters
    ----------
    key : str
        The unknown key.
    candidates : iterable of str
        The keys allowed there.

    Returns
    -------
    str

    Examples
    --------
    >>> did_you_mean("qn_", ["qn", "rn"])
    ' (did you mean `qn`?)'
    >>> did_you_mean("zzz", ["qn", "rn"])
    ''
    """
    import difflib

    best = difflib.get_close_matches(str(key), list(candidates), n=1, cutoff=0.6)
    return f" (did you mean `{best[0]}`?)" if best else ""


def validation_message(exc: pydantic.ValidationError, cls=None) -> tuple[str, str]:
    """``(field.path, message)`` of the first error, with a count of the others.

    With the spec class ``cls``, an unknown key gets the closest allowed key as a
    suggestion ("did you mean `tau`?").
    """
    errs = exc.errors()
    # A misspelt key also makes the real one "missing": name the misspelling first.
    errs = sorted(errs, key=lambda x: x["type"] != "extra_forbidden")
    e = errs[0]
    # Drop pydantic's union-member tags ('constrained-float', 'list[...]'): not field names.
    loc = ".".join(str(x) for x in e["loc"]
                   if isinstance(x, int) or str(x).replace("_", "a").isalnum())
    msg = e["msg"]
    if msg.startswith("Value error, "):
        msg = msg[len("Value error, "):]
    if e["type"] == "extra_forbidden":
        msg = "unknown key (not part of this spec)"
        if cls is not None and e["loc"]:
            msg = "unknown key" + (did_you_mean(e["loc"][-1], _fields_at(cls, e["loc"][:-1]))
                                   or " (not part of this spec)")
    elif e["type"] == "literal_error" and e["loc"] and e["loc"][-1] == "schema_version":
        msg = f"unsupported schema_version {e.get('input')!r}; this tool reads schema_version 1"
    elif e["type"].endswith("than_equal") and e["loc"][-3:-2] in (("A",), ("B",), ("C",), ("D",)):
        msg += f" ({S.STIFF_HINT})"  # a model's coefficient beyond MAX_ABS
    if len(errs) > 1:
        msg += f" (and {len(errs) - 1} more problem{'s' if len(errs) > 2 else ''})"
    return loc, msg


def _validate(cls, data: dict, source: str | None):
    try:
        return cls.model_validate(data)
    except pydantic.ValidationError as exc:
        loc, msg = validation_message(exc, cls)
        raise SpecError(msg, source=source, field=loc or None) from None


# ---------------------------------------------------------------- models

def friction_from_spec(spec: S.FrictionSpec):
    """The :class:`~atbmw_tool.friction.Friction` of a spec's ``friction`` block (forces given
    with ``unit`` and ``gain`` are divided by the gain: the model keeps input units)."""
    from ..friction import Friction

    d = spec.model_dump()
    unit, gain = d.pop("unit"), d.pop("gain")
    if gain is not None and not gain > 0:
        raise SpecError(f"must be > 0 (force per input unit), got {gain:g}", field="friction.gain")
    if gain is not None:
        d.update({k: (v / gain if v is not None else None)
                  for k, v in d.items() if k in ("coulomb", "viscous", "offset", "static")})
    return Friction(**d, unit=unit, gain=gain)


def model_from_spec(spec: S.ModelSpec) -> StateSpaceModel:
    return StateSpaceModel(
        A=np.array(spec.A), B=np.array(spec.B), C=np.array(spec.C),
        D=None if spec.D is None else np.array(spec.D),
        dt=spec.dt if spec.domain == "discrete" else None, name=spec.name,
        input=Signal(spec.input.name, spec.input.unit),
        output=Signal(spec.output.name, spec.output.unit),
        u0=spec.operating_point.input if spec.operating_point else 0.0,
        y0=spec.operating_point.output if spec.operating_point else 0.0, delay=spec.delay,
        friction=None if spec.friction is None else friction_from_spec(spec.friction))


def spec_from_model(model: StateSpaceModel, *, description: str | None = None,
                    prov: dict | None = None, identification: dict | None = None,
                    physical: dict | None = None) -> dict:
    d = S.spec_header("state_space", model.name, description)
    d["domain"] = "discrete" if model.dt else "continuous"
    if model.dt:
        d["dt"] = model.dt
    d.update(A=model.A, B=model.B, C=model.C, D=model.D,
             input={"name": model.input.name, "unit": model.input.unit},
             output={"name": model.output.name, "unit": model.output.unit},
             **({"delay": model.delay} if model.delay else {}))
    if model.u0 or model.y0:
        d["operating_point"] = {"input": model.u0, "output": model.y0}
    if model.friction is not None:
        d["friction"] = model.friction.as_dict()
    return {**d, **S.given(physical=physical, provenance=prov, identification=identification)}


# ---------------------------------------------------------------- configs and controllers

def config_from_spec(spec: S.DesignWeights) -> DesignConfig:
    """The :class:`DesignConfig` of a spec's weights (a ``design_config`` or a controller's
    ``config`` block); the conversion is the one derived from the dataclasses' fields.

    Examples
    --------
    >>> cfg = config_from_spec(S.DesignWeights(uie={"tau": 0.02}))
    >>> cfg.uie.tau, cfg.lqi.output_weight
    (0.02, 0.25)
    """
    return from_spec(spec)


def controller_from_spec(spec: S.ControllerSpec) -> UieLqgController:
    """The :class:`UieLqgController` of a ``uie_lqg``/``lqg`` spec.

    Its blocks are read by :func:`~atbmw_tool.io.derived.from_spec`, its nominal model by
    :func:`model_from_spec`; :func:`spec_from_controller` is the inverse.

    Examples
    --------
    >>> import atbmw_tool as at
    >>> ctrl = at.design_uie_lqg(at.StateSpaceModel(A=[[0, 1], [0, -10]], B=[[0], [10]],
    ...                                             C=[[1, 0]]))
    >>> spec = S.ControllerSpec.model_validate(plain(spec_from_controller(ctrl)))
    >>> back = controller_from_spec(spec)
    >>> bool((back.gains.K_x == ctrl.gains.K_x).all()), back.filter.tau == ctrl.filter.tau
    (True, True)
    """
    return UieLqgController(
        nominal_model=model_from_spec(spec.nominal_model), gains=from_spec(spec.gains),
        filter=from_spec(spec.filter), dt=spec.dt,
        config=None if spec.config is None else from_spec(spec.config),
        checks=None if spec.checks is None else from_spec(spec.checks),
        u_limits=None if spec.u_limits is None else tuple(spec.u_limits),
        anti_windup=spec.anti_windup)


def spec_from_controller(ctrl: UieLqgController, *, name: str | None = None,
                         description: str | None = None, prov: dict | None = None,
                         spec: dict | None = None) -> dict:
    """The spec of a controller: header, nominal model, ``dt``, then its derived blocks.

    Parameters
    ----------
    ctrl : UieLqgController
    name, description : str, optional
    prov : dict, optional
        The provenance block.
    spec : dict, optional
        The design-by-targets record (targets, achieved, weights).

    Returns
    -------
    dict
        ``anti_windup`` is written only when it is off.

    Examples
    --------
    >>> import atbmw_tool as at
    >>> ctrl = at.design_uie_lqg(at.StateSpaceModel(A=[[-2.0]], B=[[2.0]], C=[[1.0]]))
    >>> list(spec_from_controller(ctrl, name="c"))[:6]
    ['schema_version', 'kind', 'name', 'nominal_model', 'dt', 'discretization']
    """
    d = S.spec_header(ctrl.kind, name, description)
    d["nominal_model"] = spec_from_model(ctrl.nominal_model)
    d["dt"] = float(ctrl.dt)
    d["discretization"] = "zoh"
    for key in ("config", "gains", "filter", "checks"):
        if getattr(ctrl, key) is not None:
            d[key] = to_spec(getattr(ctrl, key))
    if ctrl.u_limits is not None:
        d["u_limits"] = [float(v) for v in ctrl.u_limits]
    if not ctrl.anti_windup:
        d["anti_windup"] = False
    return {**d, **S.given(spec=spec, provenance=prov)}


# ---------------------------------------------------------------- dispatch

# kind -> (spec class, converter from spec to the library object)
_KINDS: dict[str, tuple[type, Callable]] = {
    "state_space": (S.ModelSpec, model_from_spec),
    "design_config": (S.DesignConfigSpec, config_from_spec),
    "uie_lqg": (S.ControllerSpec, controller_from_spec),
    "lqg": (S.ControllerSpec, controller_from_spec),
}

# class name -> function(obj, **kw) -> dict, for save(). Keyed by name so that registering
# a kind does not import its (possibly heavy) module.
_WRITERS: dict[str, Callable] = {
    "StateSpaceModel": lambda obj, **kw: spec_from_model(obj, **kw),
    "UieLqgController": lambda obj, **kw: spec_from_controller(obj, **kw),
}


#: Kinds whose converter also takes the spec's path (their specs name other files by paths
#: relative to their own).
_PATH_KINDS: set[str] = set()


def register_kind(kind: str, spec_cls: type, converter: Callable,
                  obj_type: str | None = None, writer: Callable | None = None, *,
                  takes_path: bool = False) -> None:
    """Make ``load`` understand a new spec ``kind`` (and ``save`` the class named ``obj_type``).

    ``takes_path``: the converter is called as ``converter(spec, path)``."""
    _KINDS[kind] = (spec_cls, converter)
    if takes_path:
        _PATH_KINDS.add(kind)
    if obj_type is not None and writer is not None:
        _WRITERS[obj_type] = writer


def load_spec(path: str | Path, expect: tuple[str, ...] | None = None):
    """Read and validate a spec file; return ``(kind, pydantic spec)``.

    Parameters
    ----------
    path : str or Path
        A YAML spec file (any kind: model, design config, controller, ...).
    expect : tuple of str, optional
        The spec kinds accepted (any by default); another kind is a one-line ``SpecError``.

    Returns
    -------
    kind : str
    spec : pydantic model
        The validated spec, every field as written ([at.load][atbmw_tool.load] builds the
        object from it).

    Examples
    --------
    >>> import tempfile, pathlib, atbmw_tool as at
    >>> f = pathlib.Path(tempfile.mkdtemp()) / "plant.yaml"
    >>> _ = at.save(at.StateSpaceModel(A=[[0, 1], [0, -10]], B=[[0], [10]], C=[[1, 0]]), f)
    >>> kind, spec = at.load_spec(f)
    >>> kind
    'state_space'
    """
    src = str(path)
    data = read_yaml(path)
    kind = data.get("kind")
    if not isinstance(kind, str) or kind not in _KINDS:
        raise SpecError("missing 'kind'" if kind is None else f"unknown kind {kind!r}", source=src,
                        field="kind", hint=f"one of: {', '.join(sorted(_KINDS))}")
    if expect is not None and "state_space" in expect:
        expect = tuple(expect) + _LTI_KINDS  # any LTI model spec loads as a StateSpaceModel
    if expect is not None and kind not in expect:
        raise SpecError(f"this is a '{kind}' spec, expected {' or '.join(repr(k) for k in expect)}",
                        source=src, field="kind")
    spec_cls, _ = _KINDS[kind]
    return kind, _validate(spec_cls, data, src)


def load(path: str | Path, expect: tuple[str, ...] | None = None):
    """Load any spec file as its library object.

    Parameters
    ----------
    path : str or Path
        A YAML spec (model, design config, controller, ...).
    expect : tuple of str, optional
        Accepted ``kind`` values; anything else is a [SpecError][atbmw_tool.SpecError].

    Returns
    -------
    StateSpaceModel, DesignConfig, UieLqgController, ...

    Examples
    --------
    >>> import tempfile, pathlib, atbmw_tool as at
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "plant.yaml"
    >>> _ = at.save(at.StateSpaceModel(A=[[0, 1], [0, -10]], B=[[0], [10]], C=[[1, 0]]), path)
    >>> at.load(path).poles
    array([-10.+0.j,   0.+0.j])
    """
    kind, spec = load_spec(path, expect)
    if kind in _PATH_KINDS:
        return _KINDS[kind][1](spec, Path(path))
    try:
        return _KINDS[kind][1](spec)
    except AtbmwError as exc:
        raise SpecError(exc.message, source=str(path), field=exc.field, hint=exc.hint) from None


def load_model(path: str | Path) -> StateSpaceModel:
    """Load a model spec (``kind: state_space`` or ``zpk``); any other kind is a
    [SpecError][atbmw_tool.SpecError].

    Parameters
    ----------
    path : str or Path
        A model spec.

    Returns
    -------
    StateSpaceModel

    Examples
    --------
    >>> import tempfile, pathlib, atbmw_tool as at
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "plant.yaml"
    >>> _ = at.save(at.StateSpaceModel(A=[[-2.0]], B=[[2.0]], C=[[1.0]]), path)
    >>> at.load_model(path).dcgain()
    array([[1.]])
    """
    return load(path, expect=("state_space",))


def save(obj, path: str | Path, **kwargs) -> Path:
    """Write a library object as its spec, atomically (temporary file, then rename).

    The spec is validated before writing, so a file the tool writes always loads.

    Parameters
    ----------
    obj : StateSpaceModel, DesignConfig, UieLqgController, PidController, ...
        The object to write.
    path : str or Path
        The YAML file.
    **kwargs
        Passed to the writer of ``obj``'s kind (for example ``provenance=`` or ``name=``).

    Returns
    -------
    Path
        ``path``.

    Examples
    --------
    >>> import tempfile, pathlib, atbmw_tool as at
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "pid.yaml"
    >>> at.save(at.PidController(K_P=2.0, K_I=1.0, K_D=0.0, N=0.0, form="pi"), path).name
    'pid.yaml'
    >>> at.load(path).K_I
    1.0
    """
    writer = next((_WRITERS[c.__name__] for c in type(obj).__mro__ if c.__name__ in _WRITERS), None)
    if writer is None:
        raise SpecError(f"cannot save a {type(obj).__name__} as a spec")
    data = writer(obj, **kwargs)
    kind = data["kind"]
    _validate(_KINDS[kind][0], plain(data), str(path))
    return write_yaml(path, data)


def load_plant(path: str | Path):
    """A plant for simulation: a model spec (LTI) or a nonlinear plant spec."""
    return load(path, expect=tuple(k for k in _KINDS if k in _LTI_KINDS or k in _PLANT_KINDS))


#: Spec kinds that load as nonlinear plants, and those that load as a StateSpaceModel.
_PLANT_KINDS: set[str] = {"pneumatic_cylinder"}
_LTI_KINDS = ("state_space", "zpk")


def pid_from_spec(spec: S.PidSpec):
    """The :class:`~atbmw_tool.synthesis.pid.PidController` of a ``pid`` spec."""
    return from_spec(spec.gains, b=spec.b, c=spec.c, form=spec.form, aw_gain=spec.aw_gain,
                     dt=spec.dt, u_limits=None if spec.u_limits is None else tuple(spec.u_limits))


def spec_from_pid(pid, *, name: str | None = None, description: str | None = None,
                  nominal_model: StateSpaceModel | None = None, tuning: dict | None = None,
                  prov: dict | None = None, spec: dict | None = None) -> dict:
    d = S.spec_header("pid", name, description)
    d["form"] = pid.form
    d["dt"] = float(pid.dt)
    d["discretization"] = "zoh"
    d["gains"] = to_spec(pid, block="gains")
    d["b"], d["c"] = pid.b, pid.c
    if pid.aw_gain is not None:
        d["aw_gain"] = pid.aw_gain
    if pid.u_limits is not None:
        d["u_limits"] = [float(v) for v in pid.u_limits]
    if nominal_model is not None:
        d["nominal_model"] = spec_from_model(nominal_model)
    return {**d, **S.given(tuning=tuning, spec=spec, provenance=prov)}


def _register_builtin_kinds() -> None:
    from .plant_specs import (PneumaticCylinderSpec, cylinder_from_spec, model_from_zpk_spec,
                              spec_from_cylinder)
    from .wing_spec import WingSpec, wing_from_spec

    register_kind("pneumatic_cylinder", PneumaticCylinderSpec, cylinder_from_spec,
                  "PneumaticCylinder", spec_from_cylinder)
    register_kind("zpk", S.ZpkSpec, model_from_zpk_spec)
    register_kind("pid", S.PidSpec, pid_from_spec, "PidController", spec_from_pid)
    def inline_model(spec):
        return model_from_zpk_spec(spec) if spec.kind == "zpk" else model_from_spec(spec)

    register_kind("wing", WingSpec, lambda spec, path: wing_from_spec(
        spec, path.parent, str(path), (load_model, inline_model)), takes_path=True)


_register_builtin_kinds()
