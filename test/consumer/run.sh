#!/bin/sh
# run.sh PREFIX — build test/consumer against the multiact installed under
# PREFIX twice (pkg-config + g++, then CMake), run both, and check that each
# prints the header's version and reports a missing model file clearly.
set -eu
[ $# -eq 1 ] || { echo "usage: $0 PREFIX" >&2; exit 2; }
prefix=$(cd "$1" && pwd)
here=$(cd "$(dirname "$0")" && pwd)
CXX=${CXX:-g++}

need=""
command -v cmake >/dev/null 2>&1 || need="$need cmake"
command -v pkg-config >/dev/null 2>&1 || need="$need pkg-config"
if [ -n "$need" ]; then
    echo "run.sh: installing$need" >&2
    DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends $need >/dev/null
fi

hdr="$prefix/include/multiact.hpp"
[ -f "$hdr" ] || { echo "run.sh: no $hdr" >&2; exit 1; }
want=$(for p in MAJOR MINOR PATCH; do
           sed -n "s/^#define MULTIACT_VERSION_$p  *\([0-9][0-9]*\).*/\1/p" "$hdr"
       done | paste -sd. -)

work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
fail=0

check() {  # check NAME BINARY
    out=$("$2") || { echo "FAIL $1: exit $?" >&2; fail=1; return; }
    echo "$out" | sed "s/^/[$1] /"
    got=$(echo "$out" | sed -n 's/^version //p')
    [ "$got" = "$want" ] || { echo "FAIL $1: version '$got', header says '$want'" >&2; fail=1; }
    [ -n "$(echo "$out" | sed -n 's/^kernel //p')" ] || { echo "FAIL $1: no kernel name" >&2; fail=1; }
    missing="$work/no_such_model.mact"
    set +e
    err=$("$2" "$missing" 2>&1 >/dev/null)
    rc=$?
    set -e
    echo "[$1] missing model -> exit $rc: $err"
    [ $rc -eq 2 ] || { echo "FAIL $1: missing model gave exit $rc, expected 2" >&2; fail=1; }
    case "$err" in
        *no_such_model.mact*) ;;
        *) echo "FAIL $1: the error does not name the file" >&2; fail=1 ;;
    esac
}

# 1. pkg-config
export PKG_CONFIG_PATH="$prefix/lib/pkgconfig"
pcver=$(pkg-config --modversion multiact)
[ "$pcver" = "$want" ] || { echo "FAIL pkg-config: Version '$pcver', header says '$want'" >&2; fail=1; }
flags=$(pkg-config --cflags --libs multiact)
echo "pkg-config: $flags"
# shellcheck disable=SC2086
"$CXX" -std=c++17 -Wall -Wextra -o "$work/consumer_pc" "$here/main.cpp" $flags
check pkg-config "$work/consumer_pc"

# 2. CMake
cmake -S "$here" -B "$work/cmake" -DCMAKE_PREFIX_PATH="$prefix" -DCMAKE_BUILD_TYPE=Release \
      -DCMAKE_CXX_COMPILER="$CXX" >"$work/cmake.log" 2>&1 || { cat "$work/cmake.log" >&2; exit 1; }
cmake --build "$work/cmake" >>"$work/cmake.log" 2>&1 || { cat "$work/cmake.log" >&2; exit 1; }
check cmake "$work/cmake/consumer"

if [ $fail -ne 0 ]; then echo "consumer: FAILED" >&2; exit 1; fi
echo "consumer: OK (version $want, pkg-config and CMake)"
