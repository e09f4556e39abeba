#!/bin/sh
# SPDX-License-Identifier: MIT
#
# endocast demo (run by `make demo`, or `sh examples/demo.sh BUILD_DIR`):
# generates the bronchus and colon phantoms into ./phantoms (once), then
# flies through the bronchus with the progressive method, 40 frames of
# 256x256 at 90 degrees, every frame also rendered by brute force on the
# same renderer; then once more, every frame beside brute force with the
# field gradient; and prints the renderer's summary and one line of
# medians: the default against brute force in the same gradient mode
# (bitwise compared) and against brute force with field (the reference
# gradient: another image), each ratio from renders made side by side.
# Writes
#   out/bronchus/frame_NNNN.png          the fly-through
#   out/bronchus/levels/frame_NNNN_LK.png each progressive level K
#   out/bronchus/stats.json              per-frame and per-level statistics
#   out/bronchus/stats_brute_field.json  those of the run beside field
#   out/bronchus/still.exr               one frame as float R,G,B,A,Z,S
#   out/bronchus/still_depth.png         its depth image
#   out/colon/still.png                  one frame of the colon phantom
# Any failure stops the script with a non-zero status.
set -e

B=${1:-build}
R="$B/endocast-render"
P="$B/endocast-phantom"
FRAMES=40

die() {
    echo "demo: $*" >&2
    exit 1
}

[ -x "$R" ] || die "$R not found (build it first: make)"
[ -x "$P" ] || die "$P not found (build it first: make)"

mkdir -p phantoms
for name in bronchus colon; do
    if [ -f "phantoms/$name.nrrd" ] && [ -f "phantoms/$name.path" ] &&
       [ -f "phantoms/$name.tf" ]; then
        echo "demo: phantoms/$name.* already there"
    else
        echo "demo: generating phantoms/$name.*"
        "$P" "$name" phantoms || die "$P $name phantoms failed"
        for ext in nrrd path tf; do
            [ -f "phantoms/$name.$ext" ] ||
                die "$P did not write phantoms/$name.$ext"
        done
    fi
done

# Camera k (0-based) of a path file as "--eye X,Y,Z --dir X,Y,Z --up X,Y,Z".
camera_args() {
    awk -v want="$2" '
        { sub(/#.*/, "") }
        NF == 9 {
            if (n++ == want) {
                printf "--eye %s,%s,%s --dir %s,%s,%s --up %s,%s,%s\n",
                       $1, $2, $3, $4, $5, $6, $7, $8, $9
                found = 1
                exit
            }
        }
        END { if (!found) exit 1 }' "$1"
}

count_cameras() {
    awk '{ sub(/#.*/, "") } NF == 9 { n++ } END { print n + 0 }' "$1"
}

rm -rf out/bronchus out/colon
mkdir -p out/bronchus/levels out/colon

n=$(count_cameras phantoms/bronchus.path)
[ "$n" -ge 1 ] || die "phantoms/bronchus.path has no cameras"
frames=$FRAMES
if [ "$n" -lt "$frames" ]; then
    echo "demo: phantoms/bronchus.path has only $n cameras; rendering $n frames"
    frames=$n
fi

echo "demo: progressive fly-through of the bronchus, $frames frames 256x256, compared with brute force"
summary=$("$R" --volume phantoms/bronchus.nrrd --tf phantoms/bronchus.tf \
    --path phantoms/bronchus.path --frames "$frames" --size 256x256 --fov 90 \
    --method progressive --ns 4 --compare brute \
    --out out/bronchus/frame.png --levels out/bronchus/levels/frame \
    --stats out/bronchus/stats.json) || die "fly-through failed"
[ -f out/bronchus/frame_0000.png ] || die "no frames written"
[ -f out/bronchus/stats.json ] || die "no stats written"

# One frame from the middle of the path: float EXR and depth image.
mid=$((n / 2))
cam=$(camera_args phantoms/bronchus.path "$mid") ||
    die "cannot read camera $mid of phantoms/bronchus.path"
if "$R" --version | grep -q 'exr on'; then
    # shellcheck disable=SC2086 # $cam is split on purpose
    "$R" --volume phantoms/bronchus.nrrd --tf phantoms/bronchus.tf $cam \
        --size 256x256 --fov 90 --out out/bronchus/still.exr \
        --depth out/bronchus/still_depth.png --quiet ||
        die "EXR frame failed"
    [ -f out/bronchus/still.exr ] || die "no EXR written"
else
    echo "demo: EXR writer not built (apt-get install libopenexr-dev); writing PNG instead"
    # shellcheck disable=SC2086
    "$R" --volume phantoms/bronchus.nrrd --tf phantoms/bronchus.tf $cam \
        --size 256x256 --fov 90 --out out/bronchus/still.png \
        --depth out/bronchus/still_depth.png --quiet || die "still frame failed"
fi
[ -f out/bronchus/still_depth.png ] || die "no depth image written"

# One frame of the colon.
nc=$(count_cameras phantoms/colon.path)
[ "$nc" -ge 1 ] || die "phantoms/colon.path has no cameras"
cam=$(camera_args phantoms/colon.path $((nc / 2))) ||
    die "cannot read a camera of phantoms/colon.path"
# shellcheck disable=SC2086
"$R" --volume phantoms/colon.nrrd --tf phantoms/colon.tf $cam \
    --size 256x256 --fov 90 --out out/colon/still.png --quiet ||
    die "colon frame failed"

# Brute force with the reference gradient (field) on the same frames: the
# baseline a user compares the default against; another image whenever the
# default gradient is not field, so only its time is compared. It is
# rendered frame by frame beside the default again (--compare), so that the
# ratio is of renders made side by side, not of runs made a minute apart.
"$R" --volume phantoms/bronchus.nrrd --tf phantoms/bronchus.tf \
    --path phantoms/bronchus.path --frames "$frames" --size 256x256 --fov 90 \
    --method progressive --ns 4 --compare brute --compare-gradient field \
    --stats out/bronchus/stats_brute_field.json \
    --quiet || die "brute force with gradient field failed"

# totals KEY FILE: a number from the "totals" line of a stats JSON
totals() {
    awk -v k="\"$1\":" '/"totals"/ { for (i = 1; i <= NF; i++) if ($i == k) {
        v = $(i + 1); sub(/[,}]$/, "", v); print v; exit } }' "$2"
}
grad=$(awk -F'"' '/^  "gradient":/ { print $4; exit }' out/bronchus/stats.json)
p_ms=$(totals median_ms out/bronchus/stats.json)
b_ms=$(totals compare_median_ms out/bronchus/stats.json)
same=$(totals identical_frames out/bronchus/stats.json)
f_ms=$(totals compare_median_ms out/bronchus/stats_brute_field.json)
pf_ms=$(totals median_ms out/bronchus/stats_brute_field.json)
[ -n "$p_ms" ] && [ -n "$b_ms" ] && [ -n "$f_ms" ] && [ -n "$pf_ms" ] &&
    [ -n "$same" ] ||
    die "cannot read the medians from the stats"
if [ "$same" = "$frames" ]; then img="same image, bit for bit"
else img="images differ in $((frames - same)) of $frames frames"; fi
echo "demo: images in out/bronchus (frame_NNNN.png, levels/, still.*) and out/colon"
echo "$summary"
awk -v p="$p_ms" -v b="$b_ms" -v f="$f_ms" -v pf="$pf_ms" -v g="$grad" -v img="$img" -v n="$frames" 'BEGIN {
    printf "demo: %d frames 256x256, median ms/frame: progressive (gradient %s) %.1f; ", n, g, p
    printf "against brute force with gradient %s %.1f: %.2fx faster (%s); ", g, b, b / p, img
    printf "against brute force with gradient field %.1f, beside progressive at %.1f: ", f, pf
    printf "%.2fx faster (another gradient, another image)\n", f / pf }'

