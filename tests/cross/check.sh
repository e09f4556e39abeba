#!/bin/sh
# Cross-built test suite under qemu-user (make check-aarch64, make
# check-armhf):
#   sh tests/cross/check.sh aarch64|armhf [O]
# Builds the library, the tools, the examples and the cmocka test binaries
# with Debian's cross compiler into O-ARCH (O defaults to build) with
# -Werror, then runs every test binary under qemu-user from the
# repository's root, as make check does. cmocka and zlib for the target
# come from Debian's packages of that architecture, fetched with apt-get
# download and unpacked (dpkg -x) into O-ARCH/sysroot; nothing is
# installed for them. The inputs of test_arch (the bronchus phantom) are
# made by the host's endocast-phantom (built in O) so that the target
# renders the very bytes that the committed x86 sums were made from.
# aarch64 builds the NEON kernels (SIMDe over the SSE4.1 backend), armhf
# (ARMv7, VFPv3-D16) the scalar path only.
# EC_LOSSLESS_CASES (default 300 here) and the other test variables pass
# through; CROSS_BUILD_ONLY=1 stops after the build (tests/cross/count.sh).
set -e
arch=$1
O=${2:-build}
case $arch in
aarch64) triple=aarch64-linux-gnu; darch=arm64; qemu=qemu-aarch64 ;;
armhf) triple=arm-linux-gnueabihf; darch=armhf; qemu=qemu-arm ;;
*) echo "usage: sh tests/cross/check.sh aarch64|armhf [O]" >&2; exit 2 ;;
esac
cd "$(dirname "$0")/../.."
t0=$(date +%s)
CROSS_CC=${CROSS_CC:-$triple-gcc}
BO=$O-$arch
hint="apt-get install gcc-$triple libc6-dev-$darch-cross qemu-user-static, or as root: sh tests/cross/deps.sh $arch"
if ! command -v "$CROSS_CC" >/dev/null 2>&1; then
    echo "check-$arch: $CROSS_CC not found: $hint" >&2; exit 1
fi
QEMU=""
for q in "$qemu-static" "$qemu"; do
    if command -v "$q" >/dev/null 2>&1; then QEMU=$q; break; fi
done
if [ -z "$QEMU" ]; then
    echo "check-$arch: $qemu-static not found: $hint" >&2; exit 1
fi
if [ "$arch" = aarch64 ] && [ ! -f "${SIMDE_DIR:-/usr/include/simde}/x86/sse4.1.h" ]; then
    echo "check-$arch: SIMDe not found (${SIMDE_DIR:-/usr/include/simde}): apt-get install libsimde-dev, or as root: sh tests/cross/deps.sh $arch" >&2
    exit 1
fi

# The target's cmocka and zlib, unpacked into a sysroot.
mkdir -p "$BO"
SYSROOT=$(cd "$BO" && pwd)/sysroot
if [ ! -f "$SYSROOT/.unpacked" ]; then
    rm -rf "$SYSROOT" "$BO/debs"
    mkdir -p "$SYSROOT" "$BO/debs"
    if ! (cd "$BO/debs" && apt-get download -q "libcmocka0:$darch" \
            "libcmocka-dev:$darch" "zlib1g:$darch" "zlib1g-dev:$darch" \
            >download.log 2>&1); then
        cat "$BO/debs/download.log" >&2
        echo "check-$arch: apt-get download of the $darch cmocka and zlib packages failed: as root, sh tests/cross/deps.sh $arch (adds the $darch architecture to dpkg)" >&2
        exit 1
    fi
    for d in "$BO"/debs/*.deb; do dpkg -x "$d" "$SYSROOT"; done
    # absolute symbolic links (libz.so -> /lib/...) into the sysroot
    find "$SYSROOT" -type l | while read -r l; do
        t=$(readlink "$l")
        case $t in /*) ln -sf "$SYSROOT$t" "$l" ;; esac
    done
    touch "$SYSROOT/.unpacked"
fi
LIBS1=$SYSROOT/usr/lib/$triple
LIBS2=$SYSROOT/lib/$triple
export PKG_CONFIG_LIBDIR=$LIBS1/pkgconfig
export PKG_CONFIG_SYSROOT_DIR=$SYSROOT
export QEMU_LD_PREFIX=/usr/$triple

# The host's phantom generator makes test_arch's inputs.
make --no-print-directory O="$O" "$O/endocast-phantom" >/dev/null
ADATA=$(cd "$O" && pwd)/arch-data
if [ ! -f "$ADATA/bronchus.nrrd" ]; then
    mkdir -p "$ADATA"
    "$O/endocast-phantom" bronchus "$ADATA" >/dev/null
fi

tests=""
for s in tests/test_*.c; do
    n=${s#tests/}; tests="$tests $BO/tests/${n%.c}"
done
echo "check-$arch: building in $BO with $CROSS_CC (log: $BO/build.log)"
make --no-print-directory -j"${CROSS_JOBS:-2}" O="$BO" CC="$CROSS_CC" \
    AR="$triple-ar" WERROR="${WERROR:-1}" WITH_PNG=0 WITH_EXR=0 \
    WITH_DICOM=0 WITH_ZLIB=1 \
    CFLAGS="-I$SYSROOT/usr/include" \
    LDFLAGS="-L$LIBS1 -Wl,-rpath-link,$LIBS1:$LIBS2 -Wl,-rpath,$LIBS1:$LIBS2" \
    lib tools examples $tests >"$BO/build.log" 2>&1 || {
    tail -n 60 "$BO/build.log" >&2
    echo "check-$arch: build failed (all of it in $BO/build.log)" >&2; exit 1; }
t1=$(date +%s)
if [ -n "$CROSS_BUILD_ONLY" ]; then
    echo "check-$arch: built in $((t1 - t0)) s"; exit 0
fi
echo "check-$arch: built in $((t1 - t0)) s; running the suite under $QEMU"

fail=0
for t in $tests; do
    echo "== $t ($arch, qemu-user)"
    s=$(date +%s)
    EC_LOSSLESS_CASES=${EC_LOSSLESS_CASES:-300} EC_ARCH_DATA=$ADATA \
        "$QEMU" "$t" || { echo "FAIL: $t ($arch)" >&2; fail=1; }
    echo "   $t: $(( $(date +%s) - s )) s"
done
t2=$(date +%s)
if [ $fail -ne 0 ]; then echo "check-$arch: FAILED"; exit 1; fi
echo "check-$arch: all test binaries passed (build $((t1 - t0)) s, suite $((t2 - t1)) s)"
