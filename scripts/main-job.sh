#!/usr/bin/env bash
# The main job on the embedded default model: one forward equilibrium at a
# bent, loaded configuration (pose, stiffness, stability), then the variable
# stiffness experiment (three input sets for one pose, K_xx side by side).
set -euo pipefail
cd "$(dirname "$0")/.."
build/bin/ppcm forward --inputs -0.06,0.3,0.0,0.1,0.05,-0.2 --load 1,-2,0.05
echo
/usr/bin/python3 experiments/variable_stiffness.py --ppcm build/bin/ppcm
