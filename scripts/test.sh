#!/usr/bin/env bash
# The second command (and CI's): install what is missing, build, run the whole
# test suite, including the benchmark floors check.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release
cmake --build build -j"$(nproc)"
ctest --test-dir build -j"$(nproc)" --output-on-failure --no-tests=error -E '^Fuzz'
# The fuzz tests verbosely, so that the log shows their seed and case counts.
ctest --test-dir build -j"$(nproc)" --output-on-failure --no-tests=error -R '^Fuzz' -V
