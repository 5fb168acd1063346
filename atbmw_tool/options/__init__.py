"""Every option of the tool, in one place that the CLI, the API and the numerics share.

:mod:`.choices` holds the enumerations, ranges and checks (the CLI builds its choices from
the enumerations, Typer accepts ``str`` enums, and the numerics validate against the same
objects, so a choice or a range can never drift between them; each check raises the
bad-input error of its layer naming the field) and :class:`SimulationOptions`;
:mod:`.commands` one options object per command.
"""

from . import choices, commands
from .choices import *  # noqa: F403 - the names of choices.__all__
from .commands import *  # noqa: F403 - the names of commands.__all__

__all__ = choices.__all__ + commands.__all__
