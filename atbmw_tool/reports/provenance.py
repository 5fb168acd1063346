"""The provenance appendix: the only place a report names files, each relative to the report.

A path given to the report (absolute, or relative to where the report was made) is written
relative to the report directory, and so is an absolute path a run recorded; a relative
path recorded by a run was relative to where that run was made, unknown here, and is shown
as recorded, in columns that say so. The command line gets the same treatment, token by
token (a token that names an existing file or directory is a path).
"""

from __future__ import annotations

import os
import shlex
from pathlib import Path

import numpy as np

from .._version import __version__
from .runs import _meta_str
from .tables import NA, Bullets, Code, Heading, Paragraph, Table

__all__ = ["relative", "provenance_section", "relative_command"]


def relative(path, out_dir: Path, *, recorded: bool = False) -> str:
    """``path`` relative to the report directory (POSIX separators).

    A relative ``path`` given to the report is taken from the current directory; one a run
    ``recorded`` is shown as recorded (where that run was made is not known).

    Examples
    --------
    >>> relative("/data/runs/a.parquet", Path("/data/report"))
    '../runs/a.parquet'
    >>> relative("build/x.yaml", Path("/elsewhere"), recorded=True)
    'build/x.yaml'
    """
    if path is None:
        return NA
    p = str(path)
    if not os.path.isabs(p):
        if recorded:
            return Path(p).as_posix()
        p = os.path.abspath(p)
    return Path(os.path.relpath(p, os.path.abspath(out_dir))).as_posix()


def relative_command(command: str | None, out_dir: Path) -> str:
    """The command line with every absolute path token made relative to the report."""
    if not command:
        return "(not recorded: built from Python)"
    try:
        tokens = shlex.split(command)
    except ValueError:
        return command
    return shlex.join(relative(t, out_dir) if os.path.isabs(t) or (
        not t.startswith("-") and os.path.exists(t)) else t for t in tokens)


def _given(out_dir, runs, refs, plants, extra) -> list:
    rows = [("run", relative(r.path, out_dir), r.sha256) for r in runs]
    rows += [("controller", relative(c.given.path, out_dir), c.given.sha256)
             for c in refs if c.given is not None]
    rows += [("plant", relative(p.path, out_dir), p.sha256) for p in plants]
    rows += [(role, relative(p, out_dir), sha) for role, p, sha in extra]
    return rows


def provenance_section(out_dir: Path, *, runs, refs, run_ref, plants, extra, command) -> list:
    """The appendix: versions, the command, every input file and what each run records."""
    import matplotlib

    blocks: list = [Heading("Appendix: provenance", 2, "provenance")]
    blocks.append(Bullets((f"atbmw_tool {__version__} (this report)",
                           f"matplotlib {matplotlib.__version__} (figures)", f"numpy {np.__version__}")))
    blocks.append(Paragraph("Command (paths relative to this report):"))
    blocks.append(Code(relative_command(command, out_dir)))
    blocks.append(Table(headers=("role", "file (relative to this report)", "sha256"),
                        rows=tuple(_given(out_dir, runs, refs, plants, extra)),
                        caption="Input files, hashed by this report (sha256).",
                        code_columns=frozenset({1, 2})))
    if runs:
        rows = []
        for r in runs:
            ref = run_ref[id(r)]
            rows.append((f"{ref.label} \u00b7 {Path(str(_meta_str(r.meta, 'plant', 'path') or '')).stem or NA}",
                         relative(r.path, out_dir),
                         relative(_meta_str(r.meta, "controller", "path"), out_dir, recorded=True),
                         r.controller_sha or NA,
                         relative(_meta_str(r.meta, "plant", "path"), out_dir, recorded=True),
                         r.plant_sha or NA,
                         _meta_str(r.meta, "provenance", "tool_version") or NA))
        blocks.append(Table(
            headers=("run", "log", "controller (as the run recorded it)", "controller sha256",
                     "plant (as the run recorded it)", "plant sha256", "tool version"),
            rows=tuple(rows), caption="What each run records about its controller and plant: "
                                      "a relative path there is relative to where that run was "
                                      "made, and is shown as recorded.",
            code_columns=frozenset({1, 2, 3, 4, 5})))
        blocks += _dependencies(runs, run_ref)
    return blocks


def _dependencies(runs, run_ref) -> list:
    deps: dict[str, dict[str, list[str]]] = {}
    for r in runs:
        prov = r.meta.get("provenance") if isinstance(r.meta, dict) else None
        recorded = prov.get("dependencies") if isinstance(prov, dict) else None
        if not isinstance(recorded, dict):
            continue
        for pkg, ver in recorded.items():
            deps.setdefault(str(pkg), {}).setdefault(str(ver), []).append(run_ref[id(r)].label)
    if not deps:
        return [Paragraph("The runs record no dependency versions.")]
    rows = []
    for pkg in sorted(deps):
        versions = deps[pkg]
        for ver in sorted(versions):
            n = len(versions[ver])
            who = "all runs" if len(versions) == 1 and n == len(runs) else \
                ", ".join(dict.fromkeys(versions[ver]))
            rows.append((pkg, ver, who))
    return [Table(headers=("package", "version", "recorded by"), rows=tuple(rows),
                  caption="Dependency versions recorded in the run metadata.")]
