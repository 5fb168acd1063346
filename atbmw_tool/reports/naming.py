"""How a report names its controllers, plants and runs: by spec name or ``--label``, never a file.

A controller is identified by the sha256 its runs record (or of its spec file when it is
given with ``--controller``). Its label is, by the first rule that applies:

1. a ``--label KEY=TEXT`` whose ``KEY`` is the controller's file name, file stem, path as
   given or recorded, or spec name;
2. the ``name`` of its spec: the file given with ``--controller``, or the file its runs
   recorded, when that file exists and still has the recorded sha256;
3. the stem of the recorded (or given) file.

Two different controllers with one label driving the same actuator get their file stems
appended, so no two rows or curves share a label. Plants are named by
`atbmw_tool.reports.figures.plant_label` (``B_catII.yaml`` -> ``B Cat II``) and a run as
``"<controller> · <plant>"`` (`atbmw_tool.reports.sections.ReportContext.run_name`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from ..errors import DataError
from .runs import _meta_str, file_sha256
from .visual import controller_key

__all__ = ["ControllerRef", "resolve_controllers"]


@dataclass(eq=False)
class ControllerRef:
    """One controller of a report, with the name every table and figure uses."""

    ident: str
    kind: str | None
    label: str
    source: str | None = None
    given: object = None  # the ControllerInput, when given with --controller
    actuators: list = field(default_factory=list)
    runs: list = field(default_factory=list)

    @property
    def key(self) -> str:
        """The visual key (`controller_key`)."""
        return controller_key(self.kind, self.label)


def _spec_name(path: str | None, sha: str | None) -> str | None:
    """The ``name`` of a recorded controller file, if it exists and still has ``sha``."""
    if not path or not sha:
        return None
    p = Path(path)
    try:
        if not p.is_file() or file_sha256(p) != sha:
            return None
        from ..io.yamlio import read_yaml

        name = read_yaml(p).get("name")
    except Exception:  # an unreadable recorded file only costs its name  # noqa: BLE001
        return None
    return name if isinstance(name, str) and name.strip() else None


def _label_for(keys, labels: dict, used: set) -> str | None:
    for k in keys:
        if k and k in labels:
            used.add(k)
            return labels[k]
    return None


def _keys(path: str | None, name: str | None) -> list:
    if not path:
        return [name]
    p = Path(path)
    return [str(path), p.name, p.stem, name]


def resolve_controllers(runs, ctrls, labels: dict | None = None) -> tuple[dict, dict]:
    """Every controller of a report and the one each run used.

    Parameters
    ----------
    runs : list of Run
    ctrls : list of ControllerInput
        Given with ``--controller``.
    labels : dict, optional
        ``--label`` KEY -> TEXT (`atbmw_tool.io.option_text.parse_labels`); a KEY that
        names no controller is a DataError.

    Returns
    -------
    (dict, dict)
        ``{ident: ControllerRef}`` in order of appearance, and ``{id(run): ControllerRef}``.
    """
    labels = dict(labels or {})
    used: set = set()
    refs: dict[str, ControllerRef] = {}
    for c in ctrls:
        label = _label_for(_keys(str(c.path), c.spec_name), labels, used) or c.spec_name \
            or Path(c.path).stem
        refs.setdefault(c.sha256, ControllerRef(ident=c.sha256, kind=c.kind, label=label,
                                                source=str(c.path), given=c))
    by_run = {}
    for r in runs:
        sha, path = r.controller_sha, _meta_str(r.meta, "controller", "path")
        ident = sha or (f"path:{path}" if path else f"run:{r.path}")
        if ident not in refs:
            name = _spec_name(path, sha)
            label = _label_for(_keys(path, name), labels, used) or name or \
                (Path(path).stem if path else "unknown controller")
            refs[ident] = ControllerRef(ident=ident, kind=r.controller_kind, label=label, source=path)
        ref = refs[ident]
        ref.runs.append(r)
        if r.actuator not in ref.actuators:
            ref.actuators.append(r.actuator)
        by_run[id(r)] = ref
    unused = sorted(set(labels) - used)
    if unused:
        raise DataError(f"--label {unused[0]}: no controller of the report has this file name, "
                        "stem or spec name", field="--label",
                        hint="known: " + ", ".join(sorted({k for ref in refs.values() for k in
                                                           _keys(ref.source, None)[1:3] if k})))
    _disambiguate(refs)
    return refs, by_run


def _disambiguate(refs: dict) -> None:
    """Two controllers of one label on one actuator: append their file stems."""
    seen: dict = {}
    for ref in refs.values():
        for act in ref.actuators or [None]:
            seen.setdefault((ref.label, act), []).append(ref)
    for group in seen.values():
        if len({r.ident for r in group}) > 1:
            for r in group:
                stem = Path(r.source).stem if r.source else r.ident[:8]
                if not r.label.endswith(f"[{stem}]"):
                    r.label = f"{r.label} [{stem}]"
