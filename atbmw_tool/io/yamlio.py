"""Safe YAML reading and deterministic YAML writing.

Reading uses a ``SafeLoader`` that also refuses aliases (so "billion laughs" alias
bombs cannot expand) and caps the file size at :data:`MAX_YAML_BYTES`.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import yaml

from ..errors import SpecError
from .atomic import write_text_atomic

__all__ = ["read_yaml", "dump_yaml", "write_yaml", "MAX_YAML_BYTES"]

#: Largest spec file accepted, in bytes.
MAX_YAML_BYTES = 2_000_000


# libyaml's parser and composer when PyYAML has them (16x faster on a spec, which every
# command reads); the constructor stays PyYAML's safe one either way.
_BaseLoader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


class _StrictLoader(_BaseLoader):
    """The safe loader; aliases are refused by :func:`_refuse_shared_nodes`."""


def _refuse_shared_nodes(root, text: str) -> None:
    """Both composers (libyaml's and PyYAML's) make an alias a second reference to its
    anchor's node: refuse any node met twice (before anything is constructed, so an alias
    bomb never expands), naming the line of the first alias (the shared node only knows its
    anchor's)."""
    seen, stack = set(), [root]
    while stack:
        node = stack.pop()
        if id(node) in seen:
            alias = next(e for e in yaml.parse(text, Loader=_BaseLoader)
                         if isinstance(e, yaml.AliasEvent))
            raise SpecError(f"YAML aliases are not allowed (line {alias.start_mark.line + 1})",
                            hint="write the value out instead of using *alias")
        seen.add(id(node))
        if isinstance(node, yaml.MappingNode):
            for key, value in node.value:
                stack.extend((key, value))
        elif isinstance(node, yaml.SequenceNode):
            stack.extend(node.value)


# YAML 1.1 reads 1e9 as a string; engineers mean a number (as YAML 1.2 does).
_FLOAT_12 = re.compile(r"^[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)(?:[eE][-+]?[0-9]+)$")
_StrictLoader.add_implicit_resolver("tag:yaml.org,2002:float", _FLOAT_12, list("-+.0123456789"))


def _parse(text: str, source: str):
    try:
        # A SafeLoader subclass (so only plain data is built), also refusing aliases and
        # reading 1e9 as a number; this is what safe_load does with SafeLoader.
        loader = _StrictLoader(text)
        try:
            node = loader.get_single_node()
            if node is None:
                return None
            _refuse_shared_nodes(node, text)
            return loader.construct_document(node)
        finally:
            loader.dispose()
    except SpecError as exc:
        raise exc.with_context(source=source) from None
    except yaml.constructor.ConstructorError as exc:
        where = f" (line {exc.problem_mark.line + 1})" if exc.problem_mark else ""
        raise SpecError(f"YAML tag not allowed{where}: {exc.problem}", source=source,
                        hint="specs hold plain data only") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise SpecError(f"not valid YAML{where}: {problem}", source=source) from None


def read_yaml(path: str | Path) -> dict:
    r"""Read a YAML mapping from ``path`` with the strict safe loader.

    Parameters
    ----------
    path : str or Path
        A YAML file whose document is a mapping (a missing or malformed file is a
        one-line [SpecError][atbmw_tool.SpecError]).

    Returns
    -------
    dict

    Examples
    --------
    >>> import tempfile, pathlib, atbmw_tool as at
    >>> f = pathlib.Path(tempfile.mkdtemp()) / "published.yaml"
    >>> _ = f.write_text("table_III:\n  B: {K_P: 1.5}\n")
    >>> at.read_yaml(f)
    {'table_III': {'B': {'K_P': 1.5}}}
    """
    p = Path(path)
    src = str(path)
    if not p.exists():
        raise SpecError("file not found", source=src)
    if p.is_dir():
        raise SpecError("is a directory, expected a YAML file", source=src)
    size = p.stat().st_size
    if size > MAX_YAML_BYTES:
        raise SpecError(f"file is {size} bytes, larger than the {MAX_YAML_BYTES}-byte limit for specs",
                        source=src)
    try:
        text = p.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise SpecError("not a text file (expected UTF-8 YAML)", source=src) from None
    except OSError as exc:
        raise SpecError(f"cannot read: {exc.strerror}", source=src) from None
    if not text.strip():
        raise SpecError("file is empty", source=src, hint="expected a YAML spec")
    data = _parse(text, src)
    if not isinstance(data, dict):
        raise SpecError(f"expected a YAML mapping at the top level, got {type(data).__name__}",
                        source=src)
    return data


def plain(obj):
    """Plain Python data for YAML and JSON: numpy arrays, scalars and tuples made built-in.

    The one serializer of results into specs (YAML) and JSON. Non-finite floats become
    ``None`` (``null``): the specs take finite numbers only, and JSON has no infinity.

    Parameters
    ----------
    obj : object
        Nested dicts, lists, tuples, numpy arrays and scalars.

    Examples
    --------
    >>> import numpy as np
    >>> plain({"gain": np.float64(2.5), "poles": np.array([-1.0, np.inf]), "ok": np.bool_(True)})
    {'gain': 2.5, 'poles': [-1.0, None], 'ok': True}
    """
    if isinstance(obj, dict):
        return {str(k): plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [plain(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return plain(obj.tolist())
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (np.floating, float)):
        f = float(obj)
        return f if math.isfinite(f) else None
    if isinstance(obj, np.integer):
        return int(obj)
    return obj


class _Dumper(yaml.SafeDumper):
    pass


def _represent_list(dumper, data):
    flow = all(not isinstance(v, (dict, list)) for v in data) or all(
        isinstance(v, list) and all(not isinstance(x, (dict, list)) for x in v) for v in data)
    return dumper.represent_sequence("tag:yaml.org,2002:seq", data, flow_style=flow and len(data) <= 64)


def _represent_float(dumper, data):
    # Shortest repr that round-trips, so files are exact and deterministic.
    text = repr(float(data))
    if "e" in text and "." not in text.split("e")[0]:
        mant, exp = text.split("e")
        text = f"{mant}.0e{exp}"
    return dumper.represent_scalar("tag:yaml.org,2002:float", text)


_Dumper.add_representer(list, _represent_list)
_Dumper.add_representer(float, _represent_float)


def dump_yaml(data: dict) -> str:
    """Deterministic YAML text: keys in insertion order, floats exact, short lists inline."""
    return yaml.dump(plain(data), Dumper=_Dumper, sort_keys=False, allow_unicode=True,
                     default_flow_style=False, width=100)


def write_yaml(path: str | Path, data: dict) -> Path:
    """Write ``data`` as YAML atomically."""
    return write_text_atomic(path, dump_yaml(data))
