#!/usr/bin/env bash
# The main job on the embedded default model: every experiment of the README
# (`ppcm experiment all`), written to results/ (CSV, summary.json and PNG
# figures per experiment), then the list of what was written. About 3
# minutes on 2 cores.
set -euo pipefail
cd "$(dirname "$0")/.."
build/bin/ppcm experiment all --out results/
