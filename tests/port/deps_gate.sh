#!/bin/sh
# make deps-gate: the porting surface is complete (docs/PORTING.md).
#   sh tests/port/deps_gate.sh OUTDIR CC "CFLAGS" SRC...
# 1. The core (SRC) compiled with a port's ec_deps.h (tests/port/
#    port_deps.h, freestanding headers only) leaves nothing undefined (nm
#    -u) but the port_* functions it maps every dependency to, the
#    library's own ec_* symbols and the compiler-runtime allowlist below.
# 2. The same with EC_THREADS=0 EC_CLOCK=0 names no thread and no clock
#    function; with the default ec_deps.h such a build has no pthread_*
#    and no clock_gettime.
# 3. 1 again with each cross compiler that is installed
#    (aarch64-linux-gnu-gcc, arm-linux-gnueabihf-gcc; the x86 kernels left
#    out as the Makefile does there), where the compiler runtime differs.
# Compile only: nothing is linked or run.
set -e
out=$1
cc=$2
cflags=$3
shift 3
# the thread and clock switches are the gate's to set
cflags=$(echo " $cflags " | sed 's/ -DEC_THREADS=[^ ]*/ /g; s/ -DEC_CLOCK=[^ ]*/ /g')
threads='-DEC_THREADS=1 -DEC_CLOCK=1' 
srcs="$*"
mkdir -p "$out"

# What a port cannot route through ec_deps.h (each is in docs/PORTING.md):
#   memcpy memset memmove memcmp  calls the compiler emits for copies and
#                                 loops (GCC and Clang need them even
#                                 freestanding)
#   __cpu_model __cpu_indicators __cpu_features2
#                                 __builtin_cpu_supports (x86 dispatch,
#                                 libgcc)
#   _GLOBAL_OFFSET_TABLE_         the linker's (PIC code)
#   __stack_chk_fail __stack_chk_guard __stack_chk_fail_local
#                                 -fstack-protector (toolchains that
#                                 enable it by default)
#   __aarch64_*                   outline atomics of the __atomic builtins
#                                 (libgcc; -mno-outline-atomics inlines
#                                 them)
#   __aeabi_* __gnu_*             ARM EABI run-time helpers (integer
#                                 division, 64-bit shifts, conversions)
#   __divdi3 __udivdi3 __moddi3 __umoddi3 __udivmoddi4 __divmoddi4
#   __fixdfdi __fixunsdfdi __floatdidf __floatundidf __fixsfdi
#   __fixunssfdi __floatdisf __floatundisf __popcountsi2 __popcountdi2
#   __ctzdi2 __clzdi2            libgcc's 64-bit arithmetic and bit
#                                 counts on 32-bit targets
allow='^(memcpy|memset|memmove|memcmp|__cpu_model|__cpu_indicators|__cpu_features2|_GLOBAL_OFFSET_TABLE_|__stack_chk_fail|__stack_chk_guard|__stack_chk_fail_local|__aarch64_[a-z0-9_]+|__aeabi_[a-z0-9_]+|__gnu_[a-z0-9_]+|__(u?div|u?mod|u?divmod)[a-z]i[34]|__fix(uns)?[sd]fdi|__float(un)?di[sd]f|__popcount[sd]i2|__[cl]tzdi2)$'

flags_of() { # source -> its ISA flags in the Makefile
    case $1 in
    src/simd/sse41.c) echo -msse4.1 ;;
    src/simd/avx2.c | src/simd/avx2x4.c) echo -mavx2 ;;
    src/ray.c) echo -fno-trapping-math ;;
    esac
}

# $1 tag, $2 compiler and flags, $3 nm, $4 extra flags, $5 sources;
# prints the undefined symbols that are not ec_*
undef() {
    d="$out/$1"
    mkdir -p "$d"
    rm -f "$d"/*.o
    for f in $5; do
        # shellcheck disable=SC2086
        $2 $cflags $4 $(flags_of "$f") -c "$f" -o "$d/$(echo "$f" | tr / _).o"
    done
    $3 -u "$d"/*.o | awk 'NF == 2 && $1 == "U" { print $2 }' |
        grep -v '^ec_' | sort -u
}

PORT='-DEC_DEPS_HEADER="port_deps.h" -Itests/port'
fail=0
check_port() { # $1 tag, $2 cc, $3 nm, $4 flags, $5 sources
    syms=$(undef "$1" "$2" "$3" "$4 $PORT" "$5")
    bad=$(echo "$syms" | grep -v '^port_' | grep -Ev "$allow" || true)
    if [ -n "$bad" ]; then
        echo "deps-gate ($1): the core names what ec_deps.h does not route:" $bad
        fail=1
    else
        echo "deps-gate ($1): only port_* and the allowlist:" \
            $(echo "$syms" | grep -v '^port_' || true)
    fi
    last_syms=$syms
}

check_port native "$cc" "${NM:-nm}" "$threads" "$srcs"
# the routed functions must all be there: a port that misses one fails to
# link, not to run
n=$(echo "$last_syms" | grep -c '^port_' || true)
if [ "$n" -lt 20 ]; then
    echo "deps-gate: only $n port_* functions named (the gate is not seeing the port header?)"
    fail=1
fi

syms=$(undef nothreads "$cc" "${NM:-nm}" "-DEC_THREADS=0 -DEC_CLOCK=0 $PORT" "$srcs")
bad=$(echo "$syms" | grep -E '^port_(thread|mutex|cond|clock)' || true)
if [ -n "$bad" ]; then
    echo "deps-gate: EC_THREADS=0 EC_CLOCK=0 still names:" $bad
    fail=1
fi
syms=$(undef noclock "$cc" "${NM:-nm}" "-DEC_THREADS=0 -DEC_CLOCK=0" "$srcs")
bad=$(echo "$syms" | grep -E '^(pthread_|clock_gettime|clock_)' || true)
if [ -n "$bad" ]; then
    echo "deps-gate: EC_THREADS=0 EC_CLOCK=0 build with ec_deps.h names:" $bad
    fail=1
else
    echo "deps-gate: EC_THREADS=0 EC_CLOCK=0: no thread and no clock function"
fi

# cross compilers: the core without the x86 kernels, scalar
xsrcs=$(for f in $srcs; do case $f in
    src/simd/sse41.c | src/simd/avx2.c | src/simd/avx2x4.c) ;;
    *) echo "$f" ;; esac; done)
for x in aarch64-linux-gnu arm-linux-gnueabihf; do
    if command -v "$x-gcc" >/dev/null 2>&1; then
        check_port "$x" "$x-gcc" "$x-nm" "$threads -DEC_NO_SIMD" "$xsrcs"
    else
        echo "deps-gate ($x): skipped ($x-gcc not installed: apt-get install gcc-$x)"
    fi
done
exit $fail
