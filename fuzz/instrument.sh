#!/bin/sh
# RUSTC_WRAPPER for fuzz/run.sh: adds libFuzzer's coverage instrumentation to knack's crates,
# the fuzz targets and the parsers they call, and to nothing else (tract, iceoryx2 and the rest
# build as usual, so the fuzz build stays short).
rustc="$1"
shift
case " $* " in
*" --crate-name build_script_"*) exec "$rustc" "$@" ;;
*" --crate-name knack_"* | *" --crate-type bin "* | *" --crate-name tobj "* | *" --crate-name stl_io "* | \
    *" --crate-name toml "* | *" --crate-name toml_parser "* | *" --crate-name serde_json "* | \
    *" --crate-name zip "* | *" --crate-name ndarray_npy "* | *" --crate-name fast_float2 "*)
    exec "$rustc" "$@" -Cpasses=sancov-module -Cllvm-args=-sanitizer-coverage-level=4 \
        -Cllvm-args=-sanitizer-coverage-inline-8bit-counters -Cllvm-args=-sanitizer-coverage-pc-table \
        -Cllvm-args=-sanitizer-coverage-trace-compares --cfg fuzzing
    ;;
*) exec "$rustc" "$@" ;;
esac
