#!/usr/bin/env bash
# Builds the fuzz targets with libFuzzer's coverage instrumentation on the stable toolchain and
# runs each one from its seeded corpus (fuzz/corpus/TARGET, read only; what a run finds goes to
# target/fuzz-corpus/TARGET).
#
#   fuzz/run.sh                 10,000 cases per target (100,000 in all): what ./test.sh runs
#   fuzz/run.sh --runs N        N cases per target
#   fuzz/run.sh --seconds S     S seconds per target instead (the longer run in BENCHMARKS.md)
#   fuzz/run.sh ... TARGET...   only these targets
#
# A case fails on a panic, on taking over 10 s, or on using over 1 GB; libFuzzer then writes
# the input to target/fuzz-artifacts/TARGET/ and this script exits non-zero. Rerun one case
# with `target/fuzz-bin/TARGET FILE`.
set -euo pipefail
cd "$(dirname "$0")/.."
limit=(-runs=10000)
targets=()
while [[ $# -gt 0 ]]; do
  case "$1" in
    --runs) limit=(-runs="$2"); shift 2 ;;
    --seconds) limit=(-max_total_time="$2"); shift 2 ;;
    -*) echo "fuzz/run.sh: unknown option $1" >&2; exit 2 ;;
    *) targets+=("$1"); shift ;;
  esac
done
[[ ${#targets[@]} -gt 0 ]] || targets=(path_csv trajectory_csv maskplanner rules_json robot_toml mesh record npz model_metadata wire)

# knack's crates, built with debug assertions and overflow checks as well: that gives them
# artifacts of their own, so the instrumented build neither overwrites the test build's nor
# rebuilds the dependencies they share. In 16 codegen units, not the release profile's one:
# they are compiled on both cores (this build 62 s -> 43 s with its 100,000 cases).
config=()
for p in knack-core knack-formats knack-geometry knack-shm knack-live knack-learning knack-fuzz; do
  config+=(--config "profile.release.package.$p.debug-assertions=true"
           --config "profile.release.package.$p.overflow-checks=true"
           --config "profile.release.package.$p.codegen-units=16")
done
# A wrapper of the caller's (./test.sh's clippy-driver) still compiles knack's crates, after the
# instrumentation is added (fuzz/instrument.sh). Cargo does not see the caller's wrapper in its
# fingerprints: crates built by a run without it are not linted again by a run with it until
# they change (a fresh clone's ./test.sh lints them all).
KNACK_LINT="${RUSTC_WORKSPACE_WRAPPER:-}" RUSTC_WORKSPACE_WRAPPER="$PWD/fuzz/instrument.sh" \
  cargo build --release --quiet -p knack-fuzz --bins "${config[@]}"
# A plain build (`cargo build --workspace`) puts uninstrumented binaries of the same names in
# target/release: run copies.
bin=target/fuzz-bin
mkdir -p "$bin"
for t in "${targets[@]}"; do cp "target/release/$t" "$bin/$t"; done

total=0
for t in "${targets[@]}"; do
  found="target/fuzz-corpus/$t" artifacts="target/fuzz-artifacts/$t/"
  mkdir -p "$found" "$artifacts"
  log="target/fuzz-artifacts/$t.log"
  if ! "$bin/$t" "${limit[@]}" -timeout=10 -rss_limit_mb=1024 -malloc_limit_mb=1024 \
      -artifact_prefix="$artifacts" -print_final_stats=1 "$found" "fuzz/corpus/$t" >"$log" 2>&1; then
    tail -40 "$log" >&2
    echo "fuzz: $t FAILED; the input is in $artifacts" >&2
    exit 1
  fi
  runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log")
  cov=$(grep -o 'cov: [0-9]*' "$log" | tail -1)
  peak=$(sed -n 's/^stat::peak_rss_mb: *//p' "$log")
  secs=$(grep -o 'Done [0-9]* runs in [0-9]* second' "$log" | grep -o 'in [0-9]*' | tr -dc 0-9)
  printf 'fuzz: %-15s %8s cases  %-9s peak %4s MB  %ss  0 failures\n' "$t" "$runs" "$cov" "$peak" "${secs:-?}"
  total=$((total + runs))
done
echo "fuzz: $total cases in all, 0 panics, 0 cases over 10 s or 1 GB"
