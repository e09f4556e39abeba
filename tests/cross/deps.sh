#!/bin/sh
# Installs what make check-aarch64 and make check-armhf need, where
# missing: Debian's cross compilers and qemu-user-static, SIMDe (the NEON
# kernels' headers), and the arm64 and armhf architectures in dpkg so that
# apt-get download can fetch those architectures' cmocka and zlib packages
# (tests/cross/check.sh unpacks them into a sysroot in the build directory;
# nothing is installed for them). Run as root.
#   sh tests/cross/deps.sh [aarch64] [armhf]    (default: both)
set -e
arches=${*:-aarch64 armhf}
pkgs="qemu-user-static libsimde-dev"
for a in $arches; do
    case $a in
    aarch64) pkgs="$pkgs gcc-aarch64-linux-gnu libc6-dev-arm64-cross"; darch=arm64 ;;
    armhf) pkgs="$pkgs gcc-arm-linux-gnueabihf libc6-dev-armhf-cross"; darch=armhf ;;
    *) echo "cross deps: unknown architecture $a (aarch64 or armhf)" >&2; exit 2 ;;
    esac
    if ! dpkg --print-foreign-architectures | grep -qx "$darch"; then
        echo "cross deps: adding dpkg architecture $darch"
        dpkg --add-architecture "$darch"
        need_update=1
    fi
done
missing=""
for p in $pkgs; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing="$missing $p"
done
export DEBIAN_FRONTEND=noninteractive
if [ -n "$missing" ] || [ -n "$need_update" ]; then
    apt-get update -qq
fi
if [ -n "$missing" ]; then
    echo "cross deps: installing$missing"
    apt-get install -y -qq --no-install-recommends $missing
else
    echo "cross deps: all present"
fi
