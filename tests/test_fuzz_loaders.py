"""Property-based fuzzing of the spec loaders and the log readers.

Every input either loads or raises the tool's own error type (AtbmwError): never a bare
KeyError, ValueError, pydantic or pyarrow exception. ATBMW_FUZZ_EXAMPLES sets the number of
examples per property (``make fuzz`` runs a long campaign).
"""

import math
import os
import tempfile
from pathlib import Path

import numpy as np
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from atbmw_tool.errors import AtbmwError
from atbmw_tool.workflows.identify import LogSelection, read_record
from atbmw_tool.io.convert import load
from atbmw_tool.io.logs import read_log, write_log

from .conftest import PAPER

EXAMPLES = int(os.environ.get("ATBMW_FUZZ_EXAMPLES", "150"))
FUZZ = settings(max_examples=EXAMPLES, deadline=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])

scalars = st.one_of(st.none(), st.booleans(), st.integers(-10**20, 10**20),
                    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=12))
trees = st.recursive(scalars, lambda kids: st.one_of(st.lists(kids, max_size=4),
                                                      st.dictionaries(st.text(max_size=8), kids, max_size=5)),
                     max_leaves=25)
KINDS = ["state_space", "design_config", "uie_lqg", "lqg", "pid", "pneumatic_cylinder", "banana"]
VALID = [yaml.safe_load((PAPER / "models" / "B_catI.yaml").read_text()),
         yaml.safe_load((PAPER / "configs" / "table_II_B.yaml").read_text())]


def _load_text(text: str):
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "spec.yaml"
        p.write_text(text, encoding="utf-8")
        try:
            load(p)
        except AtbmwError as exc:
            line = exc.one_line()
            assert "\n" not in line and line.startswith(str(p))


@FUZZ
@given(trees)
def test_random_yaml_trees(tree):
    _load_text(yaml.safe_dump(tree))


@FUZZ
@given(st.dictionaries(st.text(max_size=10), trees, max_size=6), st.sampled_from(KINDS),
       st.sampled_from([1, 2, "1", None]))
def test_random_specs_with_a_kind(body, kind, version):
    body = dict(body, kind=kind, schema_version=version)
    _load_text(yaml.safe_dump(body))


@FUZZ
@given(st.sampled_from(VALID), st.lists(st.tuples(st.text(max_size=8), trees), max_size=3),
       st.data())
def test_mutated_valid_specs(base, extra, data):
    spec = yaml.safe_load(yaml.safe_dump(base))
    key = data.draw(st.sampled_from(sorted(spec)))
    spec[key] = data.draw(trees)
    for k, v in extra:
        spec[k] = v
    _load_text(yaml.safe_dump(spec))


@FUZZ
@given(st.text(max_size=300))
def test_random_text(text):
    _load_text(text)


columns = st.lists(st.sampled_from(["t", "u", "y", "r", "x"]), min_size=0, max_size=4, unique=True)
values = st.floats(allow_nan=True, allow_infinity=True, width=64)


@FUZZ
@given(columns, st.integers(0, 40), st.data(), st.sampled_from([".parquet", ".csv"]))
def test_random_logs(cols, n, data, suffix):
    arrays = {c: np.array(data.draw(st.lists(values, min_size=n, max_size=n)), dtype=float) for c in cols}
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / f"log{suffix}"
        if suffix == ".parquet":
            if not cols:
                p.write_bytes(data.draw(st.binary(max_size=64)))
            else:
                write_log(p, arrays, units={c: "V" for c in cols})
        else:
            header = ",".join(cols)
            rows = "\n".join(",".join("" if math.isnan(v) else repr(v) for v in row)
                             for row in zip(*arrays.values())) if cols else ""
            p.write_text(header + ("\n" + rows if rows else "") + "\n")
        try:
            read_log(p)
            read_record(p, LogSelection(input_unit="V", output_unit="mm"))
        except AtbmwError as exc:
            assert "\n" not in exc.one_line()


@FUZZ
@given(st.binary(max_size=200), st.sampled_from([".parquet", ".csv", ".mat"]))
def test_random_bytes_as_logs(blob, suffix):
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / f"log{suffix}"
        p.write_bytes(blob)
        try:
            read_log(p)
        except AtbmwError:
            pass
