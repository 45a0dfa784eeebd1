#!/usr/bin/env bash
# The whole test suite from scratch: sets up what it needs, then runs pytest.
#   bash scripts/test.sh            everything
#   bash scripts/test.sh tests/core quick core-only run (still both numpys)
#   WALKSCRIPT_BPY=4.5 bash scripts/test.sh tests/blender
#                                   additionally runs the Blender tests on bpy 4.5 LTS
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup_env.sh
if [ -f scripts/setup_web.sh ]; then bash scripts/setup_web.sh; fi
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(tests)
echo "== bpy-free core tests (and the core writers) on numpy 2 =="
.venv/np2/bin/python -m pytest -q -p no:cacheprovider tests/core tests/exports/test_writers.py
echo "== all tests on bpy 5.0.1 / numpy 1.26 =="
.venv/bpy50/bin/python -m pytest -q -p no:cacheprovider "${targets[@]}"
if [ "${WALKSCRIPT_BPY:-}" = "4.5" ]; then
  echo "== Blender tests on bpy 4.5 LTS =="
  .venv/bpy45/bin/python -m pytest -q -p no:cacheprovider tests/blender
fi
