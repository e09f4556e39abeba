#!/bin/sh
# Runs the method benchmarks (bench/bench_methods.c): the bronchus and colon
# phantoms at the paper's sizes, and the real chest CT of ../shared/data when
# it is there. Usage: sh bench/run.sh BUILD_DIR [extra bench_methods options]
set -e
B=${1:-build}
[ $# -gt 0 ] && shift
PH=${EC_PHANTOMS:-phantoms}
mkdir -p "$PH"
for n in bronchus colon; do
    [ -f "$PH/$n.nrrd" ] || "$B/endocast-phantom" "$n" "$PH"
done
echo "== bronchus phantom (paper: 256x256x283, 0.703x0.703x1.0 mm)"
"$B/bench/bench_methods" "$PH/bronchus.nrrd" "$PH/bronchus.path" "$PH/bronchus.tf" --grid "$@"
echo "== colon phantom (paper: 512x512x127, 0.553x0.553x1.0 mm)"
"$B/bench/bench_methods" "$PH/colon.nrrd" "$PH/colon.path" "$PH/colon.tf" --grid "$@"
CT=../shared/data/chest_ct_512x512x141.nrrd
if [ -f "$CT" ]; then
    echo "== real chest CT, trachea to right main bronchus (step 0.4 mm)"
    "$B/bench/bench_methods" "$CT" bench/chest_ct.path bench/chest_ct.tf --step 0.4 "$@"
else
    echo "== real chest CT: skipped ($CT not found)"
fi
