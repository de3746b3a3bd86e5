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
    /// Peak resident set of the process, MiB (from the kernel's rusage of the child).
    pub peak_mib: f64,
    /// Wall time of the run.
    pub wall: std::time::Duration,
}

/// Runs the binary like [`run_bin`] and measures its peak memory and time.
#[cfg(target_os = "linux")]
// The child is reaped by wait4 (which reports its rusage), not by `Child::wait`.
#[allow(clippy::zombie_processes)]
pub fn run_bin_measured(bin: &str, args: &[&str]) -> (Run, Cost) {
    let started = std::time::Instant::now();
    let mut child = Command::new(bin)
        .args(args)
        .env_remove("L2D2_PLUGIN_PATH")
        .env("L2D2_CACHE_DIR", std::env::temp_dir().join("l2d2-test-cache"))
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("cannot run {bin}: {e}"));
    let out = drain(child.stdout.take().expect("stdout"));
    let err = drain(child.stderr.take().expect("stderr"));
    let mut status = 0;
    // SAFETY: an all-zero rusage is a valid value for the kernel to fill.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    // SAFETY: waits for our own child (its pid) and writes into the two locals.
    let r = unsafe { libc::wait4(child.id() as libc::pid_t, &mut status, 0, &mut usage) };
    assert!(r > 0, "wait4 failed: {}", std::io::Error::last_os_error());
    let code = if libc::WIFEXITED(status) { libc::WEXITSTATUS(status) } else { -1 };
    let run = Run { code, stdout: out.join().unwrap_or_default(), stderr: err.join().unwrap_or_default() };
    (run, Cost { peak_mib: usage.ru_maxrss as f64 / 1024.0, wall: started.elapsed() })
}
