"""Error types of atbmw.

Every error the tool raises on purpose is an :class:`AtbmwError`. It carries the
file and the field it is about, so the CLI can print one line of the form
``FILE: field.path: what is wrong (what to do)``. This module never imports typer.
"""

from __future__ import annotations


class AtbmwError(Exception):
    """Base class of every error atbmw raises on purpose.

    Parameters
    ----------
    message : str
        What is wrong.
    source : str, optional
        The file (or other input) the error is about.
    field : str, optional
        Dotted path of the offending field inside that input, e.g. ``gains.K_x``.
    hint : str, optional
        What the user can do about it.

    Examples
    --------
    >>> from atbmw_tool.errors import AtbmwError, SpecError
    >>> err = SpecError("must be positive", source="B.yaml", field="uie.tau", hint="use 0.01")
    >>> err.one_line()
    'B.yaml: uie.tau: must be positive (use 0.01)'
    >>> isinstance(err, AtbmwError) and isinstance(err, ValueError)
    True
    """

    def __init__(
        self,
        message: str,
        *,
        source: str | None = None,
        field: str | None = None,
        hint: str | None = None,
    ) -> None:
        super().__init__(message)
        self.message = message
        self.source = source
        self.field = field
        self.hint = hint

    def with_context(self, *, source: str | None = None, field: str | None = None) -> "AtbmwError":
        """Fill in the source (and a field prefix) if not already set; returns self."""
        if source is not None and self.source is None:
            self.source = source
        if field:
            self.field = f"{field}.{self.field}" if self.field else field
        return self

    def one_line(self) -> str:
        """The error as one line: ``FILE: field: message (hint)``."""
        parts = [p for p in (self.source, self.field) if p]
        text = " ".join(self.message.split())
        if self.hint:
            text += f" ({' '.join(self.hint.split())})"
        return ": ".join([*parts, text])

    def __str__(self) -> str:  # pragma: no cover - trivial
        return self.one_line()


class InputError(AtbmwError, ValueError):
    """Bad input: a spec, log, option or argument the tool refuses (also a ``ValueError``)."""


class SpecError(InputError):
    """A spec file (YAML) is missing, unreadable or invalid.

    Parameters
    ----------
    message : str
        What is wrong.
    source : str, optional
        The spec file.
    field : str, optional
        Dotted path of the offending field inside it, e.g. ``uie.tau``.
    hint : str, optional
        What the user can do about it.

    Examples
    --------
    >>> import atbmw_tool as at
    >>> err = at.SpecError("must be positive", source="B.yaml", field="uie.tau")
    >>> err.one_line(), isinstance(err, at.AtbmwError), isinstance(err, ValueError)
    ('B.yaml: uie.tau: must be positive', True, True)
    """


class DataError(InputError):
    """A log (Parquet, CSV, .mat) or a signal array is unusable."""


class UsageError(DataError):
    """An option's value does not follow its grammar or names nothing the option accepts: a
    usage error of the command line (the CLI exits 2, as for an unknown option)."""


class DesignError(InputError):
    """A design input is invalid (weights, model, assumption violated)."""


class SimulationError(InputError):
    """A simulation input or option is invalid."""


class WingError(InputError):
    """A wing's truss is invalid: an unknown node, a zero-length member, a mechanism."""


class IdentificationError(InputError):
    """An identification input or option is invalid."""


class ExpressionError(InputError):
    """A disturbance or reference expression is not in the whitelisted grammar."""


class NumericalFailure(AtbmwError, RuntimeError):
    """A computation ran on valid input and failed (also a ``RuntimeError``)."""


class DesignFailure(NumericalFailure):
    """A design computation failed: no stabilizing Riccati solution, an unstable nominal loop."""


class SimulationFailure(NumericalFailure):
    """A simulation blew up (non-finite state)."""


class IdentificationFailure(NumericalFailure):
    """An identification diverged."""


class CheckFailed(AtbmwError):
    """A verification (robustness check, paper gate) ran and did not pass."""


class AtbmwWarning(UserWarning):
    """A soft problem the user should know about (the CLI prints it as one ``warning:`` line)."""


def user_stacklevel() -> int:
    """The ``stacklevel`` of a warning that points at the first caller outside this package.

    A warning raised deep in the library then names the user's line, and the default filter
    shows it once for that line however many of the library's checks raise it in one call.

    Examples
    --------
    >>> user_stacklevel() >= 1
    True
    """
    import inspect
    from pathlib import Path

    package = str(Path(__file__).resolve().parent)
    frame, level = inspect.currentframe(), 0
    while frame is not None and str(Path(frame.f_code.co_filename).resolve()).startswith(package):
        frame, level = frame.f_back, level + 1
    return max(level, 1)
