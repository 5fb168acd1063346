"""The number and matrix types every spec is made of, and the strict base model.

Numbers are strict (a string is never a number), finite, and bounded by :data:`MAX_ABS`
in magnitude, so a typo cannot turn into an overflow deep inside a solver.
"""

from __future__ import annotations

from typing import Annotated

from pydantic import BaseModel, ConfigDict, Field

__all__ = ["MAX_ABS", "Number", "PositiveNumber", "Row", "Matrix", "Complex", "Strict",
           "rectangular", "rectangular_weight"]

#: Largest magnitude accepted for any number in a spec.
MAX_ABS = 1e15

Number = Annotated[float, Field(strict=True, allow_inf_nan=False, ge=-MAX_ABS, le=MAX_ABS)]
PositiveNumber = Annotated[float, Field(strict=True, allow_inf_nan=False, gt=0, le=MAX_ABS)]
Row = list[Number]
Matrix = list[Row]
Complex = Annotated[list[Number], Field(min_length=2, max_length=2)]


class Strict(BaseModel):
    # defer_build: a spec's validator is built when it first validates, so a command pays
    # for the two or three kinds it reads, not for all of them at import.
    model_config = ConfigDict(extra="forbid", frozen=True, defer_build=True)


def rectangular(name: str, m: list[list[float]]) -> list[list[float]]:
    """``m`` if it is a non-empty rectangular nested list; else a ValueError naming ``name``.

    Examples
    --------
    >>> rectangular("A", [[1.0, 2.0], [3.0]])
    Traceback (most recent call last):
    ...
    ValueError: A is ragged: row 1 has 1 entries, row 0 has 2
    """
    if not m or not m[0]:
        raise ValueError(f"{name} must be a non-empty nested list of numbers")
    width = len(m[0])
    for i, row in enumerate(m):
        if len(row) != width:
            raise ValueError(f"{name} is ragged: row {i} has {len(row)} entries, row 0 has {width}")
    return m


def rectangular_weight(value, info):
    """A weight given as a full matrix must be rectangular (its size is checked at design).

    Examples
    --------
    >>> class Info: field_name = "q"
    >>> rectangular_weight([1.0, 2.0], Info())
    [1.0, 2.0]
    """
    if isinstance(value, list) and value and isinstance(value[0], list):
        rectangular(info.field_name, value)
    return value
