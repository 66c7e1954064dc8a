#!/bin/sh
# RUSTC_WORKSPACE_WRAPPER for fuzz/run.sh: adds libFuzzer's coverage instrumentation to knack's
# crates and the fuzz targets. Cargo calls it for workspace members only, so the dependencies
# (tract, iceoryx2, the parsers knack calls) build as usual and are shared with the test build:
# the fuzzer's coverage is that of knack's own code, which is where the readers' checks are.
#
# KNACK_LINT, when fuzz/run.sh is given a workspace wrapper of its own (./test.sh's clippy-driver),
# compiles them through it: the fuzz targets are linted by the build that instruments them, the
# only build of them ./test.sh makes.
rustc="$1"
shift
case " $* " in
*" --crate-name build_script_"*) exec "$rustc" "$@" ;;
*" --crate-name knack_"* | *" --crate-type bin "*)
    exec ${KNACK_LINT:+"$KNACK_LINT"} "$rustc" "$@" -Cpasses=sancov-module -Cllvm-args=-sanitizer-coverage-level=4 \
        -Cllvm-args=-sanitizer-coverage-inline-8bit-counters -Cllvm-args=-sanitizer-coverage-pc-table \
        -Cllvm-args=-sanitizer-coverage-trace-compares --cfg fuzzing
    ;;
*) exec "$rustc" "$@" ;;
esac
