#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Calling endocast through ctypes: no compiler, no generated bindings.

Renders a synthetic tube (air inside a wall) from a camera inside it with
brute force and with the progressive method, and checks that the two images
are bit-identical. Usage:

    python3 examples/endocast_ctypes.py build/libendocast.so.0

Exits non-zero on any failure. Only the standard library is used.
"""
import ctypes as C
import math
import struct
import sys

EC_OK, EC_I16 = 0, 3
EC_BRUTE, EC_PROGRESSIVE = 0, 4
EC_OUT_RGBA, EC_OUT_DEPTH = 1, 2


class VolumeDesc(C.Structure):
    _fields_ = [("struct_size", C.c_size_t), ("nx", C.c_int32), ("ny", C.c_int32),
                ("nz", C.c_int32), ("type", C.c_int32), ("spacing", C.c_float * 3),
                ("origin", C.c_float * 3), ("data", C.c_void_p),
                ("row_stride", C.c_size_t), ("slice_stride", C.c_size_t),
                ("flags", C.c_uint32)]


class RenderDesc(C.Structure):
    _fields_ = [("struct_size", C.c_size_t), ("width", C.c_int32), ("height", C.c_int32),
                ("outputs", C.c_uint32), ("methods", C.c_uint32), ("n_threads", C.c_int32)]


class Camera(C.Structure):
    _fields_ = [("eye", C.c_float * 3), ("forward", C.c_float * 3),
                ("up", C.c_float * 3), ("fov_deg", C.c_float)]


class Settings(C.Structure):
    _fields_ = [("struct_size", C.c_size_t), ("method", C.c_int32), ("ns", C.c_int32),
                ("step", C.c_float), ("ert_eps", C.c_float), ("t_max", C.c_float),
                ("shade", C.c_int32), ("ka", C.c_float), ("kd", C.c_float),
                ("ks", C.c_float), ("shininess", C.c_float), ("k1", C.c_float),
                ("k2", C.c_float), ("isa", C.c_int32), ("interp", C.c_int32),
                ("precision", C.c_int32), ("max_level", C.c_int32)]


def main(path):
    lib = C.CDLL(path)
    vp = C.c_void_p
    lib.ec_version_string.restype = C.c_char_p
    lib.ec_status_str.restype = C.c_char_p
    lib.ec_status_str.argtypes = [C.c_int32]
    lib.ec_ctx_last_error.restype = C.c_char_p
    lib.ec_ctx_last_error.argtypes = [vp]
    lib.ec_render_output.restype = C.POINTER(C.c_float)
    lib.ec_render_output.argtypes = [vp, C.c_uint32]
    # the init functions take the caller's struct size (ABI: they never
    # write past it); in C a macro passes sizeof
    for name in ("ec_volume_desc_init_size", "ec_render_desc_init_size",
                 "ec_settings_init_size"):
        getattr(lib, name).restype = None
        getattr(lib, name).argtypes = [vp, C.c_size_t]
    for name in ("ec_ctx_destroy", "ec_tf_destroy"):
        getattr(lib, name).argtypes = [vp]
        getattr(lib, name).restype = None
    # these refuse (EC_EBADSTATE) to destroy an object still in use
    for name in ("ec_volume_destroy", "ec_pyramid_destroy", "ec_render_destroy"):
        getattr(lib, name).argtypes = [vp]
        getattr(lib, name).restype = C.c_int32

    def check(st, what):
        if st != EC_OK:
            raise SystemExit("%s: %s" % (what, lib.ec_status_str(st).decode()))

    # a tube along z: air (-1000) inside radius 6 voxels, wall (+40) outside
    n = 32
    vox = bytearray()
    for k in range(n):
        for j in range(n):
            for i in range(n):
                r = math.hypot(i - 15.5, j - 15.5)
                vox += struct.pack("<h", -1000 if r < 6 + 2 * math.sin(k / 3.0) else 40)
    buf = (C.c_char * len(vox)).from_buffer(vox)

    ctx, vol, pyr, tf, ren = vp(), vp(), vp(), vp(), vp()
    check(lib.ec_ctx_create(None, C.byref(ctx)), "ctx")
    vd = VolumeDesc()
    lib.ec_volume_desc_init_size(C.byref(vd), C.sizeof(vd))
    vd.nx = vd.ny = vd.nz = n
    vd.type = EC_I16
    vd.spacing[:] = [0.7, 0.7, 1.0]
    vd.data = C.cast(buf, vp)
    check(lib.ec_volume_create(ctx, C.byref(vd), C.byref(vol)), "volume")
    check(lib.ec_pyramid_build(ctx, vol, 4, C.byref(pyr)), "pyramid")
    nodes = (C.c_float * 15)(-1024, 0, 0, 0, 0, -600, 0, 0, 0, 0, 100, 1, 0.7, 0.6, 1)
    check(lib.ec_tf_create_from_nodes(ctx, nodes, 3, 4096, C.c_float(0), C.byref(tf)), "tf")
    rd = RenderDesc()
    lib.ec_render_desc_init_size(C.byref(rd), C.sizeof(rd))
    rd.width, rd.height, rd.outputs = 48, 40, EC_OUT_RGBA | EC_OUT_DEPTH
    check(lib.ec_render_create(ctx, pyr, C.byref(rd), C.byref(ren)), "render")
    check(lib.ec_render_set_tf(ren, tf), "set_tf")
    cam = Camera((C.c_float * 3)(10.85, 10.85, 2.0), (C.c_float * 3)(0.1, 0.05, 1.0),
                 (C.c_float * 3)(0, 1, 0), 90.0)
    st = Settings()
    lib.ec_settings_init_size(C.byref(st), C.sizeof(st))
    images = []
    for method in (EC_BRUTE, EC_PROGRESSIVE):
        st.method = method
        check(lib.ec_render_run(ren, C.byref(cam), C.byref(st), None, None, None), "run")
        npx = rd.width * rd.height
        rgba = lib.ec_render_output(ren, EC_OUT_RGBA)
        z = lib.ec_render_output(ren, EC_OUT_DEPTH)
        images.append((C.string_at(rgba, 16 * npx), C.string_at(z, 4 * npx)))
    # a bad argument is a status code, not a crash
    bad = Camera((C.c_float * 3)(0, 0, 0), (C.c_float * 3)(0, 0, 0), (C.c_float * 3)(0, 1, 0), 90.0)
    code = lib.ec_render_run(ren, C.byref(bad), None, None, None, None)
    for name, h in (("ec_render_destroy", ren), ("ec_tf_destroy", tf),
                    ("ec_pyramid_destroy", pyr), ("ec_volume_destroy", vol),
                    ("ec_ctx_destroy", ctx)):
        if getattr(lib, name)(h) not in (None, EC_OK):
            raise SystemExit("%s refused" % name)
    if code == EC_OK:
        raise SystemExit("a zero forward vector was accepted")
    if images[0] != images[1]:
        raise SystemExit("progressive differs from brute")
    covered = sum(1 for q in range(0, len(images[0][1]), 4)
                  if math.isfinite(struct.unpack_from("<f", images[0][1], q)[0]))
    if covered == 0:
        raise SystemExit("nothing was hit: the scene is wrong")
    print("ctypes: endocast %s, %dx%d, progressive == brute bit for bit (%d pixels hit), "
          "bad camera -> %s" % (lib.ec_version_string().decode(), rd.width, rd.height,
                                covered, lib.ec_status_str(code).decode()))


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "build/libendocast.so.0")
