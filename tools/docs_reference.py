"""The generated reference pages of the documentation site, and the mkdocs hook that adds them.

Three families of pages are written at build time, never committed, so they cannot drift:

* ``reference/api.md``: one mkdocstrings block per name of ``atbmw_tool.__all__``;
* ``reference/commands/*.md``: the ``--help`` of every command of the Typer app;
* ``reference/specs/*.md``: a field table per spec kind, from its JSON Schema (the schemas
  ``atbmw schema`` writes into ``configs/schemas/``).

``mkdocs.yml`` loads this file as a hook (``hooks:``): :func:`on_config` puts the generated
pages into the nav where it says ``GENERATED: commands`` or ``GENERATED: specs``, and
:func:`on_files` adds them to the site. ``python tools/docs_reference.py DIR`` writes the
same pages into DIR, to read them without building the site.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
HELP_WIDTH = 100


# ----------------------------------------------------------------- the pages

def _commands() -> list[tuple[str, object]]:
    """``(command line, click command)`` of every command, subcommands spelled out."""
    import typer

    from atbmw_tool.cli.app import app

    group = typer.main.get_command(app)
    out = []
    for name, cmd in sorted(group.commands.items()):
        subs = getattr(cmd, "commands", None)
        if subs:
            out += [(f"{name} {s}", c) for s, c in sorted(subs.items())]
        else:
            out.append((name, cmd))
    return out


def _help(args: list[str]) -> str:
    from typer.testing import CliRunner

    from atbmw_tool.cli.app import app

    res = CliRunner().invoke(app, args + ["--help"], terminal_width=HELP_WIDTH,
                             env={"COLUMNS": str(HELP_WIDTH)})
    if res.exit_code != 0:
        raise RuntimeError(f"atbmw {' '.join(args)} --help exited {res.exit_code}: {res.output}")
    return res.output.rstrip() + "\n"


def _slug(command: str) -> str:
    return command.replace(" ", "-")


def command_pages() -> dict[str, str]:
    """``{path: markdown}`` of the command reference: an index and one page per command."""
    pages = {}
    rows = ["| command | what it does |", "|---|---|"]
    for command, cmd in _commands():
        summary = (cmd.help or "").strip().split("\n\n")[0].replace("\n", " ")
        cell = summary.replace("|", "\\|")
        rows.append(f"| [`atbmw {command}`]({_slug(command)}.md) | {cell} |")
        pages[f"reference/commands/{_slug(command)}.md"] = (
            f"# atbmw {command}\n\n{summary}\n\n"
            f"The command's own help (`atbmw {command} --help`), generated from the code:\n\n"
            f"```text\n{_help(command.split())}```\n" + _json_section(command))
    intro = ("# Commands\n\nEvery command of `atbmw`, with its `--help` as the code prints it. "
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
             "```text\n" + _help([]) + "```\n\n")
    pages["reference/commands/index.md"] = intro + "\n".join(rows) + "\n"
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
        rows.append(f"| `{key}` | {kind} | {desc.replace('|', chr(92) + '|')} |")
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
        desc = (prop.get("description") or "").replace("\n", " ").replace("|", "\\|")
        rows.append(f"| `{key}` | {_type_text(prop, defs)} | {'yes' if key in required else ''} | "
                    f"{default} | {desc} |")
    return "\n".join(rows) + "\n"


def _doc(schema: dict) -> str:
    return (schema.get("description") or "").strip().replace("\n", " ")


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


def api_page() -> dict[str, str]:
    """``{path: markdown}``: the API reference, every name of ``atbmw_tool.__all__``."""
    import atbmw_tool

    names = [n for n in atbmw_tool.__all__ if n != "__version__"]
    # Each name from the module that defines it: the package re-exports lazily (PEP 562),
    # which a static reader of the sources cannot follow.
    blocks = "\n".join(f"::: {_defined_at(getattr(atbmw_tool, n))}\n" for n in names)
    return {"reference/api.md": (
        "# Python API\n\n`import atbmw_tool as at`: the top-level names mirror the commands "
        "(see the table in `atbmw_tool.api`). Generated from the docstrings (numpydoc); every "
        "example runs as a doctest in `make test`.\n\n" + blocks)}


def _defined_at(obj) -> str:
    return f"{obj.__module__}.{obj.__qualname__}"


def generated_pages() -> dict[str, str]:
    """Every generated page, ``{path under docs/: markdown}``."""
    return {**api_page(), **command_pages(), **spec_pages(), **json_page()}


# ----------------------------------------------------------------- the mkdocs hook

_PAGES: dict[str, str] = {}


def _expand(nav, pages):
    """Replace ``GENERATED: commands`` / ``GENERATED: specs`` nav entries by their pages."""
    out = []
    for item in nav:
        if isinstance(item, dict):
            (title, value), = item.items()
            if isinstance(value, str) and value.startswith("GENERATED:"):
                family = value.split(":", 1)[1].strip()
                prefix = f"reference/{family}/"
                index = prefix + "index.md"
                subs = [index] + sorted(p for p in pages if p.startswith(prefix) and p != index)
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
