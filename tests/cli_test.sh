#!/bin/sh
# SPDX-License-Identifier: MIT
#
# Tests of the endocast-render command line (run by `make check`, or
# `sh tests/cli_test.sh BUILD_DIR`). Generates a small bronchus phantom in a
# temporary directory and checks: PNG and EXR output, a 3-frame fly-through
# with --stats (JSON shape), per-level images, that progressive and brute
# force write identical images (cmp, and --compare), that the distance
# method runs and reports its map, that a small tube phantom is written
# (three files, the same for the same seed) and renders the same with
# progressive and brute force, and that bad input (to endocast-render and
# endocast-phantom) gives a non-zero exit with a message on stderr instead
# of a crash.
# Prints "cli: N passed, M failed" and exits non-zero if any test failed.

B=${1:-build}
R="$B/endocast-render"
P="$B/endocast-phantom"
pass=0
fail=0
skip=0

ok() {
    pass=$((pass + 1))
    [ -z "$CLI_VERBOSE" ] || echo "ok: $1"
}
bad() {
    fail=$((fail + 1))
    echo "FAIL: $1" >&2
    if [ -s "$T/err" ]; then sed 's/^/    stderr: /' "$T/err" >&2; fi
}
finish() {
    if [ "$skip" -gt 0 ]; then echo "cli: $skip skipped"; fi
    echo "cli: $pass passed, $fail failed"
    [ "$fail" -eq 0 ]
    exit $?
}

T=$(mktemp -d "${TMPDIR:-/tmp}/endocast-cli.XXXXXX") || {
    echo "cli: mktemp failed" >&2
    echo "cli: 0 passed, 1 failed"
    exit 1
}
trap 'rm -rf "$T"' EXIT
trap 'exit 1' INT TERM

if [ ! -x "$R" ] || [ ! -x "$P" ]; then
    echo "cli: $R or $P not built" >&2
    fail=1
    finish
fi

# --- phantom ------------------------------------------------------------
if "$P" bronchus "$T" --small >"$T/out" 2>"$T/err"; then
    :
else
    echo "cli: endocast-phantom --small failed, using the full-size phantom"
    "$P" bronchus "$T" >"$T/out" 2>"$T/err" || {
        bad "endocast-phantom bronchus"
        finish
    }
fi
V="$T/bronchus.nrrd"
TF="$T/bronchus.tf"
PATHF="$T/bronchus.path"
for f in "$V" "$TF" "$PATHF"; do
    [ -f "$f" ] || { bad "phantom file $f missing"; finish; }
done

# Camera k of the path as --eye/--dir/--up arguments.
cam=$(awk -v want=1 '
    { sub(/#.*/, "") }
    NF == 9 { if (n++ == want) {
        printf "--eye %s,%s,%s --dir %s,%s,%s --up %s,%s,%s\n",
               $1, $2, $3, $4, $5, $6, $7, $8, $9; exit } }' "$PATHF")
ncams=$(awk '{ sub(/#.*/, "") } NF == 9 { n++ } END { print n + 0 }' "$PATHF")
[ -n "$cam" ] || cam="--eye 0,0,0"
BASE="--volume $V --tf $TF --size 48x40"

# run NAME CMD...: the command must succeed.
run() {
    name=$1
    shift
    if "$@" >"$T/out" 2>"$T/err"; then ok "$name"; return 0; fi
    bad "$name (exit $?)"
    return 1
}

# fails NAME CODE CMD...: the command must exit with CODE (1 run time,
# 2 usage) and print "endocast-render: ..." on stderr.
fails() {
    name=$1
    want=$2
    shift 2
    "$@" >"$T/out" 2>"$T/err"
    rc=$?
    if [ "$rc" -ne "$want" ]; then
        bad "$name: exit $rc, expected $want"
    elif ! grep -q '^endocast-render: ' "$T/err"; then
        bad "$name: no message on stderr"
    else
        ok "$name"
    fi
}

is_png() {
    [ -s "$1" ] && [ "$(od -An -tx1 -N4 "$1" | tr -d ' \n')" = "89504e47" ]
}

# --- basics -------------------------------------------------------------
if run "--help" "$R" --help; then
    grep -q -- '--volume' "$T/out" || bad "--help text"
fi
run "--version" "$R" --version
have_exr=0
grep -q 'exr on' "$T/out" && have_exr=1

# shellcheck disable=SC2086 # $BASE and $cam are split on purpose
if run "PNG frame" "$R" $BASE $cam --out "$T/a.png"; then
    if is_png "$T/a.png"; then ok "PNG signature"; else bad "PNG signature"; fi
    grep -q 'endocast-render: 1 frame 48x40 progressive' "$T/out" ||
        bad "summary line: $(cat "$T/out")"
fi

# shellcheck disable=SC2086
run "default camera" "$R" $BASE --out "$T/default.png" --quiet
[ ! -s "$T/out" ] || bad "--quiet printed on stdout"

if [ "$have_exr" -eq 1 ]; then
    # shellcheck disable=SC2086
    if run "EXR frame" "$R" $BASE $cam --out "$T/a.exr" --depth "$T/z.png"; then
        if [ "$(od -An -tx1 -N4 "$T/a.exr" | tr -d ' \n')" = "762f3101" ]; then
            ok "EXR magic"
        else
            bad "EXR magic"
        fi
        if is_png "$T/z.png"; then ok "depth PNG"; else bad "depth PNG"; fi
    fi
else
    echo "cli: EXR writer not built, EXR test skipped"
    skip=$((skip + 1))
fi

# --- fly-through with stats --------------------------------------------
if [ "$ncams" -ge 3 ]; then
    # shellcheck disable=SC2086
    if run "3-frame path" "$R" $BASE --path "$PATHF" --frames 3 \
        --out "$T/fly.png" --stats "$T/s.json" --levels "$T/lv"; then
        for i in 0000 0001 0002; do
            is_png "$T/fly_$i.png" || bad "frame fly_$i.png missing"
            is_png "$T/lv_${i}_L0.png" || bad "level image lv_${i}_L0.png"
        done
        [ ! -e "$T/fly_0003.png" ] || bad "a 4th frame was written"
        # The last level has interval 1.
        nl=$(ls "$T"/lv_0000_L*.png 2>/dev/null | wc -l)
        [ "$nl" -ge 2 ] || bad "progressive ns 4 wrote $nl level images"
        if awk '
            { text = text $0 "\n" }
            END {
                if (text !~ /^[ \t\n]*\{/) exit 1
                if (text !~ /"frames"[ \t\n]*:[ \t\n]*\[/) exit 1
                n = split(text, parts, /"levels"[ \t\n]*:[ \t\n]*\[/)
                if (n - 1 != 3) exit 1
                for (k = 2; k <= n; k++) {
                    seg = parts[k]
                    if (seg !~ /"interval"[ \t\n]*:[ \t\n]*[0-9]+/) exit 1
                    if (seg !~ /"rays"[ \t\n]*:[ \t\n]*[0-9]+/) exit 1
                    if (seg !~ /"samples"[ \t\n]*:[ \t\n]*[0-9]+/) exit 1
                    if (seg !~ /"skipped"[ \t\n]*:[ \t\n]*[0-9]+/) exit 1
                    if (seg !~ /"ms"[ \t\n]*:[ \t\n]*[0-9]+\.[0-9]+/) exit 1
                }
                m = split(parts[1], q, /"ms"[ \t\n]*:[ \t\n]*[0-9]/)
                if (m < 2) exit 1
                if (text ~ /nan|inf/) exit 1
                if (gsub(/\{/, "{", text) != gsub(/\}/, "}", text)) exit 1
                if (gsub(/\[/, "[", text) != gsub(/\]/, "]", text)) exit 1
            }' "$T/s.json"; then
            ok "stats JSON shape"
        else
            bad "stats JSON shape: $(head -c 400 "$T/s.json")"
        fi
        if command -v python3 >/dev/null 2>&1; then
            if python3 -c 'import json,sys
d = json.load(open(sys.argv[1]))
assert len(d["frames"]) == 3
for f in d["frames"]:
    assert f["ms"] >= 0 and f["levels"][-1]["interval"] == 1
    for l in f["levels"]:
        assert set(("interval","rays","samples","skipped","ms")) <= set(l)
' "$T/s.json" 2>"$T/err"; then ok "stats JSON parses"; else bad "stats JSON parses"; fi
        fi
    fi
else
    echo "cli: path has $ncams cameras, 3-frame test skipped"
    skip=$((skip + 1))
fi

# --- lossless: progressive vs brute -------------------------------------
# shellcheck disable=SC2086
run "brute frame" "$R" $BASE $cam --method brute --out "$T/brute.png" &&
    run "block frame" "$R" $BASE $cam --method block --out "$T/block.png" &&
    run "ideal frame" "$R" $BASE $cam --method ideal --out "$T/ideal.png" &&
    run "distance frame" "$R" $BASE $cam --method distance --out "$T/distance.png" &&
    run "ns 16 frame" "$R" $BASE $cam --ns 16 --out "$T/ns16.png" &&
    run "2 threads frame" "$R" $BASE $cam --threads 2 --out "$T/thr.png" &&
    run "all cores frame" "$R" $BASE $cam --threads 0 --out "$T/thr0.png" &&
    run "scalar frame" "$R" $BASE $cam --isa scalar --out "$T/scalar.png" && {
    for m in brute block ideal distance ns16 thr thr0 scalar; do
        if cmp -s "$T/a.png" "$T/$m.png"; then
            ok "progressive == $m (cmp)"
        else
            bad "progressive and $m PNGs differ"
        fi
    done
}
# shellcheck disable=SC2086
if run "--compare brute" "$R" $BASE --path "$PATHF" --frames 2 \
    --compare brute --repeat 2; then
    if grep -Eq 'brute [0-9.]+ ms, [0-9.]+x (faster|slower)\).*images identical: yes$' "$T/out"; then
        ok "--compare reports identical images"
    else
        bad "--compare summary: $(cat "$T/out")"
    fi
fi

# --- tube phantom ---------------------------------------------------------
# A small tube: its three files, 40 cameras clear of the wall (no warning),
# the same files for the same seed and another volume for another seed,
# and progressive == brute force on its bending lumen.
TD="$T/tube"
if run "endocast-phantom tube --small" "$P" tube "$TD" --small --seed 3; then
    for f in "$TD/tube.nrrd" "$TD/tube.path" "$TD/tube.tf"; do
        if [ -s "$f" ]; then ok "tube file ${f##*/}"; else bad "tube file ${f##*/} missing"; fi
    done
    if [ -s "$T/err" ]; then bad "tube phantom warned on stderr"; else ok "tube cameras clear"; fi
    grep -q '^sizes: 128 128 142$' "$TD/tube.nrrd" &&
        grep -q '^type: short$' "$TD/tube.nrrd" && ok "tube NRRD header" ||
        bad "tube NRRD header: $(awk '/^$/ { exit } { print }' "$TD/tube.nrrd" | tr '\n' ' ')"
    n=$(awk '{ sub(/#.*/, "") } NF == 9 { n++ } END { print n + 0 }' "$TD/tube.path")
    if [ "$n" -eq 40 ]; then ok "tube path: 40 cameras"; else bad "tube path: $n cameras"; fi
    if run "tube, same seed" "$P" tube "$TD/again" --small --seed 3 &&
        run "tube, another seed" "$P" tube "$TD/other" --small --seed 4; then
        if cmp -s "$TD/tube.nrrd" "$TD/again/tube.nrrd" &&
            cmp -s "$TD/tube.path" "$TD/again/tube.path"; then
            ok "tube: same seed, same files"
        else
            bad "tube: the same seed gave other files"
        fi
        if cmp -s "$TD/tube.nrrd" "$TD/other/tube.nrrd"; then
            bad "tube: another seed gave the same volume"
        else
            ok "tube: another seed, another volume"
        fi
    fi
    TB="--volume $TD/tube.nrrd --tf $TD/tube.tf --size 48x40"
    # shellcheck disable=SC2086
    if run "tube --compare brute" "$R" $TB --path "$TD/tube.path" --frames 4 \
        --compare brute; then
        grep -q 'images identical: yes$' "$T/out" ||
            bad "tube: progressive != brute: $(cat "$T/out")"
    fi
    tcam=$(awk -v want=20 '
        { sub(/#.*/, "") }
        NF == 9 { if (n++ == want) {
            printf "--eye %s,%s,%s --dir %s,%s,%s --up %s,%s,%s\n",
                   $1, $2, $3, $4, $5, $6, $7, $8, $9; exit } }' "$TD/tube.path")
    # shellcheck disable=SC2086
    run "tube frame" "$R" $TB $tcam --out "$T/tube_p.png" &&
        run "tube brute frame" "$R" $TB $tcam --method brute --out "$T/tube_b.png" && {
        if cmp -s "$T/tube_p.png" "$T/tube_b.png"; then
            ok "tube: progressive == brute (cmp)"
        else
            bad "tube: progressive and brute PNGs differ"
        fi
    }
fi

# phantom_fails NAME CMD...: endocast-phantom must exit with 2 (usage) and
# print its usage and an "endocast-phantom: ..." message on stderr.
phantom_fails() {
    name=$1
    shift
    "$@" >"$T/out" 2>"$T/err"
    rc=$?
    if [ "$rc" -ne 2 ]; then
        bad "$name: exit $rc, expected 2"
    elif ! grep -q '^endocast-phantom: ' "$T/err" ||
        ! grep -q '^usage: endocast-phantom ' "$T/err"; then
        bad "$name: no message and usage on stderr"
    else
        ok "$name"
    fi
}
if run "endocast-phantom --help" "$P" --help; then
    grep -q 'bronchus|colon|tube' "$T/out" || bad "endocast-phantom --help: no tube"
fi
phantom_fails "phantom: unknown name" "$P" tubes "$T/bad"
phantom_fails "phantom: --seed x" "$P" tube "$T/bad" --seed x
phantom_fails "phantom: --seed -1" "$P" tube "$T/bad" --seed -1
phantom_fails "phantom: --seed without value" "$P" tube "$T/bad" --seed
phantom_fails "phantom: unknown option" "$P" tube "$T/bad" --big
phantom_fails "phantom: stray argument" "$P" tube "$T/bad" extra
"$P" tube >"$T/out" 2>"$T/err"
rc=$?
if [ "$rc" -eq 2 ] && grep -q '^usage: endocast-phantom ' "$T/err"; then
    ok "phantom: no OUTDIR"
else
    bad "phantom: no OUTDIR: exit $rc"
fi
[ ! -e "$T/bad" ] || bad "phantom: a refused command created its OUTDIR"

# --- speed/accuracy settings -------------------------------------------
# shellcheck disable=SC2086
run "--eps alias" "$R" $BASE $cam --eps 0.1 --out "$T/eps.png" &&
    run "--ert 0.1" "$R" $BASE $cam --ert 0.1 --out "$T/ert.png" && {
    if cmp -s "$T/eps.png" "$T/ert.png"; then ok "--eps == --ert"; else bad "--eps and --ert differ"; fi
}
# shellcheck disable=SC2086
run "--no-shade" "$R" $BASE $cam --no-shade --out "$T/ns1.png" &&
    run "--shade off" "$R" $BASE $cam --shade off --out "$T/ns2.png" && {
    if cmp -s "$T/ns1.png" "$T/ns2.png"; then ok "--no-shade == --shade off"; else bad "--no-shade differs"; fi
    if cmp -s "$T/ns1.png" "$T/a.png"; then bad "--no-shade image equals the shaded one"; else ok "--no-shade changes the image"; fi
}
for knob in "--interp nearest" "--precision double" "--interp nearest --precision double --no-shade" \
    "--only alpha" "--only depth"; do
    # shellcheck disable=SC2086
    if run "$knob --compare brute" "$R" $BASE --path "$PATHF" --frames 2 $knob --compare brute; then
        grep -q 'images identical: yes$' "$T/out" || bad "$knob: progressive != brute: $(cat "$T/out")"
    fi
done
# shellcheck disable=SC2086
run "nearest frame" "$R" $BASE $cam --interp nearest --out "$T/near.png" && {
    if cmp -s "$T/near.png" "$T/a.png"; then bad "nearest image equals trilinear"; else ok "nearest changes the image"; fi
}
# shellcheck disable=SC2086
run "depth of a full render" "$R" $BASE $cam --depth "$T/zfull.png" &&
    run "--only depth" "$R" $BASE $cam --only depth --depth "$T/zonly.png" --stats "$T/zonly.json" && {
    if cmp -s "$T/zfull.png" "$T/zonly.png"; then ok "--only depth Z == full Z"; else bad "--only depth Z differs"; fi
    grep -q '"only": "depth"' "$T/zonly.json" || bad "--only depth: stats key"
}
# shellcheck disable=SC2086
run "--only alpha" "$R" $BASE $cam --only alpha --out "$T/alpha.png" --levels "$T/alv" &&
    run "--only alpha brute" "$R" $BASE $cam --only alpha --method brute --out "$T/alpha_b.png" && {
    if is_png "$T/alpha.png" && cmp -s "$T/alpha.png" "$T/alpha_b.png"; then ok "--only alpha progressive == brute"
    else bad "--only alpha images"; fi
    is_png "$T/alv_L0.png" || bad "--only alpha level image"
}
# shellcheck disable=SC2086
run "--max-level 0" "$R" $BASE $cam --ns 4 --max-level 0 --out "$T/prev.png" --stats "$T/prev.json" &&
    run "levels for --max-level" "$R" $BASE $cam --ns 4 --levels "$T/pl" && {
    if cmp -s "$T/prev.png" "$T/pl_L0.png"; then ok "--max-level 0 == level 0 image"; else bad "--max-level 0 differs from the level 0 image"; fi
    if command -v python3 >/dev/null 2>&1; then
        python3 -c 'import json,sys
d = json.load(open(sys.argv[1]))
assert d["max_level"] == 0 and len(d["frames"][0]["levels"]) == 1
assert d["frames"][0]["levels"][0]["interval"] == 4' "$T/prev.json" 2>"$T/err" &&
            ok "--max-level 0 stats" || bad "--max-level 0 stats"
    fi
}
# distance: the CLI reports the one-time map build and the map's memory
# shellcheck disable=SC2086
if run "--method distance --compare brute" "$R" $BASE --path "$PATHF" --frames 2 \
    --method distance --compare brute --stats "$T/d.json"; then
    if grep -Eq '^endocast-render: 2 frames 48x40 distance, gradient voxel: .*distance map [0-9.]+ ms [0-9.]+ MiB.*images identical: yes$' "$T/out"; then
        ok "distance summary"
    else
        bad "distance summary: $(cat "$T/out")"
    fi
    if command -v python3 >/dev/null 2>&1; then
        if python3 -c 'import json,sys
d = json.load(open(sys.argv[1]))
assert d["method"] == "distance"
assert d["distance_ms"] > 0 and d["classify_ms"] > 0 and d["distance_bytes"] > 0
assert d["totals"]["identical_frames"] == 2
' "$T/d.json" 2>"$T/err"; then ok "distance stats JSON"; else bad "distance stats JSON"; fi
    fi
fi

# gradient modes: each is lossless within itself, the modes differ from
# one another, the stats name the mode, and --compare-gradient compares
# against another mode (never "identical" then)
for g in field voxel cell; do
    # shellcheck disable=SC2086
    if run "--gradient $g --compare brute" "$R" $BASE --path "$PATHF" --frames 2 \
        --gradient $g --compare brute --stats "$T/g_$g.json"; then
        grep -q "gradient $g: .*images identical: yes\$" "$T/out" ||
            bad "--gradient $g: progressive != brute: $(cat "$T/out")"
        grep -q "\"gradient\": \"$g\"" "$T/g_$g.json" || bad "--gradient $g: stats key"
        grep -q '"gradient_bytes": 0' "$T/g_$g.json" || bad "--gradient $g: gradient_bytes"
    fi
    # shellcheck disable=SC2086
    run "--gradient $g frame" "$R" $BASE $cam --gradient $g --out "$T/grad_$g.png"
done
if cmp -s "$T/grad_field.png" "$T/grad_cell.png"; then bad "cell image equals field"; else ok "cell differs from field"; fi
if cmp -s "$T/grad_voxel.png" "$T/a.png"; then ok "default gradient is voxel"; else bad "default image differs from --gradient voxel"; fi
# shellcheck disable=SC2086
if run "--compare-gradient" "$R" $BASE $cam --gradient cell --compare brute --compare-gradient field; then
    grep -q 'brute --gradient field [0-9.]* ms.*images identical: no' "$T/out" ||
        bad "--compare-gradient summary: $(cat "$T/out")"
fi
# shellcheck disable=SC2086
fails "--gradient bogus" 2 "$R" $BASE $cam --gradient bogus

# Raw input: cut the attached data out of the NRRD when it is raw encoded.
hdr=$(awk '/^$/ { exit } { print }' "$V" 2>/dev/null)
if echo "$hdr" | grep -q '^encoding: *raw' &&
   ! echo "$hdr" | grep -q '^data file'; then
    sizes=$(echo "$hdr" | sed -n 's/^sizes: *//p')
    ntype=$(echo "$hdr" | sed -n 's/^type: *//p')
    case "$ntype" in
    uchar | "unsigned char" | uint8 | uint8_t) rt=u8; es=1 ;;
    ushort | "unsigned short" | uint16 | uint16_t) rt=u16; es=2 ;;
    short | int16 | int16_t | "signed short") rt=i16; es=2 ;;
    float) rt=f32; es=4 ;;
    *) rt= ;;
    esac
    if [ -n "$rt" ] && [ -n "$sizes" ]; then
        set -- $sizes
        bytes=$(($1 * $2 * $3 * es))
        tail -c "$bytes" "$V" >"$T/v.raw"
        run "raw volume" "$R" --volume "$T/v.raw" --dims "$1,$2,$3" \
            --type "$rt" --spacing 1,1,1 --tf "$TF" --size 16x16 \
            --out "$T/raw.png"
        fails "raw volume, wrong dims" 1 "$R" --volume "$T/v.raw" \
            --dims "$1,$2,$(($3 + 1))" --type "$rt" --tf "$TF"
    fi
else
    echo "cli: phantom NRRD not raw-attached, raw test skipped"
    skip=$((skip + 1))
fi

# --- errors -------------------------------------------------------------
printf '100 1 1 1 0.5\n50 1 1 1 0.5\n' >"$T/unsorted.tf"
printf '0 0 0 0 0\n' >"$T/one.tf"
printf 'not a volume\n' >"$T/bad.nrrd"
printf '# nothing\n' >"$T/empty.path"

fails "missing --volume file" 1 "$R" --volume "$T/nope.nrrd" --tf "$TF"
fails "missing --tf file" 1 "$R" --volume "$V" --tf "$T/nope.tf"
fails "malformed NRRD" 1 "$R" --volume "$T/bad.nrrd" --tf "$TF"
fails "unsorted TF" 1 "$R" --volume "$V" --tf "$T/unsorted.tf"
fails "one-node TF" 1 "$R" --volume "$V" --tf "$T/one.tf"
fails "missing path file" 1 "$R" --volume "$V" --tf "$TF" --path "$T/nope"
fails "empty path" 1 "$R" --volume "$V" --tf "$TF" --path "$T/empty.path"
# More frames than cameras interpolate; the first and last frames are the
# path's first and last cameras.
if run "--frames beyond the path" "$R" $BASE --path "$PATHF" \
    --frames $((2 * ncams + 1)) --stats "$T/interp.json"; then
    python3 -c '
import json, sys
d = json.load(open(sys.argv[1]))
assert len(d["frames"]) == int(sys.argv[2]), len(d["frames"])
assert all(f["camera"] == -1 for f in d["frames"])' "$T/interp.json" \
        $((2 * ncams + 1)) 2>"$T/err" && ok "interpolated frames in --stats" ||
        bad "interpolated frames in --stats"
fi
fails "unwritable --out" 1 "$R" --volume "$V" --tf "$TF" --size 8x8 \
    --out "$T/no/such/dir/x.png"
fails "parallel --dir/--up" 1 "$R" --volume "$V" --tf "$TF" --size 8x8 \
    --dir 0,1,0 --up 0,2,0
fails "zero --dir" 1 "$R" --volume "$V" --tf "$TF" --size 8x8 --dir 0,0,0

fails "no arguments" 2 "$R"
fails "no --tf" 2 "$R" --volume "$V"
fails "--size 0x5" 2 "$R" --volume "$V" --tf "$TF" --size 0x5
fails "--size 5" 2 "$R" --volume "$V" --tf "$TF" --size 5
fails "--size 5x5x" 2 "$R" --volume "$V" --tf "$TF" --size 5x5x
fails "--fov 180" 2 "$R" --volume "$V" --tf "$TF" --fov 180
fails "--fov 0" 2 "$R" --volume "$V" --tf "$TF" --fov 0
fails "--fov nan" 2 "$R" --volume "$V" --tf "$TF" --fov nan
fails "--fov 90x" 2 "$R" --volume "$V" --tf "$TF" --fov 90x
fails "--method foo" 2 "$R" --volume "$V" --tf "$TF" --method foo
fails "--compare foo" 2 "$R" --volume "$V" --tf "$TF" --compare foo
fails "--ns 3" 2 "$R" --volume "$V" --tf "$TF" --ns 3
fails "--ns 2048" 2 "$R" --volume "$V" --tf "$TF" --ns 2048
fails "--ns 0" 2 "$R" --volume "$V" --tf "$TF" --ns 0
fails "--step -1" 2 "$R" --volume "$V" --tf "$TF" --step -1
fails "--ert 1" 2 "$R" --volume "$V" --tf "$TF" --ert 1
fails "--shade maybe" 2 "$R" --volume "$V" --tf "$TF" --shade maybe
fails "--leaf 1" 2 "$R" --volume "$V" --tf "$TF" --leaf 1
fails "--threads -1" 2 "$R" --volume "$V" --tf "$TF" --threads -1
fails "--isa bogus" 2 "$R" --volume "$V" --tf "$TF" --isa neon
fails "--repeat 0" 2 "$R" --volume "$V" --tf "$TF" --repeat 0
fails "--frames 0" 2 "$R" --volume "$V" --tf "$TF" --path "$PATHF" --frames 0
fails "--frames without --path" 2 "$R" --volume "$V" --tf "$TF" --frames 2
fails "--eye 1,2" 2 "$R" --volume "$V" --tf "$TF" --eye 1,2
fails "--eye 1,2,3,4" 2 "$R" --volume "$V" --tf "$TF" --eye 1,2,3,4
fails "--eye 1,,3" 2 "$R" --volume "$V" --tf "$TF" --eye 1,,3
fails "--dir inf,0,0" 2 "$R" --volume "$V" --tf "$TF" --dir inf,0,0
fails "--out x.jpg" 2 "$R" --volume "$V" --tf "$TF" --out "$T/x.jpg"
fails "--depth x.exr" 2 "$R" --volume "$V" --tf "$TF" --depth "$T/x.exr"
fails "raw without --dims" 2 "$R" --volume "$T/v.raw" --tf "$TF"
fails "--dims 1,2,3" 2 "$R" --volume "$T/v.raw" --tf "$TF" --dims 1,2,3 \
    --type u8
fails "--type u32" 2 "$R" --volume "$T/v.raw" --tf "$TF" --dims 4,4,4 \
    --type u32
fails "--spacing 0,1,1" 2 "$R" --volume "$T/v.raw" --tf "$TF" \
    --dims 4,4,4 --type u8 --spacing 0,1,1
fails "--interp cubic" 2 "$R" --volume "$V" --tf "$TF" --interp cubic
fails "--precision half" 2 "$R" --volume "$V" --tf "$TF" --precision half
fails "--max-level -2" 2 "$R" --volume "$V" --tf "$TF" --max-level -2
fails "--max-level 16" 2 "$R" --volume "$V" --tf "$TF" --max-level 16
fails "--only rgb" 2 "$R" --volume "$V" --tf "$TF" --only rgb
fails "--only depth --out" 2 "$R" --volume "$V" --tf "$TF" --only depth --out "$T/x.png"
fails "--only alpha --out exr" 2 "$R" --volume "$V" --tf "$TF" --only alpha --out "$T/x.exr"
fails "--no-shade=1" 2 "$R" --volume "$V" --tf "$TF" --no-shade=1
fails "unknown option" 2 "$R" --volume "$V" --tf "$TF" --bogus 1
fails "missing value" 2 "$R" --volume "$V" --tf "$TF" --size
fails "stray argument" 2 "$R" --volume "$V" --tf "$TF" extra

# --- reader limits, whole-path checks -----------------------------------
# (the phantom is well below the defaults; each limit just below it fails
# before any frame, and 0 lifts a limit)
dims=$(sed -n 's/^sizes: *//p' "$V" | head -n 1)
nxv=${dims%% *}
fails "--max-dim below the volume" 1 "$R" $BASE --max-dim $((nxv - 1))
grep -q 'max_dim' "$T/err" || bad "--max-dim message: $(cat "$T/err")"
fails "--max-bytes 1K" 1 "$R" $BASE --max-bytes 1K
grep -q 'max_bytes' "$T/err" || bad "--max-bytes message: $(cat "$T/err")"
fails "--max-voxels 1000" 1 "$R" $BASE --max-voxels 1000
fails "--max-records 3" 1 "$R" $BASE --path "$PATHF" --max-records 3
grep -q 'max_records' "$T/err" || bad "--max-records message"
run "--max-bytes 0 --max-dim 0 (no limits)" "$R" $BASE --max-bytes 0 \
    --max-dim 0 --max-voxels 0 --max-ratio 0 --out "$T/nolim.png"
fails "--max-bytes 1X" 2 "$R" $BASE --max-bytes 1X
fails "--max-ratio -1" 2 "$R" $BASE --max-ratio -1
fails "--max-render-bytes 64K" 1 "$R" $BASE --max-render-bytes 64K
grep -q 'max_render_bytes' "$T/err" || bad "--max-render-bytes message"
run "--max-render-bytes 64M" "$R" $BASE --max-render-bytes 64M

# A detached header naming a file outside its directory: refused, unless
# --any-data-file.
mkdir -p "$T/hdr"
hsize=$(awk '/^$/ { print NR; exit }' "$V")
{ sed -n "1,$((hsize - 1))p" "$V" | grep -v '^encoding:'; echo "encoding: raw"; \
  echo "data file: ../bronchus.rawdata"; } >"$T/hdr/det.nhdr"
enc=$(sed -n 's/^encoding: *//p' "$V" | head -n 1)
if [ "$enc" = raw ]; then
    tail -c +$(($(sed -n "1,${hsize}p" "$V" | wc -c) + 1)) "$V" \
        >"$T/bronchus.rawdata"
    fails "detached data file outside the header's directory" 1 "$R" \
        --volume "$T/hdr/det.nhdr" --tf "$TF" --size 48x40
    grep -q 'outside' "$T/err" || bad "data file message: $(cat "$T/err")"
    run "--any-data-file" "$R" --volume "$T/hdr/det.nhdr" --tf "$TF" \
        --size 48x40 --any-data-file --out "$T/det.png"
    # shellcheck disable=SC2086
    run "attached, same frame" "$R" $BASE --out "$T/att.png"
    cmp -s "$T/det.png" "$T/att.png" || bad "detached and attached differ"
else
    skip=$((skip + 1))
    echo "cli: detached data-file checks skipped (phantom encoding $enc)"
fi

# A bad camera on line 3 of a path: nothing is rendered or written.
awk 'NR == 3 { print "0 0 0 0 0 0 0 1 0"; next } { print }' "$PATHF" \
    >"$T/badcam.path"
rm -f "$T"/bc_*.png
fails "bad camera on line 3" 1 "$R" $BASE --path "$T/badcam.path" \
    --frames 3 --out "$T/bc.png"
grep -q 'checked before the first frame' "$T/err" ||
    bad "bad camera message: $(cat "$T/err")"
if ls "$T"/bc_*.png >/dev/null 2>&1; then
    bad "frames written before a bad camera was found"
else
    ok "no frame written before the bad camera"
fi
# An output directory that does not exist: refused before the first frame.
fails "unwritable output" 1 "$R" $BASE --path "$PATHF" --frames 2 \
    --out "$T/nodir/x.png" --depth "$T/d.png"
if ls "$T"/d_*.png >/dev/null 2>&1; then
    bad "depth written before the unwritable --out was found"
else
    ok "nothing written before the unwritable output"
fi

# --- bench/ab: two builds of the shared library in one process ------------
AB="$B/bench/ab"
SO=$(ls "$B"/libendocast.so.*.*.* 2>/dev/null | head -n 1)
if [ -x "$AB" ] && [ -n "$SO" ]; then
    # the same build under two names: loaded twice, the same images
    cp "$SO" "$T/libA.so" && cp "$SO" "$T/libB.so"
    run "ab, one build twice" "$AB" "$T/libA.so" "$T/libB.so" "$V" "$PATHF" \
        "$TF" --frames 2 --reps 1 --size 40
    grep -q '^images identical: yes$' "$T/out" ||
        bad "ab images identical: $(cat "$T/out")"
    grep -q '^B/A per frame: median [0-9.]*, p10-p90' "$T/out" ||
        bad "ab ratio line: $(cat "$T/out")"
    # bad input: exit 1 and an "ab: " message naming it
    ab_refuses() {
        want=$1
        shift
        "$AB" "$@" >"$T/out" 2>"$T/err"
        rc=$?
        if [ "$rc" -eq 1 ] && grep -q "^ab: .*$want" "$T/err"; then
            ok "ab refuses: $want"
        else
            bad "ab refuses $want: exit $rc"
        fi
    }
    ab_refuses nolib.so "$T/libA.so" "$T/nolib.so" "$V" "$PATHF" "$TF"
    ab_refuses nosuch "$T/libA.so" "$T/libB.so" "$V" "$PATHF" "$TF" \
        --method nosuch --frames 1
    ab_refuses "bad option" "$T/libA.so" "$T/libB.so" "$V" "$PATHF" "$TF" \
        --frames 0
    ab_refuses "unknown option" "$T/libA.so" "$T/libB.so" "$V" "$PATHF" \
        "$TF" --fast 1
else
    skip=$((skip + 1))
    echo "cli: bench/ab checks skipped (no shared library or ab in this build)"
fi

# --- DICOM directory ------------------------------------------------------
DCM="${EC_DATA_DIR:-../shared/data}/chest_ct_dicom"
"$R" --version >"$T/ver" 2>&1
if grep -q 'dicom on' "$T/ver" && [ -d "$DCM" ]; then
    run "DICOM directory" "$R" --volume "$DCM" --tf "$TF" --size 32x24 \
        --eye=-11.7,67.4,45.5 --dir 0,0,-1 --out "$T/dcm.png"
    is_png "$T/dcm.png" || bad "DICOM frame PNG"
    fails "--series not in the directory" 1 "$R" --volume "$DCM" --tf "$TF" \
        --series 1.2.3 --size 32x24
    grep -q 'no series 1.2.3' "$T/err" || bad "--series message: $(cat "$T/err")"
else
    skip=$((skip + 1))
    echo "cli: DICOM checks skipped (no DICOM reader in this build, or $DCM absent)"
fi
fails "--series with a file" 2 "$R" $BASE --series 1.2.3

finish
