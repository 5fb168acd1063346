"""How often one CI run computed the paper: read the log that ``$ATBMW_PAPER_LOG`` collects.

``.ci/run`` sets ``ATBMW_PAPER_LOG`` for the whole run. Every stage of ``atbmw paper`` and
every model that ``make paper`` identifies appends one line, ``WHAT<TAB>OUT_DIR``
(``atbmw_tool.paper.check.record_computation``). After the slow suite this script checks
that the paper was computed once:

- every stage of the paper, and every model's identification, was computed exactly once
  into the paper's build directory (``make paper``);
- no other directory received more than one stage or more than one identification: a test
  may compute a single stage in a temporary directory, never the paper again.

It prints the count per stage and exits 1, naming what broke the rule, otherwise 0.

Run: ``python tools/paper_runs.py LOG BUILD_DIR``
"""

from __future__ import annotations

import sys
from collections import Counter, defaultdict
from pathlib import Path


def judge(lines: list[str], build: Path, stages: tuple[str, ...]) -> tuple[list[str], list[str]]:
    """The report lines and the rule breaches of a log's ``lines``.

    Examples
    --------
    >>> from pathlib import Path
    >>> log = ["design\\t/b", "pid\\t/b", "identify_logs B_catI\\t/b/identified", "design\\t/tmp/x"]
    >>> report, breaches = judge(log, Path("/b"), ("design", "pid"))
    >>> breaches
    []
    >>> judge(log + ["pid\\t/tmp/x"], Path("/b"), ("design", "pid"))[1]
    ['/tmp/x: 2 stages (design, pid): a test computed more than one stage of the paper']
    """
    per_dir: dict[str, Counter] = defaultdict(Counter)
    for line in lines:
        if line.strip():
            what, out = line.rstrip("\n").split("\t")
            per_dir[out][what] += 1
    home = str(build.resolve()) if build.exists() else str(build)
    built: Counter = Counter()
    for out in [d for d in per_dir if d == home or d.startswith(home + "/")]:
        built.update(per_dir.pop(out))  # build/paper and build/paper/identified
    breaches = [f"{home}: stage {s} computed {built[s]} times, not once"
                for s in stages if built[s] != 1]
    breaches += [f"{home}: {w} computed {n} times, not once" for w, n in built.items()
                 if n != 1 and w not in stages]
    report = [f"{home}: " + ", ".join(f"{s} x{built[s]}" for s in stages)
              + f"; {sum(1 for w in built if w.startswith('identify_logs'))} models identified"]
    for out, counts in sorted(per_dir.items()):
        done = sorted(w for w in counts if not w.startswith("identify_logs"))
        models = sorted(w for w in counts if w.startswith("identify_logs"))
        report.append(f"{out}: {', '.join(done) or 'no stage'}"
                      + (f" and {len(models)} identified" if models else ""))
        if sum(counts[w] for w in done) > 1:
            breaches.append(f"{out}: {sum(counts[w] for w in done)} stages ({', '.join(done)}): "
                            "a test computed more than one stage of the paper")
        if sum(counts[w] for w in models) > 1:
            breaches.append(f"{out}: {len(models)} identifications: a test identified the "
                            "paper's models again")
    return report, breaches


def main(argv: list[str]) -> int:
    if len(argv) != 2:
        print("usage: python tools/paper_runs.py LOG BUILD_DIR", file=sys.stderr)
        return 2
    from atbmw_tool.paper import STAGES

    log, build = Path(argv[0]), Path(argv[1])
    if not log.exists():
        print(f"error: {log}: no paper computation was logged (is ATBMW_PAPER_LOG set for "
              "make paper?)", file=sys.stderr)
        return 1
    report, breaches = judge(log.read_text().splitlines(), build, STAGES)
    print("paper computations in this run:")
    print("\n".join(f"  {line}" for line in report))
    for b in breaches:
        print(f"error: {log}: {b}", file=sys.stderr)
    return 1 if breaches else 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
