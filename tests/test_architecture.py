"""Imports point one way: numerics never import io, cli, workflows, report or typer."""

import ast
from pathlib import Path

PKG = Path(__file__).resolve().parent.parent / "atbmw_tool"
NUMERICS = ["linalg.py", "models.py", "errors.py", "design", "simulate", "identify"]
FORBIDDEN = {"atbmw_tool.io", "atbmw_tool.cli", "atbmw_tool.workflows", "atbmw_tool.report",
             "atbmw_tool.paper", "typer", "pyarrow", "pydantic", "yaml", "rich"}
# Allowed only inside a function (a lazy conversion helper such as SimResult.to_dataframe).
LAZY_ONLY = {"pandas", "matplotlib"}


def _imports(path: Path):
    tree = ast.parse(path.read_text())
    pkg_parts = ["atbmw_tool", *path.relative_to(PKG).parent.parts]
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                yield a.name
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = pkg_parts[: len(pkg_parts) - node.level + 1]
                yield ".".join(base + ([node.module] if node.module else []))
            else:
                yield node.module


def test_numerics_do_not_import_outer_layers():
    files = []
    for entry in NUMERICS:
        p = PKG / entry
        if not p.exists():
            continue
        files += list(p.rglob("*.py")) if p.is_dir() else [p]
    bad = []
    for f in files:
        for mod in _imports(f):
            if any(mod == x or mod.startswith(x + ".") for x in FORBIDDEN):
                bad.append(f"{f.relative_to(PKG)} imports {mod}")
        for node in ast.parse(f.read_text()).body:
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                names = [node.module or ""]
            else:
                continue
            bad += [f"{f.relative_to(PKG)} imports {n} at module top" for n in names
                    if n.split(".")[0] in LAZY_ONLY]
    assert not bad, bad


def test_matplotlib_never_imported_at_module_top():
    for f in PKG.rglob("*.py"):
        tree = ast.parse(f.read_text())
        for node in tree.body:
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                names = [a.name for a in node.names] if isinstance(node, ast.Import) else [node.module or ""]
                assert not any(n.startswith("matplotlib") for n in names), f


def test_cli_uses_public_layers_only():
    for f in (PKG / "cli").rglob("*.py"):
        for mod in _imports(f):
            assert not mod.startswith(("atbmw_tool.design", "atbmw_tool.linalg")), (f, mod)
