"""The generated reference pages of the documentation site, and the mkdocs hook that adds them.

Three families of pages are written at build time, never committed, so they cannot drift:

* ``reference/api.md`` and ``reference/api/*.md``: an index, and a page per stage of the
  pipeline (:data:`API_PAGES`) with one mkdocstrings block per name of ``atbmw_tool.__all__``,
  rendered under its public path ``atbmw_tool.NAME`` (the griffe extension
  :class:`PublicNames` resolves the lazy re-exports), headed ``at.NAME``, anchor ``#at.NAME``;
* ``reference/commands/*.md``: a page per command and command group, generated from the
  click command objects of the Typer app: usage, description, a table of the arguments and
  options, the examples and the exit status of ``atbmw_tool.cli.help_texts``;
* ``reference/specs/*.md``: a field table per spec kind, from its JSON Schema (the schemas
  ``atbmw schema`` writes into ``configs/schemas/``), and a complete YAML example
  (:data:`SPEC_EXAMPLES`).

``mkdocs.yml`` loads this file as a hook (``hooks:``): :func:`on_config` puts the generated
pages into the nav where it says ``GENERATED: api``, ``GENERATED: commands`` or
``GENERATED: specs``, and :func:`on_files` adds them to the site. ``python
tools/docs_reference.py DIR`` writes the same pages into DIR, to read them without building
the site. ``tests/test_docs_site.py`` checks the pages and the built site.
"""

from __future__ import annotations

import json
import sys
import textwrap
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: Examples on a command page are cut before an option at this width (the site's code
#: blocks show about 90 columns at 1400 px).
EXAMPLE_WIDTH = 88


# ----------------------------------------------------------------- the pages

def _commands() -> list[tuple[str, object]]:
    """``(command line, click command)`` of every command, subcommands spelled out."""
    return [(c, cmd) for c, cmd, subs in _command_tree() if not subs]


def _command_tree() -> list[tuple[str, object, dict]]:
    """``(command line, click command, subcommands)`` of every command and command group, in
    the order of ``atbmw --help`` (a group followed by its subcommands)."""
    import typer

    from atbmw_tool.cli.app import app

    group = typer.main.get_command(app)
    ctx = group.context_class(group, info_name="atbmw")
    out = []
    for name in group.list_commands(ctx):
        cmd = group.commands[name]
        if cmd.hidden:
            continue
        subs = getattr(cmd, "commands", None) or {}
        out.append((name, cmd, subs))
        if subs:
            sub_ctx = cmd.context_class(cmd, info_name=name, parent=ctx)
            out += [(f"{name} {s}", subs[s], {}) for s in cmd.list_commands(sub_ctx)
                    if not subs[s].hidden]
    return out


def _slug(command: str) -> str:
    return command.replace(" ", "-")


def _cell(text) -> str:
    """Help text for a Markdown table cell: one line; ``|``, ``[``, ``]`` and ``*`` escaped
    (``coulomb[,viscous]`` is no link, ``x_hat_*`` no emphasis), code spans kept."""
    import re

    parts = re.split(r"(`[^`]*`)", " ".join(str(text).split()))
    return "".join(p if p.startswith("`") else re.sub(r"([|\[\]*])", r"\\\1", p)
                   for p in parts).replace("`|", "`\\|")


def _paragraphs(text: str) -> str:
    """A click help text as Markdown: a paragraph that starts with click's ``\\b`` keeps its
    lines (a preformatted block), the others are prose."""
    out = []
    for para in (text or "").strip().split("\n\n"):
        if para.startswith("\b"):
            out.append("```text\n" + para[1:].strip("\n") + "\n```")
        else:
            out.append(" ".join(para.split()))
    return "\n\n".join(out)


def _default_text(param) -> str:
    """An option's default as the help would print it ("" when it has none worth showing)."""
    if getattr(param, "is_flag", False) and param.secondary_opts:
        return "`" + (param.opts[0] if param.default else param.secondary_opts[0]) + "`"
    default = param.default
    if param.required or default is None or default == () or default is False or callable(default):
        return ""
    if getattr(param, "is_flag", False):
        return ""
    value = getattr(default, "value", default)
    if isinstance(value, (list, tuple)):
        value = " ".join(str(getattr(v, "value", v)) for v in value)
    return f"`{value}`"


def _params_table(cmd, ctx) -> str:
    """The arguments and options of a command: name(s), value, default, help."""
    rows = ["| argument or option | value | default | description |", "|---|---|---|---|"]
    for p in cmd.get_params(ctx):
        if getattr(p, "hidden", False):
            continue
        if p.param_type_name == "argument":
            metavar = p.metavar or p.name.upper()
            names = f"`{metavar}`"
            value = "argument" + (", one or more" if p.nargs != 1 else "")
        else:
            names = ", ".join(f"`{o}`" for o in (["-h", "--help"] if p.name == "help" else
                                                  p.opts + p.secondary_opts))
            value = "" if getattr(p, "is_flag", False) else f"`{p.metavar}`"
            if getattr(p, "multiple", False):
                value += " (repeatable)"
        req = "**required**" if p.required else ""
        desc = _cell(getattr(p, "help", "") or "")
        rows.append(f"| {names} | {value} | {req or _default_text(p)} | {desc} |")
    return "\n".join(rows) + "\n"


def _examples(examples) -> str:
    """Examples ``((comment, lines), ...)`` as one ``sh`` block, long lines cut before an
    option at 88 columns (``help_texts._wrap``, as the ``--help`` cuts them at 94)."""
    from atbmw_tool.cli import help_texts

    blocks = []
    for comment, lines in examples:
        joined = [" ".join(x.split()) for x in "\n".join(lines).replace("\\\n", " ").splitlines()]
        shown = [w for x in joined for w in help_texts._wrap(x, EXAMPLE_WIDTH)]
        said = textwrap.wrap(comment, EXAMPLE_WIDTH, initial_indent="# ", subsequent_indent="# ")
        blocks.append("\n".join([*said, *shown]))
    return "```sh\n" + "\n\n".join(blocks) + "\n```\n"


def _exit_status(command: str) -> str:
    from atbmw_tool.cli import help_texts

    rows = ["| status | meaning |", "|---|---|"]
    rows += [f"| `{code}` | {_cell(text)} |" for code, text in help_texts.exit_status(command)]
    return "\n".join(rows) + "\n"


def _command_page(command: str, cmd, subs: dict) -> str:
    """One command's page: usage, description, options, examples, exit status (a group:
    its subcommands and examples)."""
    from atbmw_tool.cli import help_texts
    from atbmw_tool.cli.conventions import command_summary

    ctx = cmd.context_class(cmd, info_name=f"atbmw {command}",
                        help_option_names=["-h", "--help"])
    usage = cmd.get_usage(ctx).strip()
    parts = [f"# atbmw {command}\n\n", _paragraphs(cmd.help or ""), "\n\n",
             f"## Usage\n\n```text\n{usage}\n```\n\n"]
    if subs:
        rows = ["| command | what it does |", "|---|---|"]
        rows += [f"| [`atbmw {command} {s}`]({_slug(command + ' ' + s)}.md) | "
                 f"{_cell(command_summary(command + ' ' + s, subs[s]))} |" for s in subs]
        parts += ["## Commands\n\n", "\n".join(rows), "\n\n", "## Options\n\n",
                  _params_table(cmd, ctx)]
        examples = help_texts.GROUP_EXAMPLES.get(command)
        if examples:
            parts += ["\n## Examples\n\nFrom the repository's root:\n\n", _examples(examples)]
        return "".join(parts)
    parts += ["## Options\n\n", _params_table(cmd, ctx)]
    entry = help_texts.HELP.get(command)
    if entry is not None:
        parts += ["\n## Examples\n\nFrom the repository's root (`tests/test_shell_examples.py` "
                  "runs them, in this order across the commands):\n\n", _examples(entry.examples),
                  "\n## Exit status\n\n", _exit_status(command)]
    return "".join(parts) + _json_section(command)


def command_pages() -> dict[str, str]:
    """``{path: markdown}`` of the command reference: an index and one page per command and
    per command group."""
    from atbmw_tool.cli import help_texts
    from atbmw_tool.cli.conventions import command_summary

    pages = {}
    rows = ["| command | what it does |", "|---|---|"]
    for command, cmd, subs in _command_tree():
        rows.append(f"| [`atbmw {command}`]({_slug(command)}.md) | "
                    f"{_cell(command_summary(command, cmd))} |")
        pages[f"reference/commands/{_slug(command)}.md"] = _command_page(command, cmd, subs)
    intro = ("# Commands\n\nEvery command of `atbmw`, generated from the command objects: its "
             "usage, options, examples and exit status, as `atbmw COMMAND --help` prints them. "
             "`python -m atbmw_tool` is the same as `atbmw`. Every error is one line, "
             "`error: FILE: field: what is wrong (what to do)`, exit code 1 (2 for usage errors); "
             "`atbmw --debug COMMAND ...` shows the traceback instead.\n\n"
             "The conventions every command shares (`atbmw_tool/cli/conventions.py`): `-h` as "
             "well as `--help`, each help ending with examples (run by "
             "`tests/test_shell_examples.py`) and an \"Exit status\" paragraph; `-q/--quiet` "
             "turns progress off (`ATBMW_PROGRESS=off` for a whole session); `-c` always means "
             "`--controller`; values are named by what they are (`PLANT.yaml`, `LO HI`). "
             "Progress goes to stderr once work has run about 2 s: on a terminal a bar counted "
             "in what the work is made of (plants, evaluations, stages) or a spinner; in a log "
             "file a line per tenth of the work, or a line every 10 s for work of no known "
             "size (design by targets, report). An old spelling of an option still works for "
             "one release, hidden, with one warning line: `design -c` (now `--config`) and "
             "`replay --y-column` (now `--output-col`).\n\n"
             "## The commands\n\n" + "\n".join(rows) + "\n\n"
             "## Examples\n\nFrom the repository's root:\n\n"
             + _examples(help_texts.GROUP_EXAMPLES[""]))
    pages["reference/commands/index.md"] = intro
    return pages


def _json_section(command: str) -> str:
    """The ``--json`` output's fields of a command's page ("" without ``--json``)."""
    from atbmw_tool.workflows.json_output import SCHEMAS

    if command not in SCHEMAS:
        return ""
    return (f"\n## JSON output\n\n`atbmw {command} --json` prints one JSON object (strict JSON: "
            "a value that is not a finite number is `null`). Its keys, from the schema the "
            "tests check the output against ([all outputs](../json.md)):\n\n"
            + _json_table(_inlined(SCHEMAS[command].model_json_schema())))


def _inlined(schema: dict, defs: dict | None = None) -> dict:
    """A pydantic model's JSON Schema with every ``$ref`` replaced by its definition (a
    description beside the reference kept over the definition's own)."""
    defs = schema.get("$defs", {}) if defs is None else defs
    if isinstance(schema, list):
        return [_inlined(s, defs) for s in schema]
    if not isinstance(schema, dict):
        return schema
    if "$ref" in schema:
        here = {k: v for k, v in schema.items() if k != "$ref"}
        return {**_inlined(defs[schema["$ref"].rsplit("/", 1)[-1]], defs), **here}
    return {k: _inlined(v, defs) for k, v in schema.items() if k != "$defs"}


def _json_rows(schema: dict, path: str) -> list:
    """``(key path, type, description)`` of a JSON output schema, nested keys dotted."""
    if "anyOf" in schema:
        (inner,) = [s for s in schema["anyOf"] if s.get("type") != "null"]
        rows = _json_rows({**inner, **{k: v for k, v in schema.items() if k != "anyOf"}}, path)
        if rows and rows[0][0] == path:
            rows[0] = (path, rows[0][1] + " or null", rows[0][2])
        return rows
    kinds = schema.get("type", "any")
    kinds = " or ".join(kinds) if isinstance(kinds, list) else kinds
    rows = [(path, kinds, schema.get("description", ""))] if path else []
    for key, sub in schema.get("properties", {}).items():
        rows += _json_rows(sub, f"{path}.{key}" if path else key)
    if isinstance(schema.get("additionalProperties"), dict):
        rows += _json_rows(schema["additionalProperties"], f"{path}.NAME")[0 if path else 0:]
    if "items" in schema:
        rows += _json_rows(schema["items"], f"{path}[]")[1:] if schema["items"].get(
            "properties") else []
    return rows


def _json_table(schema: dict) -> str:
    rows = ["| key | type | description |", "|---|---|---|"]
    for key, kind, desc in _json_rows(schema, ""):
        rows.append(f"| `{key}` | {kind} | {_cell(desc)} |")
    return "\n".join(rows) + "\n"


def json_page() -> dict[str, str]:
    """``{path: markdown}``: every ``--json`` output's schema on one page."""
    from atbmw_tool.workflows.json_output import SCHEMAS

    parts = ["# JSON output\n\n",
             "Six commands print their result as one JSON object with `--json`: "
             + ", ".join(f"[`{c}`](commands/{c}.md)" for c in SCHEMAS) + ". The object goes to "
             "stdout, alone; warnings and errors stay one line each on stderr, and the exit "
             "status is the command's own (`check --json` prints its verdict, then exits 1 when "
             "a gate fails). The JSON is strict: a value that is not a finite number (a gain "
             "margin without phase crossover, a bandwidth that never drops) is `null`, where "
             "the text output prints `none`. Keys are never removed within a release; new "
             "keys may appear. `tests/test_cli_conventions.py` runs every command with `--json` "
             "and checks its output against the schema below (`atbmw_tool/workflows/json_output.py`, one pydantic model per output)."
             "\n\n```sh\natbmw check B.yaml -p datasets/paper/models/B_catII.yaml --json "
             "| python3 -c 'import json, sys; print(json.load(sys.stdin)[\"success\"])'\n```\n"]
    for command, model in SCHEMAS.items():
        schema = model.model_json_schema()
        parts += [f"\n## {command}\n\n{schema.get('description', '')}\n\n",
                  _json_table(_inlined(schema)),
                  "\n<details><summary>The JSON Schema</summary>\n\n```json\n",
                  json.dumps(schema, indent=2), "\n```\n\n</details>\n"]
    return {"reference/json.md": "".join(parts)}


def _type_text(prop: dict, defs: dict) -> str:
    """A JSON Schema property's type, in words (``number``, ``list of number``, ``Units``...)."""
    if "$ref" in prop:
        name = prop["$ref"].rsplit("/", 1)[-1]
        return f"[{name}](#{name.lower()})"
    if "anyOf" in prop:
        parts = [_type_text(p, defs) for p in prop["anyOf"] if p.get("type") != "null"]
        text = " or ".join(dict.fromkeys(parts))
        return text + (" or null" if any(p.get("type") == "null" for p in prop["anyOf"]) else "")
    if "const" in prop:
        return f"`{json.dumps(prop['const'])}`"
    if "enum" in prop:
        return " \\| ".join(f"`{json.dumps(v)}`" for v in prop["enum"])
    kind = prop.get("type", "any")
    if kind == "array":
        if "prefixItems" in prop:
            return "[" + ", ".join(_type_text(p, defs) for p in prop["prefixItems"]) + "]"
        return "list of " + _type_text(prop.get("items", {}), defs)
    if kind == "object" and "additionalProperties" in prop and isinstance(prop["additionalProperties"], dict):
        return "mapping of name to " + _type_text(prop["additionalProperties"], defs)
    bounds = [f"{op} {prop[k]:g}" for k, op in (("exclusiveMinimum", ">"), ("minimum", ">="),
                                                 ("exclusiveMaximum", "<"), ("maximum", "<="))
              if k in prop and abs(prop[k]) < 1e15]
    return kind + (f" ({', '.join(bounds)})" if bounds else "")


def _fields_table(schema: dict, defs: dict) -> str:
    required = set(schema.get("required", ()))
    rows = ["| key | type | required | default | description |", "|---|---|---|---|---|"]
    for key, prop in schema.get("properties", {}).items():
        default = f"`{json.dumps(prop['default'])}`" if "default" in prop else ""
        desc = _cell(prop.get("description") or "")
        rows.append(f"| `{key}` | {_type_text(prop, defs)} | {'yes' if key in required else ''} | "
                    f"{default} | {desc} |")
    return "\n".join(rows) + "\n"


def _doc(schema: dict) -> str:
    return (schema.get("description") or "").strip().replace("\n", " ")


#: The example of each spec page: a committed file (its path) or, for what only the tool
#: writes, a function that makes the file's text. ``tests/test_docs_site.py`` loads every
#: page's example with ``atbmw_tool.load_spec``.
SPEC_EXAMPLES = {
    "model": "datasets/paper/models/B_catI.yaml",
    "zpk": "configs/wing/lead_screw.yaml",
    "design_config": "datasets/paper/configs/table_II_B.yaml",
    "pneumatic_cylinder": "configs/pneumatic_cylinder.yaml",
    "wing": "configs/wing/prototype.yaml",
    "controller": lambda: _saved("uie_lqg"),
    "pid": lambda: _saved("pid"),
    "actuators": lambda: ACTUATORS_EXAMPLE,
}

#: The project file of ``atbmw init`` for one actuator, every block given.
ACTUATORS_EXAMPLE = """\
schema_version: 1
kind: actuators
actuators:
  flap:
    log: logs/flap.parquet
    columns: {time: t, input: u, output: y}
    units: {input: V, output: mm}
    identify: {structure: companion, fix: {}, focus: prediction, detrend: mean}
    design: {kind: uie-lqg, bandwidth: 8.0, phase_margin: 45.0, gain_margin: 6.0,
             max_sensitivity: 2.0, u_max: 10.0, step: 5.0}
    simulate: {reference: "step:5:0.5", duration: 5.0, u_limits: [-10, 10], seed: 1}
    plant: null
"""

_EXAMPLE_SOURCES = {
    "controller": "`atbmw design datasets/paper/models/B_catI.yaml --config "
                  "datasets/paper/configs/table_II_B.yaml -o B.yaml` writes (Table II, actuator B; "
                  "made by the library when the site is built)",
    "pid": "`atbmw tune-pid datasets/paper/models/B_catI.yaml -o B_pid.yaml` writes (made by "
           "the library when the site is built)",
    "actuators": "a project file of `atbmw init` for one actuator, every block given "
                 "([Your own actuators](../../init.md))",
}


def _saved(kind: str) -> str:
    """The spec ``atbmw design`` (``uie_lqg``) or ``atbmw tune-pid`` (``pid``) writes for
    actuator B's Category I model."""
    import tempfile

    import atbmw_tool as at

    model = at.load(ROOT / "datasets/paper/models/B_catI.yaml")
    if kind == "pid":
        obj = at.tune_pid(model).controller
    else:
        obj = at.design_uie_lqg(model, at.load(ROOT / "datasets/paper/configs/table_II_B.yaml"))
    with tempfile.TemporaryDirectory() as d:
        return at.save(obj, Path(d) / "spec.yaml").read_text()


def spec_example(kind: str) -> tuple[str, str]:
    """``(where it comes from, YAML text)`` of a spec kind's example."""
    source = SPEC_EXAMPLES[kind]
    if callable(source):
        return _EXAMPLE_SOURCES[kind], source()
    return f"the committed `{source}`", (ROOT / source).read_text()


def spec_pages() -> dict[str, str]:
    """``{path: markdown}`` of the spec reference: one page per kind, from its JSON Schema."""
    from atbmw_tool.io.plant_specs import spec_classes

    pages, rows = {}, ["| spec | schema file | what it is |", "|---|---|---|"]
    for name, cls in sorted(spec_classes().items()):
        schema = cls.model_json_schema()
        defs = schema.get("$defs", {})
        parts = [f"# The {name} spec\n\n{_doc(schema)}\n\n",
                 f"Generated from its JSON Schema (`configs/schemas/{name}.schema.json`, written by "
                 "`atbmw schema`). Unknown keys are refused with the closest allowed one; numbers "
                 "are finite and at most 1e15 in magnitude.\n\n", "## Top level\n\n",
                 _fields_table(schema, defs)]
        where, text = spec_example(name)
        parts += [f"\n## Example\n\nA complete `{name}` spec: {where}.\n\n"
                  f"```yaml\n{text.rstrip()}\n```\n"]
        for dname, dschema in sorted(defs.items()):
            if dschema.get("properties"):
                parts += [f"\n## {dname}\n\n", f"{_doc(dschema)}\n\n" if _doc(dschema) else "",
                          _fields_table(dschema, defs)]
        pages[f"reference/specs/{name}.md"] = "".join(parts)
        rows.append(f"| [{name}]({name}.md) | `configs/schemas/{name}.schema.json` | {_doc(schema)} |")
    pages["reference/specs/index.md"] = (
        "# Spec kinds\n\nOne page per spec kind, generated from the JSON Schemas. The rules "
        "every spec follows are in [Specs](../specs.md).\n\n" + "\n".join(rows) + "\n")
    return pages


#: The API reference's pages, one per stage of the pipeline: ``(page, title, what it
#: holds, names)``. Every name of ``atbmw_tool.__all__`` is on exactly one page
#: (:func:`api_pages` refuses to build otherwise).
API_PAGES = (
    ("load", "Load and specs", "Read, validate and write spec files; the plant model; the "
     "errors every function raises on bad input.",
     ("load", "load_model", "save", "load_spec", "read_yaml", "provenance", "StateSpaceModel",
      "write_text_atomic", "AtbmwError", "SpecError")),
    ("identify", "Identify", "Models from logs (prediction error), friction, synthetic logs "
     "to try them on, and the linearized pneumatic cylinder.",
     ("identify", "identify_file", "LogSelection", "IdentResult", "identify_friction",
      "generate_datasets", "generate_lead_screw_datasets", "linearize")),
    ("design", "Design", "UIE-LQG and PID controllers, by weights or by targets; a bumpless start.",
     ("design_uie_lqg", "DesignConfig", "UieLqgController", "design_to_targets",
      "DesignTargets", "tune_pid", "PidController", "bumpless_state", "hold_input")),
    ("analysis", "Analysis", "A controller checked on a plant: stability, margins, gates; "
     "step metrics and tracking errors of runs; recovery from saturation.",
     ("check", "margins", "stepinfo", "nrte", "rms", "check_recovery", "RecoveryTargets")),
    ("simulate", "Simulate", "Closed-loop runs, their references and disturbances, the "
     "wind-tunnel scenario, and the logs they write.",
     ("simulate", "simulate_batch", "SimResult", "SimulationOptions", "scenario",
      "parse_expression", "WindTunnelScenario", "load_wind_tunnel_scenario", "wind_reference",
      "aerodynamic_load", "run_seed", "simulate_wind_tunnel", "write_simulation_log",
      "RunSources", "RunRecord", "check_stop")),
    ("sweep", "Sweep", "A controller on thousands of sampled plants.", ("sweep",)),
    ("report", "Report", "The HTML and Markdown report.", ("report",)),
    ("export", "Export", "The sampled controller as C, .mat, JSON or an FMU, and its replay "
     "over a log.", ("export", "replay")),
    ("wing", "Wing", "Every strut's controller on the coupled wing.", ("wing_simulate",)),
)


def _api_names() -> list[str]:
    import atbmw_tool

    return [n for n in atbmw_tool.__all__ if n != "__version__"]


def api_pages() -> dict[str, str]:
    """``{path: markdown}``: the API reference, an index and a page per stage, each name
    under its public path (``atbmw_tool.simulate``, headed ``at.simulate``)."""
    import atbmw_tool

    placed = [n for *_, names in API_PAGES for n in names]
    missing = sorted(set(_api_names()) - set(placed))
    twice = sorted({n for n in placed if placed.count(n) > 1})
    unknown = sorted(set(placed) - set(_api_names()))
    if missing or twice or unknown:
        raise RuntimeError(f"tools/docs_reference.py: API_PAGES: names on no page {missing}, "
                           f"on two pages {twice}, not in atbmw_tool.__all__ {unknown}")
    rows = ["| name | page | what it is |", "|---|---|---|"]
    pages = {}
    for page, title, what, names in API_PAGES:
        blocks = []
        for n in names:
            summary = (getattr(atbmw_tool, n).__doc__ or "").strip().split("\n\n")[0]
            rows.append(f"| [`at.{n}`](api/{page}.md#at.{n}) | {title} | "
                        f"{_cell(_plain(summary))} |")
            blocks.append(api_block(n))
        pages[f"reference/api/{page}.md"] = (
            f"# {title}\n\n{what} `import atbmw_tool as at`; every example runs as a doctest "
            "in `make test`. [All names](../api.md).\n\n" + "\n".join(blocks))
    pages["reference/api.md"] = (
        "# Python API\n\n`import atbmw_tool as at`: the top-level names mirror the commands "
        "([The Python API](../python.md) shows them at work). Generated from the docstrings "
        "(numpydoc); every example runs as a doctest in `make test`. One page per stage:\n\n"
        + "\n".join(f"- [{title}](api/{page}.md): {what}" for page, title, what, _ in API_PAGES)
        + "\n\n## Every name\n\n" + "\n".join(rows) + "\n")
    return pages


def api_block(name: str) -> str:
    """The Markdown of one public name: an anchor ``#at.NAME``, then its mkdocstrings block
    under the public path, headed ``at.NAME``."""
    return (f"[](){{#at.{name}}}\n\n::: atbmw_tool.{name}\n"
            f"    options:\n      heading: \"at.{name}\"\n      toc_label: \"at.{name}\"\n")


def _plain(text: str) -> str:
    """A docstring's summary for a table cell: Sphinx roles as code."""
    import re

    return re.sub(r":[a-z]+:`~?([^`]+)`", r"`\1`", text)


try:  # the docs extra (pip install -e '.[docs]'); the page generators need none of it
    import griffe
except ImportError:  # pragma: no cover
    griffe = None

if griffe is not None:
    class PublicNames(griffe.Extension):
        """A griffe extension: the package's lazily re-exported names (PEP 562, which a
        static reader cannot follow) as aliases of their definitions, so that
        ``::: atbmw_tool.simulate`` resolves and renders under that public path (the anchor
        ``#atbmw_tool.simulate``, and a cross-reference ``[at.simulate][atbmw_tool.simulate]``)."""

        def on_package(self, *, pkg, **kwargs):
            if pkg.name != "atbmw_tool":
                return
            import atbmw_tool

            for name in _api_names():
                obj = getattr(atbmw_tool, name)
                pkg.set_member(name, griffe.Alias(name, f"{obj.__module__}.{obj.__qualname__}",
                                                  parent=pkg))


def generated_pages() -> dict[str, str]:
    """Every generated page, ``{path under docs/: markdown}``."""
    return {**api_pages(), **command_pages(), **spec_pages(), **json_page()}


# ----------------------------------------------------------------- the mkdocs hook

_PAGES: dict[str, str] = {}


def _expand(nav, pages):
    """Replace ``GENERATED: api`` / ``commands`` / ``specs`` nav entries by their pages."""
    out = []
    for item in nav:
        if isinstance(item, dict):
            (title, value), = item.items()
            if isinstance(value, str) and value.startswith("GENERATED:"):
                family = value.split(":", 1)[1].strip()
                prefix = f"reference/{family}/"
                if family == "api":  # reference/api.md, then the stages in pipeline order
                    subs = ["reference/api.md"] + [f"{prefix}{p}.md" for p, *_ in API_PAGES]
                else:
                    index = prefix + "index.md"
                    subs = [index] + [p for p in pages if p.startswith(prefix) and p != index]
                out.append({title: subs})
            elif isinstance(value, list):
                out.append({title: _expand(value, pages)})
            else:
                out.append(item)
        else:
            out.append(item)
    return out


def on_config(config, **kwargs):
    if str(ROOT) not in sys.path:
        sys.path.insert(0, str(ROOT))
    _PAGES.clear()
    _PAGES.update(generated_pages())
    config["nav"] = _expand(config["nav"], _PAGES)
    return config


def on_files(files, config, **kwargs):
    from mkdocs.structure.files import File

    for path, text in _PAGES.items():
        files.append(File.generated(config, path, content=text))
    return files


if __name__ == "__main__":
    out = Path(sys.argv[1] if len(sys.argv) > 1 else "build/docs-reference")
    for path, text in generated_pages().items():
        (out / path).parent.mkdir(parents=True, exist_ok=True)
        (out / path).write_text(text)
        print(out / path)
