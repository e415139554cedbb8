#!/bin/sh
# run.sh SINGLE BUILD FIXDIR — builds programs against the single-file
# multiact.hpp alone (copied into BUILD/single, away from src/) and checks that
# they behave as the Makefile build in BUILD (docs/distribution.md):
#   * the implementation file (#define MULTIACT_IMPLEMENTATION) for $ARCH, for the
#     x86-64 baseline (scalar kernels), with clang++ (syntax and warnings) and for
#     aarch64 (NEON; compiled and linked, run under qemu-aarch64 if SINGLE_QEMU=1);
#   * examples/print_joints.cpp as one file that also holds the implementation;
#   * print_joints, test/c_api.c (C99) and the CLI linked with it: print_joints
#     prints what BUILD/examples/print_joints prints (same kernels; the baseline
#     build as BUILD's with MULTIACT_KERNELS=scalar), the C API checks pass, and
#     the CLI's MultiAct generation (ParamGate + evaluator + guidance) writes the
#     same bytes as BUILD/multiact.
# Environment: CXX, CC, ARCH (as the Makefile's), WERROR=1 adds -Werror.
set -eu
[ $# -eq 3 ] || { echo "usage: $0 SINGLE BUILD FIXDIR" >&2; exit 2; }
single=$1 build=$2 fixtures=$3
CXX=${CXX:-g++} CC=${CC:-cc} ARCH=${ARCH--march=native}
root=$(pwd)
work=$build/single
rm -rf "$work"
mkdir -p "$work/cli"
cp "$single" "$work/multiact.hpp"
cp examples/print_joints.cpp test/c_api.c "$work/"
cp -r examples/cli/. "$work/cli/"
printf '#define MULTIACT_IMPLEMENTATION\n#include "multiact.hpp"\n' > "$work/impl.cpp"
werror=""
[ "${WERROR:-}" = 1 ] && werror=-Werror
flags="-std=c++17 -O2 -ffp-contract=off -Wall -Wextra -Wpedantic -Wshadow $werror -pthread"
model=$root/models/demo.mact
prompt="a person walks backward while waving his right hand"
cd "$work"

timed() {  # timed LABEL COMMAND...: runs it and prints its wall time
    label=$1
    shift
    t0=$(date +%s.%N)
    "$@"
    t1=$(date +%s.%N)
    awk -v a="$t0" -v b="$t1" -v l="$label" 'BEGIN { printf "single: %-52s %6.1f s\n", l, b - a }'
}
same() {  # same LABEL FILE_A FILE_B
    if cmp -s "$2" "$3"; then echo "single: $1: identical"; else echo "FAIL single: $1: $2 and $3 differ" >&2; exit 1; fi
}

echo "single: $(wc -c < multiact.hpp) bytes, $(wc -l < multiact.hpp) lines"
# The header part alone, as C and as C++ (no implementation).
echo '#include "multiact.hpp"' > header_only.c
$CC -std=c99 -Wall -Wextra -Wpedantic $werror -fsyntax-only header_only.c
cp header_only.c header_only.cpp
$CXX -std=c++17 -Wall -Wextra -Wpedantic $werror -fsyntax-only header_only.cpp

# The independent compiles run two at a time (JOBS, default 2): each is one
# large translation unit.
JOBS=${JOBS:-2}
pids=""
bg() {  # bg LABEL COMMAND...: timed in the background; join waits for all
    timed "$@" &
    pids="$pids $!"
    [ "$(echo $pids | wc -w)" -lt "$JOBS" ] || join
}
join() {
    for p in $pids; do wait "$p" || { echo "FAIL single: a compile failed" >&2; exit 1; }; done
    pids=""
}
# shellcheck disable=SC2086
bg "implementation, $CXX ${ARCH:-(no -march)}" $CXX $flags $ARCH -c impl.cpp -o impl.o
# shellcheck disable=SC2086
bg "implementation, $CXX, x86-64 baseline" $CXX $flags -c impl.cpp -o impl_base.o
if command -v clang++ >/dev/null 2>&1; then
    # shellcheck disable=SC2086
    bg "implementation, clang++ ${ARCH:-} (syntax only)" clang++ $flags $ARCH -fsyntax-only impl.cpp
fi
# shellcheck disable=SC2086
bg "print_joints.cpp holding the implementation (syntax)" \
    $CXX $flags $ARCH -DMULTIACT_IMPLEMENTATION -fsyntax-only print_joints.cpp
join

# shellcheck disable=SC2086
$CXX $flags $ARCH print_joints.cpp impl.o -o print_joints
# shellcheck disable=SC2086
$CXX $flags print_joints.cpp impl_base.o -o print_joints_base
"$root/$build/examples/print_joints" "$model" "$prompt" > want.txt
./print_joints "$model" "$prompt" > got.txt
same "print_joints ($ARCH)" want.txt got.txt
MULTIACT_KERNELS=scalar "$root/$build/examples/print_joints" "$model" "$prompt" > want_scalar.txt
./print_joints_base "$model" "$prompt" > got_base.txt
same "print_joints (baseline = scalar kernels)" want_scalar.txt got_base.txt

$CC -std=c99 -Wall -Wextra -Wpedantic $werror -c c_api.c -o c_api.o
$CXX c_api.o impl.o -pthread -o c_api
MULTIACT_FIXTURES=$root/$fixtures ./c_api

# The CLI (it includes only multiact.hpp and its own folder).
cli_src=$(find cli -name '*.cpp' | sort)
t0=$(date +%s.%N)
for f in $cli_src; do
    # shellcheck disable=SC2086
    $CXX $flags $ARCH -I. -c "$f" -o "${f%.cpp}.o" &
    pids="$pids $!"
    [ "$(echo $pids | wc -w)" -lt "$JOBS" ] || join
done
join
# shellcheck disable=SC2086
$CXX $flags $ARCH -o multiact $(for f in $cli_src; do echo "${f%.cpp}.o"; done) impl.o
awk -v a="$t0" -v b="$(date +%s.%N)" -v l="the CLI ($(echo "$cli_src" | wc -l) files)" \
    'BEGIN { printf "single: %-52s %6.1f s\n", l, b - a }'
gen="generate --mode multiact --paramgate $root/models/paramgate.mact --evaluator $root/models/eval.mact \
     --model $model --frames 60 --threads 2 --no-render"
# shellcheck disable=SC2086
"$root/$build/multiact" $gen --out want_cli "$prompt" > want_cli.log
# shellcheck disable=SC2086
./multiact $gen --out got_cli "$prompt" > got_cli.log
same "CLI --mode multiact features.npy" want_cli/features.npy got_cli/features.npy
same "CLI --mode multiact joints.json" want_cli/joints.json got_cli/joints.json

if command -v aarch64-linux-gnu-g++ >/dev/null 2>&1; then
    # shellcheck disable=SC2086
    timed "implementation, aarch64-linux-gnu-g++ (NEON)" aarch64-linux-gnu-g++ $flags -c impl.cpp -o impl_a64.o
    # shellcheck disable=SC2086
    aarch64-linux-gnu-g++ $flags print_joints.cpp impl_a64.o -o print_joints_a64
    echo "single: aarch64 print_joints linked"
    if [ "${SINGLE_QEMU:-}" = 1 ]; then
        timed "print_joints under qemu-aarch64" \
            sh -c "qemu-aarch64 -L /usr/aarch64-linux-gnu ./print_joints_a64 '$model' '$prompt' > got_a64.txt"
        # NEON rounds differently from $ARCH in the last bits; printed to 3 decimals they agree.
        same "print_joints (aarch64, 3 decimals)" want.txt got_a64.txt
    fi
fi
echo "single: all checks passed"
