#!/bin/sh
# Installs the Debian/Ubuntu packages endocast needs to build, test and run
# its tools, where missing. Run as root; does nothing when all are present.
set -e
pkgs="gcc g++ make pkg-config libc6-dev zlib1g-dev libpng-dev libopenexr-dev libcmocka-dev libgdcm-dev python3 python3-dev python3-venv"
missing=""
for p in $pkgs; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing="$missing $p"
done
if [ -n "$missing" ]; then
    echo "deps: installing$missing"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq
    apt-get install -y -qq --no-install-recommends $missing
else
    echo "deps: all present"
fi
