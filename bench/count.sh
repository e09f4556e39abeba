#!/bin/sh
# SPDX-License-Identifier: MIT
#
# make count: instructions a ray of a frame's steady cost, counted by
# callgrind (repeatable, unlike time on a shared machine). For each
# configuration the CLI renders the bronchus phantom's path (3 frames at
# 128x128, one thread, AVX2 where the CPU has it, else the best ISA) with
# --repeat 1 and with --repeat 2, callgrind counting only inside
# ec_render_run; the difference is one render of every frame, divided by
# its rays (every pixel of every frame is one ray). Prints one line per
# configuration: default (progressive, gradient voxel), brute (voxel) and
# brute with gradient field, and fails when the default is above
# COUNT_MAX instructions a ray (default 2600).
#
#   sh bench/count.sh BUILD_DIR [PHANTOM_DIR]
set -e
B=${1:-build}
PH=${2:-phantoms}
MAX=${COUNT_MAX:-2600}
R="$B/endocast-render"
W=128
H=128
FRAMES=3
command -v valgrind >/dev/null 2>&1 || {
    echo "count: valgrind not found (apt-get install valgrind)" >&2
    exit 2
}
[ -x "$R" ] || { echo "count: $R not found (make first)" >&2; exit 2; }
if [ ! -f "$PH/bronchus.nrrd" ]; then
    mkdir -p "$PH"
    "$B/endocast-phantom" bronchus "$PH" >/dev/null
fi
ISA=avx2
"$R" --volume "$PH/bronchus.nrrd" --tf "$PH/bronchus.tf" --size 8x8 \
    --isa avx2 --quiet >/dev/null 2>&1 || ISA=auto
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT INT TERM

# count NAME REPEAT ARGS...: Ir inside ec_render_run
count() {
    name=$1
    rep=$2
    shift 2
    valgrind --tool=callgrind --toggle-collect=ec_render_run \
        --callgrind-out-file="$TMP/$name.$rep.out" \
        "$R" --volume "$PH/bronchus.nrrd" --tf "$PH/bronchus.tf" \
        --path "$PH/bronchus.path" --frames $FRAMES --size ${W}x$H \
        --threads 1 --isa $ISA --repeat "$rep" --quiet "$@" \
        >"$TMP/$name.$rep.log" 2>&1 || {
        cat "$TMP/$name.$rep.log" >&2
        echo "count: callgrind run $name --repeat $rep failed" >&2
        exit 1
    }
    awk '/^summary:/ { print $2 }' "$TMP/$name.$rep.out"
}

RAYS=$((W * H * FRAMES))
echo "count: bronchus phantom, $FRAMES path frames at ${W}x$H, isa $ISA, 1 thread; instructions a ray (callgrind, ec_render_run, --repeat 2 minus --repeat 1, $RAYS rays)"
fail=0
for cfg in "default" "brute:--method brute" \
           "brute_field:--method brute --gradient field"; do
    name=${cfg%%:*}
    args=
    case $cfg in *:*) args=${cfg#*:} ;; esac
    # shellcheck disable=SC2086
    c1=$(count "$name" 1 $args)
    # shellcheck disable=SC2086
    c2=$(count "$name" 2 $args)
    per=$(awk -v a="$c1" -v b="$c2" -v n="$RAYS" \
        'BEGIN { printf "%.0f", (b - a) / n }')
    printf '%-12s %6s instructions a ray\n' "$name" "$per"
    if [ "$name" = default ] && [ "$per" -gt "$MAX" ]; then
        echo "count: default $per > $MAX instructions a ray" >&2
        fail=1
    fi
done
exit $fail
