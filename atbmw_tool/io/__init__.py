"""File formats: pydantic specs (YAML), logs (Parquet/CSV/.mat), atomic writes.

``load``, ``save`` and friends are resolved lazily from :mod:`atbmw_tool.io.convert`.
"""

__all__ = ["load", "load_model", "load_spec", "provenance", "save", "sha256_file"]


def __getattr__(name: str):
    if name in __all__:
        from . import convert

        return getattr(convert, name)
    raise AttributeError(f"module 'atbmw_tool.io' has no attribute {name!r}")
