"""A battery of bad inputs, one table, every command.

The contract (README, "Every error is one line"): a failure prints ONE line,
``error: FILE: field.path: what is wrong (what to do)``, exits 1 (2 only for Typer usage
errors: a missing argument, an option of the wrong type), shows no traceback, and creates
or modifies NO output: outputs go to a temporary file in the target directory and are
renamed into place, so an existing output keeps its bytes and its mtime.

Each case builds its inputs in a fresh directory, runs the command in-process through
``typer.testing.CliRunner`` and checks three things:

1. the exit code (and that no exception escaped the error boundary);
2. the message: one line starting with ``error: FILE: `` (FILE the offending input, when
   there is one) and matching a pattern that names the problem;
3. the directory is unchanged: same entries, and every file (in particular the
   precreated "precious" output, present for about half of the cases) keeps its bytes
   and mtime; no ``.*.tmp`` leftovers.

Each row's pytest id starts with its subject: the command it runs (``identify-…``,
``design-…``, ``check-…``, ``margins-…``, ``simulate-…``, ``tune-pid-…``, ``report-…``,
``export-…``, ``replay-…``, ``sweep-…``, ...), or, before the command, ``io-`` (reading and
writing logs and spec files) or ``cli-`` (the conventions every command follows). Select one
subject's rows with ``-k``: ``pytest tests/test_bad_input.py -k identify`` (every row that runs
identify, its io- and cli- rows included), or ``-k "[io-"`` for one id prefix only.

Cases that describe the correct behaviour and fail on the current tool are bugs to fix,
not assertions to relax.
"""

from __future__ import annotations

import hashlib
import os
import re
import traceback
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np
import pytest
import scipy.io
from typer.testing import CliRunner

from atbmw_tool.cli.app import app
from atbmw_tool.io.logs import write_log

from .conftest import CONFIG, MODEL, PAPER, ROOT

runner = CliRunner()

B_CATI = PAPER / "models" / "B_catI.yaml"
B_CATII = PAPER / "models" / "B_catII.yaml"
CONFIG_B = PAPER / "configs" / "table_II_B.yaml"
CYLINDER = ROOT / "configs" / "pneumatic_cylinder.yaml"
WIND_SPEC = ROOT / "configs" / "wind_tunnel.yaml"

UNITS = {"t": "s", "u": "V", "y": "mm", "r": "mm"}
T = np.arange(0, 2.0, 1e-3)
U = np.sign(np.sin(7 * T))
Y = np.cumsum(U) * 1e-3
PRECIOUS = b"precious output: must keep these bytes\n"
PRECIOUS_MTIME_NS = 1_000_000_000 * 1_000_000_000  # 2001-09-09, far from "now"
IS_ROOT = hasattr(os, "geteuid") and os.geteuid() == 0


def invoke(*args):
    return runner.invoke(app, [str(a) for a in args])


# ----------------------------------------------------------------- shared inputs

@dataclass(frozen=True)
class Fixtures:
    ctrl: Path      # UIE-LQG controller designed on B_catI (Table II weights)
    pid: Path       # PIDF tuned on B_catI (records its nominal model, units V -> mm)
    run: Path       # a real simulation log (2 s step on B_catII)
    log: Path       # a real identification log (t, u, y with units)


@pytest.fixture(scope="module")
def fx(tmp_path_factory) -> Fixtures:
    d = tmp_path_factory.mktemp("fixtures")
    ctrl, pid, run, log = d / "ctrl.yaml", d / "pid.yaml", d / "run.parquet", d / "ident.parquet"
    for args in (("design", B_CATI, "--config", CONFIG_B, "-o", ctrl),
                 ("tune-pid", B_CATI, "-o", pid),
                 ("simulate", ctrl, "--plant", B_CATII, "-r", "step", "--duration", "2", "-o", run)):
        r = invoke(*args)
        assert r.exit_code == 0, r.output
    write_log(log, {"t": T, "u": U, "y": Y}, units={"t": "s", "u": "V", "y": "mm"})
    return Fixtures(ctrl, pid, run, log)


class Ctx:
    """Builds a case's inputs in its work directory and records which file is to blame."""

    def __init__(self, work: Path, fx: Fixtures, out: str | None):
        self.work, self.fx = work, fx
        self.out = work / out if out else None
        self.blame: str | None = None
        self.cleanups: list[Callable[[], None]] = []

    def bad(self, p):
        """Mark ``p`` as the input the error message must name first."""
        self.blame = str(p)
        return p

    def text(self, name: str, text: str, blame: bool = True) -> Path:
        p = self.work / name
        p.write_text(text)
        return self.bad(p) if blame else p

    def raw(self, name: str, data: bytes, blame: bool = True) -> Path:
        p = self.work / name
        p.write_bytes(data)
        return self.bad(p) if blame else p

    def log(self, name: str, blame: bool = True, units=UNITS, **cols) -> Path:
        p = self.work / name
        write_log(p, {k: np.asarray(v, float) for k, v in cols.items()},
                  units={k: units[k] for k in cols if k in units})
        return self.bad(p) if blame else p

    def mat(self, name: str, **cols) -> Path:
        p = self.work / name
        scipy.io.savemat(p, {k: np.asarray(v, float)[:, None] for k, v in cols.items()})
        return self.bad(p)

    def csv(self, name: str, text: str) -> Path:
        return self.text(name, text)


def _empty_dir(c) -> Path:
    d = c.work / "wind"
    d.mkdir()
    return d


def model_text(**replace) -> str:
    text = MODEL
    for old, new in replace.items():
        text = text.replace(old, new)
    return text


def b_catii_in(unit_from: str, unit_to: str) -> str:
    text = B_CATII.read_text()
    assert unit_from in text
    return text.replace(unit_from, unit_to)


def _pade_model_text(delay: float) -> str:
    """40/(s (0.02 s + 1)) mm/V behind a 2nd-order Pade approximation of an input delay."""
    import yaml

    from .realistic_actuators import _block, _model

    T = delay
    m = _model([_block([T ** 2 / 12, -T / 2, 1.0], [T ** 2 / 12, T / 2, 1.0]),
                _block([1.0], [0.02, 1.0]), _block([40.0], [1.0, 0.0])], "mm", "delayed")
    return yaml.safe_dump({"schema_version": 1, "kind": "state_space", "A": m.A.tolist(),
                           "B": m.B.tolist(), "C": m.C.tolist(), "D": m.D.tolist(),
                           "input": {"name": "voltage", "unit": "V"},
                           "output": {"name": "position", "unit": "mm"}})


def _readonly_target(c: Ctx) -> Path:
    """An output path that cannot be written.

    As root, permission bits are bypassed (chmod 0o555 does not stop root), so the
    unwritable target is then a path whose parent is a regular file.
    """
    if IS_ROOT:
        parent = c.work / "not_a_dir"
        parent.write_text("a regular file\n")
        return parent / "out.yaml"
    ro = c.work / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    c.cleanups.append(lambda: ro.chmod(0o755))
    return ro / "out.yaml"


READONLY_MATCH = "is not a directory" if IS_ROOT else "not writable"


def _dataset_dir(c: Ctx, good: bool) -> Path:
    d = c.work / "models"
    d.mkdir()
    if good:  # sorted first: its 8 logs would be written before the bad spec is reached
        (d / "a_good.yaml").write_text(B_CATI.read_text())
    bad = d / "z_bad.yaml"
    bad.write_text("kind: state_space\nA: [[0]]\n")
    c.bad(bad)
    return d


def _mkdir(p: Path) -> Path:
    p.mkdir()
    return p


def _long_expression(n_terms: int) -> str:
    return "sin(t)" + "+1" * n_terms


# ----------------------------------------------------------------- the table

@dataclass(frozen=True)
class Case:
    id: str
    args: Callable[[Ctx], list]
    match: str                  # regular expression the message must contain
    out: str | None = "out.yaml"  # output path (relative to the work dir), None: no output
    code: int = 1
    precious: bool | None = None  # None: every other case with an output gets a precious file
    out_is_dir: bool = False      # report -o and datasets generate -o take directories
    subject: str | None = None    # None: the command it runs, the first word(s) of the id

    @property
    def test_id(self) -> str:
        """The pytest id: the subject, when it is not the command, before the case's id."""
        return f"{self.subject}-{self.id}" if self.subject else self.id


C = Case


def IO(*args, **kw) -> Case:
    """A case whose subject is reading or writing a file: log formats and their units, CSV
    dialects, YAML safety, output extensions (the good side is in tests/test_io.py)."""
    return Case(*args, subject="io", **kw)


def CLI(*args, **kw) -> Case:
    """A case whose subject is a convention every command follows: --json, -q, an old spelling
    with its new one (the good side is in tests/test_cli_conventions.py)."""
    return Case(*args, subject="cli", **kw)


CASES = [
    # --- spec files (design) ------------------------------------------------------------
    IO("design-empty-yaml", lambda c: ["design", c.text("m.yaml", ""), "-o", c.out], "file is empty"),
    C("design-ragged-matrix", lambda c: ["design", c.text("m.yaml", model_text(
        **{"A: [[0, 1], [0.0006, -14.75]]": "A: [[0, 1], [0.0006]]"})), "-o", c.out], r"A: A is ragged"),
    C("design-string-for-number", lambda c: ["design", c.text("m.yaml", model_text(
        **{"-14.75": "'-14.75'"})), "-o", c.out], r"A\.1\.1: Input should be a valid number"),
    C("design-unknown-key", lambda c: ["design", c.text("m.yaml", MODEL + "gain: 3\n"), "-o", c.out],
      r"gain: unknown key"),
    C("design-wrong-schema-version", lambda c: ["design", c.text("m.yaml", model_text(
        **{"schema_version: 1": "schema_version: 2"})), "-o", c.out],
      r"schema_version: unsupported schema_version 2"),
    C("design-missing-kind", lambda c: ["design", c.text("m.yaml", model_text(
        **{"kind: state_space\n": ""})), "-o", c.out], r"kind: missing 'kind'"),
    IO("design-yaml-alias-bomb", lambda c: ["design", c.text("m.yaml", MODEL + "".join(
        f"l{i}: &l{i} [" + ", ".join([f"*l{i - 1}" if i else '"lol"'] * 9) + "]\n" for i in range(9))),
        "-o", c.out], r"YAML aliases are not allowed"),
    IO("design-yaml-python-tag", lambda c: ["design", c.text(
        "m.yaml", f"!!python/object/apply:os.system ['touch {c.work}/PWNED']\n"), "-o", c.out],
       r"YAML tag not allowed"),
    IO("design-yaml-python-tag-in-field", lambda c: ["design", c.text("m.yaml", MODEL.replace(
        "C: [[1, 0]]", f"C: !!python/object/apply:os.system ['touch {c.work}/PWNED']")), "-o", c.out],
       r"YAML tag not allowed"),
    IO("design-yaml-over-2MB", lambda c: ["design", c.text(
        "m.yaml", MODEL + "description: '" + "x" * 2_100_000 + "'\n"), "-o", c.out],
       r"larger than the 2000000-byte limit"),
    C("design-1e300-in-matrix", lambda c: ["design", c.text("m.yaml", model_text(
        **{"-14.75": "1e300"})), "-o", c.out], r"A\.1\.1: Input should be less than or equal to"),
    C("design-1e400-reads-as-inf", lambda c: ["design", c.text("m.yaml", model_text(
        **{"-14.75": "1e400"})), "-o", c.out], r"A\.1\.1: Input should be a finite number"),
    C("design-controller-as-model", lambda c: ["design", c.bad(c.fx.ctrl), "-o", c.out],
      r"kind: this is a 'uie_lqg' spec, expected 'state_space'"),
    C("design-config-as-model", lambda c: ["design", c.bad(CONFIG_B), "-o", c.out],
      r"kind: this is a 'design_config' spec, expected 'state_space'"),
    C("design-model-as-config", lambda c: ["design", B_CATI, "--config", c.bad(B_CATII), "-o", c.out],
      r"kind: this is a 'state_space' spec, expected 'design_config'"),
    C("design-config-ragged-q", lambda c: ["design", B_CATI, "--config", c.text(
        "cfg.yaml", CONFIG.replace("q: [350, 0, 9e-4]", "q: [[350, 0, 0], [0, 1], [0, 0, 9e-4]]")),
        "-o", c.out], r"lqi\.q.*ragged|ragged.*lqi\.q"),
    C("design-config-string-weight", lambda c: ["design", B_CATI, "--config", c.text(
        "cfg.yaml", CONFIG.replace("rn: 1", "rn: one")), "-o", c.out], r"kalman\.rn"),
    C("design-output-dir-missing", lambda c: ["design", B_CATI, "-o", c.bad(c.out)],
      r"output directory '.*nodir' does not exist", out="nodir/out.yaml", precious=False),
    C("design-output-is-a-directory", lambda c: ["design", B_CATI, "-o", c.bad(_mkdir(c.out))],
      r"output path is a directory", out="outdir", precious=False),
    C("design-output-unwritable", lambda c: ["design", B_CATI, "-o", c.bad(_readonly_target(c))],
      READONLY_MATCH, out=None),
    C("design-missing-argument", lambda c: ["design", "-o", c.out], r"Missing argument", code=2),

    # --- units and kinds on simulate / check / margins / linearize ------------------------
    C("simulate-plant-output-unit-differs", lambda c: ["simulate", c.fx.ctrl, "--plant", c.text(
        "p.yaml", b_catii_in("unit: mm", "unit: m")), "-r", "step", "-o", c.out],
      r"output\.unit: plant output unit 'm' differs", out="out.parquet"),
    C("check-plant-output-unit-differs", lambda c: ["check", c.fx.ctrl, "--plant", c.text(
        "p.yaml", b_catii_in("unit: mm", "unit: m"))], r"output\.unit: plant output unit 'm' differs",
      out=None),
    C("margins-plant-output-unit-differs", lambda c: ["margins", c.fx.ctrl, "--plant", c.text(
        "p.yaml", b_catii_in("unit: mm", "unit: m")), "--plot", c.out],
      r"output\.unit: plant output unit 'm' differs", out="bode.png"),
    C("margins-pid-plant-output-unit-differs", lambda c: ["margins", c.fx.pid, "--plant", c.text(
        "p.yaml", b_catii_in("unit: mm", "unit: m")), "--plot", c.out],
      r"output\.unit.*'m'", out="bode.png"),
    C("simulate-reference-unit-differs", lambda c: ["simulate", c.fx.ctrl, "--plant", B_CATII, "-r",
                                                     c.log("ref.parquet", t=T, r=np.ones_like(T),
                                                           units={"t": "s", "r": "m"}), "-o", c.out],
      r"unit 'm'", out="out.parquet"),
    C("simulate-config-as-plant", lambda c: ["simulate", c.fx.ctrl, "--plant", c.bad(CONFIG_B), "-r",
                                             "step", "-o", c.out],
      r"kind: this is a 'design_config' spec, expected 'state_space' or 'pneumatic_cylinder'",
      out="out.parquet"),
    C("simulate-model-as-controller", lambda c: ["simulate", c.bad(B_CATI), "--plant", B_CATII, "-r",
                                                 "step", "-o", c.out],
      r"kind: this is a 'state_space' spec, expected", out="out.parquet"),
    C("check-controller-as-plant", lambda c: ["check", c.fx.ctrl, "--plant", c.bad(c.fx.ctrl)],
      r"kind: this is a 'uie_lqg' spec, expected 'state_space'", out=None),
    C("check-empty-controller", lambda c: ["check", c.text("c.yaml", "   \n"), "--plant", B_CATII],
      "file is empty", out=None),
    C("check-controller-wrong-gain-size", lambda c: ["check", c.text("c.yaml", re.sub(
        r"K_x: \[([^,\]]+), [^\]]+\]", r"K_x: [\1]", c.fx.ctrl.read_text(), count=1)), "--plant", B_CATII],
      r"gains\.K_x needs 2 entries", out=None),
    C("margins-model-as-controller", lambda c: ["margins", c.bad(B_CATI), "--plant", B_CATII],
      r"kind: this is a 'state_space' spec, expected 'uie_lqg' or 'lqg' or 'pid'", out=None),
    C("margins-plot-dir-missing", lambda c: ["margins", c.fx.ctrl, "--plant", B_CATII, "--plot",
                                             c.bad(c.out)], r"does not exist", out="nodir/bode.png",
      precious=False),
    C("linearize-model-not-a-cylinder", lambda c: ["linearize", c.bad(B_CATI), "-o", c.out],
      r"kind: this is a 'state_space' spec, expected 'pneumatic_cylinder'"),
    C("linearize-position-outside-stroke", lambda c: ["linearize", c.bad(CYLINDER), "--position", "1000",
                                                      "-o", c.out], r"position.*stroke"),

    # --- simulate: references, disturbances, options ---------------------------------------
    C("simulate-reference-nan-r", lambda c: ["simulate", c.fx.ctrl, "--plant", B_CATII, "-r", c.log(
        "ref.parquet", t=T, r=np.where(T > 1, np.nan, 0.0)), "-o", c.out],
      r"column 'r' has NaN or Inf", out="out.parquet"),
    C("simulate-reference-inf-r", lambda c: ["simulate", c.fx.ctrl, "--plant", B_CATII, "-r", c.log(
        "ref.parquet", t=T, r=np.where(T > 1, np.inf, 0.0)), "-o", c.out],
      r"column 'r' has NaN or Inf", out="out.parquet"),
    C("simulate-reference-nan-t", lambda c: ["simulate", c.fx.ctrl, "--plant", B_CATII, "-r", c.log(
        "ref.parquet", t=np.where(T > 1, np.nan, T), r=np.zeros_like(T)), "-o", c.out],
      r"'t' has NaN or Inf|time has NaN", out="out.parquet"),
    C("simulate-reference-duplicate-t", lambda c: ["simulate", c.fx.ctrl, "--plant", B_CATII, "-r", c.log(
        "ref.parquet", t=np.r_[T[:5], T[4], T[6:]], r=np.zeros_like(T)), "-o", c.out],
      r"row 5", out="out.parquet"),
    IO("simulate-reference-csv-header-only", lambda c: ["simulate", c.fx.ctrl, "--plant", B_CATII, "-r",
                                                         c.csv("ref.csv", "t,r\n"), "-o", c.out],
       r"header but no data rows", out="out.parquet"),
    IO("simulate-reference-truncated-parquet", lambda c: ["simulate", c.fx.ctrl, "--plant", B_CATII, "-r",
                                                           c.raw("ref.parquet", c.fx.run.read_bytes()[
                                                               :c.fx.run.stat().st_size // 2]), "-o", c.out],
       r"not a readable Parquet file", out="out.parquet"),
    C("simulate-disturbance-attribute", lambda c: ["simulate", c.fx.ctrl, "--plant", B_CATII, "-r", "step",
                                                    "--disturbance", "t.__class__", "-o", c.out],
      r"--disturbance: at column 2", out="out.parquet"),
    C("simulate-disturbance-import", lambda c: ["simulate", c.fx.ctrl, "--plant", B_CATII, "-r", "step",
                                                 "--disturbance", "__import__('os').system('id')", "-o",
                                                 c.out], r"--disturbance: .*'__import__' is not allowed",
      out="out.parquet"),
    C("simulate-disturbance-over-500-chars", lambda c: ["simulate", c.fx.ctrl, "--plant", B_CATII, "-r",
                                                         "step", "--disturbance", _long_expression(300),
                                                         "-o", c.out], r"--disturbance.*500",
      out="out.parquet"),
    C("simulate-disturbance-too-deep", lambda c: ["simulate", c.fx.ctrl, "--plant", B_CATII, "-r", "step",
                                                   "--disturbance", "(" * 51 + "t" + ")" * 51, "-o", c.out],
      r"--disturbance: .*nested more than 50 levels", out="out.parquet"),
    C("simulate-disturbance-empty", lambda c: ["simulate", c.fx.ctrl, "--plant", B_CATII, "-r", "step",
                                                "--disturbance", "", "-o", c.out], r"--disturbance",
      out="out.parquet"),
    C("simulate-disturbance-division-by-zero", lambda c: ["simulate", c.fx.ctrl, "--plant", B_CATII, "-r",
                                                           "step", "--disturbance", "1/0", "-o", c.out],
      r"--disturbance.*non-finite", out="out.parquet"),
    C("simulate-disturbance-missing-column", lambda c: ["simulate", c.fx.ctrl, "--plant", B_CATII, "-r",
                                                         "step", "--disturbance",
                                                         f"{c.bad(c.fx.log)}:load", "-o", c.out],
      r"column 'load' not found", out="out.parquet"),
    C("simulate-negative-seed", lambda c: ["simulate", c.fx.ctrl, "--plant", B_CATII, "-r", "step",
                                           "--noise-std", "0.01", "--seed", "-1", "-o", c.out],
      r"seed", out="out.parquet"),
    C("simulate-seed-not-an-integer", lambda c: ["simulate", c.fx.ctrl, "--plant", B_CATII, "-r", "step",
                                                 "--seed", "abc", "-o", c.out], r"--seed", code=2,
      out="out.parquet"),
    C("simulate-u-limits-reversed", lambda c: ["simulate", c.fx.ctrl, "--plant", B_CATII, "-r", "step",
                                               "--u-limits", "5", "-5", "-o", c.out],
      r"u_limits must be two finite numbers", out="out.parquet"),
    # the closed-loop poles come first, so the message names the unstable pole
    C("simulate-plant-1e15-blows-up", lambda c: ["simulate", c.fx.ctrl, "--plant", c.text(
        "p.yaml", _huge_plant(B_CATII.read_text()), blame=False), "-r", "step", "--duration", "1",
                                                 "-o", c.out],
      r"closed loop UNSTABLE: least stable pole at s = 3\.162e\+07 rad/s.*--allow-unstable",
      out="out.parquet"),
    C("simulate-duration-too-large", lambda c: ["simulate", c.fx.ctrl, "--plant", B_CATII, "-r", "step",
                                                "--duration", "1e9", "-o", c.out], r"duration",
      out="out.parquet"),
    C("simulate-output-dir-missing", lambda c: ["simulate", c.fx.ctrl, "--plant", B_CATII, "-r", "step",
                                                "-o", c.bad(c.out)], r"does not exist",
      out="nodir/out.parquet", precious=False),

    # --- identify ---------------------------------------------------------------------------
    IO("identify-empty-parquet", lambda c: ["identify", c.raw("log.parquet", b""), "-o", c.out],
       r"file is empty"),
    IO("identify-truncated-parquet", lambda c: ["identify", c.raw("log.parquet", c.fx.log.read_bytes()[
        :c.fx.log.stat().st_size // 2]), "-o", c.out], r"not a readable Parquet file"),
    IO("identify-empty-csv", lambda c: ["identify", c.csv("log.csv", ""), "-o", c.out], r"file is empty"),
    IO("identify-csv-header-only", lambda c: ["identify", c.csv("log.csv", "t,u,y\n"), "-o", c.out],
       r"header but no data rows"),
    # pandas reads a short row as NaN in the missing field: the message must point at it
    IO("identify-csv-short-column", lambda c: ["identify", c.csv(
        "log.csv", "t,u,y\n0,1,0\n0.001,-1,0.1\n0.002,1\n0.003,-1,0.2\n"), "-o", c.out],
       r"column 'y'.*row 2"),
    IO("identify-csv-non-number", lambda c: ["identify", c.csv(
        "log.csv", "t,u,y\n0,1,0\n0.001,oops,0.1\n0.002,1,0.2\n"), "-o", c.out],
       r"column 'u' has a non-number at row 1"),
    IO("identify-conflicting-unit-flag", lambda c: ["identify", c.bad(c.fx.log), "--input-unit", "A",
                                                    "-o", c.out], r"records input unit 'V'.*'A'"),
    IO("identify-csv-header-unit-conflict", lambda c: ["identify", c.csv(
        "log.csv", "t [s],u [V],y [mm]\n" + "".join(f"{t:.3f},{u:g},{y:.6g}\n" for t, u, y in
                                                      zip(T, U, Y))), "--output-unit", "m", "-o", c.out],
       r"records output unit 'mm'.*'m'"),
    C("identify-validation-without-units", lambda c: ["identify", c.fx.log, "--validation", c.bad(
        c.log("val.parquet", units={}, t=T, u=U, y=Y)), "-o", c.out], r"validation units"),
    C("identify-duplicate-timestamp", lambda c: ["identify", c.log(
        "log.parquet", t=np.r_[T[:5], T[4], T[6:]], u=U, y=Y), "-o", c.out],
      r"t: duplicate timestamp at row 5"),
    C("identify-non-monotonic-time", lambda c: ["identify", c.log(
        "log.parquet", t=np.r_[T[:5], T[6], T[5], T[7:]], u=U, y=Y), "-o", c.out],
      r"t: time is not increasing at row 6"),
    C("identify-non-uniform-time", lambda c: ["identify", c.log(
        "log.parquet", t=np.r_[T[:5], T[5:] + 5e-4], u=U, y=Y), "-o", c.out], r"sampling is not uniform"),
    C("identify-nan-in-u", lambda c: ["identify", c.log("log.parquet", t=T, u=np.where(T > 1, np.nan, U),
                                                        y=Y), "-o", c.out],
      r"u: column 'u' has NaN or Inf \(first at row 1001\)"),
    C("identify-inf-in-y", lambda c: ["identify", c.log("log.parquet", t=T, u=U,
                                                        y=np.where(T > 1.5, np.inf, Y)), "-o", c.out],
      r"y: column 'y' has NaN or Inf"),
    C("identify-nan-in-t", lambda c: ["identify", c.log("log.parquet", t=np.where(T > 1, np.nan, T), u=U,
                                                        y=Y), "-o", c.out], r"t: time has NaN or Inf"),
    C("identify-inf-in-t", lambda c: ["identify", c.log("log.parquet", t=np.where(T > 1, np.inf, T), u=U,
                                                        y=Y), "-o", c.out], r"t: time has NaN or Inf"),
    C("identify-1e300-in-y", lambda c: ["identify", c.log("log.parquet", t=T, u=U, y=Y * 1e300), "-o",
                                        c.out], r"y"),
    IO("identify-mat-different-lengths", lambda c: ["identify", c.mat("log.mat", t=T, u=U, y=Y[:-10]),
                                                    "--input-unit", "V", "--output-unit", "mm", "-o", c.out],
       r"'u' \(2000 samples\) and 'y' \(1990\) differ in length"),
    IO("identify-mat-short-time", lambda c: ["identify", c.mat("log.mat", t=T[:-10], u=U, y=Y),
                                             "--input-unit", "V", "--output-unit", "mm", "-o", c.out],
       r"time column 't' has 1990 samples"),
    # --- friction -----------------------------------------------------------------------------
    C("simulate-friction-negative-coulomb", lambda c: ["simulate", c.fx.ctrl, "--plant", c.text(
        "p.yaml", B_CATI.read_text() + "friction: {coulomb: -0.1, smoothing: 0.5}\n"), "-r", "step",
        "--duration", "1", "-o", c.out], r"friction\.coulomb: must be >= 0", out="out.parquet"),
    C("simulate-friction-zero-smoothing", lambda c: ["simulate", c.fx.ctrl, "--plant", c.text(
        "p.yaml", B_CATI.read_text() + "friction: {coulomb: 0.1, smoothing: 0}\n"), "-r", "step",
        "--duration", "1", "-o", c.out], r"friction\.smoothing: must be > 0", out="out.parquet"),
    C("identify-friction-negative-smoothing", lambda c: ["identify", c.fx.log, "--friction", "coulomb",
                                                         "--friction-smoothing", "-1", "-o", c.out],
      r"--friction-smoothing: the smoothing v_s must be > 0"),
    C("identify-friction-stribeck-without-velocity", lambda c: ["identify", c.fx.log, "--friction",
                                                                "coulomb,stribeck", "-o", c.out],
      r"--friction: 'coulomb,stribeck': expected stribeck=V_ST with V_ST > 0", code=2),
    C("identify-friction-without-motion", lambda c: ["identify", c.log(
        "log.parquet", t=T, u=U, y=1e-4 * np.random.default_rng(1).standard_normal(T.size)),
        "--friction", "coulomb", "-o", c.out], r"the output does not move .*friction needs velocity"),
    C("identify-friction-with-linear-fit-options", lambda c: ["identify", c.fx.log, "--friction",
                                                              "coulomb", "--init", "auto", "-o", c.out],
      r"--init set\(s\) the linear fit; the friction fit is always output error", code=2),
    C("identify-loop-without-friction", lambda c: ["identify", c.fx.log, "--loop", "pd:kp=1,kv=1",
                                                   "--reference", "y", "-o", c.out],
      r"--friction: --loop, --reference, --physical and --friction-smoothing need --friction"),
    IO("identify-mat-without-variables", lambda c: ["identify", c.mat("log.mat", time=T, volts=U), "--time",
                                                    "time", "--input", "volts", "--y", "pos", "-o", c.out],
       r"variable\(s\) pos not found in the \.mat file"),
    C("identify-missing-column", lambda c: ["identify", c.log("log.parquet", t=T, u=U), "-o", c.out],
      r"column 'y' not found"),
    C("identify-fewer-samples-than-parameters", lambda c: ["identify", c.log(
        "log.parquet", t=T[:5], u=U[:5], y=Y[:5]), "-o", c.out], r"fewer samples than"),
    C("identify-constant-input", lambda c: ["identify", c.log("log.parquet", t=T, u=np.ones_like(T), y=Y),
                                            "-o", c.out], r"not persistently exciting"),
    C("identify-range-keeps-nothing", lambda c: ["identify", c.bad(c.fx.log), "--range", "10", "20", "-o",
                                                 c.out], r"range: range 10\.\.20 s keeps 0 samples"),
    C("identify-fix-without-value", lambda c: ["identify", c.fx.log, "--fix", "b1", "-o", c.out],
      r"--fix: 'b1': expected NAME=VALUE", code=2),
    C("identify-fix-unknown-parameter", lambda c: ["identify", c.bad(c.fx.log), "--fix", "zz=1", "-o",
                                                   c.out], r"unknown parameter 'zz'"),
    C("identify-plot-is-a-file", lambda c: ["identify", c.fx.log, "--plot", c.text(
        "plots", "a regular file\n"), "-o", c.out], r"plot|not a directory|exists"),
    C("identify-order-not-an-integer", lambda c: ["identify", c.fx.log, "--structure", "free", "--order",
                                                  "four", "-o", c.out], r"--order", code=2),
    C("identify-output-dir-missing", lambda c: ["identify", c.fx.log, "-o", c.bad(c.out)],
      r"does not exist", out="nodir/out.yaml", precious=False),

    # --- tune-pid ---------------------------------------------------------------------------
    C("tune-pid-phase-margin-0", lambda c: ["tune-pid", c.bad(B_CATI), "--phase-margin", "0", "-o", c.out],
      r"phase_margin: phase_margin must be strictly between 0 and 90"),
    C("tune-pid-phase-margin-90", lambda c: ["tune-pid", c.bad(B_CATI), "--phase-margin", "90", "-o",
                                             c.out], r"phase_margin: phase_margin must be strictly between"),
    C("tune-pid-phase-margin-negative", lambda c: ["tune-pid", c.bad(B_CATI), "--phase-margin", "-5", "-o",
                                                   c.out], r"phase_margin: .*got -5"),
    C("tune-pid-wc-negative", lambda c: ["tune-pid", c.bad(B_CATI), "--wc", "-1", "-o", c.out],
      r"wc: .*wc must be positive"),
    C("tune-pid-wc-huge", lambda c: ["tune-pid", c.bad(B_CATI), "--wc", "1e9", "-o", c.out], r"wc"),
    C("tune-pid-no-io-path", lambda c: ["tune-pid", c.text("m.yaml", B_CATI.read_text().replace(
        "B: [[0.099], [11.36]]", "B: [[0.0], [0.0]]")), "-o", c.out], r"no input-output path"),
    C("tune-pid-config-as-model", lambda c: ["tune-pid", c.bad(CONFIG_B), "-o", c.out],
      r"this is a 'design_config' spec, expected 'state_space'"),
    C("tune-pid-phase-margin-not-a-number", lambda c: ["tune-pid", B_CATI, "--phase-margin", "sixty",
                                                       "-o", c.out], r"--phase-margin", code=2),

    # --- report -----------------------------------------------------------------------------
    C("report-log-without-u", lambda c: ["report", c.log("run.parquet", t=T, r=np.zeros_like(T), y=Y),
                                         "-o", c.out], r"u: not a simulation log: column 'u' is missing",
      out="report", out_is_dir=True),
    C("report-identification-log", lambda c: ["report", c.bad(c.fx.log), "-o", c.out],
      r"not a simulation log", out="report", out_is_dir=True),
    C("report-missing-run", lambda c: ["report", c.bad(c.work / "missing.parquet"), "-o", c.out],
      r"file not found", out="report", out_is_dir=True),
    IO("report-truncated-run", lambda c: ["report", c.raw("run.parquet", c.fx.run.read_bytes()[
        :c.fx.run.stat().st_size // 2]), "-o", c.out], r"not a readable Parquet file", out="report",
       out_is_dir=True),
    C("report-model-as-controller", lambda c: ["report", c.fx.run, "-c", c.bad(B_CATI), "--plant", B_CATII,
                                               "-o", c.out],
      r"this is a 'state_space' spec, expected 'uie_lqg' or 'lqg' or 'pid'", out="report", out_is_dir=True),
    C("report-config-as-controller", lambda c: ["report", c.fx.run, "-c", c.bad(CONFIG_B), "--plant",
                                                B_CATII, "-o", c.out],
      r"this is a 'design_config' spec, expected", out="report", out_is_dir=True),
    C("report-controller-as-plant", lambda c: ["report", c.fx.run, "-c", c.fx.ctrl, "--plant",
                                               c.bad(c.fx.ctrl), "-o", c.out],
      r"this is a 'uie_lqg' spec, expected 'state_space'", out="report", out_is_dir=True),
    C("report-plant-unit-differs", lambda c: ["report", c.fx.run, "-c", c.fx.ctrl, "--plant", c.text(
        "p.yaml", b_catii_in("unit: mm", "unit: m")), "-o", c.out], r"unit", out="report",
      out_is_dir=True),
    C("report-output-parent-missing", lambda c: ["report", c.fx.run, "-o", c.bad(c.out)],
      r"does not exist", out="nodir/report", out_is_dir=True, precious=False),
    C("report-output-is-a-file", lambda c: ["report", c.fx.run, "-o", c.text("report", "a file\n")],
      r"not a directory", out=None),
    C("report-spec-without-op", lambda c: ["report", c.fx.run, "--spec", "nrte=6", "-o", c.out],
      r"--spec: 'nrte=6': expected METRIC OP NUMBER", out="report", out_is_dir=True, code=2),
    C("report-spec-unknown-metric", lambda c: ["report", c.fx.run, "--spec", "bandwidth>=3", "-o",
                                               c.out], r"--spec: 'bandwidth>=3': expected a metric the sweep records, not 'bandwidth'", out="report",
      out_is_dir=True, code=2),
    C("report-spec-double-op", lambda c: ["report", c.fx.run, "--spec", "nrte<<6", "-o", c.out],
      r"--spec: 'nrte<<6': expected METRIC OP NUMBER", out="report", out_is_dir=True, code=2),
    C("wing-simulate-controller-without-name", lambda c: [
        "wing", "simulate", ROOT / "configs" / "wing" / "prototype.yaml", "-c", "B.yaml", "-r", "B=step:1",
        "-o", c.out], r"--controller: 'B.yaml': expected NAME=CTRL.yaml", out="out.parquet",
      code=2),
    C("wing-simulate-limits-without-colon", lambda c: [
        "wing", "simulate", ROOT / "configs" / "wing" / "prototype.yaml", "-c", "B=B.yaml", "--u-limits",
        "B=-10", "-r", "B=step:1", "-o", c.out], r"--u-limits: 'B=-10': expected NAME=LO:HI",
      out="out.parquet", code=2),
    C("report-label-without-text", lambda c: ["report", c.fx.run, "--label", "ctrl.yaml", "-o", c.out],
      r"--label: 'ctrl.yaml': expected KEY=TEXT", out="report", out_is_dir=True, code=2),
    C("report-label-names-no-controller", lambda c: ["report", c.fx.run, "--label", "nope.yaml=X",
                                                     "-o", c.out],
      r"no controller of the report", out="report", out_is_dir=True),
    C("report-wind-tunnel-without-tables", lambda c: ["report", c.fx.run, "--wind-tunnel",
                                                      c.bad(_empty_dir(c)), "-o", c.out],
      r"table_VII.csv is missing", out="report", out_is_dir=True),
    C("report-jobs-zero", lambda c: ["report", c.fx.run, "--jobs", "0", "-o", c.out],
      r"--jobs", code=2, out="report", out_is_dir=True),

    # --- datasets generate, paper -----------------------------------------------------------
    C("datasets-bad-spec-after-good-one", lambda c: ["datasets", "generate", "--models",
                                                     _dataset_dir(c, good=True), "-o", c.out],
      r"schema_version", out="synthetic", out_is_dir=True, precious=False),
    C("datasets-only-bad-spec", lambda c: ["datasets", "generate", "--models", _dataset_dir(c, good=False),
                                           "-o", c.out], r"schema_version", out="synthetic",
      out_is_dir=True, precious=False),
    C("datasets-unknown-model", lambda c: ["datasets", "generate", "--model", "ZZZ", "-o", c.out],
      r"no model spec named 'ZZZ'", out="synthetic", out_is_dir=True),
    C("paper-data-dir-missing", lambda c: ["paper", "--data", c.work / "nodata", "--stage", "design",
                                           "-o", c.out], r"published values not found", out="paper",
      out_is_dir=True),

    # --- export, replay -----------------------------------------------------------
    C("export-unknown-format", lambda c: ["export", c.fx.ctrl, "--format", "xyz", "-o", c.out],
      r"--format: unknown format 'xyz' \(one of: c, mat, json, fmu\)", out="exported",
      out_is_dir=True),
    C("export-invalid-name", lambda c: ["export", c.fx.ctrl, "--name", "3-way", "-o", c.out],
      r"--name: invalid name '3-way': a C identifier", out="exported", out_is_dir=True),
    C("export-name-is-a-keyword", lambda c: ["export", c.fx.ctrl, "--name", "double", "-o", c.out],
      r"--name: invalid name 'double': it is a C keyword", out="exported", out_is_dir=True),
    C("export-dt-at-nyquist", lambda c: ["export", c.bad(c.fx.ctrl), "--dt", "0.02", "-o", c.out],
      r"dt: dt = 0.02 s is at or above the Nyquist limit 0.01\d+ s of the controller's fastest pole",
      out="exported", out_is_dir=True),
    C("export-check-with-json", lambda c: ["export", c.fx.ctrl, "--format", "json", "--check",
                                           "-o", c.out],
      r"--check: compiles C code; it does not apply to --format json", out="exported", out_is_dir=True),
    C("export-output-is-a-file", lambda c: ["export", c.fx.ctrl, "-o", c.text("exported", "a file\n")],
      r"the output path exists and is not a directory", out=None),
    # --- the FMU export ---------------------------------------------------------------------
    C("export-fmu-fmi-4", lambda c: ["export", c.fx.ctrl, "--format", "fmu", "--fmi", "4",
                                     "-o", c.out],
      r"--fmi: unknown fmi 4 \(one of: 2, 3\)", out="exported", out_is_dir=True),
    C("export-fmu-name-not-a-c-identifier", lambda c: ["export", c.fx.ctrl, "--format", "fmu",
                                                       "--name", "B-uie", "-o", c.out],
      r"--name: invalid name 'B-uie': a C identifier", out="exported", out_is_dir=True),
    C("export-fmu-pneumatic-plant", lambda c: ["export", c.bad(CYLINDER), "--format", "fmu", "--dt",
                                               "0.001", "-o", c.out],
      r"kind: a 'pneumatic_cylinder' spec is not an LTI model: --format fmu exports controllers "
      r"and LTI plants", out="exported", out_is_dir=True),
    C("export-fmu-friction-plant", lambda c: ["export", c.text("B_friction.yaml", B_CATII.read_text()
                                                               + "friction: {coulomb: 0.2}\n"),
                                              "--format", "fmu", "--dt", "0.001", "-o", c.out],
      r"friction: a plant with a friction block is nonlinear", out="exported", out_is_dir=True),
    C("export-fmu-plant-without-dt", lambda c: ["export", c.bad(B_CATII), "--format", "fmu",
                                                "-o", c.out],
      r"--dt: a continuous-time plant needs the sample time of its FMU", out="exported",
      out_is_dir=True),
    C("export-fmu-no-compiler", lambda c: ["export", _without_compiler(c, c.fx.ctrl), "--format",
                                           "fmu", "-o", c.out],
      r"no C compiler \(cc, gcc or clang\) on PATH .*--sources-only", out="exported",
      out_is_dir=True),
    C("replay-log-dt-differs", lambda c: ["replay", c.fx.ctrl, c.log(
        "hw.parquet", t=T[::2], r=np.ones(T[::2].size), y=Y[::2], u=U[::2]), "-o", c.out],
      r"t: sample time 0.002 s differs from the controller's dt 0.001 s", out="replay.parquet"),
    C("replay-log-without-r", lambda c: ["replay", c.fx.ctrl, c.log("hw.parquet", t=T, y=Y, u=U),
                                         "-o", c.out], r"r: column 'r' not found", out="replay.parquet"),
    C("replay-log-without-y", lambda c: ["replay", c.fx.ctrl, c.log("hw.parquet", t=T, r=Y, u=U),
                                         "-o", c.out], r"y: column 'y' not found", out="replay.parquet"),
    C("replay-missing-y-column", lambda c: ["replay", c.fx.ctrl, c.bad(c.fx.run), "--output-col",
                                            "y_sensor", "-o", c.out],
      r"y_sensor: column 'y_sensor' not found", out="replay.parquet"),
    C("replay-log-in-other-units", lambda c: ["replay", c.fx.ctrl, c.log(
        "hw.parquet", units={"t": "s", "r": "m", "y": "m", "u": "V"}, t=T, r=Y, y=Y, u=U), "-o", c.out],
      r"r: column 'r' has unit 'm', the controller's nominal model 'mm' \(convert the log to mm\)",
      out="replay.parquet"),
    C("replay-output-is-a-directory", lambda c: ["replay", c.fx.ctrl, c.fx.run, "-o",
                                                 c.bad(_mkdir(c.work / "replay.parquet"))],
      r"output path is a directory", out=None),

    # design by targets ----------------------------------------------------------
    C("design-targets-zero-bandwidth", lambda c: ["design", B_CATI, "--bandwidth", "0", "-o", c.out],
      r"^error: bandwidth: must be a positive frequency in rad/s, got 0"),
    C("design-targets-negative-bandwidth", lambda c: ["design", B_CATI, "--bandwidth", "-3", "-o",
                                                      c.out],
      r"^error: bandwidth: must be a positive frequency in rad/s, got -3"),
    C("design-targets-bandwidth-above-nyquist", lambda c: ["design", B_CATI, "--bandwidth", "5000",
                                                           "-o", c.out],
      r"^error: bandwidth: 5000 rad/s is at or above the Nyquist frequency 3142 rad/s"),
    C("design-targets-step-without-u-max", lambda c: ["design", B_CATI, "--bandwidth", "10", "--step",
                                                      "1", "-o", c.out],
      r"--step needs --u-max", code=2),
    C("design-targets-robust-to-other-units", lambda c: ["design", B_CATI, "--bandwidth", "10",
                                                         "--robust-to", c.text("p.yaml", b_catii_in(
                                                             "unit: mm", "unit: m")), "-o", c.out],
      r"output\.unit: plant output unit 'm' differs"),
    C("design-targets-identified-without-block", lambda c: ["design", c.bad(B_CATI), "--bandwidth",
                                                            "10", "--robust-to", "identified",
                                                            "-o", c.out],
      r"identification: has no identification block"),
    # design by targets on the sampled loop: delay and lag families, an infeasible target
    C("design-targets-robust-to-delay-negative", lambda c: [
        "design", B_CATI, "--bandwidth", "10", "--robust-to-delay", "-1", "-o", c.out],
      r"^error: --robust-to-delay: must be a positive number of seconds, got -1"),
    C("design-targets-robust-to-lag-nan", lambda c: [
        "design", B_CATI, "--bandwidth", "10", "--robust-to-lag", "nan", "-o", c.out],
      r"^error: --robust-to-lag: must be a positive number of seconds, got nan"),
    C("design-targets-delay-longer-than-1-over-bandwidth", lambda c: [
        "design", B_CATI, "--bandwidth", "10", "--robust-to-delay", "0.2", "-o", c.out],
      r"^error: --robust-to-delay: 0.2 s is longer than 1/bandwidth = 0.1 s"),
    C("design-targets-2000-rad-s-through-a-3-ms-delay", lambda c: [
        "design", c.text("delayed.yaml", _pade_model_text(0.003)), "--bandwidth", "2000",
        "-o", c.out],
      r"no design meets every target \(sampled loop at dt = 0.001 s\): sampled_stability binds"
      r".*best reached bandwidth .* PM .* GM .* Ms .* delay margin"),

    # --- time units, column units, formats, CSV dialect, unstable loops, dt, check
    IO("identify-unknown-time-unit", lambda c: ["identify", c.csv("log.csv", _csv("t [h],u [V],y [mm]")),
                                               "-o", c.out], r"t: unknown time unit 'h'.*ms"),
    IO("identify-time-unit-flag-conflict", lambda c: ["identify", c.csv("log.csv", _csv(
        "t [ms],u [V],y [mm]", t_scale=1e3)), "--time-unit", "s", "-o", c.out],
       r"records time unit 'ms' for 't', --time-unit says 's'"),
    IO("identify-time-unit-flag-unknown", lambda c: ["identify", c.csv("log.csv", _csv("t,u [V],y [mm]")),
                                                     "--time-unit", "fortnight", "-o", c.out],
       r"unknown time unit 'fortnight'"),
    IO("identify-parquet-name-and-metadata-disagree", lambda c: ["identify", c.bad(_unit_conflict_log(
        c.work / "log.parquet")), "-o", c.out], r"column 'y \[mm\]' names unit 'mm' but the log's "
                                                 r"metadata records 'm'"),
    IO("identify-csv-name-and-metadata-disagree", lambda c: ["identify", c.csv(
        "log.csv", '# atbmw units: {"y": "m"}\n' + _csv("t [s],u [V],y [mm]")), "-o", c.out],
       r"names unit 'mm' but the log's metadata records 'm'"),
    IO("identify-csv-decimal-comma-refused", lambda c: ["identify", c.csv(
        "log.csv", _csv("t [s];u [V];y [mm]", sep=";", decimal=",")), "-o", c.out],
       r"non-number at row 0: '0,0'.*decimal comma.*--decimal ,"),
    IO("identify-csv-decimal-comma-with-comma-delimiter", lambda c: ["identify", c.csv(
        "log.csv", _csv("t [s],u [V],y [mm]")), "--decimal", ",", "-o", c.out],
       r"a decimal comma needs ';' or tab between the columns"),
    IO("identify-csv-bad-metadata-line", lambda c: ["identify", c.csv(
        "log.csv", "# atbmw units: {oops\n" + _csv("t [s],u [V],y [mm]")), "-o", c.out],
       r"metadata line 1 \('units'\) is not valid JSON"),
    IO("simulate-output-unknown-extension", lambda c: ["simulate", c.fx.ctrl, "--plant", B_CATII, "-r",
                                                       "step", "-o", c.bad(c.out)],
       r"cannot write a log as '\.txt' \(name the output \.parquet or \.csv\)", out="run.txt"),
    IO("replay-output-unknown-extension", lambda c: ["replay", c.fx.ctrl, c.fx.run, "-o", c.bad(c.out)],
       r"cannot write a log as '\.txt' \(name the output \.parquet or \.csv\)", out="replay.txt"),
    IO("simulate-output-no-extension", lambda c: ["simulate", c.fx.ctrl, "--plant", B_CATII, "-r",
                                                  "step", "-o", c.bad(c.out)],
       r"cannot write a log as '\(no extension\)'", out="run"),
    C("simulate-unstable-loop-refused", lambda c: ["simulate", c.text("pid.yaml", UNSTABLE_PID), "--plant",
                                                   B_CATII, "-r", "step", "-o", c.out],
      r"closed loop UNSTABLE: least stable pole at s = 0\.647 rad/s, \|z\| = 1\.00065 at dt = "
      r"0\.001 s; nothing was simulated.*--allow-unstable", out="out.parquet"),
    C("simulate-unstable-loop-refused-csv", lambda c: ["simulate", c.text("pid.yaml", UNSTABLE_PID),
                                                       "--plant", B_CATII, "-r", "step", "-o", c.out],
      r"closed loop UNSTABLE", out="out.csv"),
    C("design-dt-negative", lambda c: ["design", B_CATI, "--dt", "-0.001", "-o", c.out],
      r"--dt: the sample time must be in \(0, 10\] s, got -0\.001"),
    C("tune-pid-dt-zero", lambda c: ["tune-pid", B_CATI, "--dt", "0", "-o", c.out],
      r"--dt: the sample time must be in \(0, 10\] s"),
    C("simulate-controller-dt-zero", lambda c: ["simulate", c.text("c.yaml", c.fx.ctrl.read_text().replace(
        "\ndt: 0.001\n", "\ndt: 0.0\n")), "--plant", B_CATII, "-r", "step", "-o", c.out],
      r"dt: Input should be greater than 0", out="out.parquet"),
    C("check-min-phase-margin-negative", lambda c: ["check", c.fx.ctrl, "--plant", B_CATII,
                                                    "--min-phase-margin", "-5"],
      r"--min-phase-margin: must be a finite number >= 0, got -5", out=None),
    C("check-pid-plant-unit-differs", lambda c: ["check", c.fx.pid, "--plant", c.text(
        "p.yaml", b_catii_in("unit: mm", "unit: m"))], r"output\.unit: plant output unit 'm' differs",
      out=None),
    C("design-config-typo-did-you-mean", lambda c: ["design", B_CATI, "--config", c.text(
        "cfg.yaml", CONFIG.replace("rn: 1", "rnn: 1")), "-o", c.out],
      r"kalman\.rnn: unknown key \(did you mean `rn`\?\)"),
    C("design-model-typo-did-you-mean", lambda c: ["design", c.text("m.yaml", MODEL.replace(
        "output:", "outptu:")), "-o", c.out], r"outptu: unknown key \(did you mean `output`\?\)"),
    # the wind-tunnel scenario of simulate --------------------------------------------
    C("simulate-scenario-unknown-actuator", lambda c: ["simulate", c.fx.ctrl, "--plant", B_CATII, "-r",
                                                       "case2", "--actuator", "B", "--scenario", c.text(
        "wt.yaml", WIND_SPEC.read_text().replace("{B: 0.2,", "{X: 0.2,")), "-o", c.out],
      r"strut_share\.X: unknown actuator 'X'", out="out.parquet"),
    C("simulate-scenario-negative-precision", lambda c: ["simulate", c.fx.ctrl, "--plant", B_CATII, "-r",
                                                         "case2", "--actuator", "B", "--scenario", c.text(
        "wt.yaml", WIND_SPEC.read_text().replace("precision_mm: 0.1", "precision_mm: -0.1")), "-o", c.out],
      r"precision_mm: precision_mm must be at least 0, got -0\.1", out="out.parquet"),
    C("simulate-scenario-wind-speed-not-a-number", lambda c: ["simulate", c.fx.ctrl, "--plant", B_CATII,
                                                              "-r", "case2", "--actuator", "B", "--scenario",
                                                              c.text("wt.yaml", WIND_SPEC.read_text().replace(
        "wind_speed: 20.0", "wind_speed: twenty")), "-o", c.out],
      r"wind_speed: wind_speed must be a number, got 'twenty'", out="out.parquet"),
    C("simulate-scenario-actuator-not-on-the-wing", lambda c: ["simulate", c.fx.ctrl, "--plant", B_CATII,
                                                               "-r", "high-lift", "--actuator", "Q",
                                                               "--scenario", "wind-tunnel", "-o", c.out],
      r"unknown actuator 'Q'", out="out.parquet"),
    C("simulate-scenario-with-quantization", lambda c: ["simulate", c.fx.ctrl, "--plant", B_CATII, "-r",
                                                        "case2", "--actuator", "B", "--scenario",
                                                        "wind-tunnel", "--quantization", "0.1", "-o", c.out],
      r"--quantization cannot be combined with --scenario", out="out.parquet"),
    C("simulate-scenario-unknown-name", lambda c: ["simulate", c.fx.ctrl, "--plant", B_CATII, "-r",
                                                   "case2", "--actuator", "B", "--scenario", "storm",
                                                   "-o", c.out], r"unknown scenario 'storm'",
      out="out.parquet"),

    # --- sweep --------------------------------------------------------------------
    C("sweep-unknown-parameter", lambda c: ["sweep", c.fx.ctrl, "--plant", B_CATI, "-r", "step",
                                            "--perturb", "k3=±10%", "--n", "10", "--seed", "1",
                                            "-o", c.out],
      r"--perturb: unknown parameter 'k3' \(use a11\.\.a22", out="sweep", out_is_dir=True,
      precious=False),
    C("sweep-n-zero", lambda c: ["sweep", c.fx.ctrl, "--plant", B_CATI, "-r", "step", "--perturb",
                                 "a22=±10%", "--n", "0", "--seed", "1", "-o", c.out],
      r"--n: --n must be a positive number of plants, got 0", out="sweep", out_is_dir=True,
      precious=False),
    C("sweep-n-negative", lambda c: ["sweep", c.fx.ctrl, "--plant", B_CATI, "-r", "step", "--perturb",
                                     "a22=±10%", "--n", "-3", "--seed", "1", "-o", c.out],
      r"--n must be a positive number of plants, got -3", out="sweep", out_is_dir=True,
      precious=False),
    C("sweep-gain-sign-flip", lambda c: ["sweep", c.fx.ctrl, "--plant", B_CATI, "-r", "step",
                                         "--perturb", "b2=+-150%", "--n", "10", "--seed", "1",
                                         "-o", c.out],
      r"b2=±150% lets b2 = 11\.36 reach 0 and change sign, which flips the sign of the plant's gain",
      out="sweep", out_is_dir=True, precious=False),
    C("sweep-leading-gain-zero", lambda c: ["sweep", c.fx.ctrl, "--plant", B_CATI, "-r", "step",
                                            "--perturb", "b1=±100%", "--n", "10", "--seed", "1",
                                            "-o", c.out],
      r"b1=±100% lets b1 = 0\.099 reach 0", out="sweep", out_is_dir=True, precious=False),
    C("sweep-structural-one-flip", lambda c: ["sweep", c.fx.ctrl, "--plant", B_CATI, "-r", "step",
                                              "--perturb", "A[1,2]=±150%", "--n", "10", "--seed", "1",
                                              "-o", c.out],
      r"flips the sign of the plant's gain", out="sweep", out_is_dir=True, precious=False),
    C("sweep-unreachable-scheduler", lambda c: ["sweep", c.fx.ctrl, "--plant", B_CATI, "-r", "step",
                                                "--perturb", "a22=±10%", "--n", "10", "--seed", "1",
                                                "--scheduler", f"tcp://127.0.0.1:{_closed_port()}",
                                                "-o", c.out],
      r"--scheduler: cannot reach the Dask scheduler at tcp://127\.0\.0\.1:\d+ within 4 s",
      out="sweep", out_is_dir=True, precious=False),
    C("sweep-holds-another-sweep", lambda c: ["sweep", c.fx.ctrl, "--plant", B_CATI, "-r", "step",
                                              "--perturb", "a22=±10%", "--n", "10", "--seed", "1",
                                              "-o", _other_sweep(c)],
      r"the directory holds another sweep \(sweep\.json\) \(pass --resume", out=None),
    C("sweep-resume-nothing", lambda c: ["sweep", c.fx.ctrl, "--plant", B_CATI, "-r", "step",
                                         "--perturb", "a22=±10%", "--n", "10", "--seed", "1",
                                         "--resume", "-o", c.bad(_mkdir(c.work / "empty"))],
      r"--resume: the directory holds no sweep to continue", out=None),
    C("sweep-spec-not-grammar", lambda c: ["sweep", c.fx.ctrl, "--plant", B_CATI, "-r", "step",
                                           "--perturb", "a22=±10%", "--n", "10", "--seed", "1",
                                           "--spec", "nrte<=__import__('os').getpid()", "-o", c.out],
      r"--spec: \"nrte<=__import__\('os'\)\.getpid\(\)\": expected METRIC OP NUMBER", out="sweep", out_is_dir=True, precious=False, code=2),
    C("sweep-identification-std-only", lambda c: ["sweep", c.fx.ctrl, "--plant", c.text(
        "ident.yaml", MODEL + "identification:\n  structure: companion\n  parameters:\n"
        "    a22: {value: -14.75, std: 0.2, fixed: false}\n"), "-r", "step",
        "--from-identification", "--n", "10", "--seed", "1", "-o", c.out],
      r"identification\.covariance: the identification block stores only standard deviations",
      out="sweep", out_is_dir=True, precious=False),
    C("sweep-bad-extra-lag", lambda c: ["sweep", c.fx.ctrl, "--plant", B_CATI, "-r", "step",
                                        "--perturb", "a22=±10%", "--extra-lag", "0.005:0.001",
                                        "--n", "10", "--seed", "1", "-o", c.out],
      r"--extra-lag: '0\.005:0\.001': expected MIN:MAX with 0 < MIN <= MAX \(seconds\)", out="sweep", out_is_dir=True,
      precious=False, code=2),
    C("sweep-two-populations", lambda c: ["sweep", c.fx.ctrl, "--plant", B_CATI, "-r", "step",
                                          "--perturb", "a22=±10%", "--plants", B_CATII, "--n", "10",
                                          "--seed", "1", "-o", c.out],
      r"give exactly one of --perturb, --from-identification or --plants", out="sweep",
      out_is_dir=True, precious=False),
    C("sweep-workers-and-scheduler", lambda c: ["sweep", c.fx.ctrl, "--plant", B_CATI, "-r", "step",
                                                "--perturb", "a22=±10%", "--n", "10", "--seed", "1",
                                                "--workers", "2", "--scheduler",
                                                "tcp://127.0.0.1:8786", "-o", c.out],
      r"--workers: give --workers or --scheduler, not both", out="sweep", out_is_dir=True,
      precious=False),

    # --- stepinfo --y-init and init's actuators.yaml ----------------------------------------
    C("stepinfo-y-init-not-finite", lambda c: ["stepinfo", c.bad(c.fx.run), "--y-init", "nan"],
      r"y_init: y_init must be a finite number, got nan", out=None),
    C("stepinfo-y-init-makes-no-step", lambda c: ["stepinfo", c.bad(c.fx.run), "--y-init", "0"],
      r"y_init: y_init = 0 makes no step at t\[0\]", out=None),
    C("init-actuators-misspelt-key", lambda c: ["init", _project_with(c, "design: {bandwdith: 8}"),
                                                "--makefile"],
      r"actuators\.flap\.design\.bandwdith: unknown key \(did you mean `bandwidth`\?\)",
      out="proj/actuators.mk"),
    C("init-actuators-bad-u-limits", lambda c: ["init", _project_with(
        c, "design: {bandwidth: 8}\n    simulate: {u_limits: [2, -2]}"), "--makefile"],
      r"actuators\.flap\.simulate: u_limits: u_limits must be two finite numbers lo < hi",
      out="proj/actuators.mk"),
    C("init-actuators-unknown-simulate-option", lambda c: ["init", _project_with(
        c, "design: {bandwidth: 8}\n    simulate: {noise: 0.1}"), "--makefile"],
      r"actuators\.flap\.simulate\.noise: unknown key \(did you mean `noise_std`\?\)",
      out="proj/actuators.mk"),
    # --- saturation: limits that belong to the controller, recovery, a bumpless start -----
    C("design-u-limits-reversed", lambda c: ["design", B_CATI, "--config", CONFIG_B, "--u-limits", "5", "-5",
                                             "-o", c.out], r"--u-limits: u_limits must be two finite"),
    C("design-targets-u-limits-reversed", lambda c: ["design", B_CATI, "--bandwidth", "10",
                                                     "--u-limits", "5", "-5", "-o", c.out],
      r"--u-limits: u_limits must be two finite"),
    C("design-max-step-zero", lambda c: ["design", B_CATI, "--bandwidth", "10", "--u-limits", "-5", "5",
                                         "--max-step", "0", "-o", c.out],
      r"--max-step: must be a finite nonzero step"),
    C("design-max-step-nan", lambda c: ["design", B_CATI, "--bandwidth", "10", "--u-limits", "-5", "5",
                                        "--max-step", "nan", "-o", c.out],
      r"--max-step: must be a finite nonzero step"),
    C("design-max-step-without-limits", lambda c: ["design", B_CATI, "--bandwidth", "10",
                                                   "--max-step", "1", "-o", c.out],
      r"--max-step needs --u-limits", code=2),
    C("tune-pid-u-limits-reversed", lambda c: ["tune-pid", B_CATI, "--u-limits", "5", "-5", "-o", c.out],
      r"--u-limits: u_limits must be two finite"),
    C("check-max-step-zero", lambda c: ["check", c.fx.ctrl, "--plant", B_CATII, "--u-limits", "-5", "5",
                                        "--max-step", "0"], r"--max-step: must be a finite nonzero step",
      out=None),
    C("check-max-step-nan", lambda c: ["check", c.fx.ctrl, "--plant", B_CATII, "--u-limits", "-5", "5",
                                       "--max-step", "nan"], r"--max-step: must be a finite nonzero step",
      out=None),
    C("check-u-limits-reversed", lambda c: ["check", c.fx.ctrl, "--plant", B_CATII, "--u-limits", "5",
                                            "-5", "--max-step", "1"],
      r"--u-limits: u_limits must be two finite", out=None),
    C("check-max-step-without-any-limits", lambda c: ["check", c.bad(c.fx.ctrl), "--plant", B_CATII,
                                                      "--max-step", "1"],
      r"--u-limits: the recovery check needs the actuator's limits", out=None),
    C("simulate-y0-nan", lambda c: ["simulate", c.fx.ctrl, "--plant", B_CATII, "-r", "step",
                                    "--y0", "nan", "-o", c.out], r"y0: must be finite",
      out="out.parquet"),
    C("simulate-y0-pneumatic", lambda c: ["simulate", c.fx.ctrl, "--plant", CYLINDER, "-r", "step",
                                          "--y0", "10", "-o", c.out],
      r"y0: a start at rest at y0 needs an LTI plant", out="out.parquet"),
    C("export-u-limits-reversed", lambda c: ["export", c.fx.ctrl, "--u-limits", "5", "-5", "-o", c.out],
      r"--u-limits: u_limits must be two finite", out="exported", out_is_dir=True),
    C("replay-u-limits-reversed", lambda c: ["replay", c.fx.ctrl, c.fx.run, "--u-limits", "5", "-5",
                                             "-o", c.out], r"--u-limits: u_limits must be two finite",
      out="out.parquet"),
    C("sweep-u-limits-reversed", lambda c: ["sweep", c.fx.ctrl, "--plant", B_CATI, "-r", "step",
                                            "--perturb", "a22=±10%", "--n", "10", "--seed", "1",
                                            "--u-limits", "5", "-5", "-o", c.out],
      r"u_limits must be two finite", out="sweep", out_is_dir=True, precious=False),
    C("simulate-spec-u-limits-reversed", lambda c: ["simulate", c.text("c.yaml", c.fx.ctrl.read_text()
                                                                     + "u_limits: [5.0, -5.0]\n"),
                                                  "--plant", B_CATII, "-r", "step", "-o", c.out],
      r"u_limits: .*LO < HI", out="out.parquet"),
    # --- the CLI conventions: --json prints nothing on bad input, -q never hides an error, and
    # an old spelling given with its new one is a usage error ----------------------------------
    CLI("check-json-plant-unit-differs", lambda c: ["check", c.fx.ctrl, "--json", "--plant", c.text(
        "p.yaml", b_catii_in("unit: mm", "unit: m"))], r"output\.unit: plant output unit 'm' differs",
        out=None),
    CLI("margins-json-model-as-controller", lambda c: ["margins", c.bad(B_CATI), "--plant", B_CATII,
                                                       "--json"], r"state_space", out=None),
    CLI("nrte-json-truncated-run", lambda c: ["nrte", c.raw("run.parquet", c.fx.run.read_bytes()[
        :c.fx.run.stat().st_size // 2]), c.fx.run, "--json"], r"not a readable Parquet file", out=None),
    CLI("stepinfo-json-y-init-not-finite", lambda c: ["stepinfo", c.bad(c.fx.run), "--y-init", "nan",
                                                      "--json"],
        r"y_init: y_init must be a finite number, got nan", out=None),
    CLI("identify-json-fewer-samples-than-parameters", lambda c: ["identify", c.log(
        "log.parquet", t=T[:5], u=U[:5], y=Y[:5]), "--json", "-o", c.out], r"fewer samples than"),
    CLI("design-json-bandwidth-above-nyquist", lambda c: ["design", B_CATI, "--bandwidth", "5000",
                                                          "--json", "-o", c.out],
        r"^error: bandwidth: 5000 rad/s is at or above the Nyquist frequency 3142 rad/s"),
    CLI("simulate-quiet-still-prints-the-error", lambda c: ["simulate", c.fx.ctrl, "-q", "--plant",
                                                            B_CATII, "-r", "step", "--y0", "nan",
                                                            "-o", c.out], r"y0: must be finite",
        out="out.parquet"),
    CLI("design-old-and-new-config-spelling", lambda c: ["design", B_CATI, "-c", CONFIG_B, "--config",
                                                         CONFIG_B, "-o", c.out],
        r"-c is the old spelling of --config: give one of them", code=2),
    CLI("identify-json-with-friction", lambda c: ["identify", c.fx.log, "--friction", "coulomb",
                                                  "--json", "-o", c.out],
        r"--json prints the linear fit's summary", code=2),
    CLI("replay-old-spelling-missing-column", lambda c: ["replay", c.fx.ctrl, c.bad(c.fx.run),
                                                         "--y-column", "y_sensor", "-o", c.out],
        r"y_sensor: column 'y_sensor' not found", out="out.parquet"),
    CLI("replay-old-and-new-output-column-spelling", lambda c: [
        "replay", c.fx.ctrl, c.fx.run, "--y-column", "y", "--output-col", "y", "-o", c.out],
        r"--y-column is the old spelling of --output-col", code=2, out="out.parquet"),
    # --- units outside the known set (atbmw_tool/io/units.py), from a log or a flag
    IO("identify-column-unit-typo", lambda c: ["identify", c.csv("log.csv", _csv(
        "t [s],u [V],y [mmm]")), "-o", c.out], r"y: unknown unit 'mmm' \(did you mean 'mm'\?\)$"),
    IO("identify-parquet-metadata-unit-unknown", lambda c: ["identify", c.log(
        "log.parquet", units={"t": "s", "u": "volts", "y": "mm"}, t=T, u=U, y=Y), "-o", c.out],
       r"u: unknown unit 'volts'"),
    IO("identify-input-unit-flag-typo", lambda c: ["identify", c.csv("log.csv", _csv("t [s],u,y [mm]")),
                                                   "--input-unit", "mmm", "-o", c.out],
       r"--input-unit: unknown unit 'mmm' \(did you mean 'mm'\?\)$"),
    IO("identify-output-unit-flag-unknown", lambda c: ["identify", c.log(
        "log.parquet", units={"t": "s", "u": "V"}, t=T, u=U, y=Y), "--output-unit", "furlong", "-o",
        c.out], r"--output-unit: unknown unit 'furlong'"),
    IO("identify-time-column-in-a-length-unit", lambda c: ["identify", c.csv("log.csv", _csv(
        "t [mm],u [V],y [mm]")), "-o", c.out], r"t: 'mm' is a length unit, not a time unit"),
    IO("identify-validation-unit-typo", lambda c: ["identify", c.fx.log, "--validation", c.csv(
        "val.csv", _csv("t [s],u [V],y [mmm]")), "-o", c.out], r"y: unknown unit 'mmm'"),
    IO("identify-friction-unit-typo", lambda c: ["identify", c.csv("log.csv", _csv(
        "t [s],u [V],y [mmm]")), "--friction", "coulomb", "-o", c.out], r"y: unknown unit 'mmm'"),
]


def _project_with(c: Ctx, blocks: str) -> Path:
    """An `atbmw init` folder whose actuators.yaml has the given design/simulate blocks."""
    proj = c.work / "proj"
    proj.mkdir()
    c.text("proj/actuators.yaml", "schema_version: 1\nkind: actuators\nactuators:\n  flap:\n"
           "    log: logs/flap.parquet\n    units: {input: V, output: mm}\n    " + blocks + "\n")
    return proj


#: A PI with a negative gain: its loop on B Cat II has a real pole at +0.647 rad/s.
UNSTABLE_PID = """schema_version: 1
kind: pid
form: pi
gains: {K_P: -1.0, K_I: 0.0, K_D: 0.0, N: 0.0}
"""


def _csv(header: str, *, sep: str = ",", decimal: str = ".", t_scale: float = 1.0) -> str:
    rows = []
    for t, u, y in zip(T[:200], U[:200], Y[:200]):
        vals = [repr(float(t * t_scale)), repr(float(u)), repr(float(y))]
        if decimal == ",":
            vals = [v.replace(".", ",") for v in vals]
        rows.append(sep.join(vals))
    return header + "\n" + "\n".join(rows) + "\n"


def _unit_conflict_log(path: Path) -> Path:
    """A Parquet log whose column 'y [mm]' is recorded in its metadata as 'm'."""
    write_log(path, {"t": T, "u [V]": U, "y [mm]": Y}, units={"t": "s", "y [mm]": "m"})
    return path


def _without_compiler(c: Ctx, arg):
    """``arg``, with PATH emptied for the run (restored after): no cc, gcc or clang."""
    old = os.environ.get("PATH", "")
    os.environ["PATH"] = str(c.work.parent / "no-such-bin")
    c.cleanups.append(lambda: os.environ.__setitem__("PATH", old))
    return arg


def _closed_port() -> int:
    """A local TCP port nobody listens on (bound, then released)."""
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _other_sweep(c: Ctx) -> Path:
    """A directory holding a previous sweep's manifest and one part file."""
    out = _mkdir(c.work / "previous_sweep")
    (out / "sweep.json").write_text('{"kind": "sweep", "key": {"n": 5}}\n')
    _mkdir(out / "runs")
    (out / "runs" / "part-000000.parquet").write_bytes(PRECIOUS)
    return c.bad(out)


def _huge_plant(text: str) -> str:
    """B_catII with a21 = 1e15: inside the spec's bounds, but the loop overflows."""
    new = re.sub(r"A: \[\[([^\]]*)\], \[[^,\]]+,", r"A: [[\1], [1.0e15,", text, count=1)
    assert new != text
    return new


assert len({c.id for c in CASES}) == len(CASES), "case ids must be unique"


# ----------------------------------------------------------------- the check

def snapshot(root: Path) -> dict:
    """Every entry under ``root``: directories by name, files by size, mtime and sha256."""
    out = {}
    for dirpath, dirnames, filenames in os.walk(root):
        for d in dirnames:
            out[os.path.relpath(os.path.join(dirpath, d), root)] = "dir"
        for f in filenames:
            p = os.path.join(dirpath, f)
            st = os.stat(p)
            with open(p, "rb") as fh:
                digest = hashlib.sha256(fh.read()).hexdigest()
            out[os.path.relpath(p, root)] = (st.st_size, st.st_mtime_ns, digest)
    return out


def _plant_precious(case: Case, out: Path) -> Path | None:
    if out is None or not out.parent.is_dir() or out.exists():
        return None
    if case.out_is_dir:
        out.mkdir()
        target = out / ("report.md" if case.id.startswith("report") else "previous.parquet")
    else:
        target = out
    target.write_bytes(PRECIOUS)
    os.utime(target, ns=(PRECIOUS_MTIME_NS, PRECIOUS_MTIME_NS))
    return target


@pytest.mark.parametrize("index", range(len(CASES)), ids=[c.test_id for c in CASES])
def test_bad_input(tmp_path, fx, index):
    case = CASES[index]
    work = tmp_path / "work"
    work.mkdir()
    c = Ctx(work, fx, case.out)
    try:
        args = case.args(c)
        precious = case.precious if case.precious is not None else (index % 2 == 0)
        kept = _plant_precious(case, c.out) if precious else None
        before = snapshot(work)

        r = invoke(*args)

        # 1. exit code, and nothing escaped the error boundary
        tb = "".join(traceback.format_exception(r.exception)) if r.exception and not isinstance(
            r.exception, SystemExit) else ""
        assert not tb, f"uncaught exception (the CLI prints a traceback):\n{tb}"
        assert "Traceback" not in r.output, r.output
        assert r.exit_code == case.code, f"exit code {r.exit_code}, expected {case.code}; output:\n{r.output}"

        # 2. the message
        text = r.output.strip()
        if case.code == 1:
            lines = text.splitlines()
            assert len(lines) == 1, f"expected one line, got {len(lines)}:\n{r.output}"
            assert lines[0].startswith("error: "), r.output
            if c.blame is not None:
                assert lines[0].startswith(f"error: {c.blame}: "), (
                    f"the message does not name {c.blame} first:\n{r.output}")
        assert re.search(case.match, text, re.S), f"message does not match {case.match!r}:\n{r.output}"

        # 3. nothing created, nothing modified
        after = snapshot(work)
        assert not [p for p in after if Path(p).name.endswith(".tmp")], f"temporary leftovers: {after}"
        created = sorted(set(after) - set(before))
        changed = sorted(p for p in before if p in after and before[p] != after[p])
        assert not created and not changed and set(before) <= set(after), (
            f"created {created}, modified {changed}, removed {sorted(set(before) - set(after))}")
        if kept is not None:
            assert kept.read_bytes() == PRECIOUS and kept.stat().st_mtime_ns == PRECIOUS_MTIME_NS
        assert not (work / "PWNED").exists(), "a YAML tag ran a shell command"
    finally:
        for undo in c.cleanups:
            undo()


def test_battery_size():
    commands = {c.id.split("-")[0] for c in CASES}
    assert len(CASES) >= 219  # docs/simulate.md gives the count: grow both together
    assert {"design", "identify", "tune", "simulate", "check", "margins", "report"} <= commands
    assert sum(1 for i, c in enumerate(CASES) if (c.precious if c.precious is not None else i % 2 == 0)
               and c.out) >= len(CASES) // 3


# ----------------------------------------------------------------- the good side of the edges

def test_identify_log_without_units_works_with_a_warning(tmp_path):
    """No unit metadata and no --input-unit: still identified, with a warning per channel."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    log = tmp_path / "nounits.parquet"
    pq.write_table(pa.table({"t": T, "u": U, "y": Y}), log)
    out = tmp_path / "m.yaml"
    r = invoke("identify", log, "-o", out)
    assert r.exit_code == 0, r.output
    assert "Traceback" not in r.output
    assert re.search(r"warning: .*no unit for input column 'u'", r.output), r.output
    assert re.search(r"warning: .*no unit for output column 'y'", r.output), r.output
    assert out.exists()
    r = invoke("identify", log, "--input-unit", "V", "--output-unit", "mm", "-o", tmp_path / "m2.yaml")
    assert r.exit_code == 0 and "no unit for" not in r.output, r.output
    from atbmw_tool import load

    m = load(tmp_path / "m2.yaml")
    assert (m.input.unit, m.output.unit) == ("V", "mm")


def test_valid_expression_longer_than_a_file_name(tmp_path, fx):
    """A legal expression of 256..500 characters is an expression, not a file name."""
    expr = "+".join(["0.001*t"] * 50)  # 399 characters, within the documented 500
    assert 255 < len(expr) <= 500
    out = tmp_path / "out.parquet"
    r = invoke("simulate", fx.ctrl, "--plant", B_CATII, "-r", "step", "--duration", "1",
               "--disturbance", expr, "-o", out)
    assert r.exit_code == 0, r.output
    assert out.exists()
