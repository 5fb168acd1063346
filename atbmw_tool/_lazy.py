"""Lazy re-exports of a package's names from its modules (PEP 562).

A package that re-exports names this way loads a module only when one of its names is first
used, so a command that needs one does not pay for the others.
"""

from __future__ import annotations

import importlib


def lazy_exports(package: str, exports: dict[str, tuple[str, ...]]):
    """``(__all__, __getattr__, __dir__)`` of ``package``, exporting ``exports`` lazily.

    Parameters
    ----------
    package : str
        The package's ``__name__``.
    exports : dict of str to tuple of str
        Module name (relative to the package) -> the names it exports.

    Returns
    -------
    tuple
        ``__all__`` (sorted names), and the module-level ``__getattr__`` and ``__dir__``.

    Examples
    --------
    >>> all_, getattr_, dir_ = lazy_exports("atbmw_tool.lti", {"roots": ("find_root",)})
    >>> all_, getattr_("find_root").__name__
    (['find_root'], 'find_root')
    """
    where = {name: module for module, names in exports.items() for name in names}
    names = sorted(where)

    def __getattr__(name: str):
        module = where.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        return getattr(importlib.import_module(f".{module}", package), name)

    def __dir__():
        return names

    return names, __getattr__, __dir__
