"""The examples and the "Exit status" paragraph of every command's help.

One entry per command (its full name: ``"datasets generate"``), in the order in which the
examples run: each example may use files an earlier one wrote (``B.yaml`` is the first
``design`` example's), all from the root of a checkout of the repository. The help-example
test (``tests/test_shell_examples.py``) runs them all, in this order, in a temporary copy of
the repository; ``tests/test_cli_conventions.py`` checks that every command has an entry.

An example is a comment (what it shows) and one or more command lines; a long line may go on
after a trailing backslash, as in a shell.
"""

from __future__ import annotations

import textwrap
from typing import NamedTuple

#: Paths of the examples.
B_I = "datasets/paper/models/B_catI.yaml"
B_II = "datasets/paper/models/B_catII.yaml"
CONFIG_B = "datasets/paper/configs/table_II_B.yaml"
LOG_B = "datasets/synthetic/B_catI_prbs_40dB"


class Help(NamedTuple):
    """A command's examples ``((comment, lines), ...)`` and what its exit codes 1 mean."""

    examples: tuple
    failure: str = "bad input: one line on stderr names the file, the field and the fix"
    #: Exit 1 may leave an output (the command's failure says which); else nothing is written.
    written: bool = False


#: The exit codes every command shares; ``{failure}`` is the command's own meaning of 1.
EXIT_STATUS = (("0", "success"),
               ("1", "{failure}"),
               ("2", "usage error: an unknown option, a missing argument, an option value "
                     "outside its grammar"),
               ("130", "interrupted (143: SIGTERM); every output is complete or absent"))

HELP: dict[str, Help] = {
    "schema": Help(examples=(
        ("the JSON Schemas of every spec, for an editor", ("atbmw schema -o configs/schemas",)),
    )),
    "datasets generate": Help(examples=(
        ("PRBS and chirp logs of one Table I model (60 s at 1 kHz, 40 and 20 dB SNR)",
         ("atbmw datasets generate --model B_catI -o datasets/synthetic",)),
    )),
    "datasets lead-screw": Help(examples=(
        ("the logs of a lead-screw actuator to try identification on (PRBS and chirp, 10 s)",
         ("atbmw datasets lead-screw -o lead_screw --seed 1 --duration 10",)),
    )),
    "identify": Help(examples=(
        ("a model from a PRBS log, judged on a second log",
         (f"atbmw identify {LOG_B}_estimation.parquet \\",
          f"    --validation {LOG_B}_validation.parquet -o B_id.yaml",)),
        ("the fit summary as JSON", (f"atbmw identify {LOG_B}_estimation.parquet -q --json -o B_id.yaml",)),
        ("a dead time, a drive lag and friction estimated together (the lead screw's logs)",
         ("atbmw identify lead_screw/lead_screw_prbs.parquet --structure lag --delay auto \\",
          "    --friction coulomb -o screw.yaml",)),
    ), failure="bad input (nothing is written), or a fit that did not converge: its model is "
               "written, marked success: false, for inspection (--allow-poor-fit exits 0)",
       written=True),
    "design": Help(examples=(
        ("the paper's weights (Table II, actuator B)",
         (f"atbmw design {B_I} --config {CONFIG_B} -o B.yaml",)),
        ("by targets: a 12 rad/s loop that also holds on the Category II plant, as JSON",
         (f"atbmw design {B_I} --bandwidth 12 --robust-to {B_II} --json -o B_targets.yaml",)),
    ), failure="bad input, or targets that no design meets (the binding target is named; "
               "--best-effort writes the closest design)"),
    "tune-pid": Help(examples=(
        ("a PIDF tuned to a 60 deg phase margin", (f"atbmw tune-pid {B_I} -o B_pid.yaml",)),
    )),
    "check": Help(examples=(
        ("the design against the plant it will drive", (f"atbmw check B.yaml --plant {B_II}",)),
        ("the same as JSON, and recovery from saturation", (
            f"atbmw check B.yaml -p {B_II} --json",
            f"atbmw check B.yaml -p {B_II} --u-limits -10 10 --max-step 5",)),
    ), failure="a gate, the closed-loop stability or (A.16) fails (named on stderr), or bad input"),
    "margins": Help(examples=(
        ("loop margins at the plant input, with a Bode plot",
         (f"atbmw margins B_pid.yaml --plant {B_II} --plot bode.png",)),
        ("as JSON", (f"atbmw margins B.yaml -p {B_II} --json",)),
    )),
    "simulate": Help(examples=(
        ("the high-lift scenario on the nominal and on the actual plant", (
            f"atbmw simulate B.yaml --plant {B_I} -r high-lift --actuator B -o run_I.parquet",
            f"atbmw simulate B.yaml --plant {B_II} -r high-lift --actuator B -o run_II.parquet",)),
        ("a 5 mm step at 0.5 s under a +-10 V saturation",
         (f"atbmw simulate B.yaml -p {B_II} -r step:5:0.5 --duration 3 --u-limits -10 10 "
          "-o step.parquet",)),
    ), failure="bad input, or an unstable closed loop (the pole is named; --allow-unstable runs it)"),
    "nrte": Help(examples=(
        ("tracking on the actual plant against the nominal run (eq. 17-18)",
         ("atbmw nrte run_I.parquet run_II.parquet",)),
        ("as JSON", ("atbmw nrte run_I.parquet run_II.parquet --json",)),
    )),
    "stepinfo": Help(examples=(
        ("rise, settling, overshoot of every step of a run", ("atbmw stepinfo step.parquet",)),
        ("as JSON, with a 5 % settling band", ("atbmw stepinfo step.parquet --settling-threshold 0.05 --json",)),
    )),
    "linearize": Help(examples=(
        ("the pneumatic cylinder at mid-stroke, then a design for it", (
            "atbmw linearize configs/pneumatic_cylinder.yaml --position 100 -o cylinder.yaml",
            "atbmw design cylinder.yaml --config configs/pneumatic_design.yaml -o cylinder_uie.yaml",)),
    )),
    "report": Help(examples=(
        ("the runs, the loop and the NRTE gate in one page",
         (f"atbmw report run_I.parquet run_II.parquet -c B.yaml --plant {B_II} --spec 'nrte<=6' "
          "-o report",)),
    )),
    "export": Help(examples=(
        ("C99 for the target, with the actuator's limits (firmware/B.h, firmware/B.c)",
         ("atbmw export B.yaml --u-limits -10 10 -o firmware",)),
        ("single precision, compiled here and compared with the design",
         ("atbmw export B.yaml --u-limits -10 10 --precision float --check -o firmware-f32",)),
        ("an FMI 3.0 co-simulation FMU of the controller, for Simulink or a Python master",
         ("atbmw export B.yaml --format fmu --fmi 3 -o fmu",)),
    ), failure="bad input, or (--check) compiled code that deviates from the design"),
    "replay": Help(examples=(
        ("the sampled controller over a recorded log; exit 1 if u deviates",
         ("atbmw replay B.yaml run_II.parquet -o replay.parquet",)),
    ), failure="u deviates beyond --tolerance (the likely cause is named), or bad input"),
    "sweep": Help(examples=(
        ("the design on 200 plants within +-20 % of B's parameters, then its report", (
            f"atbmw sweep B.yaml --plant {B_I} --perturb 'a22=±20%' --perturb 'b2=±20%' \\",
            "    --n 200 -r step --duration 2 --spec 'nrte<=6' --seed 1 -o sweep_B",
            "atbmw report --sweep sweep_B -o sweep_B/report",)),
    ), failure="bad input or a failed task (the complete part files stay: rerun with --resume); "
               "an interrupted sweep keeps its complete parts"),
    "wing simulate": Help(examples=(
        ("each strut's UIE-LQG from its Category I model, then all five on the prototype wing",
         tuple(f"atbmw design datasets/paper/models/{s}_catI.yaml --config "
               f"datasets/paper/configs/table_II_{s}.yaml -q -o wing_{s}.yaml" for s in "BLMNO")
         + ("atbmw wing simulate configs/wing/prototype.yaml " + " ".join(
             f"-c {s}=wing_{s}.yaml -r {s}=high-lift" for s in "BLMNO") + " -o wing_run.parquet",)),
        ("the same at twice the truss's stiffness, B alone stepping 3 mm at 1 s",
         ("atbmw wing simulate configs/wing/prototype.yaml --coupling 2 " + " ".join(
             f"-c {s}=wing_{s}.yaml" for s in "BLMNO") + " -r B=step:3:1 --duration 4 "
          "-o wing_step.parquet",)),
    ), failure="bad input (an unknown node, a mechanism, a strut without a controller), or an "
               "unstable coupled loop (--allow-unstable runs it)"),
    "wing linearize": Help(examples=(
        ("the model strut B's actuator sees with the other four unpowered, then held locked",
         ("atbmw wing linearize configs/wing/prototype.yaml --at B -o B_in_wing.yaml",
          "atbmw wing linearize configs/wing/prototype.yaml --at B --others locked "
          "-o B_locked.yaml")),
        ("with the others under their UIE-LQGs at twice the stiffness (discrete at their dt); "
         "B's own controller prints its sampled margins on it",
         ("atbmw wing linearize configs/wing/prototype.yaml --at B --others closed --coupling 2 "
          + " ".join(f"-c {s}=wing_{s}.yaml" for s in "BLMNO") + " -o B_closed.yaml",)),
    ), failure="bad input (an unknown strut, --others closed without a controller for some other "
               "strut, controllers at different sample times)"),
    "wing sweep": Help(examples=(
        ("the Table II set on the prototype from alpha 0 to 3, stiffnesses +-10 % (2 draws), "
         "with the MIMO bound beside it",
         ("atbmw wing sweep configs/wing/prototype.yaml --set 'Table II=wing_{name}.yaml' "
          + " ".join(f"-r {s}=step:2:0.5" for s in "BLMNO") + " --duration 3 --alpha-max 3 "
          "--alphas 4 --perturb 10 --draws 2 --seed 1 --workers 1 -o wing_study",)),
    ), failure="bad input (a set without a controller for some strut, a gate on a metric the "
               "study does not record), or a failed task"),
    "init": Help(examples=(
        ("a project for your own actuator from its log, then its pipeline with make", (
            "mkdir -p wing/logs",
            f"cp {LOG_B}_estimation.parquet wing/logs/flap.parquet",
            "atbmw init wing --bandwidth 8",)),
    )),
    "paper": Help(examples=(
        ("Tables II and V regenerated and gated against the printed values",
         ("atbmw paper --stage design --check -o paper_tables",)),
    ), failure="a table drifted from the printed values (--check; the first drift is named), or "
               "bad input"),
}


#: The order of the top-level help: the pipeline from a log to the target, then the tools.
PIPELINE = ("identify", "design", "tune-pid", "check", "margins", "simulate", "nrte", "stepinfo",
            "report", "export", "replay", "sweep", "wing")
TOOLS = ("init", "paper", "datasets", "linearize", "schema")
#: The order of a sub-group's commands.
GROUP_ORDER = ("generate", "lead-screw", "simulate", "linearize", "sweep")

#: One line per command for the group listings (a command's help opens with more).
SUMMARIES = {
    "identify": "Identify a continuous-time model from a log (prediction error).",
    "design": "Design a UIE-LQG, LQG or PID from a model, by targets or weights.",
    "tune-pid": "Tune a PIDF to a phase margin (MATLAB pidtune): the baseline.",
    "check": "Check a controller on an actual plant: stability, margins, gates.",
    "margins": "Loop margins (allmargin) of the sampled and the continuous loop.",
    "simulate": "Simulate a controller on a plant and write a log.",
    "nrte": "The paper's normalized tracking error (eq. 17-18) of two runs.",
    "stepinfo": "Step metrics (MATLAB stepinfo) of every step of a run.",
    "report": "An HTML and Markdown report of runs, loops, sweeps and wings.",
    "export": "The sampled controller as C99, .mat, JSON or an FMU.",
    "replay": "The sampled controller over a recorded log; exit 1 if u deviates.",
    "sweep": "A controller on thousands of sampled plants (Dask), with a yield.",
    "wing": "A truss section's struts, each under its own controller.",
    "init": "A project for your own actuators, with an incremental Makefile.",
    "paper": "Regenerate the paper's tables and figures, gated on drift.",
    "datasets": "Synthetic logs: the Table I models, a lead screw of known truth.",
    "linearize": "Linearize the pneumatic cylinder at an operating point.",
    "schema": "JSON Schemas of every spec, for an editor's completion.",
    "datasets generate": "PRBS and chirp logs of the Table I models (60 s at 1 kHz).",
    "datasets lead-screw": "PRBS and chirp logs of a lead screw whose truth is known.",
    "wing simulate": "Every strut's controller at once on the coupled wing.",
    "wing linearize": "The model one strut's actuator sees inside the wing.",
    "wing sweep": "The coupling study: controller sets as the truss stiffens.",
}

#: Examples of the command groups' help (the top level is ``""``), as :data:`HELP`'s; the
#: help-example test runs them after every command's, so they may use those files.
GROUP_EXAMPLES: dict[str, tuple] = {
    "": (
        ("a model from a log, a controller by targets, its check on the actual plant", (
            f"atbmw identify {LOG_B}_estimation.parquet -o B_id.yaml",
            "atbmw design B_id.yaml --bandwidth 12 -o B_uie.yaml",
            f"atbmw check B_uie.yaml --plant {B_II}")),
        ("a command's own help, with its examples", ("atbmw simulate -h",)),
    ),
    "datasets": (
        ("PRBS and chirp logs of one Table I model, and a lead screw's with a known truth", (
            "atbmw datasets generate --model B_catI -o datasets/synthetic",
            "atbmw datasets lead-screw -o lead_screw --seed 1 --duration 10")),
    ),
    "wing": (
        ("every strut's controller on the prototype wing, B stepping, then the model B sees", (
            "atbmw wing simulate configs/wing/prototype.yaml " + " ".join(
                f"-c {s}=wing_{s}.yaml" for s in "BLMNO") + " -r B=step:2:0.5 --duration 2 "
            "-o wing_B_step.parquet",
            "atbmw wing linearize configs/wing/prototype.yaml --at B -o B_in_wing.yaml")),
    ),
}


def group_epilog(group: str) -> str | None:
    """The examples of a command group's help (``""``: the top level).

    Examples
    --------
    >>> print(group_epilog("datasets").splitlines()[0])
    Examples (from the repository's root):
    """
    examples = GROUP_EXAMPLES.get(group)
    return "\n\n".join(_example_blocks(examples)) if examples else None


def _example_blocks(examples) -> list[str]:
    """The help's examples: a heading, then a comment and its command lines per block."""
    blocks = ["Examples (from the repository's root):"]
    for comment, lines in examples:
        shown = [w for x in lines for w in _wrap(x)]
        blocks.append("\b\n" + "\n".join([f"  # {comment}", *(f"  {x}" for x in shown)]))
    return blocks


def exit_status(command: str) -> list[tuple[str, str]]:
    """``(code, meaning)`` of ``command``'s exit statuses (the help's and the docs page's).

    Examples
    --------
    >>> exit_status("tune-pid")[1][1].endswith("nothing is written or changed")
    True
    """
    entry = HELP[command]
    failure = entry.failure + ("" if entry.written else "; nothing is written or changed")
    return [(code, text.format(failure=failure)) for code, text in EXIT_STATUS]


def epilog(command: str) -> str | None:
    """The help's closing text of ``command``: its examples, then the exit status.

    Click rewraps paragraphs; a paragraph that starts with a ``\\b`` line keeps its lines.

    Examples
    --------
    >>> print(epilog("tune-pid"))  # doctest: +NORMALIZE_WHITESPACE
    Examples (from the repository's root):
    <BLANKLINE>
    \b
      # a PIDF tuned to a 60 deg phase margin
      atbmw tune-pid datasets/paper/models/B_catI.yaml -o B_pid.yaml
    <BLANKLINE>
    \b
    Exit status:
      0    success
      1    bad input: one line on stderr names the file, the field and the fix; nothing is
           written or changed
      2    usage error: an unknown option, a missing argument, an option value outside its
           grammar
      130  interrupted (143: SIGTERM); every output is complete or absent
    """
    entry = HELP.get(command)
    if entry is None:
        return None
    blocks = _example_blocks(entry.examples)
    status = []
    for code, text in exit_status(command):
        wrapped = textwrap.wrap(text, 86)
        status += [f"  {code:<5}{wrapped[0]}", *(f"       {x}" for x in wrapped[1:])]
    blocks.append("\b\nExit status:\n" + "\n".join(status))
    return "\n\n".join(blocks)


def _wrap(line: str, width: int = 94) -> list[str]:
    """A long command line cut before an option, shell style (a trailing backslash)."""
    if len(line) <= width or line.endswith("\\"):
        return [line]
    groups = []  # each option with its values
    for w in line.split(" "):
        if w.startswith("-") or not groups:
            groups.append(w)
        else:
            groups[-1] += " " + w
    out, cur = [], ""
    for g in groups:
        if cur.strip() and len(cur) + 1 + len(g) > width - 2:
            out.append(cur + " \\")
            cur = "    " + g
        else:
            cur = f"{cur} {g}" if cur else g
    return out + [cur]


def example_lines(command: str) -> list[str]:
    """The command lines of ``command``'s examples, continuation lines joined."""
    return _lines(HELP[command].examples)


def group_example_lines(group: str) -> list[str]:
    """The command lines of a command group's examples (``""``: the top level)."""
    return _lines(GROUP_EXAMPLES[group])


def _lines(examples) -> list[str]:
    out = []
    for _, lines in examples:
        text = "\n".join(lines).replace("\\\n", " ")
        out += [" ".join(line.split()) for line in text.splitlines()]
    return out
