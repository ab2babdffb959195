#!/usr/bin/env bash
# CI's sanitizer run: the test suite built with AddressSanitizer and
# UndefinedBehaviorSanitizer at -O1 (assertions on) in build-sanitize/, and
# run there, without the benchmarks (not built, and benchmark_floors skipped),
# the tool-level experiments check (the same experiments run sanitized as unit
# tests; it would add their figures, drawn by an unsanitized python),
# the Python module (python3 would need the sanitizer runtimes preloaded) and
# the install test (it builds a downstream project, which is not sanitized).
#
# Eigen and Debian's prebuilt Ceres. Debian's Ceres CMake target links the
# static libceres.a, compiled without sanitizers. Eigen's aligned_malloc /
# aligned_free are inline functions whose body depends on
# __SANITIZE_ADDRESS__: without it (Ceres) glibc's malloc is used as it is,
# with it (our code) Eigen's handmade_aligned_malloc, which keeps the
# original pointer in the 8 bytes before a shifted block. Both versions of
# the same functions then meet in one binary, the linker keeps one copy of
# each, and a block allocated on one path can be freed on the other: the
# heap-buffer-overflow in handmade_aligned_free of issue 13 (an ODR
# violation, not a bug in ppcm). Defining EIGEN_MALLOC_ALREADY_ALIGNED=1
# gives our instantiations the path Ceres' were compiled with, so every
# Eigen instantiation in the binary agrees, and Ceres stays in the sanitized
# binaries. AddressSanitizer's malloc aligns to 16 bytes, which that path
# needs; Eigen asserts it on every allocation (assertions are on here).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
sanitizers="-fsanitize=address,undefined -fno-sanitize-recover=all"
cmake -S . -B build-sanitize -DCMAKE_BUILD_TYPE=Debug -DCMAKE_CXX_FLAGS_DEBUG="-O1 -g" \
      -DCMAKE_CXX_FLAGS="$sanitizers -fno-omit-frame-pointer -DEIGEN_MALLOC_ALREADY_ALIGNED=1" \
      -DCMAKE_EXE_LINKER_FLAGS="$sanitizers" -DCMAKE_SHARED_LINKER_FLAGS="$sanitizers" \
      -DPPCM_BUILD_BENCHMARKS=OFF -DPPCM_BUILD_PYTHON=OFF
cmake --build build-sanitize -j"$(nproc)"
export ASAN_OPTIONS="detect_leaks=1:abort_on_error=1:detect_stack_use_after_return=1:strict_init_order=1"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
echo "sanitizer run (address, undefined) of the unit tests in build-sanitize/"
ctest --test-dir build-sanitize -j"$(nproc)" --output-on-failure --no-tests=error -E '^(benchmark_floors|Fuzz.*|install.*|experiments_quick_all)$'
# The fuzz tests verbosely, so that the log shows their seed and case counts
# (the command-line cases run the sanitized `ppcm`).
ctest --test-dir build-sanitize -j"$(nproc)" --output-on-failure --no-tests=error -R '^Fuzz' -V
