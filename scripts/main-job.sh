#!/usr/bin/env bash
# The main job: one forward equilibrium at a bent, loaded configuration of the
# default model, with its pose, stiffness and stability.
set -euo pipefail
cd "$(dirname "$0")/.."
build/bin/ppcm forward --inputs -0.06,0.3,0.0,0.1,0.05,-0.2 --load 1,-2,0.05
