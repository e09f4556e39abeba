#!/bin/sh
# Installs what the fuzz targets need (make fuzz-deps; CI before make
# fuzz-smoke): clang when it is missing, and the compiler-rt runtime
# (libFuzzer, ASan, UBSan) of that clang when -fsanitize=fuzzer cannot
# link. Run as root; does nothing when both are present.
set -e
CC=${FUZZ_CC:-clang}
export DEBIAN_FRONTEND=noninteractive
updated=0
apt_install() {
    if [ $updated -eq 0 ]; then
        apt-get update -qq
        updated=1
    fi
    apt-get install -y -qq --no-install-recommends "$@"
}
if ! command -v "$CC" >/dev/null 2>&1; then
    echo "fuzz-deps: installing clang"
    apt_install clang
fi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
printf 'int LLVMFuzzerTestOneInput(const unsigned char *d, unsigned long n);\nint LLVMFuzzerTestOneInput(const unsigned char *d, unsigned long n) { (void)d; (void)n; return 0; }\n' > "$tmp/t.c"
links() {
    "$CC" -fsanitize=fuzzer,address,undefined "$tmp/t.c" -o "$tmp/t" >/dev/null 2>&1
}
if ! links; then
    major=$("$CC" -dumpversion | cut -d. -f1)
    echo "fuzz-deps: installing libclang-rt-$major-dev (libFuzzer runtime)"
    apt_install "libclang-rt-$major-dev"
    if ! links; then
        echo "fuzz-deps: $CC -fsanitize=fuzzer still does not link" >&2
        exit 1
    fi
fi
echo "fuzz-deps: $CC with libFuzzer present"
