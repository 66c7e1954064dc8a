#!/bin/sh
# RUSTC_WORKSPACE_WRAPPER for fuzz/run.sh: adds libFuzzer's coverage instrumentation to knack's
# crates and the fuzz targets. Cargo calls it for workspace members only, so the dependencies
# (tract, iceoryx2, the parsers knack calls) build as usual and are shared with the test build:
# the fuzzer's coverage is that of knack's own code, which is where the readers' checks are.
rustc="$1"
shift
case " $* " in
*" --crate-name build_script_"*) exec "$rustc" "$@" ;;
*" --crate-name knack_"* | *" --crate-type bin "*)
    exec "$rustc" "$@" -Cpasses=sancov-module -Cllvm-args=-sanitizer-coverage-level=4 \
        -Cllvm-args=-sanitizer-coverage-inline-8bit-counters -Cllvm-args=-sanitizer-coverage-pc-table \
        -Cllvm-args=-sanitizer-coverage-trace-compares --cfg fuzzing
    ;;
*) exec "$rustc" "$@" ;;
esac
