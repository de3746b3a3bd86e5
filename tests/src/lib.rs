//! Helpers for the end-to-end tests: run the `l2d2` binary and read what it printed.

use std::path::{Path, PathBuf};
use std::process::Command;

/// What a command printed and how it ended.
#[derive(Debug)]
pub struct Run {
    /// Exit status code.
    pub code: i32,
    /// Standard output.
    pub stdout: String,
    /// Standard error.
    pub stderr: String,
}

impl Run {
    /// Stdout parsed as JSON.
    pub fn json(&self) -> serde_json::Value {
        serde_json::from_str(&self.stdout)
            .unwrap_or_else(|e| panic!("stdout is not JSON ({e}):\n{}\nstderr:\n{}", self.stdout, self.stderr))
    }
}

/// The workspace root.
pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("tests/ is in the workspace root").to_path_buf()
}

/// The example scene.
pub fn scene() -> String {
    root().join("examples/scenes/ur10-table.toml").display().to_string()
}

/// Runs the l2d2 binary at `bin` with `args`, isolated from the user's plugin path.
pub fn run_bin(bin: &str, args: &[&str]) -> Run {
    let out = Command::new(bin)
        .args(args)
        .env_remove("L2D2_PLUGIN_PATH")
        .env("L2D2_CACHE_DIR", std::env::temp_dir().join("l2d2-test-cache"))
        .output()
        .unwrap_or_else(|e| panic!("cannot run {bin}: {e}"));
    Run {
        code: out.status.code().unwrap_or(-1),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
    }
}

/// A fresh empty folder under the system temp dir.
pub fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("l2d2-e2e-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

/// Where the engine's build put the plugin components (fixtures included).
pub fn plugin_build_dir() -> PathBuf {
    PathBuf::from(l2d2::plugin::registry::BUILD_DIR)
}

/// Copies fixture `name` (its component and manifest) into `dir`; returns the .wasm path.
pub fn install_fixture(dir: &Path, name: &str) -> PathBuf {
    let src = root().join("plugins/fixtures").join(name);
    let wasm = dir.join(format!("{name}.wasm"));
    if name == "not-a-component" {
        std::fs::copy(src.join("not-a-component.wasm"), &wasm).expect("copy fixture");
    } else {
        let built = plugin_build_dir().join(format!("l2d2_fixture_{}.wasm", name.replace('-', "_")));
        std::fs::copy(&built, &wasm).unwrap_or_else(|e| panic!("copy {}: {e}", built.display()));
    }
    let manifest = if name == "not-a-component" { src.join("not-a-component.toml") } else { src.join("plugin.toml") };
    std::fs::copy(manifest, dir.join(format!("{name}.toml"))).expect("copy manifest");
    wasm
}

/// Reads a child's output pipe to the end on a thread of its own (so a chatty child never
/// blocks on a full pipe), as text.
pub fn drain(mut r: impl std::io::Read + Send + 'static) -> std::thread::JoinHandle<String> {
    std::thread::spawn(move || {
        let mut v = Vec::new();
        let _ = r.read_to_end(&mut v);
        String::from_utf8_lossy(&v).into_owned()
    })
}

/// What one run of the binary cost the machine: its peak resident memory and wall time.
#[derive(Debug, Clone, Copy)]
pub struct Cost {
    /// Peak resident set of the process, MiB (its own high-water mark).
    pub peak_mib: f64,
    /// Wall time of the run.
    pub wall: std::time::Duration,
}

/// The environment variable through which `l2d2-under-test` reports its peak memory.
pub const PEAK_FILE_ENV: &str = "L2D2_UNDER_TEST_PEAK_FILE";

/// This process's peak resident memory, KiB (VmHWM in /proc/self/status; None where the
/// system has no such file).
pub fn peak_rss_kib() -> Option<u64> {
    std::fs::read_to_string("/proc/self/status")
        .ok()?
        .lines()
        .find(|l| l.starts_with("VmHWM:"))?
        .split_whitespace()
        .nth(1)?
        .parse()
        .ok()
}

/// Runs the binary like [`run_bin`] and measures its peak memory and time. The peak is the
/// child's own high-water mark, which it reports as it exits; not the kernel's rusage of the
/// child, which also counts the memory of the test process that spawned it.
pub fn run_bin_measured(bin: &str, args: &[&str]) -> (Run, Cost) {
    static RUNS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let n = RUNS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let peak_file = std::env::temp_dir().join(format!("l2d2-peak-{}-{n}", std::process::id()));
    let _ = std::fs::remove_file(&peak_file);
    let started = std::time::Instant::now();
    let out = Command::new(bin)
        .args(args)
        .env_remove("L2D2_PLUGIN_PATH")
        .env("L2D2_CACHE_DIR", std::env::temp_dir().join("l2d2-test-cache"))
        .env(PEAK_FILE_ENV, &peak_file)
        .output()
        .unwrap_or_else(|e| panic!("cannot run {bin}: {e}"));
    let wall = started.elapsed();
    let kib: u64 = std::fs::read_to_string(&peak_file)
        .ok()
        .and_then(|s| s.trim().parse().ok())
        .unwrap_or_else(|| panic!("{bin} did not report its peak memory in {}", peak_file.display()));
    let _ = std::fs::remove_file(&peak_file);
    let run = Run {
        code: out.status.code().unwrap_or(-1),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
    };
    (run, Cost { peak_mib: kib as f64 / 1024.0, wall })
}
