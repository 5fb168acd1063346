"""Docstrings agree with signatures, and every public API object has a runnable example.

Modelled on python-control's ``control/tests/docstrings_test.py``: each parameter of a
public function is documented in its numpydoc ``Parameters`` section, and nothing is
documented that the signature lacks. The examples themselves run as doctests
(``make test`` passes ``--doctest-modules`` over the package and the README).
"""

import doctest
import importlib
import inspect
import pkgutil
import re

import pytest

import atbmw_tool as at

API = [n for n in at.__all__ if n != "__version__"]


def _section(doc: str, title: str) -> list[str]:
    """The lines of a numpydoc section, up to the next ``Title`` / ``-----`` header."""
    lines = inspect.cleandoc(doc).splitlines()
    is_rule = [bool(re.fullmatch(r"-{3,}", ln.strip())) for ln in lines] + [False]
    for i in range(len(lines) - 1):
        if lines[i].strip() == title and is_rule[i + 1]:
            out = []
            for k in range(i + 2, len(lines)):
                if is_rule[k + 1]:
                    break
                out.append(lines[k])
            return out
    return []


def documented_parameters(doc: str) -> list[str]:
    """Names from the numpydoc Parameters section (``a, b : float`` gives both)."""
    names = []
    for line in _section(doc, "Parameters"):
        if line and not line.startswith(" "):
            head = line.split(" : ")[0].strip()
            names += [n.strip().lstrip("*") for n in head.split(",") if n.strip()]
    return names


@pytest.mark.parametrize("name", API)
def test_public_name_has_docstring_with_example(name):
    obj = getattr(at, name)
    doc = inspect.getdoc(obj) or ""
    assert doc, f"{name} has no docstring"
    assert "Examples\n--------" in doc, f"{name} has no Examples section"
    assert ">>>" in doc.split("Examples\n--------", 1)[1], f"{name}'s Examples has no doctest"


@pytest.mark.parametrize("name", [n for n in API if callable(getattr(at, n))])
def test_documented_parameters_match_signature(name):
    obj = getattr(at, name)
    try:
        sig = inspect.signature(obj)
    except (TypeError, ValueError):
        pytest.skip(f"{name} has no introspectable signature")
    params = [p.name for p in sig.parameters.values() if p.name != "self"
              and p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD)]
    doc = inspect.getdoc(obj) or ""
    documented = documented_parameters(doc)
    if inspect.isclass(obj):  # a result class documents its fields as Attributes
        documented += documented_parameters(doc.replace("Attributes\n----------", "Parameters\n----------"))
    if issubclass(type(obj), type) and issubclass(obj, BaseException):
        params = [p for p in params if p != "args"]
    missing = [p for p in params if p not in documented]
    extra = [d for d in documented if d not in params and d not in
             [p.name for p in sig.parameters.values()]]
    assert not missing, f"{name}: parameters not documented: {missing}"
    assert not extra, f"{name}: documented but not in the signature: {extra}"


def test_the_package_has_at_least_15_doctests():
    finder = doctest.DocTestFinder()
    count = 0
    for mod in pkgutil.walk_packages(at.__path__, "atbmw_tool."):
        if mod.name.endswith("__main__"):
            continue
        module = importlib.import_module(mod.name)
        count += sum(1 for t in finder.find(module) if t.examples)
    assert count >= 15, count


def test_parameter_parser_reads_numpydoc():
    doc = """Summary.

    Parameters
    ----------
    a, b : float
        Two.
    c : int, optional

    Returns
    -------
    x : float
    """
    assert documented_parameters(doc) == ["a", "b", "c"]
