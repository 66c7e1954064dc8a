#!/usr/bin/env bash
# Every check knack has, on a fresh machine: installs what it needs, then format, lints, the
# core's firmware builds, and every test (the firmware digest test runs QEMU).
set -euo pipefail
cd "$(dirname "$0")"

step() { printf '\n== %s\n' "$*"; }

step "toolchain"
rustup target add thumbv7em-none-eabihf >/dev/null
rustup component add rustfmt clippy >/dev/null 2>&1 || true

if ! command -v qemu-system-arm >/dev/null; then
  step "installing qemu-system-arm (Debian)"
  sudo_=""; [ "$(id -u)" -eq 0 ] || sudo_="sudo"
  $sudo_ apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo_ apt-get install -y -qq qemu-system-arm >/dev/null
fi
qemu-system-arm --version | head -1

step "format"
cargo fmt --all -- --check
(cd firmware && cargo fmt -- --check)

step "clippy (host, -D warnings)"
cargo clippy --workspace --all-targets --locked -- -D warnings

step "knack-core for thumbv7em-none-eabihf (default features, every feature; no std, no dev-deps)"
cargo build -p knack-core --target thumbv7em-none-eabihf --release --locked
cargo build -p knack-core --target thumbv7em-none-eabihf --release --locked --all-features
cargo clippy -p knack-core --target thumbv7em-none-eabihf --all-features --locked -- -D warnings
(cd firmware && cargo clippy --release --locked -- -D warnings)

step "tests"
cargo test --workspace --locked
