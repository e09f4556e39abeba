#!/bin/sh
# AArch64 instructions a ray, NEON against scalar, counted under qemu-user
# (make count-aarch64): no ARM hardware is needed, and none of it is a
# timing. tests/cross/count.c renders one frame of the bronchus phantom
# (the first camera of its fly-through, SIZE x SIZE, one thread) with each
# ISA and method; qemu-aarch64 runs it one instruction a block
# (-singlestep) and logs every executed instruction whose address lies in
# the frame's code (src/ray.c .. src/simd/neon.c, and libm's powf, which
# the specular term calls), with the function's name; the log is summed
# by function into all frame code and the sampling kernels (sample, shade,
# opaque_cells, powf).
#   sh tests/cross/count.sh [O] [SIZE]     (defaults: build, 64)
set -e
O=${1:-build}
SIZE=${2:-64}
cd "$(dirname "$0")/../.."
BO=$O-aarch64
triple=aarch64-linux-gnu
CROSS_CC=${CROSS_CC:-$triple-gcc}
command -v python3 >/dev/null 2>&1 || { echo "count-aarch64: python3 not found: apt-get install python3" >&2; exit 1; }
# the library and the phantom as make check-aarch64 builds them
CROSS_BUILD_ONLY=1 sh tests/cross/check.sh aarch64 "$O"
QEMU=qemu-aarch64-static
command -v $QEMU >/dev/null 2>&1 || QEMU=qemu-aarch64
ADATA=$(cd "$O" && pwd)/arch-data
SYSROOT=$(cd "$BO" && pwd)/sysroot
# static and not position-independent: the addresses nm reads are the
# ones qemu runs
$CROSS_CC -std=c99 -O2 -static -no-pie -Iinclude -o "$BO/count" tests/cross/count.c \
    "$BO/libendocast.a" "$SYSROOT/usr/lib/$triple/libz.a" -lm -lpthread
objs=""
for o in ray jump shade march march_double corridor startbuf render frame_setup \
         levels sched cpu simd/dispatch simd/scalar simd/neon; do
    objs="$objs $BO/obj/src/$o.o"
done
ranges=$(python3 - "$BO/count" $objs <<'PY'
import subprocess, sys
nm = "aarch64-linux-gnu-nm"
want = {"__ieee754_powf"}
for o in sys.argv[2:]:
    for l in subprocess.run([nm, "--defined-only", o], capture_output=True,
                            text=True, check=True).stdout.splitlines():
        f = l.split()
        if len(f) == 3 and f[1] in "tT":
            want.add(f[2])
rs = []
for l in subprocess.run([nm, "-S", sys.argv[1]], capture_output=True, text=True,
                        check=True).stdout.splitlines():
    f = l.split()
    if len(f) == 4 and f[2] in "tT" and f[3] in want:
        s = int(f[0], 16)
        rs.append([s, s + int(f[1], 16)])
rs.sort()
m = []
for s, e in rs:
    if m and s <= m[-1][1] + 16:
        m[-1][1] = max(m[-1][1], e)
    else:
        m.append([s, e])
print(",".join("0x%x..0x%x" % (s, e - 1) for s, e in m))
PY
)
echo "count-aarch64: bronchus phantom, camera 0, ${SIZE}x${SIZE}, instructions a ray (AArch64, qemu -singlestep)"
printf '%-12s %-7s %10s %10s %12s %12s\n' method isa rays samples frame/ray kernels/ray
for m in brute progressive; do
    for isa in scalar neon; do
        "$QEMU" -singlestep -d exec,nochain -dfilter "$ranges" -D /dev/stderr \
            "$BO/count" "$ADATA" $isa $m "$SIZE" 2>&1 >/dev/null | awk -v m=$m -v isa=$isa '
            /^Trace/ { n++; f = $NF
                       if (f ~ /^(neon_)?(sample|shade)_(u8|u16|i16|f32)$/ || f ~ /opaque_cells/ || f == "__ieee754_powf") k++
                       next }
            /^frame:/ { rays = $7; samples = $9; next }
            { print > "/dev/stderr" }
            END { if (!rays) { print "count-aarch64: no frame" > "/dev/stderr"; exit 1 }
                  printf "%-12s %-7s %10d %10d %12.0f %12.0f\n", m, isa, rays, samples, n / rays, k / rays }'
    done
done
