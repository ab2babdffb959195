#!/usr/bin/env bash
# Short benchmark run (5 repetitions, medians) + convergence study, then the
# floors of floors.json.
# Usage: ci_check.sh BIN_DIR
set -euo pipefail
bin="$1"
here="$(cd "$(dirname "$0")" && pwd)"
out="$(mktemp -d)"
"$bin/ppcm_forward_benchmarks" --benchmark_min_time=0.05 --benchmark_repetitions=5 \
  --benchmark_filter='^forward/newton/warm/(20|40|80|160|320)$|^forward/newton-dense/warm/40$|^forward/ceres/warm/20$' \
  --benchmark_out="$out/bench.json" --benchmark_out_format=json > "$out/bench.txt"
"$bin/ppcm_convergence_study" --samples 200 --seed 1 --json "$out/study.json"
/usr/bin/python3 "$here/report.py" check "$out/bench.json" "$out/study.json" "$here/floors.json"
