"""The paper's stages run in order (:func:`run_paper`), each table written as CSV, Markdown and
its gates, and the gates read back from a previous run (:func:`check_existing`).
"""

from __future__ import annotations

import os
from pathlib import Path
from .. import SpecError, check_stop, load, write_text_atomic
from .gates import PaperResult, Table, default_config_dir, default_data_dir, published_values
from .design_tables import design_table, robustness_table
from .pid_tables import pid_table
from .simulation_tables import pneumatic_case, table_iv


class _Context:
    """What the stages share: directories, published values, and file-backed controllers."""

    def __init__(self, out: Path, data_dir: Path, config_dir: Path, synthetic_dir: Path | None):
        self.out, self.data_dir, self.config_dir = out, data_dir, config_dir
        self.synthetic_dir = synthetic_dir or data_dir.parent / "synthetic"
        self.published = published_values(data_dir)
        self.controllers = out / "controllers"
        self.controllers.mkdir(parents=True, exist_ok=True)

    @property
    def actuators(self) -> list[str]:
        return list(self.published["actuators"])

    def controller(self, name: str, make):
        """Load ``controllers/NAME.yaml``, producing it with ``make()`` when missing."""
        path = self.controllers / f"{name}.yaml"
        if not path.exists():
            make()
        return load(path)

    def table_controllers(self, table: str) -> dict:
        """Each actuator's controller of Table II or V (UIE-LQG) or III (PID), from its file or
        made with its table."""
        make, prefix = (pid_table, "pid_table") if table == "III" else (design_table, "table")
        return {a: self.controller(f"{prefix}_{table}_{a}", lambda: make(
            table, self.data_dir, self.published, self.controllers)) for a in self.actuators}


def _stage_design(ctx: _Context) -> list[Table]:
    return [design_table(x, ctx.data_dir, ctx.published, ctx.controllers) for x in ("II", "V")]


def _stage_robustness(ctx: _Context) -> list[Table]:
    return [robustness_table(ctx.table_controllers("II"), ctx.data_dir)]


def _stage_pid(ctx: _Context) -> list[Table]:
    return [pid_table(x, ctx.data_dir, ctx.published, ctx.controllers) for x in ("III", "VI")]


def _stage_simulate(ctx: _Context) -> list[Table]:
    runs = ctx.out / "runs"
    runs.mkdir(exist_ok=True)
    iv = table_iv(ctx.table_controllers("II"), ctx.data_dir, ctx.published,
                  extra={"PID (atbmw, Table III)": ctx.table_controllers("III")}, runs_out=runs)
    return [iv, pneumatic_case(ctx.config_dir, runs_out=runs)]


def _stage_identify(ctx: _Context) -> list[Table]:
    from .identification_tables import identified_tables

    return identified_tables(ctx)


def _stage_spec_design(ctx: _Context) -> list[Table]:
    from .spec_design_tables import spec_design_table

    return [spec_design_table(ctx.data_dir, ctx.actuators, ctx.controllers)]


def _stage_wind_tunnel(ctx: _Context) -> list[Table]:
    from .wind_tunnel import wind_tunnel_stage

    return wind_tunnel_stage(ctx)


def _stage_sweep(ctx: _Context) -> list[Table]:
    from .sweep_table import sweep_table

    ctx.table_controllers("II")
    return [sweep_table(ctx.controllers / "table_II_B.yaml", ctx.data_dir, ctx.out)]


#: Each stage's progress name, function and tables, in the order ``run_paper`` runs them.
_STAGES = {
    "design": ("Tables II and V", _stage_design, ("table_II", "table_V")),
    "robustness": ("robustness", _stage_robustness, ("robustness_table_II",)),
    "pid": ("Tables III and VI", _stage_pid, ("table_III", "table_VI")),
    "simulate": ("Table IV, pneumatic", _stage_simulate, ("table_IV", "pneumatic_case")),
    "identify": ("identified models", _stage_identify,
                 ("table_I_identified", "table_II_identified", "table_V_identified")),
    "spec_design": ("design by targets", _stage_spec_design, ("table_spec_design",)),
    "wind-tunnel": ("Tables VII and VIII", _stage_wind_tunnel, ("table_VII", "table_VIII")),
    "sweep": ("sweep of B over ±20 %", _stage_sweep, ("table_sweep",))}
#: Stages of ``run_paper``, in order.
STAGES = tuple(_STAGES)


def run_paper(out_dir: str | Path, data_dir: str | Path | None = None, config_dir=None,
              progress=None, stages: tuple[str, ...] = STAGES, synthetic_dir=None) -> PaperResult:
    """Regenerate the tables of ``stages`` under ``out_dir`` and return them with their gates.

    Stages exchange controllers through ``out_dir/controllers/*.yaml``, so each can run in
    its own process (the Makefile runs one per target); a missing input is produced on the
    way. Every table is written as CSV, Markdown and ``<name>.gates.json``.

    Parameters
    ----------
    data_dir : path, optional
        ``datasets/paper`` (models, configs, published values).
    config_dir : path, optional
        ``configs`` (the pneumatic cylinder and its design weights).
    progress : callable(stage_name, done, total), optional
        Called before each stage (the CLI draws a progress bar with it).
    stages : tuple of str
        A subset of :data:`STAGES`.
    synthetic_dir : path, optional
        Where the identify stage finds (or writes) the synthetic logs; ``datasets/synthetic``.
    """
    unknown = set(stages) - set(STAGES)
    if unknown:
        raise SpecError(f"unknown paper stage(s): {', '.join(sorted(unknown))}",
                        hint=f"stages are {', '.join(STAGES)}")
    ctx = _Context(Path(out_dir), Path(data_dir) if data_dir else default_data_dir(),
                   Path(config_dir) if config_dir else default_config_dir(),
                   Path(synthetic_dir) if synthetic_dir else None)
    plan = [k for k in STAGES if k in set(stages)]
    tables: list[Table] = []
    for i, key in enumerate(plan):
        name, fn, _ = _STAGES[key]
        check_stop(f"paper {key}")
        if progress is not None:
            progress(name, i, len(plan))
        tables += fn(ctx)
        record_computation(key, ctx.out)
    if progress is not None:
        progress("done", len(plan), len(plan))
    files: list[Path] = []
    for t in tables:
        files.append(write_text_atomic(ctx.out / f"{t.name}.csv", t.csv_text()))
        files.append(write_text_atomic(ctx.out / f"{t.name}.md", t.markdown()))
        files.append(write_text_atomic(ctx.out / f"{t.name}.gates.json", t.gates_json()))
    return PaperResult(tables=tables, files=files)


def record_computation(stage: str, out_dir: str | Path) -> None:
    """Append ``STAGE<TAB>OUT_DIR`` to the file ``$ATBMW_PAPER_LOG`` names, when it is set.

    ``.ci/run`` sets it, and ``tools/paper_runs.py`` reads the lines back to show that one CI
    run computes each stage of the paper once, into ``build/paper``, and that no test computes
    the paper again. Without the variable nothing is written.
    """
    path = os.environ.get("ATBMW_PAPER_LOG")
    if path:
        with open(path, "a", encoding="utf-8") as fh:
            fh.write(f"{stage}\t{Path(out_dir).resolve()}\n")


def check_existing(out_dir: str | Path, stages: tuple[str, ...] = STAGES) -> PaperResult:
    """Gates of tables already regenerated under ``out_dir`` (by ``make``'s stage targets)."""
    out = Path(out_dir)
    tables = []
    for name in (t for k in STAGES if k in stages for t in _STAGES[k][2]):
        path = out / f"{name}.gates.json"
        if not path.exists():
            raise SpecError("regenerated table is missing", source=str(path),
                            hint="run the stage first (make paper) or drop --reuse")
        tables.append(Table.from_gates_json(name, path.read_text()))
    return PaperResult(tables=tables, files=[])
