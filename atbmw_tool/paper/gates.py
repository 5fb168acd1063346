"""The regenerated tables (:class:`Table`, as CSV and Markdown) and the gates that fail when they
drift (:class:`Gate`); Tables II and V gate K_x, K_w, K_r and L at an absolute deviation
<= :data:`GAIN_ABS_TOL` and K_d at a relative one <= :data:`KD_REL_TOL`.
"""

from __future__ import annotations
import csv
import io
from dataclasses import asdict, dataclass, field
from pathlib import Path
import numpy as np
from .. import SpecError, read_yaml


GAIN_ABS_TOL = 0.011


KD_REL_TOL = 0.005


def default_data_dir() -> Path:
    """``datasets/paper`` of the source checkout this package runs from."""
    return Path(__file__).resolve().parents[2] / "datasets" / "paper"


def default_config_dir() -> Path:
    """``configs`` of the source checkout (the pneumatic plant and its design weights)."""
    return Path(__file__).resolve().parents[2] / "configs"


@dataclass(frozen=True)
class Gate:
    """One checked value against its reference.

    ``mode`` is ``"abs"`` (``|value - reference| <= tolerance``), ``"rel"`` (the same relative
    to ``|reference|``), ``"at_most"`` (``value <= reference``) or ``"at_least"``
    (``value >= reference``).
    """

    table: str
    item: str
    value: float
    reference: float
    tolerance: float = 0.0
    mode: str = "abs"
    group: str | None = None  # drift-table row; by default the item without its actuator

    @property
    def deviation(self) -> float:
        d = self.value - self.reference
        return d / abs(self.reference) if self.mode == "rel" else d

    @property
    def ok(self) -> bool:
        if self.mode == "at_most":
            return bool(self.value <= self.reference)
        if self.mode == "at_least":
            return bool(self.value >= self.reference)
        return bool(abs(self.deviation) <= self.tolerance)

    @property
    def score(self) -> float:
        """How close to failing: 1 is on the limit, above 1 fails."""
        if self.mode == "at_most":
            return self.value / self.reference if self.reference else float("inf")
        if self.mode == "at_least":
            return self.reference / self.value if self.value > 0 else float("inf")
        return abs(self.deviation) / self.tolerance if self.tolerance else float("inf")

    def describe(self) -> str:
        if self.mode in ("at_most", "at_least"):
            op = "<=" if self.mode == "at_most" else ">="
            return f"{self.value:.4g} (limit {op} {self.reference:.4g})"
        if self.mode == "rel":
            return f"{self.deviation * 100:+.4g} % (tolerance {self.tolerance * 100:.4g} %)"
        return f"{self.deviation:+.4g} (tolerance {self.tolerance:.4g})"


@dataclass
class Table:
    """A regenerated table: header, rows of cells, and the gates it contributes."""

    name: str
    title: str
    header: list[str]
    rows: list[list] = field(default_factory=list)
    gates: list[Gate] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    def csv_text(self) -> str:
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(self.header)
        for r in self.rows:
            w.writerow([_fmt(c) for c in r])
        return buf.getvalue()

    def gates_json(self) -> str:
        import json

        return json.dumps([asdict(g) for g in self.gates], indent=1) + "\n"

    @classmethod
    def from_gates_json(cls, name: str, text: str) -> "Table":
        import json

        return cls(name=name, title=name, header=[], gates=[Gate(**g) for g in json.loads(text)])

    def markdown(self) -> str:
        lines = [f"# {self.title}", "", "| " + " | ".join(self.header) + " |",
                 "|" + "---|" * len(self.header)]
        lines += ["| " + " | ".join(_fmt(c) for c in r) + " |" for r in self.rows]
        if self.notes:
            lines += [""] + [f"- {n}" for n in self.notes]
        return "\n".join(lines) + "\n"


def _fmt(c) -> str:
    if isinstance(c, bool):
        return "yes" if c else "NO"
    if isinstance(c, (float, np.floating)):
        c = float(c)
        if c == 0:
            return "0"
        if abs(c) >= 1e5 or abs(c) < 1e-3:
            return f"{c:.4e}"
        return f"{c:.6g}"
    return str(c)


@dataclass
class PaperResult:
    tables: list[Table]
    files: list[Path]

    @property
    def gates(self) -> list[Gate]:
        return [g for t in self.tables for g in t.gates]

    @property
    def failures(self) -> list[Gate]:
        return [g for g in self.gates if not g.ok]

    @property
    def success(self) -> bool:
        return not self.failures

    def drift_table(self) -> str:
        """A plain-text drift summary: the worst gate of each table and quantity."""
        groups: dict[tuple[str, str], list[Gate]] = {}
        for g in self.gates:
            key = g.group or g.item.split(" ", 1)[-1].split("[")[0]
            groups.setdefault((g.table, key), []).append(g)
        lines = [f"{'table':<22}{'quantity':<34}{'n':>3}  {'worst':<40} ok"]
        for (tab, item), gs in groups.items():
            worst = max(gs, key=lambda g: g.score)
            lines.append(f"{tab:<22}{item:<34}{len(gs):>3}  {worst.describe():<40} "
                         f"{'yes' if all(g.ok for g in gs) else 'NO'}")
        return "\n".join(lines)


def published_values(data_dir: Path) -> dict:
    path = data_dir / "published.yaml"
    if not path.exists():
        raise SpecError("published values not found", source=str(path),
                        hint="run from a source checkout or pass --data DIR")
    return read_yaml(path)

