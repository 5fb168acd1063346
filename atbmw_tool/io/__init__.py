"""File formats: pydantic specs (YAML), logs (Parquet/CSV/.mat), atomic writes."""

from .convert import load, load_model, load_spec, provenance, save, sha256_file

__all__ = ["load", "load_model", "load_spec", "provenance", "save", "sha256_file"]
