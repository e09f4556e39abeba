#!/bin/sh
# Installs what bench/vtk_peer.sh needs, where missing: as root on Debian the
# Mesa EGL driver (headless OpenGL through llvmpipe) and python3-venv, then a
# venv BUILD_DIR/vtk-venv with the PyPI packages vtk and numpy.
# Usage: sh bench/vtk_setup.sh BUILD_DIR
set -e
B=${1:-build}
VENV="$B/vtk-venv"

if command -v dpkg-query >/dev/null 2>&1; then
    pkgs="libegl1 libegl-mesa0 libgl1-mesa-dri"
    python3 -c "import ensurepip, venv" >/dev/null 2>&1 || pkgs="$pkgs python3-venv"
    command -v python3 >/dev/null 2>&1 || pkgs="$pkgs python3 python3-venv"
    missing=""
    for p in $pkgs; do
        dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" ||
            missing="$missing $p"
    done
    if [ -n "$missing" ]; then
        if [ "$(id -u)" = 0 ]; then
            echo "bench-vtk: installing$missing"
            export DEBIAN_FRONTEND=noninteractive
            apt-get update -qq
            apt-get install -y -qq --no-install-recommends $missing
        else
            echo "bench-vtk: missing Debian packages$missing (run as root to install them)"
        fi
    fi
fi

if [ -x "$VENV/bin/python" ] &&
   "$VENV/bin/python" -c "import vtkmodules.vtkRenderingVolume, numpy" >/dev/null 2>&1; then
    echo "bench-vtk: $VENV has vtk $("$VENV/bin/python" -c 'import vtkmodules; print(vtkmodules.__version__)')"
    exit 0
fi
mkdir -p "$B"
python3 -m venv "$VENV"
"$VENV/bin/python" -m pip install -q --disable-pip-version-check "vtk>=9.4,<10" numpy
echo "bench-vtk: installed vtk $("$VENV/bin/python" -c 'import vtkmodules; print(vtkmodules.__version__)') into $VENV"
