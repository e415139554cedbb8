#!/bin/sh
# run.sh BUILD SECONDS NICE TARGET... — runs each fuzz target of BUILD (built by
# `make fuzz-build`) for SECONDS, checksum on and off side by side, and
# prints per run: executions, exec/s, coverage, new corpus files, crashes.
# Seed corpora are put together under BUILD/seeds/<target> from
# test/fuzz/seeds, the generated twins (make_seeds) and the small fixtures;
# corpora grow in BUILD/corpus/<target>[_nocrc]; crashes, leaks and timeouts
# are written to BUILD/crashes/<target>[_nocrc]/ and logs to BUILD/logs/.
set -eu
B=$1; SECS=$2; NICE=$3; shift 3
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
cd "$ROOT"
FIX=${MULTIACT_FIXTURES:-build/fixtures}

mkdir -p "$B/gen/model" "$B/gen/eval" "$B/gen/paramgate" "$B/logs"
"$B/make_seeds" "$B/gen"

# Files of at most MAX bytes from the given places into DIR (names kept apart by their folder).
collect() {
    dir=$1; max=$2; shift 2
    mkdir -p "$dir"
    for f in "$@"; do
        [ -f "$f" ] || continue
        [ "$(wc -c < "$f")" -le "$max" ] || continue
        cp "$f" "$dir/$(echo "$f" | tr '/' '_')"
    done
}
# One file per non-comment line of a text file.
lines() {
    dir=$1; src=$2; n=0
    mkdir -p "$dir"
    grep -v '^#' "$src" | while IFS= read -r line; do
        n=$((n + 1))
        printf '%s' "$line" > "$dir/$(basename "$src" .txt)_$n"
    done
}

rm -rf "$B/seeds"
SMALL_MACT=$(find "$FIX" models -name '*.mact' -size -256k 2>/dev/null | sort)
collect "$B/seeds/model" 262144 $B/gen/model/*.mact $SMALL_MACT
collect "$B/seeds/evaluator" 262144 $B/gen/eval/*.mact $SMALL_MACT
collect "$B/seeds/paramgate" 262144 $B/gen/paramgate/*.mact $SMALL_MACT
collect "$B/seeds/prompt" 4096 test/fuzz/seeds/prompt/*
for t in test/data/*.txt; do lines "$B/seeds/prompt" "$t"; done
collect "$B/seeds/args" 4096 test/fuzz/seeds/args/*

printf '%-16s %12s %9s %7s %7s %7s %s\n' target execs exec/s cov ft corpus crashes
status=0
for t in "$@"; do
    case $t in
        model) dict=mact_model; len=131072 ;;
        evaluator) dict=mact_evaluator; len=131072 ;;
        paramgate) dict=mact_paramgate; len=65536 ;;
        prompt) dict=prompt; len=2048 ;;
        args) dict=args; len=1024 ;;
        *) echo "run.sh: unknown target $t" >&2; exit 2 ;;
    esac
    # Only the container targets have a checksum-off twin (prompt and args read no container).
    variants=""
    [ -x "$B/fuzz_${t}_nocrc" ] && variants=_nocrc
    # The two variants of a target run side by side (CI has 2 cores), then both rows print.
    for v in "" $variants; do
        name=$t$v
        mkdir -p "$B/corpus/$name" "$B/crashes/$name"
        ( rc=0
          $NICE "$B/fuzz_$name" -max_total_time="$SECS" -print_final_stats=1 -timeout=20 -rss_limit_mb=2048 \
              -max_len=$len -dict="test/fuzz/dict/$dict.dict" -artifact_prefix="$B/crashes/$name/" \
              "$B/corpus/$name" "$B/seeds/$t" > "$B/logs/$name.log" 2>&1 || rc=$?
          echo $rc > "$B/logs/$name.rc" ) &
    done
    wait
    for v in "" $variants; do
        name=$t$v
        log=$B/logs/$name.log
        rc=$(cat "$B/logs/$name.rc")
        execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
        speed=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log" | tail -1)
        cov=$(grep -o 'cov: [0-9]*' "$log" | tail -1 | cut -d' ' -f2)
        ft=$(grep -o 'ft: [0-9]*' "$log" | tail -1 | cut -d' ' -f2)
        ncorp=$(ls "$B/corpus/$name" | wc -l)
        ncrash=$(ls "$B/crashes/$name" | wc -l)
        printf '%-16s %12s %9s %7s %7s %7s %s\n' "$name" "${execs:-?}" "${speed:-?}" "${cov:-?}" "${ft:-?}" "$ncorp" \
            "$ncrash$( [ "$rc" -ne 0 ] && echo " (exit $rc, see $log)")"
        [ "$rc" -eq 0 ] && [ "$ncrash" -eq 0 ] || status=1
    done
done
exit $status
