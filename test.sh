#!/usr/bin/env bash
# Every check knack has, on a fresh machine: installs what it needs, then format, lints, the
# core's firmware builds, and every test (the firmware digest test runs QEMU, the live tests run
# controller and host processes over real shared memory), 100,000 fuzz cases over every reader,
# the trainer's round trip through tract, and `knack demo`.
#
# One build serves the lints, the tests and the binaries: the workspace is compiled once, in
# the release profile, with clippy as the compiler's wrapper for knack's own crates (clippy
# lints them during the build that also produces the test and release binaries).
set -euo pipefail
cd "$(dirname "$0")"

# One clean build: incremental caches would only take disk.
export CARGO_INCREMENTAL=0
df -h . | tail -1 | awk '{print "disk: " $4 " free of " $2}'

# Background jobs still running stopped and temporary files removed however the script ends
# (a job's variable is cleared once it has been waited for).
cleanup() {
  local job
  for job in ${python_job:-} ${demo_job:-}; do kill "$job" 2>/dev/null || true; done
  rm -rf ${smoke:+"$smoke"} ${python_log:+"$python_log"}
}
trap cleanup EXIT

started=$(date +%s)
stage_name=""
stage_started=$started
times=()
stage() {
  local now
  now=$(date +%s)
  if [ -n "$stage_name" ]; then
    times+=("$(printf '%5d s  %s' $((now - stage_started)) "$stage_name")")
    printf '== %s: %d s\n' "$stage_name" $((now - stage_started))
  fi
  stage_name="$*"
  stage_started=$now
  [ -n "$stage_name" ] && printf '\n== %s\n' "$stage_name"
  return 0
}
summary() {
  stage ""
  printf '\nstage times:\n'
  printf '%s\n' "${times[@]}"
  printf '%5d s  in all\n' $(($(date +%s) - started))
}

stage "toolchain"
rustup target add thumbv7em-none-eabihf >/dev/null
rustup component add rustfmt clippy >/dev/null 2>&1 || true
clippy_driver="$(dirname "$(rustup which cargo)")/clippy-driver"

# Debian packages: QEMU for the firmware test, DejaVu Sans for plot text.
missing=()
command -v qemu-system-arm >/dev/null || missing+=(qemu-system-arm)
[ -f /usr/share/fonts/truetype/dejavu/DejaVuSans.ttf ] || missing+=(fonts-dejavu-core)
if [ ${#missing[@]} -gt 0 ]; then
  stage "installing ${missing[*]} (Debian)"
  sudo_=""; [ "$(id -u)" -eq 0 ] || sudo_="sudo"
  $sudo_ apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo_ apt-get install -y -qq "${missing[@]}" >/dev/null
fi
qemu-system-arm --version | head -1

# The Python environment installs in the background while Rust builds: it waits on the network
# and the disk more than on the CPU. The trainer smoke waits for it. (Its bytecode is compiled
# at install, a third of the install's CPU: without it every Python process here compiles torch
# again where PYTHONDONTWRITEBYTECODE is set, 27 s more for the smoke stage.)
stage "python environment (train/.venv, pinned in train/pyproject.toml): started in the background"
python_log=$(mktemp)
(
  if ! train/.venv/bin/python -c "import knack_train, torch, onnx, onnxruntime, scipy, mcap, mcap_ros2" 2>/dev/null; then
    python3 -m venv train/.venv
    train/.venv/bin/pip install -q --upgrade pip
    train/.venv/bin/pip install -q -e train
  fi
) >"$python_log" 2>&1 &
python_job=$!

stage "format"
cargo fmt --all -- --check
(cd firmware && cargo fmt -- --check)

# clippy-driver as the workspace's compiler wrapper: knack's crates are linted (-D warnings)
# while they are compiled for real; dependencies are compiled by rustc as usual. The firmware
# build here is the one its QEMU test then runs.
export RUSTC_WORKSPACE_WRAPPER="$clippy_driver"
export CLIPPY_ARGS="-D__CLIPPY_HACKERY__warnings__CLIPPY_HACKERY__"

# The firmware is its own workspace and links knack-core with default features: clippy as the
# compiler's wrapper there lints both (cargo caps lints, and so clippy, for registry crates).
# Every feature is checked (type-checked and linted, no code generated: nothing links a library
# alone); the firmware then compiles and links knack-core for real.
stage "knack-core for thumbv7em-none-eabihf (every feature checked; then default features built, in the firmware; no std, no dev-deps), linted by clippy"
cargo check -p knack-core --target thumbv7em-none-eabihf --release --locked --all-features
(cd firmware && RUSTC_WORKSPACE_WRAPPER="" RUSTC_WRAPPER="$clippy_driver" cargo build --release --locked)

# What the tests run (libraries' and binaries' unit tests where they have any, `test = true`;
# integration tests, and the binaries they call) and the benchmarks (with the bench binaries).
# A binary gets a test harness only where its `test` flag is true (knack's binaries have no unit
# tests and set it false, and `bench` too), and the fuzz targets are built by the fuzz stage
# alone, instrumented and linted.
stage "build: the libraries, binaries, tests and benchmarks of the workspace (the fuzz targets in the fuzz stage), release profile, linted by clippy"
cargo test --workspace --tests --benches --release --locked --no-run

stage "tests"
cargo test --workspace --release --locked

knack=target/release/knack
test -x target/release/knack-controller

# The demo runs in real time (about 35 s of motion, 3 s of CPU): it runs beside the fuzz build
# and is checked after the MaskPlanner import. The wake-up jitter it prints is therefore taken beside
# a build; BENCHMARKS.md has the live system's figures.
smoke=$(mktemp -d)
stage "knack demo: the main job end to end (bundled model, controller process, shared memory, replay): started in the background"
$knack demo --out "$smoke/demo" >"$smoke/demo.log" 2>&1 &
demo_job=$!

stage "fuzz: every reader and the wire decoders, 10,000 cases each (libFuzzer, coverage-guided; fuzz/run.sh)"
fuzz/run.sh

stage "python environment: waiting for the background install"
python_status=0
wait "$python_job" || python_status=$?
python_job=""
if [ "$python_status" -ne 0 ]; then
  cat "$python_log"
  echo "python environment: the install failed (its output is above)"
  exit 1
fi

stage "trainer smoke: a few dozen samples, two epochs, ONNX export, run by tract through knack eval"
$knack generate --family lshape --count 48 --demos-per-object 4 --seed 5 --out "$smoke/data"
train/.venv/bin/python -m knack_train.train --data "$smoke/data" --out "$smoke/model/smoke" --epochs 2 --threads 2
$knack eval --model "$smoke/model/smoke.onnx" --data "$smoke/data" --split test > "$smoke/rust.json"
train/.venv/bin/python -m knack_train.compare "$smoke/model/smoke.metrics.json" "$smoke/rust.json"
echo "smoke: 1 passed, 0 failed"

stage "MaskPlanner / PaintNet import against scipy's Euler conversion (a reader knack did not write)"
train/.venv/bin/python -m knack_train.check_maskplanner --knack "$knack"

stage "knack demo: waiting for it; its output"
demo_status=0
wait "$demo_job" || demo_status=$?
demo_job=""
cat "$smoke/demo.log"
[ "$demo_status" -eq 0 ] || { echo "demo: knack demo failed (exit $demo_status)"; exit 1; }
for f in demo_lshape.csv window_path.csv window_live.csv record.mcap transfer.png demonstration.png; do
  test -s "$smoke/demo/$f" || { echo "demo: $f missing"; exit 1; }
done
echo "demo: 1 passed, 0 failed"

stage "the demo's MCAP run log decoded by the mcap and mcap-ros2-support packages (a reader knack did not write): every tick's pose is the live telemetry's, to the bit"
train/.venv/bin/python -m knack_train.check_mcap "$smoke/demo/record.mcap" "$smoke/demo/window_live.csv"
echo "mcap: 1 passed, 0 failed"
du -sh target | awk '{print "target/: " $1}'
summary
