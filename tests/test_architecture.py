"""The package's shape: layers, one-way imports, no cycles, no shadowed API names.

The import graph is read from the AST of every module, function-level imports included,
so a cycle hidden in a lazy import is still a cycle. The layering is default-deny: every
module must belong to a layer, so a new module cannot slip past the rules.
"""

import ast
import importlib
import pkgutil
import subprocess
import sys
from pathlib import Path

import pytest

import atbmw_tool

PKG = Path(atbmw_tool.__file__).resolve().parent
ROOT = "atbmw_tool"

#: Layer of every module, by dotted-name prefix (longest match wins); rank = position.
LAYERS = {
    "base": ["atbmw_tool._version", "atbmw_tool._lazy", "atbmw_tool.errors", "atbmw_tool.options", "atbmw_tool.linalg",
             "atbmw_tool.timegrid", "atbmw_tool.stop"],
    # the linear-systems core: nothing above re-derives a response, a loop or a crossing
    "lti": ["atbmw_tool.lti"],
    "models": ["atbmw_tool.models", "atbmw_tool.friction"],
    "analysis": ["atbmw_tool.analysis"],
    "synthesis": ["atbmw_tool.synthesis"],
    "numerics": ["atbmw_tool.tuning", "atbmw_tool.identification", "atbmw_tool.simulation",
                 "atbmw_tool.deploy",  # deploy: the exported controller code
                 "atbmw_tool.sweeps",  # the sweep's numerics ...
                 "atbmw_tool.wing"],  # the truss and its coupled plant
    "io": ["atbmw_tool.io"],
    "report": ["atbmw_tool.reports"],
    "workflows": ["atbmw_tool.workflows",
                  "atbmw_tool.sweeps.engine"],  # ... and its Dask engine (imports distributed)
    "api": ["atbmw_tool.api", "atbmw_tool"],
    # the paper's tables, built on the public API only (test_the_paper_uses_only_the_public_api)
    "paper": ["atbmw_tool.paper"],
    "cli": ["atbmw_tool.cli", "atbmw_tool.__main__"],
}
_ORDER = list(LAYERS)
#: Which layers each layer may import (besides itself): every layer below it, in order.
MAY_IMPORT = {layer: set(_ORDER[:i + 1]) for i, layer in enumerate(_ORDER)}
# The CLI uses the public API and the workflows, plus the shared errors and options.
MAY_IMPORT["cli"] = {"api", "workflows", "paper", "cli", "atbmw_tool.errors", "atbmw_tool.options",
                     "atbmw_tool._version", "atbmw_tool.stop"}
#: Third-party packages that the numerics never import, and those only inside a function.
NUMERICS_FORBIDDEN = {"typer", "pyarrow", "pydantic", "yaml", "rich", "dask", "distributed"}
LAZY_ONLY = {"pandas", "matplotlib"}


def module_files() -> dict[str, Path]:
    out = {}
    for f in sorted(PKG.rglob("*.py")):
        parts = list(f.relative_to(PKG).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join([ROOT, *parts])] = f
    return out


MODULES = module_files()


def layer_of(module: str) -> str | None:
    best, best_len = None, -1
    for layer, prefixes in LAYERS.items():
        for p in prefixes:
            if (module == p or module.startswith(p + ".")) and len(p) > best_len:
                best, best_len = layer, len(p)
    return best


def imports_of(module: str, path: Path):
    """``(imported name, lineno, at_top)`` for every import of a module, resolved to absolute."""
    tree = ast.parse(path.read_text())
    top = {id(n) for n in tree.body}
    is_pkg = path.name == "__init__.py"
    base_parts = module.split(".") if is_pkg else module.split(".")[:-1]
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                yield a.name, node.lineno, id(node) in top
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                anchor = base_parts[: len(base_parts) - node.level + 1]
                target = ".".join(anchor + ([node.module] if node.module else []))
            else:
                target = node.module
            # `from pkg import name` imports the submodule pkg.name when there is one.
            subs = [f"{target}.{a.name}" for a in node.names if f"{target}.{a.name}" in MODULES]
            for t in subs or [target]:
                yield t, node.lineno, id(node) in top


def internal_graph() -> dict[str, set[str]]:
    graph = {m: set() for m in MODULES}
    for m, f in MODULES.items():
        for name, _, _ in imports_of(m, f):
            if name == ROOT or name.startswith(ROOT + "."):
                # The nearest module that exists (a name may be an attribute of a module).
                target = name
                while target not in MODULES and "." in target:
                    target = target.rsplit(".", 1)[0]
                if target != m:
                    graph[m].add(target)
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on, out = {}, {}, [], set(), []
    counter = [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    sys.setrecursionlimit(10000)
    for v in graph:
        if v not in index:
            visit(v)
    return out


def test_every_module_belongs_to_a_layer():
    orphans = [m for m in MODULES if layer_of(m) is None]
    assert not orphans, f"modules without a layer (add them to LAYERS): {orphans}"


def test_no_import_cycles_including_function_level_imports():
    found = cycles(internal_graph())
    assert not found, f"import cycles: {found}"


def test_cycle_finder_finds_a_cycle():
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_imports_point_one_way():
    bad = []
    for m, targets in internal_graph().items():
        src = layer_of(m)
        for t in targets:
            allowed = MAY_IMPORT[src]
            if layer_of(t) not in allowed and t not in allowed and t != ROOT + "._version":
                bad.append(f"{m} ({src}) imports {t} ({layer_of(t)})")
    assert not bad, "\n".join(bad)


def private_imports_of_the_paper(files: dict[str, Path], root: Path = PKG.parent) -> list[str]:
    """Imports of ``atbmw_tool`` submodules outside ``atbmw_tool.paper``, function level included.

    Allowed: ``atbmw_tool`` itself, ``atbmw_tool.paper.*`` (relative ``.x`` within the paper),
    and ``from atbmw_tool import NAME`` (``from .. import NAME``) with NAME in ``__all__``.
    """
    public = set(atbmw_tool.__all__)
    paper = ROOT + ".paper"
    bad = []
    for module, path in files.items():
        base = module.split(".") if path.name == "__init__.py" else module.split(".")[:-1]
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                targets = [(a.name, None) for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                target = node.module or ""
                if node.level:
                    anchor = base[: len(base) - node.level + 1]
                    target = ".".join(anchor + ([node.module] if node.module else []))
                targets = [(target, a.name) for a in node.names]
            else:
                continue
            for target, name in targets:
                if target != ROOT and not target.startswith(ROOT + "."):
                    continue  # numpy, the standard library, ...
                if target == paper or target.startswith(paper + "."):
                    continue
                if target == ROOT and (name is None or name in public):
                    continue
                what = f"from {target} import {name}" if name else f"import {target}"
                bad.append(f"{path.relative_to(root)}:{node.lineno}: {what}")
    return bad


def test_the_paper_uses_only_the_public_api():
    """A user reproducing the paper has what the paper itself uses: ``atbmw_tool``'s API."""
    paper = ROOT + ".paper"
    files = {m: f for m, f in MODULES.items() if m == paper or m.startswith(paper + ".")}
    assert len(files) > 5, sorted(files)
    bad = private_imports_of_the_paper(files)
    assert not bad, "atbmw_tool.paper imports private modules (re-export what it needs from " \
                    "atbmw_tool.api):\n" + "\n".join(bad)


def test_the_paper_check_finds_private_imports(tmp_path):
    src = tmp_path / "atbmw_tool" / "paper" / "x.py"
    src.parent.mkdir(parents=True)
    src.write_text("import atbmw_tool as at\nfrom .. import load, stop\nfrom .gates import Gate\n"
                   "def f():\n    from ..simulation.engine import simulate\n"
                   "    import atbmw_tool.io.convert\n")
    bad = private_imports_of_the_paper({"atbmw_tool.paper.x": src}, root=tmp_path)
    assert [b.split(": ", 1)[1] for b in bad] == [
        "from atbmw_tool import stop", "from atbmw_tool.simulation.engine import simulate",
        "import atbmw_tool.io.convert"], bad


def test_numerics_keep_to_numpy_scipy_control_numba():
    bad = []
    for m, f in MODULES.items():
        if layer_of(m) not in ("base", "lti", "models", "analysis", "synthesis", "numerics"):
            continue
        for name, line, at_top in imports_of(m, f):
            root = name.split(".")[0]
            if root in NUMERICS_FORBIDDEN:
                bad.append(f"{m}:{line} imports {name}")
            if root in LAZY_ONLY and at_top:
                bad.append(f"{m}:{line} imports {name} at module top (import it inside the function)")
    assert not bad, bad


def test_matplotlib_never_imported_at_module_top():
    bad = [f"{m}:{line}" for m, f in MODULES.items() for name, line, top in imports_of(m, f)
           if top and name.split(".")[0] == "matplotlib"]
    assert not bad, bad


def test_no_public_name_is_shadowed_by_a_submodule():
    """Import every module, then every name of ``__all__`` must still be the API object."""
    for mod in pkgutil.walk_packages(atbmw_tool.__path__, ROOT + "."):
        if not mod.name.endswith("__main__"):
            importlib.import_module(mod.name)
    from atbmw_tool import api

    for name in atbmw_tool.__all__:
        obj = getattr(atbmw_tool, name)
        assert type(obj).__name__ != "module", f"atbmw_tool.{name} is a module"
        if name != "__version__":
            assert obj is getattr(api, name), name
            assert callable(obj), name
    top_level = {m.split(".")[1] for m in MODULES if m.count(".") >= 1}
    clash = sorted(top_level & set(atbmw_tool.__all__))
    assert not clash, f"subpackages named like API functions: {clash}"


def test_readme_example_after_every_submodule_import():
    """``at.simulate`` stays the function after every submodule is imported (a subpackage of
    that name once replaced it)."""
    code = ("import importlib, pkgutil, numpy as np, atbmw_tool as at\n"
            "for m in pkgutil.walk_packages(at.__path__, 'atbmw_tool.'):\n"
            "    m.name.endswith('__main__') or importlib.import_module(m.name)\n"
            "ctrl = at.design_uie_lqg(at.load('datasets/paper/models/B_catI.yaml'))\n"
            "t = np.arange(0, 2, 1e-3); r = np.where(t > .5, 5., 0.)\n"
            "print(at.simulate(ctrl, at.load('datasets/paper/models/B_catII.yaml'), t, r).y.size)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=PKG.parent, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "2000"


@pytest.mark.parametrize("limit_lines, what", [(80, "function"), (600, "module")])
def test_size_limits(limit_lines, what):
    """No function over ~80 lines (docstring excluded), no module over ~600 lines."""
    big = []
    for m, f in MODULES.items():
        text = f.read_text()
        if what == "module":
            n = len(text.splitlines())
            if n > limit_lines:
                big.append((n, m))
            continue
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                n = node.end_lineno - node.lineno + 1
                first = node.body[0]
                if isinstance(first, ast.Expr) and isinstance(getattr(first, "value", None),
                                                              ast.Constant):
                    n -= first.end_lineno - first.lineno + 1
                if n > limit_lines:
                    big.append((n, f"{m}.{node.name}"))
    assert not big, sorted(big, reverse=True)


#: The public convenience functions keep their keyword options (as scipy's and python-control's
#: do) and build the command's options object: their modules are exempt from the cap below.
_KEYWORD_API = ("atbmw_tool.api", "atbmw_tool.api_runs")
#: At most this many named parameters (positional and keyword-only; self, cls, *args and
#: **kwargs not counted, and not allowed as a way around it) per function.
MAX_PARAMETERS = 8


def _is_typer_command(node) -> bool:
    """A function decorated ``@app.command(...)`` / ``@group.callback(...)``: a Typer signature."""
    for d in node.decorator_list:
        f = d.func if isinstance(d, ast.Call) else d
        if isinstance(f, ast.Attribute) and f.attr in ("command", "callback"):
            return True
    return False


def test_no_function_takes_more_than_eight_parameters():
    """A command's options travel as one options object (atbmw_tool/options/), built once by
    the CLI and the public API; numerics take cohesive groups (NamedTuples, frozen dataclasses)."""
    over, bags = [], []
    for m, f in MODULES.items():
        for node in ast.walk(ast.parse(f.read_text())):
            if not isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                continue
            a = node.args
            if a.kwarg is not None and (m.startswith(ROOT + ".workflows") or m in _KEYWORD_API):
                bags.append(f"{m}.{node.name}")
            if _is_typer_command(node) or (m in _KEYWORD_API and not node.name.startswith("_")):
                continue
            names = [x.arg for x in a.posonlyargs + a.args + a.kwonlyargs
                     if x.arg not in ("self", "cls")]
            if len(names) > MAX_PARAMETERS:
                over.append((len(names), f"{m}.{node.name}"))
    assert not over, sorted(over, reverse=True)
    assert not bags, f"options passed as **kwargs through the API or a workflow: {bags}"


def test_cli_start_does_not_import_the_numerics():
    code = ("import sys; from atbmw_tool.cli.app import app\n"
            "heavy = [m for m in ('scipy', 'control', 'pandas', 'pyarrow', 'matplotlib', 'numba', "
            "'dask', 'atbmw_tool.synthesis', 'atbmw_tool.analysis', 'atbmw_tool.tuning', 'atbmw_tool.simulation') if m in sys.modules]\n"
            "print(','.join(heavy))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "", f"CLI start imports {out.stdout.strip()}"


def test_long_signatures_are_keyword_only():
    """Past eight parameters, the rest are keyword-only (Typer commands and numba kernels,
    which take no keyword-only arguments, are exempt)."""
    bad = []
    for m, f in MODULES.items():
        if layer_of(m) == "cli":
            continue
        for node in ast.walk(ast.parse(f.read_text())):
            if not isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                continue
            if any("njit" in ast.unparse(d) or "jit" in ast.unparse(d) for d in node.decorator_list):
                continue
            positional = [a.arg for a in node.args.posonlyargs + node.args.args
                          if a.arg not in ("self", "cls")]
            if len(positional) > 8:
                bad.append(f"{m}.{node.name}: {len(positional)} positional parameters")
    assert not bad, bad



def test_test_files_are_named_by_subject():
    """Tests are filed by what they test (docs/testing.md, section 4), never by an issue,
    a wave or where a bug was found."""
    import re

    origin = re.compile(r"issue|wave|bug|first_use|silent_wrong|regression|\d{2,}")
    tests = Path(__file__).resolve().parent
    named = [p.name for p in tests.glob("test_*.py") if origin.search(p.stem)]
    assert not named, f"test files named after an origin, not a subject: {named}"
    listed = (tests.parent / "docs" / "testing.md").read_text()
    unlisted = [p.name for p in tests.glob("test_*.py") if p.name not in listed]
    assert not unlisted, f"test files missing from docs/testing.md's table of subjects: {unlisted}"



#: Models of io/specs.py still written out over a numerics dataclass's fields, and why.
SPEC_DUPLICATES_LEFT = {
    ("ControllerSpec", "UieLqgController"): "file spec: header, model, sizes checked across blocks",
    ("PidSpec", "PidController"): "file spec: header, model, the gains block beside form and dt",
    ("FrictionSpec", "Friction"): "its descriptions and unit bounds are not field metadata yet",
    ("SignalSpec", "Signal"): "its length bounds are not field metadata yet",
}


def test_no_spec_model_restates_a_dataclass_field_list():
    """A spec block holding the fields of a numerics dataclass (models, friction, synthesis) is
    derived from it by ``io.derived.spec_model``, not written out again in io/specs.py: no model
    written there has all the fields of such a dataclass, or of one of its blocks."""
    import dataclasses

    import pydantic

    from atbmw_tool.io import specs

    modules = ["atbmw_tool.models", "atbmw_tool.friction"] + [
        f"atbmw_tool.synthesis.{m.name}" for m in pkgutil.iter_modules([str(PKG / "synthesis")])]
    blocks = {}  # (dataclass, block) -> its field names
    for name in modules:
        for cls in vars(importlib.import_module(name)).values():
            if isinstance(cls, type) and dataclasses.is_dataclass(cls) and cls.__module__ == name:
                for f in dataclasses.fields(cls):
                    blocks.setdefault((cls.__name__, f.metadata.get("block")), set()).add(f.name)
    written = {n: set(c.model_fields) for n, c in vars(specs).items()  # not derived nor inherited
               if isinstance(c, type) and issubclass(c, pydantic.BaseModel)
               and c.__module__ == specs.__name__ and not hasattr(c, "__dataclass__")}
    found = {(model, cls) for model, fields in written.items()
             for (cls, _), names in blocks.items() if len(names) > 1 and names <= fields}
    assert found <= set(SPEC_DUPLICATES_LEFT), sorted(found - set(SPEC_DUPLICATES_LEFT))
    assert found == set(SPEC_DUPLICATES_LEFT), f"derived now: {set(SPEC_DUPLICATES_LEFT) - found}"
