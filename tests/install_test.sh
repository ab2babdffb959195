#!/usr/bin/env bash
# ppcm installed and used as a user uses it: `cmake --install` of a build
# into a temporary prefix, then examples/downstream built against that
# prefix twice, by find_package(ppcm) and by `pkg-config ppcm`, and run:
# each must print a finite pose.
# Usage: install_test.sh BUILD_DIR EXAMPLE_DIR [CMAKE [CXX [CONFIG]]]
set -euo pipefail
build=$1 example=$2 cmake=${3:-cmake} cxx=${4:-c++} config=${5:-Release}

tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
prefix=$tmp/prefix

fail() { echo "FAIL: $*" >&2; exit 1; }

# "pose x y phi" with three finite numbers (nan and inf do not match).
check_pose() {  # what output
  local num='[-+]?[0-9]+(\.[0-9]*)?([eE][-+]?[0-9]+)?'
  grep -Eq "^pose $num $num $num\$" <<<"$2" || fail "$1: no finite pose in its output: $2"
  echo "$1: $(grep '^pose' <<<"$2")"
}

"$cmake" --install "$build" --prefix "$prefix" --config "$config" >"$tmp/install.log" ||
  { cat "$tmp/install.log"; fail "cmake --install"; }
[ -x "$prefix/bin/ppcm" ] || fail "the ppcm tool was not installed in $prefix/bin"

# 1. find_package(ppcm), found in the prefix and nowhere else.
"$cmake" -S "$example" -B "$tmp/cmake-build" -DCMAKE_PREFIX_PATH="$prefix" \
  -DCMAKE_BUILD_TYPE="$config" -DCMAKE_CXX_COMPILER="$cxx" >"$tmp/configure.log" ||
  { cat "$tmp/configure.log"; fail "configuring $example against $prefix"; }
found=$(sed -n 's/^ppcm_DIR:PATH=//p' "$tmp/cmake-build/CMakeCache.txt")
[[ $found == "$prefix"/* ]] || fail "find_package(ppcm) found '$found', not the package in $prefix"
"$cmake" --build "$tmp/cmake-build" --config "$config" >"$tmp/build.log" ||
  { cat "$tmp/build.log"; fail "building $example"; }
check_pose "find_package(ppcm)" "$("$tmp/cmake-build/ppcm_downstream")"

# 2. pkg-config, its paths relative to where ppcm.pc was installed.
pc=$(find "$prefix" -name ppcm.pc | head -n 1) && [ -n "$pc" ] || fail "no ppcm.pc in $prefix"
export PKG_CONFIG_PATH=$(dirname "$pc")${PKG_CONFIG_PATH:+:$PKG_CONFIG_PATH}
flags=$(pkg-config --cflags --libs ppcm) || fail "pkg-config --cflags --libs ppcm"
includedir=$(pkg-config --variable=includedir ppcm)
[ -f "$includedir/ppcm/solvers/forward_solve.hpp" ] || fail "ppcm.pc's includedir '$includedir' has no ppcm headers"
echo "pkg-config --cflags --libs ppcm: $flags"
# shellcheck disable=SC2086  # the flags are words
"$cxx" -std=c++17 -O2 "$example/main.cpp" -o "$tmp/pkg-config-example" $flags || fail "building with pkg-config's flags"
check_pose "pkg-config ppcm" "$("$tmp/pkg-config-example")"
