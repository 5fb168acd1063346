"""The conventions every command follows: -h, examples and an "Exit status" paragraph in every
help, -q/--quiet everywhere, one meaning of -c, metavars that name values, the old spellings as
hidden aliases, --json outputs that follow their documented schemas, progress lines off a
terminal, and every unit of an option's help shown in brackets."""

import json
import re

import numpy as np
import pytest
from pydantic import ValidationError
from typer.testing import CliRunner

from atbmw_tool.cli import conventions, help_texts, progress
from atbmw_tool.workflows import json_output
from atbmw_tool.cli.app import app

from .conftest import PAPER

runner = CliRunner()
B_I, B_II = PAPER / "models" / "B_catI.yaml", PAPER / "models" / "B_catII.yaml"
CONFIG_B = PAPER / "configs" / "table_II_B.yaml"
COMMANDS = conventions.command_names(app)


def invoke(*args):
    return runner.invoke(app, [str(a) for a in args])


def test_every_command_is_listed_once_with_examples():
    assert sorted(help_texts.HELP) == sorted(COMMANDS)
    for command in COMMANDS:
        assert help_texts.example_lines(command), command
        assert all(x.startswith(("atbmw ", "mkdir ", "cp ")) for x in help_texts.example_lines(command))


@pytest.mark.parametrize("command", COMMANDS)
def test_help_has_examples_exit_status_quiet_and_named_metavars(command):
    for flag in ("-h", "--help"):
        r = invoke(*command.split(), flag)
        assert r.exit_code == 0, r.output
    text = r.output
    assert "Examples (from the repository's root):" in text
    for line in help_texts.example_lines(command):
        assert line.split()[0] in text
    assert "Exit status:" in text and re.search(r"^\s+2\s+usage error", text, re.M)
    assert re.search(r"^\s+1\s+\S", text, re.M)
    assert "-q, --quiet" in text
    options = text.split("Options:")[1].split("Examples")[0]
    names = [re.split(r"\s{2,}", x.strip())[0] for x in options.splitlines()
             if x.strip().startswith("-")]  # each option with its metavar
    usage = text.split("\n\n")[0]
    for bad in ("<", "{", "FLOAT", "INTEGER", "PATH", "list[", "BOOLEAN"):
        assert not any(bad in x for x in names + [usage]), (command, bad, names, usage)


def test_minus_c_means_controller_in_every_command():
    import typer

    group = typer.main.get_command(app)
    for command in COMMANDS:
        cmd = group.commands[command.split()[0]]
        cmd = cmd.commands[command.split()[1]] if " " in command else cmd
        for p in cmd.params:
            if "-c" in getattr(p, "opts", ()) and not p.hidden:  # hidden: an old spelling
                assert p.name in ("controller", "controllers") and "--controller" in p.opts, command
    r = invoke("design", "-h")
    assert "-c," not in r.output and "--config DESIGN.yaml" in r.output


def test_old_spelling_still_works_with_one_warning(tmp_path):
    new, old = tmp_path / "new.yaml", tmp_path / "old.yaml"
    assert invoke("design", B_I, "--config", CONFIG_B, "-o", new).exit_code == 0
    r = invoke("design", B_I, "-c", CONFIG_B, "-o", old)
    assert r.exit_code == 0, r.output
    warning = [x for x in r.output.splitlines() if x.startswith("warning:")]
    assert len(warning) == 1 and "-c is the old spelling of --config" in warning[0]
    strip = lambda p: re.sub(r"(?m)^.*(command|created|hash|path).*$", "", p.read_text())  # noqa: E731
    assert strip(old) == strip(new)
    r = invoke("design", B_I, "-c", CONFIG_B, "--config", CONFIG_B, "-o", tmp_path / "x.yaml")
    assert r.exit_code == 2 and "give one of them" in r.output
    assert not (tmp_path / "x.yaml").exists()


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("json")
    f = {"ctrl": d / "B.yaml", "pid": d / "pid.yaml", "run": d / "run.parquet",
         "run2": d / "run2.parquet", "log": d / "log.parquet", "dir": d}
    assert invoke("design", B_I, "--config", CONFIG_B, "-o", f["ctrl"]).exit_code == 0
    assert invoke("tune-pid", B_I, "-o", f["pid"]).exit_code == 0
    for plant, run in ((B_I, f["run"]), (B_II, f["run2"])):
        r = invoke("simulate", f["ctrl"], "--plant", plant, "-r", "step:5:0.5", "--duration", "2",
                   "-o", run)
        assert r.exit_code == 0, r.output
    from atbmw_tool import load
    from atbmw_tool.identification import prbs, synthetic_record
    from atbmw_tool.io.logs import write_log

    t = np.arange(8000) * 1e-3
    u = prbs(len(t), 1e-3, seed=3)
    y, _ = synthetic_record(load(B_I), t, u, snr_db=40, seed=4)
    write_log(f["log"], {"t": t, "u": u, "y": y}, units={"t": "s", "u": "V", "y": "mm"})
    return f


def _json_cases(f):
    d = f["dir"]
    return {
        "check": ["check", f["ctrl"], "-p", B_II, "--u-limits", "-30", "30", "--max-step", "1"],
        "margins": ["margins", f["pid"], "-p", B_II],
        "nrte": ["nrte", f["run"], f["run2"]],
        "stepinfo": ["stepinfo", f["run2"]],
        "identify": ["identify", f["log"], "--validation", f["log"], "-o", d / "id.yaml"],
        "design": ["design", B_I, "--bandwidth", "12", "--robust-to", B_II, "-o", d / "t.yaml"],
    }


@pytest.mark.parametrize("command", sorted(json_output.SCHEMAS))
def test_json_output_parses_and_follows_its_schema(files, command):
    r = runner.invoke(app, [str(a) for a in _json_cases(files)[command]] + ["--json", "-q"])
    assert r.exit_code in (0, 1), r.output
    start = r.stdout.index("{")
    obj = json.loads(r.stdout[start:])
    model = json_output.SCHEMAS[command]
    model.model_validate_json(r.stdout[start:], strict=True)  # every key, of its type, no other
    assert list(obj) == list(model.model_json_schema()["properties"])
    if command == "check":
        assert obj["success"] is (r.exit_code == 0) and obj["recovery"]["cases"]
        assert obj["loops"]["continuous"]["phase_margin"] > 30
    if command == "design":
        assert obj["by_targets"] and obj["feasible"] and "nominal" in obj["achieved"]
    if command == "stepinfo":
        assert len(obj["steps"]) == 1 and abs(obj["steps"][0]["r_after"] - 5) < 1e-12
    if command == "identify":
        assert obj["fit"]["validation"] and obj["units"] == {"input": "V", "output": "mm"}


def test_design_json_of_weights_and_of_a_pid(tmp_path):
    r = invoke("design", B_I, "--config", CONFIG_B, "--json", "-o", tmp_path / "c.yaml")
    obj = json.loads(r.stdout)
    json_output.Design.model_validate_json(r.stdout, strict=True)
    assert not obj["by_targets"] and obj["targets"] is None
    assert np.allclose(obj["gains"]["K_x"], [18.71, 0.87], atol=0.01)
    r = invoke("design", B_I, "--kind", "pid", "--json", "-o", tmp_path / "p.yaml")
    obj = json.loads(r.stdout)
    json_output.Design.model_validate_json(r.stdout, strict=True)
    assert obj["gains"]["K_P"] > 0


def test_an_output_model_refuses_what_is_missing_wrong_or_extra():
    model = json_output.StepInfo
    assert model.model_validate_json('{"unit": "mm", "steps": []}', strict=True).steps == []
    with pytest.raises(ValidationError, match=r"steps\n  Field required"):
        model.model_validate_json('{"unit": "mm"}', strict=True)
    with pytest.raises(ValidationError, match=r"unit\n  Input should be a valid string"):
        model.model_validate_json('{"unit": 3, "steps": []}', strict=True)
    with pytest.raises(ValidationError, match=r"x\n  Extra inputs are not permitted"):
        model.model_validate_json('{"unit": "mm", "steps": [], "x": 1}', strict=True)
    assert json_output.plain({"a": float("nan")}) == {"a": None}


def test_loop_margins_are_the_described_fields_of_a_margins_result():
    import dataclasses

    from atbmw_tool.analysis.margins import MarginsResult

    described = [f.name for f in dataclasses.fields(MarginsResult) if "description" in f.metadata]
    assert list(json_output.LoopMargins.model_fields) == described + [
        "upward_gain_margin_db", "upward_gain_margin_frequency", "downward_gain_margin_db",
        "downward_gain_margin_frequency", "max_real_pole", "spectral_radius"]
    props = json_output.LoopMargins.model_json_schema()["properties"]
    ms = {f.name: f for f in dataclasses.fields(MarginsResult)}["Ms"]
    assert props["Ms"]["description"] == ms.metadata["description"] != ""


def test_progress_lines_per_tenth_after_the_delay():
    now, lines = [0.0], []
    p = progress.LineProgress("sweep", "plants", delay=2.0, write=lines.append,
                              clock=lambda: now[0])
    p.update(50, 400)
    assert lines == []  # quick work prints nothing
    for k in range(60, 401, 5):
        now[0] = k / 20
        p.update(k, 400)
    assert len(lines) == 10 and lines[-1].startswith("sweep: 400/400 plants (100 %)")
    assert [int(re.search(r"\((\d+) %\)", x).group(1)) // 10 for x in lines] == list(range(1, 11))
    few = []
    q = progress.LineProgress("paper", "stages", delay=0, write=few.append)
    for k in range(1, 5):
        q.update(k, 4, "design")
    assert few == [f"paper (design): {k}/4 stages ({25 * k} %), 0 s" for k in range(1, 5)]


def test_sweep_progress_lines_off_a_terminal_and_quiet(files, tmp_path, monkeypatch):
    monkeypatch.setattr(progress, "DELAY_S", 0.0)
    monkeypatch.delenv("ATBMW_PROGRESS", raising=False)
    base = ["sweep", files["ctrl"], "--plant", B_I, "-r", "step", "--duration", "1", "--n", "40",
            "--chunk", "4", "--seed", "1", "--perturb", "a22=±10%", "--workers", "1"]
    r = invoke(*base, "-o", tmp_path / "a")
    assert r.exit_code == 0, r.output
    lines = [x for x in r.stderr.splitlines() if x.startswith("sweep: ")]
    assert 5 <= len(lines) <= 11 and lines[-1].startswith("sweep: 40/40 plants (100 %)"), r.stderr
    r = invoke(*base, "-q", "-o", tmp_path / "b")
    assert r.exit_code == 0 and "sweep: " not in r.stderr


def test_activity_lines_for_work_of_no_known_size(monkeypatch, capsys):
    import time

    monkeypatch.setattr(progress, "DELAY_S", 0.0)
    monkeypatch.delenv("ATBMW_PROGRESS", raising=False)
    capsys.readouterr()  # what earlier tests' threads (Dask) may have left
    with progress.activity("design by targets", every=0.05):
        time.sleep(0.3)
    lines = [x for x in capsys.readouterr().err.splitlines() if x.startswith("design by")]
    assert len(lines) >= 2 and all(re.fullmatch(r"design by targets: running, \d+ s", x)
                                   for x in lines), lines
    monkeypatch.setenv("ATBMW_PROGRESS", "off")
    with progress.activity("design by targets", every=0.05):
        time.sleep(0.15)
    assert "design by targets" not in capsys.readouterr().err


@pytest.mark.parametrize("args,registered", [
    (["check", "c.yaml"], ["check"]),
    (["--debug", "stepinfo", "--help"], ["stepinfo"]),
    (["datasets", "generate"], ["datasets"]),
    (["--help"], None), (["chek"], None), ([], None), (["--version"], None),
])
def test_the_console_script_builds_only_the_command_it_runs(args, registered):
    """The command line names one command: only it is turned into Click parameters; any other
    line (help of the app, a misspelt name that wants suggestions) sees the whole app, and the
    app is whole again afterwards."""
    from atbmw_tool.cli.app import _only_the_invoked_command

    def names():
        return ([c.name or c.callback.__name__.replace("_", "-") for c in app.registered_commands]
                + [g.name for g in app.registered_groups])

    whole = names()
    with _only_the_invoked_command(args):
        assert names() == (whole if registered is None else registered)
    assert names() == whole


def test_the_narrowed_command_helps_and_fails_as_the_whole_app_does():
    """``atbmw check --help`` and a usage error of ``atbmw check`` from the console script are
    the whole app's to the byte (the reference: the same process calling the whole app)."""
    import subprocess
    import sys

    def run(code, argv):
        return subprocess.run([sys.executable, "-c", "import sys; sys.argv[0] = 'atbmw'; " + code,
                               *argv], capture_output=True, text=True, timeout=60)

    for argv in (["check", "--help"], ["check"], ["datasets", "generate", "--help"]):
        narrowed = run("from atbmw_tool.cli.entry import main; main()", argv)
        whole = run("from atbmw_tool.cli.app import app; app()", argv)
        assert narrowed.returncode == whole.returncode
        assert (narrowed.stdout, narrowed.stderr) == (whole.stdout, whole.stderr)
        assert "Usage: atbmw " in narrowed.stdout + narrowed.stderr


# ----------------------------------------------------------------- help texts with units

def _commands(group, prefix=()):
    import click

    for name, cmd in sorted(group.commands.items()):
        if isinstance(cmd, click.Group):
            yield from _commands(cmd, prefix + (name,))
        else:
            yield prefix + (name,), cmd


def test_help_shows_every_unit_in_brackets():
    import typer

    root = typer.main.get_command(app)
    n_units = 0
    for path, cmd in _commands(root):
        r = runner.invoke(app, [*path, "--help"], terminal_width=200)
        assert r.exit_code == 0, r.output
        text = " ".join(r.output.split())
        for param in cmd.params:
            for unit in re.findall(r"\[[^\[\]]+\]", getattr(param, "help", None) or ""):
                n_units += 1
                assert unit in text, f"{' '.join(path)} --help lost {unit}:\n{r.output}"
    assert n_units >= 12


def test_soft_problems_are_one_line_each_and_an_unclosed_file_is_not_one(capsys):
    """The error boundary prints each warning of a command once, as one line, after its
    output; a ResourceWarning (an unclosed file, as a signal landing in an import leaves)
    is ignored, as Python's default filters do."""
    import warnings

    from atbmw_tool.cli._core import boundary
    from atbmw_tool.errors import AtbmwWarning

    @boundary
    def command():
        warnings.warn("the model is nearly uncontrollable", AtbmwWarning)
        warnings.warn("the model is nearly uncontrollable", AtbmwWarning)
        warnings.warn("unclosed file <_io.BufferedReader name='x.pyc'>", ResourceWarning)
        print("result")

    command()
    out, err = capsys.readouterr()
    assert out == "result\n"
    assert err == "warning: the model is nearly uncontrollable\n"


def test_the_top_level_help_lists_the_pipeline_in_order_with_whole_lines_and_examples():
    from atbmw_tool.cli.help_texts import PIPELINE, SUMMARIES, TOOLS

    r = invoke("-h")
    assert r.exit_code == 0
    text = r.output
    listed = [line.split()[0] for line in text.splitlines()
              if line.startswith("  ") and line.split() and line.split()[0] in SUMMARIES]
    assert listed == [c for c in PIPELINE + TOOLS if c in listed] and set(listed) == set(
        PIPELINE + TOOLS)
    assert text.index("Pipeline:") < text.index("Tools:") < text.index("Examples")
    for name in PIPELINE + TOOLS:
        line = next(x for x in text.splitlines() if x.startswith(f"  {name} "))
        assert line.rstrip().endswith(".") and "..." not in line, line  # whole, on one line
        assert len(line) <= 80, line
    for group in ("datasets", "wing"):
        out = invoke(group, "-h").output
        assert "Examples (from the repository's root):" in out and f"atbmw {group} " in out


def test_quiet_prints_only_the_final_result_line(tmp_path):
    from .conftest import PAPER

    loud = invoke("design", PAPER / "models" / "B_catI.yaml", "--bandwidth", "12",
                  "-o", tmp_path / "a.yaml")
    quiet = invoke("design", PAPER / "models" / "B_catI.yaml", "--bandwidth", "12", "-q",
                   "-o", tmp_path / "b.yaml")
    assert loud.exit_code == quiet.exit_code == 0
    assert len(loud.stdout.splitlines()) > 3  # the targets table, then the result
    assert quiet.stdout.splitlines() == [loud.stdout.splitlines()[-1].replace("a.yaml", "b.yaml")]
    as_json = invoke("design", PAPER / "models" / "B_catI.yaml", "--bandwidth", "12", "-q",
                     "--json", "-o", tmp_path / "c.yaml")
    import json

    assert json.loads(as_json.stdout)["output"].endswith("c.yaml")  # --json: the whole object
