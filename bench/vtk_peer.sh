#!/bin/sh
# Peer benchmark against VTK's CPU ray caster (vtkFixedPointVolumeRayCastMapper):
# runs bench/vtk_peer.py with the Python that has the vtk module, the venv
# of bench/vtk_setup.sh (BUILD_DIR/vtk-venv) when it is there, else python3.
# Prints "VTK peer: skipped (...)" and exits 0 when vtk cannot be imported or
# no offscreen OpenGL window can be made (docs/BENCH-VTK.md).
# Usage: sh bench/vtk_peer.sh BUILD_DIR [OUT_DIR] [extra bench/vtk_peer.py options]
# OUT_DIR defaults to bench/results; BENCH_QUICK=1 renders 6 frames, 1 round.
B=${1:-build}
[ $# -gt 0 ] && shift
OUT=bench/results
case "$1" in
    ""|-*) ;;
    *) OUT=$1; shift ;;
esac
QUICK=""
[ "${BENCH_QUICK:-0}" = 1 ] && QUICK="--frames 6 --rounds 1"
PY=python3
[ -x "$B/vtk-venv/bin/python" ] && PY="$B/vtk-venv/bin/python"
if ! command -v "$PY" >/dev/null 2>&1; then
    echo "VTK peer: skipped (no python3)"
    exit 0
fi
if ! "$PY" -c "import vtkmodules.vtkRenderingVolume, numpy" >/dev/null 2>&1; then
    echo "VTK peer: skipped (python modules vtk and numpy not importable by $PY; make bench-vtk installs them)"
    exit 0
fi
export VTK_DEFAULT_OPENGL_WINDOW="${VTK_DEFAULT_OPENGL_WINDOW:-vtkEGLRenderWindow}"
# The probe runs in its own shell so that a crash of it is reported here.
if ! why=$(sh -c '"$0" bench/vtk_peer.py --probe' "$PY" 2>&1); then
    why=$(printf '%s\n' "$why" | sed 's/\x1b\[[0-9;]*m//g; s/^.*\(WARN\|ERR\)| *//' |
          grep -v '^ *$' | tail -n 2 | tr '\n' ' ')
    echo "VTK peer: skipped (no offscreen OpenGL window: $why)"
    exit 0
fi
echo "VTK peer: $PY, $why"
# shellcheck disable=SC2086  # QUICK is a list of words
exec "$PY" bench/vtk_peer.py --build "$B" --out "$OUT" $QUICK "$@"
