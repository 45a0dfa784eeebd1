#!/usr/bin/env bash
# Quick start: set up the environment and run the seed example headless.
# Writes out/seed.blend, out/seed.plan.json and out/seed.png (a contact sheet).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup_env.sh
mkdir -p out
.venv/bpy50/bin/python scripts/walkscript_batch.py \
  --script examples/seed.walk \
  --out-blend out/seed.blend \
  --plan-json out/seed.plan.json \
  --preview out/seed.png "$@"
echo "wrote out/seed.blend, out/seed.plan.json, out/seed.png"
