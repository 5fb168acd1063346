"""The coupling study (``wing sweep``): its rows against runs of ``at.wing_simulate``, its draws,
its summary against the rows, and its bad input."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

import atbmw_tool as at
from atbmw_tool.wing.study import BOUND, draw_factors, drawn_wing
from atbmw_tool.wing.truss import Member, Truss, condense

from .conftest import ROOT, design_table_ii, invoke, ok

PROTOTYPE = ROOT / "configs" / "wing" / "prototype.yaml"


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    d = design_table_ii(tmp_path_factory.mktemp("wing_study"))
    out = d / "study"
    refs = [a for n in "BLMN" for a in ("-r", f"{n}=step:2:0.5")]
    r = ok("wing", "sweep", PROTOTYPE, "--set", f"II={d}", *refs, "--duration", "2",
           "--alpha-max", "3", "--alphas", "4", "--perturb", "10", "--draws", "2", "--seed", "3",
           "--workers", "1", "-o", out)
    return d, out, r.output


def test_a_rows_nrte_is_the_runs_of_wing_simulate(study):
    d, out, _ = study
    rows = pd.read_parquet(out / "coupling.parquet")
    ctrls = {n: d / f"{n}.yaml" for n in "BLMNO"}
    refs = {n: "step:2:0.5" for n in "BLMN"}
    base = at.wing_simulate(PROTOTYPE, ctrls, refs, duration=2.0, coupling=0.0)
    run = at.wing_simulate(PROTOTYPE, ctrls, refs, duration=2.0, coupling=2.0)
    for j, n in enumerate("BLMN"):
        a1 = np.sqrt(np.mean((base.y[:, j] - base.r[:, j]) ** 2))
        a2 = np.sqrt(np.mean((run.y[:, j] - base.y[:, j]) ** 2))
        row = rows[(rows.set == "II") & (rows.alpha == 2.0) & (rows.draw == 0) & (rows.strut == n)]
        assert row.nrte.item() == pytest.approx(a2 / a1 * 100, rel=1e-12)
        assert row.max_abs_u.item() == pytest.approx(np.abs(run.u[:, j]).max(), rel=1e-12)
    held = rows[(rows.strut == "O") & rows.stable]
    assert held.nrte.isna().all()  # O holds r = 0: no NRTE
    assert (rows[rows.alpha == 0.0].nrte.fillna(0.0) == 0.0).all()


def test_the_draws_are_the_same_wing_at_every_alpha_and_scale_the_passive_members(study):
    d, out, _ = study
    rows = pd.read_parquet(out / "coupling.parquet")
    assert sorted(rows.draw.unique()) == [0, 1, 2]
    assert set(rows.set) == {"II", BOUND} and sorted(rows.alpha.unique()) == [0.0, 1.0, 2.0, 3.0]
    wing = at.load(PROTOTYPE)
    passive = [m for m in wing.truss.members if not m.active]
    f = draw_factors(len(passive), 10.0, 3, 1)
    assert np.all((0.9 <= f) & (f <= 1.1)) and np.array_equal(f, draw_factors(len(passive), 10.0, 3, 1))
    members = [m if m.active else Member(m.name, m.nodes, m.stiffness * f[passive.index(m)])
               for m in wing.truss.members]
    by_hand = condense(Truss(wing.truss.nodes, wing.truss.fixed, members)).stiffness
    np.testing.assert_allclose(drawn_wing(wing, f).condensed.stiffness, by_hand, rtol=0, atol=1e-12)


def test_the_summary_is_the_rows_judged_by_the_gate(study):
    d, out, printed = study
    rows = pd.read_parquet(out / "coupling.parquet")
    summary = json.loads((out / "summary.json").read_text())
    assert summary["kind"] == "wing_coupling_study" and summary["gate"] == "nrte<=6"
    for label in ("II", BOUND):
        s = summary["sets"][label]
        for r in s["rows"]:
            at_a = rows[(rows.set == label) & (rows.alpha == r["alpha"])]
            worst = at_a.groupby("draw").nrte.max()
            assert r["nominal_nrte"] == pytest.approx(worst[0], rel=1e-12) or worst[0] == 0
            ok_draw = at_a.assign(ok=at_a.stable & ((at_a.nrte <= 6) | at_a.nrte.isna())) \
                .groupby("draw").ok.all()
            assert r["pass_fraction"] == pytest.approx(ok_draw.mean())
        failing = [r["alpha"] for r in s["rows"] if r["pass_fraction"] < 1]
        assert s["fails_at"] == (failing[0] if failing else None)
    assert "first failing alpha" in printed and (out / "summary.md").read_text() in printed + "\n"


@pytest.mark.parametrize("args, match", [
    (["--spec", "phase_margin>=30"], r"gates each strut's nrte.*not 'phase_margin'"),
    (["--alphas", "1"], r"--alphas: must be at least 2"),
    (["--set", "bad={name}_missing.yaml"], r"set 'bad': no controller for strut 'B'"),
])
def test_bad_study_options_are_one_line(study, tmp_path, args, match):
    d, _, _ = study
    base = ["--set", f"II={d}"] if args[0] != "--set" else []
    r = invoke("wing", "sweep", PROTOTYPE, *base, *args, "-r", "B=step:1", "--duration", "1",
               "--workers", "1", "-o", tmp_path / "s")
    assert r.exit_code == 1, r.output
    import re

    assert re.search(match, r.stderr) and "\n" not in r.stderr.strip()
    assert not (tmp_path / "s").exists()
