"""The conventions every command follows, applied in one place rather than option by option.

Every command of the app is an :class:`AtbmwCommand` (:class:`AtbmwTyper` makes it the
default class), which, when Typer builds it:

* adds ``-q/--quiet`` unless the command declares ``quiet`` itself; :func:`quiet` tells the
  progress displays (and a command) whether it was given, and the command's standard output
  is held back to its result, its ``wrote ...`` line (else its last line; not with
  ``--json``, whose object is the result);
* closes the help with the command's examples and its "Exit status" paragraph
  (:mod:`atbmw_tool.cli.help_texts`);
* names every value by what it is (``PLANT.yaml``, ``RUN.parquet``, ``LO HI``, ``DEG``), never
  by a Python type: :data:`METAVARS` by parameter name, :data:`COMMAND_METAVARS` per command,
  then a fallback by type for an option not listed;
* keeps an old spelling of an option working for one release as a hidden alias
  (:data:`ALIASES`), with one warning line naming the new spelling once the command has
  succeeded (a failure stays one error line).

``-h`` is accepted as well as ``--help`` (the app's context settings, inherited by every
command).
"""

from __future__ import annotations

from typing import NamedTuple

import typer
from typer.core import TyperArgument, TyperCommand, TyperGroup, TyperOption

from . import help_texts

#: The app's context settings: -h as well as --help, on every command.
CONTEXT_SETTINGS = {"help_option_names": ["-h", "--help"]}

QUIET_HELP = ("Print only the result line ('wrote ...'; errors and warnings still print); no "
              "progress display.")

#: Metavars by parameter name (any command).
METAVARS = {
    "controller": "CONTROLLER.yaml", "plant": "PLANT.yaml", "model": "MODEL.yaml",
    "config": "DESIGN.yaml", "run": "RUN.parquet", "run_I": "RUN_I.parquet",
    "run_II": "RUN_II.parquet", "runs": "RUN.parquet", "log": "LOG", "validation": "LOG",
    "directory": "DIR", "u_limits": "LO HI", "t_range": "T0 T1", "dt": "S",
    "bandwidth": "W", "wc": "W", "phase_margin": "DEG", "min_phase_margin": "DEG",
    "gain_margin": "DB", "min_gain_margin": "DB", "max_sensitivity": "MS",
    "min_delay_margin": "S", "delay_margin": "S", "u_max": "U", "step": "A", "max_step": "A",
    "settling_time": "S", "max_overshoot": "PERCENT", "overshoot": "PERCENT",
    "u_noise_rms": "U", "roll_off": "DB", "robust_to": "PLANT.yaml|identified",
    "b": "B", "c": "C", "form": "pidf|pid|pi|pd", "time": "COLUMN", "input": "COLUMN",
    "input_col": "COLUMN", "output_col": "COLUMN", "time_col": "COLUMN", "y_column": "COLUMN",
    "time_unit": "s|ms|us|ns", "decimal": "CHAR", "input_unit": "UNIT", "output_unit": "UNIT",
    "fix": "NAME=VALUE", "order": "N", "max_memory": "GB", "reference": "REF",
    "actuator": "NAME", "disturbance": "EXPR", "quantization": "Q", "noise_std": "STD",
    "seed": "K", "duration": "S", "scenario": "SCENARIO", "y0": "Y", "y_init": "Y",
    "threshold": "FRACTION", "tolerance": "U", "fmt": "FORMAT", "precision": "double|float",
    "name": "NAME", "title": "TEXT", "label": "KEY=TEXT", "spec": "GATE", "wind_tunnel": "DIR",
    "identified": "MODEL.yaml", "jobs": "N", "index": "DIR", "sweep": "DIR", "plot": "DIR",
    "perturb": "NAME=±P%", "sigma_limit": "SIGMA", "plants": "MODEL.yaml|DIR",
    "extra_lag": "TAU_MIN:TAU_MAX", "delay": "D_MIN:D_MAX", "n": "N", "workers": "N",
    "scheduler": "tcp://HOST:PORT", "chunk": "N", "data": "DIR", "stage": "STAGE",
    "synthetic": "DIR", "models": "DIR", "only": "NAME", "position": "MM", "u0": "V",
    "force": "NEWTON", "robust_to_delay": "D", "robust_to_lag": "TAU",
    "friction": "TERMS", "loop": "pd:kp=KP,kv=KV", "physical": "gtau=G",
    "friction_smoothing": "V_S",
}

#: Metavars that differ by command (what ``-o`` writes, above all).
COMMAND_METAVARS = {
    "design": {"output": "CONTROLLER.yaml"}, "tune-pid": {"output": "PID.yaml"},
    "identify": {"output": "MODEL.yaml", "log": "LOG.parquet|csv|mat",
                 "reference": "COLUMN", "delay": "auto|SECONDS"},
    "linearize": {"output": "MODEL.yaml"}, "simulate": {"output": "RUN.parquet|csv"},
    "replay": {"output": "RUN.parquet", "log": "LOG.parquet"}, "export": {"output": "DIR", "fmt": "c|mat|json|fmu", "fmi": "2|3"},
    "sweep": {"output": "DIR"}, "report": {"output": "DIR"}, "paper": {"output": "DIR"},
    "schema": {"output": "DIR"}, "datasets generate": {"output": "DIR"}, "datasets lead-screw": {"output": "DIR"},
    "margins": {"plot": "FILE.png"}, "init": {"actuator": "NAME=LOG"},
}


class Alias(NamedTuple):
    """An option's old spelling, kept hidden for one release."""

    old: str
    target: str  # the parameter it sets
    new: str     # its spelling now
    why: str = ""


#: Old spellings by command.
ALIASES = {
    "design": (Alias("-c", "config", "--config", "-c means --controller in every command"),),
    "replay": (Alias("--y-column", "y_column", "--output-col", "the output column is "
                     "--output-col (--y) in every command"),),
}


def quiet() -> bool:
    """Whether the running command was given ``-q/--quiet``."""
    return _state["quiet"]


_state = {"quiet": False}


class AtbmwCommand(TyperCommand):
    """A Typer command with the conventions of this module (see the module's docstring)."""

    prefix = ""  # the group's name and a space, for a subcommand ("datasets ")

    def __init__(self, name, *, params=None, epilog=None, **kwargs):
        path = f"{self.prefix}{name}"
        params = list(params or [])
        names = {p.name for p in params}
        self._injected = []
        if "quiet" not in names:
            params.append(TyperOption(param_decls=["-q", "--quiet", "quiet"], is_flag=True,
                                      default=False, help=QUIET_HELP))
            self._injected.append("quiet")
        self._aliases = []
        by_name = {p.name: p for p in params}
        for alias in ALIASES.get(path, ()):
            target = by_name[alias.target]
            key = f"old_spelling_of_{alias.target}"
            params.append(TyperOption(param_decls=[alias.old, key], type=target.type,
                                      multiple=target.multiple, nargs=target.nargs, hidden=True))
            self._aliases.append((key, alias))
        overrides = COMMAND_METAVARS.get(path, {})
        for p in params:
            if p.metavar is None and not getattr(p, "is_flag", False):
                p.metavar = overrides.get(p.name) or METAVARS.get(p.name) or _fallback(p)
        super().__init__(name, params=params, epilog=epilog or help_texts.epilog(path), **kwargs)
        self.command_path_name = path

    def collect_usage_pieces(self, ctx):
        """``[OPTIONS] MODEL.yaml``: arguments by their metavar, ``[X]...`` when optional."""
        pieces = [self.options_metavar] if self.options_metavar else []
        for p in self.get_params(ctx):
            if isinstance(p, TyperArgument):
                var = p.metavar or p.name.upper()
                var = var if p.required else f"[{var}]"
                pieces.append(var + ("..." if p.nargs != 1 else ""))
        return pieces

    def invoke(self, ctx):
        _state["quiet"] = bool(ctx.params.get("quiet", False))
        for key in self._injected:
            ctx.params.pop(key, None)
        notes = []
        for key, alias in self._aliases:
            value = ctx.params.pop(key, None)
            if value is None or value == ():
                continue
            if ctx.params.get(alias.target) not in (None, ()):
                raise typer.BadParameter(f"{alias.old} is the old spelling of {alias.new}: give "
                                         "one of them", param_hint=alias.new)
            notes.append(f"warning: {alias.old} is the old spelling of {alias.new} "
                         f"({alias.why}); use {alias.new}: {alias.old} goes in the next release")
            ctx.params[alias.target] = value
        try:
            if _state["quiet"] and not ctx.params.get("as_json"):
                result = _last_line_only(super().invoke, ctx)
            else:
                result = super().invoke(ctx)
        finally:
            _state["quiet"] = False  # one invocation's flag (CliRunner runs many in a process)
        for note in notes:  # after success only: an error stays one line
            typer.echo(note, err=True)
        return result


def _last_line_only(invoke, ctx):
    """Run the command with its standard output held back, then print its result: its
    ``wrote ...`` line(s), else its last line; errors and warnings go to stderr as they come."""
    import contextlib
    import io
    import sys

    held = io.StringIO()
    try:
        with contextlib.redirect_stdout(held):
            return invoke(ctx)
    finally:
        lines = [x for x in held.getvalue().splitlines() if x.strip()]
        result = [x for x in lines if x.startswith("wrote ")] or lines[-1:]
        if result:
            sys.stdout.write("\n".join(result) + "\n")


def _fallback(param) -> str:
    """A metavar from the parameter's type, for an option no table lists."""
    choices = getattr(param.type, "choices", None)
    if choices:
        return "|".join(str(getattr(c, "value", c)) for c in choices)
    kind = getattr(param.type, "name", "")
    word = {"float": "X", "integer": "N", "int": "N", "path": "FILE", "boolean": "BOOL"}
    one = word.get(kind.split()[0] if kind else "", "TEXT")
    if "dir" in (param.name or ""):
        one = "DIR"
    return " ".join([one] * param.nargs) if param.nargs > 1 else one


def first_sentence(text: str) -> str:
    """The first sentence of a help text, whole (``eq. 17-18`` does not end it).

    Examples
    --------
    >>> first_sentence("Normalized tracking error (NRTE, eq. 17-18) between two runs. More.")
    'Normalized tracking error (NRTE, eq. 17-18) between two runs.'
    """
    import re

    para = " ".join((text or "").strip().split("\n\n")[0].split())
    m = re.search(r"\.(?=\s+[A-Z(`])", para)
    return para[:m.start() + 1] if m else para


def command_summary(full: str, cmd) -> str:
    """The one-line summary of command ``full`` (``"wing simulate"``) that ``atbmw -h`` and the
    docs list: its line in ``help_texts.SUMMARIES``, else its help's first sentence.

    Examples
    --------
    >>> from types import SimpleNamespace
    >>> command_summary("nrte", None)
    "The paper's normalized tracking error (eq. 17-18) of two runs."
    >>> command_summary("no-such", SimpleNamespace(help="Do one thing. Then more.", short_help=None))
    'Do one thing.'
    """
    return help_texts.SUMMARIES.get(full) or first_sentence(cmd.help or cmd.short_help or "")


class AtbmwGroup(TyperGroup):
    """A command group whose help lists the commands in pipeline order (:data:`help_texts.PIPELINE`,
    then the tools), each with its help's whole first sentence, and closes with examples."""

    prefix = ""

    def list_commands(self, ctx):
        order = help_texts.PIPELINE + help_texts.TOOLS if not self.prefix else help_texts.GROUP_ORDER
        names = list(self.commands)
        return sorted(names, key=lambda n: (order.index(n) if n in order else len(order), n))

    def format_commands(self, ctx, formatter):
        rows = {"Pipeline": [], "Tools": []}
        for name in self.list_commands(ctx):
            cmd = self.get_command(ctx, name)
            if cmd is None or cmd.hidden:
                continue
            where = "Tools" if name in help_texts.TOOLS and not self.prefix else "Pipeline"
            full = f"{self.prefix}{name}".strip()
            rows[where].append((name, command_summary(full, cmd)))
        if self.prefix:  # a sub-group: one list, in its own order
            rows = {"Commands": rows["Pipeline"]}
        for title, items in ((k, v) for k, v in rows.items() if v):
            with formatter.section(title):
                formatter.write_dl(items, col_max=16)

    def format_epilog(self, ctx, formatter):
        text = help_texts.group_epilog(self.prefix.strip())
        if text:
            formatter.write_paragraph()
            formatter.write_text(text)


class AtbmwTyper(typer.Typer):
    """A Typer app whose commands are :class:`AtbmwCommand` s (named ``prefix`` + name) and
    whose help is an :class:`AtbmwGroup`'s."""

    def __init__(self, *args, prefix: str = "", **kwargs):
        kwargs.setdefault("context_settings", CONTEXT_SETTINGS)
        kwargs.setdefault("cls", type("AtbmwGroup", (AtbmwGroup,),
                                      {"prefix": f"{prefix} " if prefix else ""}))
        super().__init__(*args, **kwargs)
        self._command_class = type("AtbmwCommand", (AtbmwCommand,),
                                   {"prefix": f"{prefix} " if prefix else ""})

    def command(self, name=None, **kwargs):
        kwargs.setdefault("cls", self._command_class)
        return super().command(name, **kwargs)


def command_names(app) -> list[str]:
    """Every command's full name (``"datasets generate"``), in help order."""
    group = typer.main.get_command(app)
    out = []
    for name, cmd in sorted(group.commands.items()):
        subs = getattr(cmd, "commands", None)
        out += [f"{name} {s}" for s in sorted(subs)] if subs else [name]
    return out
