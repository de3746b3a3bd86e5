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

# The lints run inside the test build: the workspace's own crates are compiled by clippy-driver
# (what `cargo clippy` runs, here with codegen), so `-D warnings` fails the build on any clippy
# or compiler warning in any target (libraries, tests, binaries, benches, examples), and nothing
# is compiled twice. The test run below sets the same variables, so cargo reuses this build.
# (A plain `cargo test` afterwards, without these variables, recompiles the workspace's crates
# once; the dependencies are shared.) The plugins workspace's crates are linted the same way:
# l2d2-builtins' build script hands L2D2_PLUGINS_WRAPPER to the plugins' build as their
# workspace wrapper, which saves a second compile of tract and every guest dependency in check
# mode (57 s of the last cold run).
clippy_driver="$(command -v clippy-driver || true)"
if [ -z "$clippy_driver" ]; then
  echo "clippy-driver not found: install it with 'rustup component add clippy'" >&2
  exit 1
fi
export RUSTC_WORKSPACE_WRAPPER="$clippy_driver"
export L2D2_PLUGINS_WRAPPER="$clippy_driver"
export CLIPPY_ARGS="-D__CLIPPY_HACKERY__warnings__CLIPPY_HACKERY__"
step "build the tests, with the lints of the engine and the plugins (clippy -D warnings)"
# The built-in plugins' WebAssembly build (tract included, for the ONNX segmenter the tests
# use) is started now, beside the engine's dependencies: cargo would start l2d2-builtins'
# build script, which runs the same command, only ten minutes in (measured), and the engine's
# crates then wait for it. The build script finds it done (same flags, wrapper and target
# folder).
mkdir -p target
cargo build --release --target wasm32-wasip2 --manifest-path plugins/Cargo.toml \
  --target-dir target/wasm-plugins --locked >target/plugins-build.log 2>&1 &
plugins_build=$!
cargo test --release --workspace --all-targets --locked --no-run --timings
# Built by now (the build script waited for it); its log, if it failed, says why.
wait "$plugins_build" || { cat target/plugins-build.log >&2; exit 1; }

# cargo-nextest (where installed) runs the same tests as `cargo test`, each in its own process,
# one per core across all test binaries, slowest first (.config/nextest.toml): `cargo test`
# runs one binary after another, and the last slow test of each ran alone on one core. Doc
# tests are not nextest's; cargo runs them after. Without nextest, plain `cargo test` runs
# everything (the same tests, only slower).
if cargo nextest --version >/dev/null 2>&1; then
  step "tests (cargo-nextest: every test binary, one test per core, slowest first)"
  cargo nextest run --release --workspace --locked
  step "doc tests"
  cargo test --release --workspace --locked --doc
else
  step "tests (cargo test; install cargo-nextest to run them sooner)"
  cargo test --release --workspace --locked
fi

step "all tests passed"
current=""
