#!/usr/bin/env bash
# Kept for the merge: re-run it after merging a branch that still adds files or imports under
# atbmw_tool/report/ (the package is atbmw_tool/reports/ here); delete it once every branch is in.
# Rename the package atbmw_tool/report -> atbmw_tool/reports, so that the public API function
# `atbmw_tool.report` is not shadowed by a subpackage (the rule of tests/test_architecture.py,
# as `sweeps` for `sweep` and `simulation` for `simulate`). Idempotent; run from the repo root.
set -euo pipefail
if [ -d atbmw_tool/report ]; then git mv atbmw_tool/report atbmw_tool/reports; fi
files=$(git grep -lE "(from \.+report\b|from \.+report\.|atbmw_tool\.report\b|atbmw_tool/report/)" -- '*.py' Makefile '*.md' '*.toml' '*.yml' || true)
for f in $files; do
  sed -i -E \
    -e 's/(from \.+)report\b/\1reports/g' \
    -e 's/atbmw_tool\.report\b/atbmw_tool.reports/g' \
    -e 's#atbmw_tool/report/#atbmw_tool/reports/#g' "$f"
done
