#!/bin/sh
# The benchmark suite behind `make bench` (never part of the tests):
#   - bench_methods on the bronchus and colon phantoms at the paper's sizes
#     and on the tube phantom (the bronchus's grid, a lumen that bends out
#     of sight): Table 3, Tables 1-2, instruction sets and threads; and on
#     the real chest CT of ../shared/data when it is there (Table 3 and
#     scaling);
#   - roofline: the bare sampling rate of one core;
#   - summary.py: bench/results/summary.md (and roofline_fraction.csv);
#   - plot.py: PNG figures, when python3 has matplotlib (make bench-deps);
#   - the VTK peer benchmark, when python3 has vtk and bench/vtk_peer.sh is
#     there.
# Usage: sh bench/run.sh BUILD_DIR
# Environment: BENCH_QUICK=1 (6 frames, 1 rep, results in BUILD_DIR/bench-quick
# unless BENCH_OUT is set), BENCH_OUT=DIR, BENCH_FRAMES=N, BENCH_REPS=N (Table
# 3 reps), EC_PHANTOMS=DIR (default phantoms), EC_DATA=DIR (default
# ../shared/data), CC and BENCH_CFLAGS (recorded in machine.csv).
B=${1:-build}
PH=${EC_PHANTOMS:-phantoms}
DATA=${EC_DATA:-../shared/data}
if [ "${BENCH_QUICK:-0}" = 1 ]; then
    OUT=${BENCH_OUT:-$B/bench-quick}
    FR=${BENCH_FRAMES:-6}; R3=${BENCH_REPS:-1}; RG=1; RS=1; RFM=2; RFR=2
    SZ="--sizes 256,512 --size-frames 2"
else
    OUT=${BENCH_OUT:-bench/results}
    FR=${BENCH_FRAMES:-40}; R3=${BENCH_REPS:-2}; RG=1; RS=1; RFM=8; RFR=5
    SZ="--sizes 256,512,1024 --size-frames 6"
fi
mkdir -p "$OUT" "$PH" || exit 1
# old results of this suite (not those of make trade or make bench-vtk)
for f in "$OUT"/*.csv "$OUT"/*.png; do
    case "${f##*/}" in vtk*|trade*) ;; *) rm -f "$f" ;; esac
done
rm -f "$OUT"/summary.md "$OUT"/log.txt
LOG=$OUT/log.txt
fail=0

# run CMD...: output to the terminal and the log; a failure is remembered
run() {
    { "$@" 2>&1; echo $? > "$OUT/.rc"; } | tee -a "$LOG"
    [ "$(cat "$OUT/.rc")" = 0 ] || fail=1
    rm -f "$OUT/.rc"
}
say() { echo "$@" | tee -a "$LOG"; }

for n in bronchus colon tube; do
    [ -f "$PH/$n.nrrd" ] || "$B/endocast-phantom" "$n" "$PH" || exit 1
done

{
    echo "key,value"
    echo "date,$(date -u '+%Y-%m-%d %H:%M UTC')"
    echo "cpu,$(grep -m1 'model name' /proc/cpuinfo | sed 's/.*: //; s/,/ /g')"
    echo "cores,$(nproc 2>/dev/null || echo unknown)"
    echo "compiler,$(${CC:-cc} --version 2>/dev/null | head -1 | sed 's/,/ /g')"
    echo "cflags,$(echo "${BENCH_CFLAGS:--O3 -g} -ffp-contract=off" | sed 's/,/ /g')"
    echo "kernel,$(uname -sr)"
    echo "commit,$(git rev-parse --short HEAD 2>/dev/null || echo unknown)$(git diff --quiet HEAD -- . ':(exclude)bench/results' 2>/dev/null || echo ' (with local changes)')"
    echo "load_start,$(cut -d' ' -f1-3 /proc/loadavg)"
    echo "quick,${BENCH_QUICK:-0}"
} > "$OUT/machine.csv"
t0=$(date +%s)

COMMON="--out $OUT --frames $FR --reps $R3 --grid-reps $RG --scaling-reps $RS --size 256 $SZ"
say "== bronchus phantom (paper: 256x256x283, 0.703x0.703x1.0 mm)"
run "$B/bench/bench_methods" "$PH/bronchus.nrrd" "$PH/bronchus.path" "$PH/bronchus.tf" \
    --scene bronchus --step 0.3515 $COMMON
say "== colon phantom (paper: 512x512x127, 0.553x0.553x1.0 mm)"
run "$B/bench/bench_methods" "$PH/colon.nrrd" "$PH/colon.path" "$PH/colon.tf" \
    --scene colon --step 0.2765 $COMMON
say "== tube phantom (256x256x283, 0.703x0.703x1.0 mm, a coiled, bending lumen)"
run "$B/bench/bench_methods" "$PH/tube.nrrd" "$PH/tube.path" "$PH/tube.tf" \
    --scene tube --step 0.3515 $COMMON
CT=$DATA/chest_ct_512x512x141.nrrd
ROOF_CT=
if [ -f "$CT" ]; then
    say "== real chest CT, trachea to right main bronchus (step 0.4 mm)"
    run "$B/bench/bench_methods" "$CT" bench/chest_ct.path bench/chest_ct.tf \
        --scene chest_ct --step 0.4 --only table3,scaling,sizes $COMMON
    ROOF_CT="--volume chest_ct $CT bench/chest_ct.tf"
else
    say "== real chest CT: skipped ($CT not found)"
fi
say "== sampling roofline"
run "$B/bench/roofline" --csv "$OUT/roofline.csv" --tf bench/chest_ct.tf \
    --msamples $RFM --reps $RFR \
    --volume bronchus "$PH/bronchus.nrrd" "$PH/bronchus.tf" \
    --volume colon "$PH/colon.nrrd" "$PH/colon.tf" \
    --volume tube "$PH/tube.nrrd" "$PH/tube.tf" $ROOF_CT
echo "load_end,$(cut -d' ' -f1-3 /proc/loadavg)" >> "$OUT/machine.csv"
echo "wall_s,$(( $(date +%s) - t0 ))" >> "$OUT/machine.csv"

# py_with MODULE: the first of $PYTHON, python3, /usr/bin/python3 that can
# import MODULE (a python3 of pyenv or a venv does not see the Debian
# packages that make bench-deps installs)
py_with() {
    for p in ${PYTHON:-} python3 /usr/bin/python3; do
        command -v "$p" >/dev/null 2>&1 && "$p" -c "import $1" >/dev/null 2>&1 &&
            { echo "$p"; return 0; }
    done
    return 1
}
PY=$(py_with csv) || PY=
if [ -n "$PY" ]; then
    # plots first: the summary links the figures that exist
    if PYM=$(py_with matplotlib); then
        run "$PYM" bench/plot.py "$OUT"
    else
        say "plots: skipped (python3 has no matplotlib: make bench-deps)"
    fi
    run "$PY" bench/summary.py "$OUT"
else
    say "summary and plots: skipped (no python3)"
fi

if [ -f bench/vtk_peer.sh ] && { [ -x "$B/vtk-venv/bin/python" ] || py_with vtk >/dev/null; }; then
    say "== VTK peer"
    run sh bench/vtk_peer.sh "$B" "$OUT"
else
    say "VTK peer: skipped (run make bench-vtk)"
fi

say "bench: results in $OUT ($(( $(date +%s) - t0 )) s)"
[ $fail = 0 ] || { say "bench: FAILED (see above)"; exit 1; }
