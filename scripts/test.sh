#!/usr/bin/env bash
# The whole l2d2 test suite, from a fresh clone: installs the WebAssembly target the plugins
# need, checks formatting and lints in both workspaces (engine and plugins), then runs every
# unit and end-to-end test. CI (.ci/run) runs exactly this script.
set -euo pipefail
cd "$(dirname "$0")/.."

if command -v rustup >/dev/null 2>&1; then
  rustup target add wasm32-wasip2
  rustup component add rustfmt clippy >/dev/null 2>&1 || true
fi

step() { printf '\n==> %s\n' "$*"; }

step "formatting"
cargo fmt --all -- --check
cargo fmt --all --manifest-path plugins/Cargo.toml -- --check
cargo fmt --manifest-path examples/plugin-template/Cargo.toml -- --check
cargo fmt --manifest-path tests/native-segmenter/Cargo.toml -- --check

step "lints (engine workspace)"
cargo clippy --release --workspace --all-targets --locked -- -D warnings

step "lints (plugins workspace, wasm32-wasip2)"
cargo clippy --release --manifest-path plugins/Cargo.toml --target wasm32-wasip2 --all-targets --locked -- -D warnings

step "tests"
cargo test --release --workspace --locked

step "all tests passed"
