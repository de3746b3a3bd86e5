#!/usr/bin/env bash
# The whole l2d2 test suite, from a fresh clone: installs the WebAssembly target the plugins
# need and the browser the web app's tests drive, checks formatting and lints in both
# workspaces (engine and plugins), then runs every unit and end-to-end test. CI (.ci/run) runs exactly this script.
set -euo pipefail
cd "$(dirname "$0")/.."


# Each step's wall time, printed again at the end (also when a step fails), so the tail of a CI
# log says where the time went.
started=$SECONDS
timings=""
current=""
step_started=$SECONDS
step() {
  if [ -n "$current" ]; then timings+="$(printf '%6ss  %s' $((SECONDS - step_started)) "$current")"$'\n'; fi
  current="$*"
  step_started=$SECONDS
  printf '\n==> %s\n' "$*"
}
summary() {
  local rc=$?
  step "end"
  printf '\n==> time per step (exit %s, %ss in all)\n%s' "$rc" $((SECONDS - started)) "$timings"
}
trap summary EXIT

step "toolchain (wasm32-wasip2, rustfmt, clippy)"
if command -v rustup >/dev/null 2>&1; then
  rustup target add wasm32-wasip2
  rustup component add rustfmt clippy >/dev/null 2>&1 || true
fi

# The web app's browser tests drive Debian's headless Chromium through chromedriver.
if ! { command -v chromium && command -v chromedriver; } >/dev/null 2>&1; then
  step "installing chromium and chromium-driver (for the browser tests)"
  sudo=""
  if [ "$(id -u)" != 0 ]; then sudo="sudo"; fi
  export DEBIAN_FRONTEND=noninteractive
  $sudo apt-get install -y -qq chromium chromium-driver >/dev/null \
    || { $sudo apt-get update -qq && $sudo apt-get install -y -qq chromium chromium-driver >/dev/null; }
fi

step "formatting"
cargo fmt --all -- --check
cargo fmt --all --manifest-path plugins/Cargo.toml -- --check
cargo fmt --manifest-path examples/plugin-template/Cargo.toml -- --check
cargo fmt --manifest-path tests/native-segmenter/Cargo.toml -- --check

# The test build comes first: the built-in plugins' WebAssembly build (l2d2-builtins' build
# script, which has no dependencies) then runs beside the engine's dependencies on the other
# core. Linting first made it the whole of a 12-minute step that nothing else overlapped.
step "build the tests"
cargo test --release --workspace --locked --no-run

step "lints (engine workspace)"
cargo clippy --release --workspace --all-targets --locked -- -D warnings

step "lints (plugins workspace, wasm32-wasip2)"
# The engine's build script built the plugins into target/wasm-plugins: sharing that folder
# reuses its host-built proc macros (wit-bindgen, serde) instead of compiling them again.
cargo clippy --release --manifest-path plugins/Cargo.toml --target wasm32-wasip2 --target-dir target/wasm-plugins --all-targets --locked -- -D warnings

step "tests"
cargo test --release --workspace --locked

step "all tests passed"
current=""
