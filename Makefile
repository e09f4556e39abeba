# endocast build. GNU make.
#   make                 static + shared library, the installed tools (tools/)
#                        and the example programs (examples/, in $(O)/examples)
#   make check           build and run the cmocka test suite, the CLI tests,
#                        the examples and the Python binding's tests
#   make sanitize        the test suite under ASan+UBSan (best ISA, then
#                        SSE4.1 as the best), then TSan
#   make valgrind        memcheck over the CLI and two test binaries
#   make demo            phantoms + progressive fly-through of the bronchus
#   make bench           benchmark suite (bench/run.sh): CSV, summary.md and
#                        plots in bench/results; BENCH_QUICK=1 for a short run
#   make bench-deps      install python3-matplotlib for the plots (root)
#   make trade           speed/accuracy trade-off of the settings (a few
#                        minutes): bench/results/trade.{csv,md}, trade_*.png
#   make bench-vtk       peer benchmark against VTK's CPU ray caster
#   make split           where a frame's time goes, per method (a few
#                        minutes): bench/results/split.{csv,md}
#   make count           instructions a ray (callgrind) of the default,
#                        brute and brute field; fails above COUNT_MAX
#   make footprint       code size of the objects (size) and the memory the
#                        library holds for the bronchus phantom and the chest
#                        CT (tests/test_footprint; docs/FOOTPRINT.md)
#   make deps            install the Debian packages the build needs (root)
#   make deps-gate       the porting surface: the core names no libc, libm,
#                        thread or clock function but through src/ec_deps.h
#   make musl-gate       the same image bits built on glibc and on musl
#                        (docs/PORTING.md)
#   make install         PREFIX=/usr/local DESTDIR=
# Options: WITH_PNG=0/1 WITH_EXR=0/1 WITH_ZLIB=0/1 WITH_DICOM=0/1
#          (default: detected),
#          EC_THREADS=0 (no pthreads), EC_CLOCK=0 (no clock_gettime:
#          timings from ec_ctx_desc.clock_fn or 0), WERROR=1, O= (build
#          directory)

# The version has one source: the header's EC_VERSION_* macros.
ec_ver = $(shell sed -n 's/^\#define EC_VERSION_$(1) \([0-9][0-9]*\).*/\1/p' include/endocast.h)
MAJOR := $(call ec_ver,MAJOR)
MINOR := $(call ec_ver,MINOR)
PATCH := $(call ec_ver,PATCH)
VERSION := $(MAJOR).$(MINOR).$(PATCH)

PREFIX ?= /usr/local
LIBDIR ?= $(PREFIX)/lib
INCLUDEDIR ?= $(PREFIX)/include
BINDIR ?= $(PREFIX)/bin
PKGCONFIGDIR ?= $(LIBDIR)/pkgconfig
DESTDIR ?=

CC ?= cc
CXX ?= c++
PKG_CONFIG ?= pkg-config
O ?= build
EC_THREADS ?= 1
EC_CLOCK ?= 1

have = $(shell $(PKG_CONFIG) --exists $(1) 2>/dev/null && echo 1 || echo 0)
WITH_PNG ?= $(call have,libpng)
WITH_EXR ?= $(call have,OpenEXR)
WITH_ZLIB ?= $(call have,zlib)
HAVE_CMOCKA := $(call have,cmocka)

WARN := -std=c99 -Wall -Wextra -Wshadow -Wcast-align -Wstrict-prototypes \
        -Wmissing-prototypes -Wvla -Wundef -Wpointer-arith -Wformat=2
ifeq ($(WERROR),1)
WARN += -Werror
endif
# -O3: the kernels' corner and difference loops unrolled into registers
# (measured 5-15 % faster frames than -O2 on the phantoms and the chest CT,
# the same bits: no option here reorders float operations).
OPT ?= -O3 -g
# -ffp-contract=off: no fused multiply-add, so every path rounds alike.
BASEFLAGS := $(WARN) $(OPT) -ffp-contract=off -fno-math-errno \
             -fvisibility=hidden -Iinclude -Isrc -DEC_BUILD \
             -DEC_THREADS=$(EC_THREADS) -DEC_CLOCK=$(EC_CLOCK)
CFLAGS ?=
LDFLAGS ?=
ALL_CFLAGS = $(BASEFLAGS) $(CFLAGS)

ifeq ($(EC_THREADS),1)
THREAD_LIBS := -lpthread
endif
CORE_LIBS := -lm $(THREAD_LIBS)

IO_CFLAGS := -DEC_WITH_PNG=$(WITH_PNG) -DEC_WITH_EXR=$(WITH_EXR) -DEC_WITH_ZLIB=$(WITH_ZLIB)
IO_LIBS :=
IO_PC :=
ifeq ($(WITH_PNG),1)
IO_CFLAGS += $(shell $(PKG_CONFIG) --cflags libpng)
IO_LIBS += $(shell $(PKG_CONFIG) --libs libpng)
IO_PC += libpng
endif
ifeq ($(WITH_EXR),1)
IO_CFLAGS += $(shell $(PKG_CONFIG) --cflags OpenEXR)
# only OpenEXR's C library, under the name its pkg-config file gives
EXR_PC_LIBS := $(shell $(PKG_CONFIG) --libs OpenEXR)
EXR_CORE := $(filter -lOpenEXRCore%,$(EXR_PC_LIBS))
IO_LIBS += $(filter -L%,$(EXR_PC_LIBS)) $(if $(EXR_CORE),$(EXR_CORE),$(EXR_PC_LIBS))
IO_PC += OpenEXR
endif
ifeq ($(WITH_ZLIB),1)
IO_CFLAGS += $(shell $(PKG_CONFIG) --cflags zlib)
IO_LIBS += $(shell $(PKG_CONFIG) --libs zlib)
IO_PC += zlib
endif

# DICOM series reader (src/io/dicom.cc, C++ on GDCM). GDCM ships CMake
# files but no pkg-config file: found by a compile-and-link probe, once.
GDCM_INC ?= $(firstword $(wildcard /usr/include/gdcm-3.* /usr/local/include/gdcm-3.*))
GDCM_LIBS ?= -lgdcmMSFF -lgdcmDICT -lgdcmIOD -lgdcmDSED -lgdcmCommon
ifeq ($(origin WITH_DICOM),undefined)
WITH_DICOM := $(shell printf '\043include <gdcmImageReader.h>\n\043include <gdcmScanner.h>\nint main() { gdcm::ImageReader r; gdcm::Scanner s; return 0; }\n' | \
    $(CXX) -x c++ $(if $(GDCM_INC),-I$(GDCM_INC)) - -o /dev/null $(GDCM_LIBS) >/dev/null 2>&1 && echo 1 || echo 0)
endif
IO_CFLAGS += -DEC_WITH_DICOM=$(WITH_DICOM)
ifeq ($(WITH_DICOM),1)
DICOM_CXXFLAGS := -std=c++11 $(if $(GDCM_INC),-isystem $(GDCM_INC))
IO_LIBS += $(GDCM_LIBS) -lstdc++
endif

# SIMD kernels (src/simd/): x86 (SSE4.1, AVX2) and AArch64 (NEON, on
# SIMDe's headers: SIMDE_DIR); SIMD=0 builds the scalar path alone.
MACHINE := $(shell $(CC) -dumpmachine 2>/dev/null)
ifneq ($(filter x86_64% i686% i586% i386% amd64%,$(MACHINE)),)
SIMD ?= 1
SIMD_ARCH_SRC := src/simd/sse41.c src/simd/avx2.c src/simd/avx2x4.c
else ifneq ($(filter aarch64% arm64%,$(MACHINE)),)
SIMDE_DIR ?= /usr/include/simde
SIMD ?= $(if $(wildcard $(SIMDE_DIR)/x86/sse4.1.h),1,0)
SIMD_ARCH_SRC := src/simd/neon.c
NEON_NOTE := NEON $(if $(filter 1,$(SIMD)),on,OFF (SIMDe not found in $(SIMDE_DIR): apt-get install libsimde-dev))
else
SIMD := 0
endif
ifeq ($(SIMD),1)
SIMD_SRC := $(SIMD_ARCH_SRC)
else
BASEFLAGS += -DEC_NO_SIMD
SIMD_SRC :=
endif

# src/simd/dispatch.c only selects kernels and src/simd/scalar.c holds the
# scalar ones: built in every build, without ISA flags.
CORE_SRC := src/ctx.c src/volume.c src/pyramid.c src/tf.c src/camera.c \
            src/classify.c src/distance.c src/ray.c src/jump.c src/shade.c \
            src/march.c src/march_double.c src/corridor.c src/startbuf.c \
            src/render.c src/frame_setup.c src/levels.c src/sched.c src/cpu.c \
            src/ec_math.c src/simd/dispatch.c src/simd/scalar.c \
            $(SIMD_SRC)
IO_SRC := src/io/png.c src/io/exr.c src/io/nrrd.c src/io/text.c src/io/path.c
ifeq ($(WITH_DICOM),1)
IO_CXX_SRC := src/io/dicom.cc
else
IO_SRC += src/io/dicom_off.c
IO_CXX_SRC :=
endif
LIB_SRC := $(CORE_SRC) $(IO_SRC)

LIB_OBJ := $(LIB_SRC:%.c=$(O)/obj/%.o) $(IO_CXX_SRC:%.cc=$(O)/obj/%.o)
PIC_OBJ := $(LIB_SRC:%.c=$(O)/pic/%.o) $(IO_CXX_SRC:%.cc=$(O)/pic/%.o)

STATIC := $(O)/libendocast.a
SHARED := $(O)/libendocast.so.$(VERSION)
SONAME := libendocast.so.$(MAJOR)

TOOLS := $(O)/endocast-render $(O)/endocast-phantom
EXAMPLE_SRC := $(wildcard examples/*.c)
EXAMPLES := $(EXAMPLE_SRC:examples/%.c=$(O)/examples/%)
TEST_SRC := $(wildcard tests/test_*.c)
TESTS := $(TEST_SRC:tests/%.c=$(O)/tests/%)
BENCH_SRC := $(wildcard bench/bench_*.c)
BENCHES := $(BENCH_SRC:bench/%.c=$(O)/bench/%) $(O)/bench/roofline $(O)/bench/ab

.PHONY: all lib tools examples check check-python sanitize check-asan check-ubsan check-tsan \
        gates deps-gate musl-gate nothreads nosimd headers fuzz valgrind check-asan-sse41 \
        demo bench bench-deps split count footprint trade trade-deps deps install install-pc install-static install-shared \
        install-includes install-tools install-cmake install-check uninstall clean features symbols

all: features lib tools examples

lib: $(STATIC) $(SHARED)

features:
	@echo "endocast $(VERSION): PNG writer $(if $(filter 1,$(WITH_PNG)),on,OFF (libpng not found: apt-get install libpng-dev))," \
	      "EXR writer $(if $(filter 1,$(WITH_EXR)),on,OFF (OpenEXR not found: apt-get install libopenexr-dev))," \
	      "gzip NRRD $(if $(filter 1,$(WITH_ZLIB)),on,OFF (zlib not found: apt-get install zlib1g-dev))," \
	      "DICOM $(if $(filter 1,$(WITH_DICOM)),on,OFF (GDCM not found: apt-get install libgdcm-dev))," \
	      "threads $(if $(filter 1,$(EC_THREADS)),on,off)"
	@$(if $(NEON_NOTE),echo "endocast $(VERSION): $(NEON_NOTE)",:)

$(O)/obj/src/io/%.o: src/io/%.c include/ec_io.h include/endocast.h src/io/io_internal.h
	@mkdir -p $(dir $@)
	$(CC) $(ALL_CFLAGS) $(IO_CFLAGS) -c $< -o $@

$(O)/pic/src/io/%.o: src/io/%.c include/ec_io.h include/endocast.h src/io/io_internal.h
	@mkdir -p $(dir $@)
	$(CC) $(ALL_CFLAGS) $(IO_CFLAGS) -fPIC -c $< -o $@

CXXWARN := -Wall -Wextra -Wshadow
ifeq ($(WERROR),1)
CXXWARN += -Werror
endif
CXX_FLAGS = $(CXXWARN) $(OPT) -fvisibility=hidden -Iinclude -Isrc -DEC_BUILD \
            $(DICOM_CXXFLAGS) $(IO_CFLAGS) $(CFLAGS)

$(O)/obj/src/io/%.o: src/io/%.cc include/ec_io.h include/endocast.h src/io/io_internal.h
	@mkdir -p $(dir $@)
	$(CXX) $(CXX_FLAGS) -c $< -o $@

$(O)/pic/src/io/%.o: src/io/%.cc include/ec_io.h include/endocast.h src/io/io_internal.h
	@mkdir -p $(dir $@)
	$(CXX) $(CXX_FLAGS) -fPIC -c $< -o $@

# ray.c's row loops select on quotients: without -fno-trapping-math gcc 12
# does not vectorise them (no value changes: the option only lets a
# division run where its exception flags could be raised).
$(O)/obj/src/ray.o $(O)/pic/src/ray.o: ALL_CFLAGS += -fno-trapping-math

# Only the kernel files get ISA flags (no -mfma: every path rounds alike).
$(O)/obj/src/simd/sse41.o $(O)/pic/src/simd/sse41.o: SIMD_FLAGS := -msse4.1
$(O)/obj/src/simd/avx2.o $(O)/pic/src/simd/avx2.o: SIMD_FLAGS := -mavx2
$(O)/obj/src/simd/avx2x4.o $(O)/pic/src/simd/avx2x4.o: SIMD_FLAGS := -mavx2
# NEON is part of the AArch64 baseline: no -m flag, only SIMDe's headers
# (a directory of their own: a cross compiler keeps the host's
# /usr/include out of its search path).
$(O)/obj/src/simd/neon.o $(O)/pic/src/simd/neon.o: SIMD_FLAGS := -isystem $(SIMDE_DIR)

$(O)/obj/src/simd/%.o: src/simd/%.c $(wildcard src/simd/*.h) include/endocast.h $(wildcard src/*.h)
	@mkdir -p $(dir $@)
	$(CC) $(ALL_CFLAGS) $(SIMD_FLAGS) -c $< -o $@

$(O)/pic/src/simd/%.o: src/simd/%.c $(wildcard src/simd/*.h) include/endocast.h $(wildcard src/*.h)
	@mkdir -p $(dir $@)
	$(CC) $(ALL_CFLAGS) $(SIMD_FLAGS) -fPIC -c $< -o $@

# (frame.h includes src/simd/kern.h)
$(O)/obj/%.o: %.c include/endocast.h $(wildcard src/*.h) src/simd/kern.h
	@mkdir -p $(dir $@)
	$(CC) $(ALL_CFLAGS) -c $< -o $@

$(O)/pic/%.o: %.c include/endocast.h $(wildcard src/*.h) src/simd/kern.h
	@mkdir -p $(dir $@)
	$(CC) $(ALL_CFLAGS) -fPIC -c $< -o $@

$(STATIC): $(LIB_OBJ)
	@rm -f $@
	$(AR) rcs $@ $^

$(SHARED): $(PIC_OBJ) src/endocast.map
	$(CC) -shared -Wl,-soname,$(SONAME) -Wl,--version-script=src/endocast.map \
	    $(LDFLAGS) -o $@ $(PIC_OBJ) $(IO_LIBS) $(CORE_LIBS)
	ln -sf libendocast.so.$(VERSION) $(O)/$(SONAME)
	ln -sf $(SONAME) $(O)/libendocast.so

tools: $(TOOLS)

# The installed command-line tools (tools/, into $(O)).
$(O)/endocast-render: tools/endocast-render.c $(STATIC)
	@mkdir -p $(O)
	$(CC) $(ALL_CFLAGS) -o $@ $< $(STATIC) $(LDFLAGS) $(IO_LIBS) $(CORE_LIBS)

$(O)/endocast-phantom: tools/endocast-phantom.c $(STATIC)
	@mkdir -p $(O)
	$(CC) $(ALL_CFLAGS) -o $@ $< $(STATIC) $(LDFLAGS) $(IO_LIBS) $(CORE_LIBS)

# Example programs a user copies from (examples/NAME.c into
# $(O)/examples/NAME), built as an outside program would be: the public
# headers only, without -Isrc or EC_BUILD. make check runs each.
examples: $(EXAMPLES)

$(O)/examples/%: examples/%.c include/endocast.h include/ec_io.h $(STATIC)
	@mkdir -p $(dir $@)
	$(CC) $(WARN) $(OPT) -Iinclude $(CFLAGS) -o $@ $< \
	    $(STATIC) $(LDFLAGS) $(IO_LIBS) $(CORE_LIBS)

# Tests link the static library so that they can reach internal functions.
# cmocka is checked before any of them compiles.
$(TESTS): | cmocka-check
.PHONY: cmocka-check
cmocka-check:
	@if [ "$(HAVE_CMOCKA)" != 1 ]; then \
	    echo "cmocka not found: apt-get install libcmocka-dev (or: make deps)"; exit 1; fi
$(O)/tests/%: tests/%.c tests/ec_test.h $(STATIC)
	@mkdir -p $(dir $@)
	$(CC) $(ALL_CFLAGS) $(IO_CFLAGS) -Wno-missing-prototypes -o $@ $< $(STATIC) \
	    $(LDFLAGS) -lcmocka $(IO_LIBS) $(CORE_LIBS)

# The shared library is only for the ctypes and Python steps: builds that
# skip them (the sanitizer and portable builds) do not compile it.
CHECK_SHARED := $(if $(filter 1,$(SKIP_CTYPES)),,$(SHARED))
# bench/ab (two shared-library builds in one process) with the shared library
CHECK_AB := $(if $(CHECK_SHARED),$(O)/bench/ab,)
check: features $(TESTS) $(TOOLS) $(EXAMPLES) $(CHECK_SHARED) $(CHECK_AB)
ifneq ($(HAVE_CMOCKA),1)
	@echo "cmocka not found: apt-get install libcmocka-dev (or: make deps)"; exit 1
endif
	@fail=0; for t in $(TESTS); do \
	    echo "== $$t"; EC_TOOLS=$(O) $$t || fail=1; done; \
	    sh tests/cli_test.sh $(O) || fail=1; \
	    for e in $(EXAMPLES); do \
	        echo "== $$e"; $$e || { echo "FAIL: $$e" >&2; fail=1; }; done; \
	    if [ "$(SKIP_CTYPES)" = 1 ]; then echo "ctypes: skipped in this build"; \
	    elif command -v python3 >/dev/null 2>&1; then \
	        python3 examples/endocast_ctypes.py $(O)/$(SONAME) || fail=1; \
	    else echo "ctypes: skipped (no python3)"; fi; \
	    if [ "$(SKIP_CTYPES)" = 1 ]; then echo "python: skipped in this build"; \
	    else $(MAKE) --no-print-directory check-python || fail=1; fi; \
	    if [ $$fail -ne 0 ]; then echo "check: FAILED"; exit 1; fi; \
	    echo "check: all test binaries passed"

# The libraries the I/O part of this configuration links (the Python
# binding's build reads them: python/endocast_build.py).
.PHONY: print-io-libs
print-io-libs:
	@echo $(IO_LIBS)

# Python binding (python/): a venv in $(O)/py-venv (reused when it works),
# pip install ./python (its libendocast.a built with -fPIC in $(O)/py-lib),
# pytest, and pynrrd, OpenEXR, scipy, scikit-image and playwright when pip
# can get them (their tests skip otherwise); the tests compare
# endocast.render and endocast-view's /render.png with the tools built
# here, and drive endocast-view's page in Debian's chromium when it is
# installed (screenshots in $(O)/view-artefacts).
PY_VENV = $(abspath $(O))/py-venv
check-python: $(TOOLS)
	@if ! command -v python3 >/dev/null 2>&1; then \
	    echo "python: skipped (no python3)"; exit 0; fi; \
	set -e; t0=$$(date +%s); \
	if ! $(PY_VENV)/bin/python -c "import sys" >/dev/null 2>&1; then \
	    rm -rf $(PY_VENV); python3 -m venv $(PY_VENV); fi; \
	ENDOCAST_BUILD_DIR=$(abspath $(O))/py-lib $(PY_VENV)/bin/python -m pip \
	    install -q --disable-pip-version-check ./python pytest; \
	$(PY_VENV)/bin/python -m pip install -q --disable-pip-version-check \
	    pynrrd openexr || echo "python: pynrrd/OpenEXR not installable: their tests skip"; \
	$(PY_VENV)/bin/python -m pip install -q --disable-pip-version-check \
	    scipy scikit-image || echo "python: scipy/scikit-image not installable: the endocast-path tests skip"; \
	$(PY_VENV)/bin/python -m pip install -q --disable-pip-version-check \
	    playwright || echo "python: playwright not installable: the browser tests skip"; \
	if ! command -v chromium >/dev/null 2>&1; then \
	    echo "python: no chromium (apt-get install chromium): the browser tests of endocast-view skip"; fi; \
	cd python/tests && ENDOCAST_TOOLS=$(abspath $(O)) \
	    ENDOCAST_ARTEFACTS=$(abspath $(O))/view-artefacts $(PY_VENV)/bin/python \
	    -m pytest -q -p no:cacheprovider -rs .; \
	echo "check-python: passed in $$(( $$(date +%s) - t0 )) s"

# Sanitizer builds live in their own build directories.
SAN_COMMON := OPT="-O1 -g -fno-omit-frame-pointer" WERROR=$(WERROR)
# float-cast-overflow and float-divide-by-zero are not part of "undefined".
ASAN_FLAGS := -fsanitize=address,undefined,float-cast-overflow,float-divide-by-zero
# The sanitizer runtimes of $(CC), checked before the sanitizer builds.
.PHONY: san-check
san-check:
	@mkdir -p $(O)
	@printf 'int main(void) { return 0; }\n' > $(O)/san_probe.c
	@for f in address,undefined thread; do \
	    $(CC) -fsanitize=$$f $(O)/san_probe.c -o $(O)/san_probe >/dev/null 2>&1 || { \
	    echo "sanitize: $(CC) cannot link -fsanitize=$$f: install its runtime" \
	         "(gcc $$($(CC) -dumpversion | cut -d. -f1): apt-get install libgcc-$$($(CC) -dumpversion | cut -d. -f1)-dev," \
	         "which brings libasan, libubsan and libtsan; clang N: apt-get install libclang-rt-N-dev)"; exit 1; }; done
	@rm -f $(O)/san_probe $(O)/san_probe.c
check-asan: san-check
	$(MAKE) O=$(O)-asan $(SAN_COMMON) \
	    CFLAGS="$(ASAN_FLAGS) -fno-sanitize-recover=all" \
	    LDFLAGS="$(ASAN_FLAGS)" SKIP_CTYPES=1 check
check-ubsan: check-asan
# The same suite with the SSE4.1 kernels as the best ISA (EC_ISA_MAX caps
# what the build reports), so ASan sees every kernel's loads.
check-asan-sse41: san-check
	$(MAKE) O=$(O)-asan-sse41 $(SAN_COMMON) \
	    CFLAGS="$(ASAN_FLAGS) -fno-sanitize-recover=all -DEC_ISA_MAX=2" \
	    LDFLAGS="$(ASAN_FLAGS)" SKIP_CTYPES=1 \
	    EC_LOSSLESS_CASES=$${EC_LOSSLESS_CASES:-1000} check
check-tsan: san-check
	$(MAKE) O=$(O)-tsan $(SAN_COMMON) CFLAGS="-fsanitize=thread" \
	    LDFLAGS="-fsanitize=thread" EC_TSAN_ONLY=1 $(O)-tsan/tests/test_threads \
	    $(O)-tsan/tests/test_port
	TSAN_OPTIONS="halt_on_error=1" $(O)-tsan/tests/test_threads
	TSAN_OPTIONS="halt_on_error=1" $(O)-tsan/tests/test_port
sanitize: check-asan check-asan-sse41 check-tsan

# valgrind memcheck (no sanitizer build): the CLI on a phantom fly-through
# and two test binaries; any error or leak fails.
VALGRIND := valgrind --error-exitcode=1 --leak-check=full \
            --errors-for-leak-kinds=definite,indirect --quiet
valgrind: $(O)/tests/test_api $(O)/tests/test_io $(TOOLS)
	@command -v valgrind >/dev/null 2>&1 || { \
	    echo "valgrind not found: apt-get install valgrind"; exit 1; }
	$(VALGRIND) $(O)/tests/test_api
	$(VALGRIND) $(O)/tests/test_io
	@mkdir -p $(O)/vg
	$(O)/endocast-phantom bronchus $(O)/vg --small >/dev/null
	$(VALGRIND) $(O)/endocast-render --volume $(O)/vg/bronchus.nrrd \
	    --tf $(O)/vg/bronchus.tf --path $(O)/vg/bronchus.path --frames 2 \
	    --size 32x24 --out $(O)/vg/f.png --depth $(O)/vg/d.png --quiet
	@echo "valgrind: memcheck clean"

# Release gates: only ec_* exported; a no-threads build has no pthread
# symbols; the public headers compile as C99 -pedantic and as C++.
gates: symbols nothreads nosimd headers install-check deps-gate musl-gate

# The porting surface (docs/PORTING.md): the core built with a port's
# ec_deps.h (tests/port/port_deps.h) names nothing but what that header
# maps and the compiler-runtime allowlist; EC_THREADS=0 EC_CLOCK=0 builds
# name no thread or clock function; again with the ARM cross compilers
# when they are installed. Compiles only.
deps-gate:
	@sh tests/port/deps_gate.sh $(O)-deps "$(CC)" "$(ALL_CFLAGS)" $(CORE_SRC)

# The image's dependence on the C library (docs/PORTING.md):
# tests/port/libc_bits.c built against glibc and against musl (static, the
# core built again with musl-gcc in $(O)-musl) prints hashes of renders of
# a phantom (every method, both precisions, non-integer shininess), of the
# library's own tan/sin/atan/pow and of libm's powf; the two outputs must
# be the same. Needs musl-gcc (apt-get install musl-tools).
MUSL_CC ?= musl-gcc
musl-gate: $(STATIC)
	@command -v $(MUSL_CC) >/dev/null 2>&1 || { \
	    echo "musl-gate: $(MUSL_CC) not found: apt-get install musl-tools"; exit 1; }
	$(MAKE) --no-print-directory O=$(O)-musl CC=$(MUSL_CC) WITH_PNG=0 WITH_EXR=0 \
	    WITH_ZLIB=0 WITH_DICOM=0 WERROR=$(WERROR) $(O)-musl/libendocast.a
	$(CC) $(ALL_CFLAGS) -Wno-missing-prototypes -o $(O)/libc_bits tests/port/libc_bits.c \
	    $(STATIC) $(LDFLAGS) $(CORE_LIBS)
	$(MUSL_CC) $(ALL_CFLAGS) -Wno-missing-prototypes -static -o $(O)-musl/libc_bits \
	    tests/port/libc_bits.c $(O)-musl/libendocast.a $(CORE_LIBS)
	@$(O)/libc_bits > $(O)/libc_bits.glibc && $(O)-musl/libc_bits > $(O)-musl/libc_bits.musl; \
	    grep '^info' $(O)/libc_bits.glibc > $(O)/libc_bits.info.glibc; \
	    grep '^info' $(O)-musl/libc_bits.musl > $(O)/libc_bits.info.musl; \
	    if cmp -s $(O)/libc_bits.info.glibc $(O)/libc_bits.info.musl; then \
	        echo "musl-gate: (libm's tan, sin, atan, pow: the same on these inputs)"; \
	    else echo "musl-gate: (libm's tan, sin, atan, pow differ between glibc and musl:" \
	        "$$(diff $(O)/libc_bits.info.glibc $(O)/libc_bits.info.musl | grep -c '^<') of 4 hashes; not used by the library)"; fi; \
	    grep -v '^info' $(O)/libc_bits.glibc > $(O)/libc_bits.cmp.glibc; \
	    grep -v '^info' $(O)-musl/libc_bits.musl > $(O)/libc_bits.cmp.musl; \
	    if ! cmp -s $(O)/libc_bits.cmp.glibc $(O)/libc_bits.cmp.musl; then \
	        echo "musl-gate: glibc and musl builds differ:"; \
	        diff $(O)/libc_bits.cmp.glibc $(O)/libc_bits.cmp.musl | head -20; exit 1; fi; \
	    echo "musl-gate: glibc and musl give the same bits ($$(grep -c '^render' $(O)/libc_bits.cmp.glibc) renders," \
	        "ec__tan/sin/atan/pow, libm powf)"

# The portable build: SIMD kernels switched off, the whole suite must pass
# (EC_LOSSLESS_CASES keeps it short; the default build runs the full set).
nosimd:
	$(MAKE) O=$(O)-nosimd SIMD=0 WERROR=$(WERROR) SKIP_CTYPES=1 \
	    EC_LOSSLESS_CASES=$${EC_LOSSLESS_CASES:-500} check
	@if nm $(O)-nosimd/libendocast.a | grep -q 'avx2_\|sse41_'; then \
	    echo "nosimd: SIMD=0 build contains SIMD kernels"; exit 1; fi
	@echo "nosimd: SIMD=0 build passes the suite with the scalar path only"

# (also without the clock: EC_CLOCK=0, where tests/test_port.c checks
# that the timings come from the clock hook or read 0)
nothreads:
	$(MAKE) O=$(O)-nothreads-noclock EC_THREADS=0 EC_CLOCK=0 WITH_PNG=0 WITH_EXR=0 WITH_ZLIB=0 WITH_DICOM=0 \
	    WERROR=$(WERROR) $(O)-nothreads-noclock/libendocast.a $(O)-nothreads-noclock/tests/test_port
	@if nm $(O)-nothreads-noclock/libendocast.a | grep -q pthread_create; then \
	    echo "nothreads: EC_THREADS=0 build references pthread_create"; exit 1; fi
	@if nm $(O)-nothreads-noclock/libendocast.a | grep -q 'U clock_gettime'; then \
	    echo "nothreads: EC_CLOCK=0 build references clock_gettime"; exit 1; fi
	$(O)-nothreads-noclock/tests/test_port
	@echo "nothreads: EC_THREADS=0 EC_CLOCK=0 build has no pthread_create and no clock_gettime, and passes test_port"

headers:
	@command -v $(CXX) >/dev/null 2>&1 || { echo "headers: $(CXX) not found: apt-get install g++ (or set CXX)"; exit 1; }
	@mkdir -p $(O)
	printf '#include "endocast.h"\n#include "ec_io.h"\nint main(void) { return (int)ec_version_number() == 0; }\n' > $(O)/hdr.c
	$(CC) -std=c99 -pedantic -Wall -Wextra -Werror -Iinclude -c $(O)/hdr.c -o $(O)/hdr_c.o
	$(CXX) -x c++ -std=c++11 -pedantic -Wall -Wextra -Werror -Iinclude -c $(O)/hdr.c -o $(O)/hdr_cxx.o
	@echo "headers: C99 -pedantic and C++11 clean"

symbols: $(SHARED)
	@bad=$$(nm -D --defined-only $(SHARED) | awk '{print $$3}' | grep -v '^ec_' | grep -v '^_' ); \
	    if [ -n "$$bad" ]; then echo "exported non-ec_ symbols: $$bad"; exit 1; fi; \
	    echo "symbols: only ec_* exported"

# libFuzzer run over the NRRD reader and the other fuzz targets (clang):
# every tests/fuzz/fuzz_NAME.c is one target, linked into
# $(O)-fuzz/fuzz/fuzz_NAME against the library built once with the
# fuzzer and sanitizer instrumentation by the object rules above (a
# recursive make with O=$(O)-fuzz), so it always holds all of LIB_SRC.
#   make fuzz-build              build every target
#   make fuzz FUZZ_SECONDS=60    build, then run each target that long on
#                                a working copy of tests/fuzz/corpus/NAME
#                                in $(O)-fuzz/corpus/NAME (new inputs stay
#                                there); fails if a target fails
#   make fuzz-smoke              the same, 20 seconds a target (CI)
#   make fuzz-deps               install clang and its libFuzzer runtime
#                                where missing (root)
#   FUZZ_TARGETS="fuzz_nrrd"     a subset; FUZZ_CC=clang-15 FUZZ_CXX=clang++-15
#                                another clang
FUZZ_SECONDS ?= 60
FUZZ_CC ?= clang
FUZZ_CXX ?= clang++
FUZZ_O := $(O)-fuzz
FUZZ_SAN := $(ASAN_FLAGS) -fno-sanitize-recover=all
FUZZ_OPT := -O1 -g -fno-omit-frame-pointer
FUZZ_SRC := $(wildcard tests/fuzz/fuzz_*.c)
FUZZ_BINS := $(FUZZ_SRC:tests/fuzz/%.c=$(FUZZ_O)/fuzz/%)
FUZZ_TARGETS ?= $(FUZZ_SRC:tests/fuzz/%.c=%)

.PHONY: fuzz-build fuzz-smoke fuzz-deps fuzz-lib-force

fuzz-build: $(FUZZ_BINS)

# The sub-make decides what is stale; the targets relink only when the
# archive changed.
$(FUZZ_O)/libendocast.a: fuzz-lib-force | fuzz-check
	@$(MAKE) --no-print-directory O=$(FUZZ_O) CC=$(FUZZ_CC) CXX=$(FUZZ_CXX) \
	    OPT="$(FUZZ_OPT)" CFLAGS="-fsanitize=fuzzer-no-link $(FUZZ_SAN)" \
	    LDFLAGS= WERROR=$(WERROR) $@

$(FUZZ_O)/fuzz/%: tests/fuzz/%.c $(wildcard tests/fuzz/*.h) $(FUZZ_O)/libendocast.a \
                 include/endocast.h include/ec_io.h
	@mkdir -p $(dir $@)
	$(FUZZ_CC) $(WARN) $(FUZZ_OPT) -fsanitize=fuzzer $(FUZZ_SAN) -Iinclude \
	    -o $@ $< $(FUZZ_O)/libendocast.a $(IO_LIBS) -lm -lpthread

fuzz: fuzz-build
	sh tests/fuzz/run.sh $(FUZZ_O) $(FUZZ_SECONDS) $(FUZZ_TARGETS)

fuzz-smoke:
	@$(MAKE) --no-print-directory fuzz FUZZ_SECONDS=20

fuzz-deps:
	FUZZ_CC=$(FUZZ_CC) sh tests/fuzz/deps.sh

# Before building anything for make fuzz: the compiler and its libFuzzer
# runtime, with the step that installs them when they are missing.
.PHONY: fuzz-check
fuzz-check:
	@command -v $(FUZZ_CC) >/dev/null 2>&1 || { \
	    echo "fuzz: $(FUZZ_CC) not found: run sh tests/fuzz/deps.sh (make fuzz-deps) as root, or set FUZZ_CC=clang-N"; exit 1; }
	@printf 'int LLVMFuzzerTestOneInput(const unsigned char *d, unsigned long n);\nint LLVMFuzzerTestOneInput(const unsigned char *d, unsigned long n) { (void)d; (void)n; return 0; }\n' | \
	    $(FUZZ_CC) -x c -fsanitize=fuzzer,address,undefined - -o $(O)-fuzz-probe >/dev/null 2>&1 || { \
	    echo "fuzz: $(FUZZ_CC) cannot link -fsanitize=fuzzer (no libFuzzer runtime): run sh tests/fuzz/deps.sh (make fuzz-deps) as root"; exit 1; }
	@rm -f $(O)-fuzz-probe

bench: $(BENCHES) $(TOOLS)
	CC="$(CC)" BENCH_CFLAGS="$(OPT) $(CFLAGS)" BENCH_QUICK="$(BENCH_QUICK)" \
	    sh bench/run.sh $(O)

trade: $(O)/bench/trade $(TOOLS)
	sh bench/trade.sh $(O) $(TRADE_ARGS)

trade-deps: bench-deps

split: $(TOOLS)
	@command -v python3 >/dev/null 2>&1 || { echo "split: python3 not found: apt-get install python3"; exit 1; }
	python3 bench/split.py $(O) $(SPLIT_ARGS)

# Instructions a ray of the default, brute force and brute force with the
# field gradient (callgrind, bench/count.sh); fails above COUNT_MAX (2600).
count: $(TOOLS)
	sh bench/count.sh $(O)

# docs/FOOTPRINT.md's figures: text size of the core, I/O and kernel
# objects, then the footprint test's table (it asserts the targets).
footprint: $(TOOLS) $(O)/tests/test_footprint
	@echo "code (size, text bytes): core, I/O, kernels"
	@size -t $(filter-out $(O)/obj/src/io/% $(O)/obj/src/simd/%,$(LIB_OBJ)) | tail -1
	@size -t $(filter $(O)/obj/src/io/%,$(LIB_OBJ)) | tail -1
	@size $(filter $(O)/obj/src/simd/%,$(LIB_OBJ))
	EC_TOOLS=$(O) $(O)/tests/test_footprint

bench-deps:
	@if python3 -c "import matplotlib" >/dev/null 2>&1 || \
	    /usr/bin/python3 -c "import matplotlib" >/dev/null 2>&1; then \
	    echo "bench-deps: matplotlib present"; else \
	    DEBIAN_FRONTEND=noninteractive apt-get update -qq && \
	    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq \
	        --no-install-recommends python3-matplotlib; fi

# Any bench/NAME.c builds into $(O)/bench/NAME, linked with the static
# library so that it can reach the internal ec__ functions.
# dlopen: in libc since glibc 2.34 and in musl, in libdl before
$(O)/bench/ab: CORE_LIBS += -ldl
$(O)/bench/%: bench/%.c $(STATIC)
	@mkdir -p $(dir $@)
	$(CC) $(ALL_CFLAGS) -Wno-missing-prototypes -o $@ $< $(STATIC) \
	    $(LDFLAGS) $(IO_LIBS) $(CORE_LIBS)

demo: all
	sh examples/demo.sh $(O)

deps:
	sh .ci/deps.sh

# Peer benchmark against VTK's CPU ray caster (docs/BENCH-VTK.md): installs
# the vtk wheel into $(O)/vtk-venv (and Mesa EGL as root), then runs it.
.PHONY: bench-vtk
bench-vtk: $(TOOLS)
	sh bench/vtk_setup.sh $(O)
	sh bench/vtk_peer.sh $(O)

install: install-pc install-cmake install-static install-shared \
         install-includes install-tools

install-tools: $(TOOLS)
	install -d $(DESTDIR)$(BINDIR)
	install -m 755 $(TOOLS) $(DESTDIR)$(BINDIR)

# Libraries a static link needs besides libendocast.a: those without a
# pkg-config file (GDCM, libstdc++ for the DICOM unit) are listed here,
# the others come from Requires.private.
PC_LIBS_PRIVATE := $(filter-out $(shell $(PKG_CONFIG) --libs $(IO_PC) 2>/dev/null),$(IO_LIBS)) $(CORE_LIBS)
STATIC_LIBS := $(IO_LIBS) $(CORE_LIBS)
CMAKEDIR ?= $(LIBDIR)/cmake/endocast
install-cmake:
	install -d $(DESTDIR)$(CMAKEDIR)
	sed -e 's|@VERSION@|$(VERSION)|g' -e 's|@MAJOR@|$(MAJOR)|g' \
	    -e 's|@MINOR@|$(MINOR)|g' -e 's|@STATIC_LIBS@|$(strip $(STATIC_LIBS))|g' \
	    -e "s|@INCLUDE_FROM_LIBDIR@|$$(realpath -m --relative-to='$(LIBDIR)' '$(INCLUDEDIR)')|g" \
	    src/endocastConfig.cmake.in > $(DESTDIR)$(CMAKEDIR)/endocastConfig.cmake
	sed -e 's|@VERSION@|$(VERSION)|g' -e 's|@MAJOR@|$(MAJOR)|g' \
	    -e 's|@MINOR@|$(MINOR)|g' \
	    src/endocastConfigVersion.cmake.in > $(DESTDIR)$(CMAKEDIR)/endocastConfigVersion.cmake

# Installs into a scratch DESTDIR and builds an outside program against it
# four ways (pkg-config and CMake's find_package, shared and static), then
# runs each.
IC := $(abspath $(O))/install-check
install-check: $(TOOLS) $(STATIC) $(SHARED)
	@command -v $(PKG_CONFIG) >/dev/null 2>&1 || { echo "install-check: $(PKG_CONFIG) not found: apt-get install pkg-config"; exit 1; }
	rm -rf $(IC)
	$(MAKE) --no-print-directory install DESTDIR=$(IC)/root PREFIX=/usr/local
	PKG_CONFIG_PATH=$(IC)/root/usr/local/lib/pkgconfig PKG_CONFIG_SYSROOT_DIR=$(IC)/root \
	    sh -c '$(CC) -std=c99 -o $(IC)/pc_shared tests/consumer/consumer.c $$($(PKG_CONFIG) --cflags --libs endocast) && \
	           $(CC) -std=c99 -static-libgcc -o $(IC)/pc_static tests/consumer/consumer.c $$($(PKG_CONFIG) --cflags endocast) \
	               $(IC)/root/usr/local/lib/libendocast.a $$($(PKG_CONFIG) --static --libs-only-other --libs-only-l endocast | sed "s/-lendocast//")'
	LD_LIBRARY_PATH=$(IC)/root/usr/local/lib $(IC)/pc_shared
	$(IC)/pc_static
	@if command -v cmake >/dev/null 2>&1; then \
	    cmake -S tests/consumer -B $(IC)/cmake -DCMAKE_PREFIX_PATH=$(IC)/root/usr/local \
	        -DCMAKE_C_COMPILER=$(CC) >$(IC)/cmake.log 2>&1 && \
	    cmake --build $(IC)/cmake >>$(IC)/cmake.log 2>&1 || { cat $(IC)/cmake.log; exit 1; }; \
	    LD_LIBRARY_PATH=$(IC)/root/usr/local/lib $(IC)/cmake/consumer_shared && \
	    $(IC)/cmake/consumer_static; \
	else echo "install-check: cmake not found (apt-get install cmake): CMake consumer skipped"; fi
	@echo "install-check: pkg-config and CMake consumers, shared and static, built and ran"

install-includes:
	install -d $(DESTDIR)$(INCLUDEDIR)
	install -m 644 include/endocast.h include/ec_io.h $(DESTDIR)$(INCLUDEDIR)

install-static: $(STATIC)
	install -d $(DESTDIR)$(LIBDIR)
	install -m 644 $(STATIC) $(DESTDIR)$(LIBDIR)

install-shared: $(SHARED)
	install -d $(DESTDIR)$(LIBDIR)
	install -m 755 $(SHARED) $(DESTDIR)$(LIBDIR)
	ln -sf libendocast.so.$(VERSION) $(DESTDIR)$(LIBDIR)/$(SONAME)
	ln -sf $(SONAME) $(DESTDIR)$(LIBDIR)/libendocast.so

install-pc:
	install -d $(DESTDIR)$(PKGCONFIGDIR)
	printf 'prefix=%s\nlibdir=%s\nincludedir=%s\n\nName: endocast\nDescription: lossless progressive volume ray casting for virtual endoscopy\nVersion: %s\nLibs: -L$${libdir} -lendocast\nLibs.private: %s\nRequires.private: %s\nCflags: -I$${includedir}\n' \
	    '$(PREFIX)' '$(LIBDIR)' '$(INCLUDEDIR)' '$(VERSION)' '$(strip $(PC_LIBS_PRIVATE))' '$(IO_PC)' \
	    > $(DESTDIR)$(PKGCONFIGDIR)/endocast.pc

uninstall:
	rm -f $(DESTDIR)$(INCLUDEDIR)/endocast.h $(DESTDIR)$(INCLUDEDIR)/ec_io.h
	rm -f $(DESTDIR)$(LIBDIR)/libendocast.a $(DESTDIR)$(LIBDIR)/libendocast.so*
	rm -f $(DESTDIR)$(PKGCONFIGDIR)/endocast.pc
	rm -rf $(DESTDIR)$(CMAKEDIR)
	rm -f $(DESTDIR)$(BINDIR)/endocast-render $(DESTDIR)$(BINDIR)/endocast-phantom

clean:
	rm -rf $(O) $(O)-asan $(O)-asan-sse41 $(O)-tsan $(O)-nothreads $(O)-nothreads-noclock $(O)-deps $(O)-musl $(O)-nosimd $(O)-fuzz

# The cmocka suite cross-built for ARM and run under qemu-user
# (tests/cross/check.sh; the toolchain, qemu-user-static and SIMDe from
# sh tests/cross/deps.sh, as root): aarch64 with the NEON kernels, armhf
# (32-bit ARMv7) on the scalar path, each in $(O)-ARCH with -Werror.
.PHONY: check-aarch64 check-armhf check-arm cross-deps
check-aarch64:
	sh tests/cross/check.sh aarch64 $(O)
check-armhf:
	sh tests/cross/check.sh armhf $(O)
check-arm: check-aarch64 check-armhf
# AArch64 instructions a ray, NEON against scalar, on the bronchus phantom
# under qemu-user (tests/cross/count.sh; COUNT_SIZE=64 pixels a side)
.PHONY: count-aarch64
count-aarch64:
	sh tests/cross/count.sh $(O) $(or $(COUNT_SIZE),64)
cross-deps:
	sh tests/cross/deps.sh
