#!/bin/sh
# SPDX-License-Identifier: MIT
# Runs libFuzzer targets one after the other (make fuzz, make fuzz-smoke):
#   sh tests/fuzz/run.sh BUILD_DIR SECONDS TARGET...
# BUILD_DIR/fuzz/TARGET is run for SECONDS seconds on BUILD_DIR/corpus/TARGET,
# a working copy that the seeds of tests/fuzz/corpus/TARGET are added to
# (new inputs stay there). Logs go to BUILD_DIR/logs/TARGET.log, crashing
# inputs to BUILD_DIR/artifacts/TARGET/. Prints the executions and the
# coverage of each target; exits non-zero if any target failed (crash, leak,
# timeout, out of memory, sanitizer report). FUZZ_ARGS adds libFuzzer flags.
set -u
if [ $# -lt 3 ]; then
    echo "usage: $0 BUILD_DIR SECONDS TARGET..." >&2
    exit 2
fi
dir=$1
secs=$2
shift 2
here=$(cd "$(dirname "$0")" && pwd)
# Sanitizer reports with their stacks.
UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1}
export UBSAN_OPTIONS
fail=0
summary=""

for t in "$@"; do
    bin=$dir/fuzz/$t
    work=$dir/corpus/$t
    art=$dir/artifacts/$t
    log=$dir/logs/$t.log
    if [ ! -x "$bin" ]; then
        echo "fuzz: $bin missing (make fuzz-build)" >&2
        fail=1
        summary="$summary$t: not built
"
        continue
    fi
    mkdir -p "$work" "$art" "$dir/logs"
    if [ -d "$here/corpus/$t" ]; then
        for f in "$here/corpus/$t"/*; do
            [ -f "$f" ] && cp -n "$f" "$work/"
        done
    fi
    # Per target: the largest input and the dictionary.
    case $t in
    fuzz_nrrd) opts="-max_len=32768 -dict=$here/nrrd.dict" ;;
    fuzz_tf | fuzz_path) opts="-max_len=4096 -dict=$here/text.dict" ;;
    *) opts="-max_len=4096" ;;
    esac
    echo "== $t: $secs s, log $log"
    # shellcheck disable=SC2086
    "$bin" $opts -max_total_time="$secs" -timeout=10 -rss_limit_mb=2048 \
        -print_final_stats=1 -artifact_prefix="$art/" ${FUZZ_ARGS:-} \
        "$work" </dev/null >"$log" 2>&1
    rc=$?
    runs=$(sed -n 's/^Done \([0-9][0-9]*\) runs.*/\1/p' "$log" | tail -n 1)
    last=$(grep '^#[0-9].*cov: ' "$log" | tail -n 1)
    cov=$(printf '%s\n' "$last" | sed -n 's/.*cov: \([0-9][0-9]*\).*/\1/p')
    ft=$(printf '%s\n' "$last" | sed -n 's/.*ft: \([0-9][0-9]*\).*/\1/p')
    # No "Done" line after a crash: the last stats line's count.
    [ -n "$runs" ] || runs=$(printf '%s\n' "$last" | sed -n 's/^#\([0-9][0-9]*\).*/\1/p')
    files=$(find "$work" -type f | wc -l | tr -d ' ')
    line="$t: ${runs:-?} runs, cov ${cov:-?}, ft ${ft:-?}, corpus $files files"
    if [ $rc -ne 0 ]; then
        fail=1
        line="$line: FAILED (exit $rc)"
        echo "---- $t failed (exit $rc); end of $log:"
        tail -n 60 "$log"
        echo "---- inputs kept in $art/:"
        ls -l "$art/"
    fi
    summary="$summary$line
"
done

echo "== fuzz summary ($secs s a target)"
printf '%s' "$summary"
if [ $fail -ne 0 ]; then
    echo "fuzz: FAILED"
    exit 1
fi
echo "fuzz: no target failed"
