//! Builds the plugins workspace (`plugins/`) for `wasm32-wasip2` with plain cargo and embeds the
//! built-in plugins (every crate outside `plugins/fixtures/`; `segmenters/onnx` only with the
//! `onnx` feature) into `l2d2-builtins`. The fixtures'
//! location is passed to the tests through `L2D2_PLUGIN_BUILD_DIR` and `L2D2_PLUGINS_SRC`.

use std::path::{Path, PathBuf};
use std::process::Command;

const TARGET: &str = "wasm32-wasip2";
/// The ONNX segmenter compiles tract (about 4 minutes on 2 cores, most of the plugins' build), so
/// it is built and embedded only with the `onnx` feature.
const ONNX_MEMBER: &str = "segmenters/onnx";
const ONNX_PACKAGE: &str = "l2d2-segmenter-onnx";
/// A `RUSTC_WORKSPACE_WRAPPER` for the plugins workspace's own crates (the outer build's wrapper
/// is removed: it is meant for the engine).
const GUEST_WRAPPER: &str = "L2D2_PLUGINS_WRAPPER";

fn main() {
    let manifest_dir = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR"));
    let root = manifest_dir
        .parent()
        .and_then(Path::parent)
        .expect("engine/builtins lives two levels below the workspace root")
        .to_path_buf();
    let plugins = root.join("plugins");
    let sdk = root.join("sdk");
    let out_dir = PathBuf::from(std::env::var("OUT_DIR").expect("cargo sets OUT_DIR"));

    let members = workspace_members(&plugins.join("Cargo.toml"));
    for p in [
        plugins.join("Cargo.toml"),
        plugins.join("Cargo.lock"),
        sdk.join("src"),
        sdk.join("wit"),
        sdk.join("Cargo.toml"),
    ] {
        println!("cargo:rerun-if-changed={}", p.display());
    }
    for m in &members {
        let dir = plugins.join(m);
        for f in ["src", "Cargo.toml", "plugin.toml", "wit", "model"] {
            if dir.join(f).exists() {
                println!("cargo:rerun-if-changed={}", dir.join(f).display());
            }
        }
    }
    println!("cargo:rerun-if-changed=build.rs");
    println!("cargo:rerun-if-env-changed={GUEST_WRAPPER}");

    check_target();

    let target_dir = root.join("target").join("wasm-plugins");
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let mut cmd = Command::new(cargo);
    cmd.args(["build", "--release", "--target", TARGET, "--manifest-path"])
        .arg(plugins.join("Cargo.toml"))
        .arg("--target-dir")
        .arg(&target_dir);
    let onnx = std::env::var_os("CARGO_FEATURE_ONNX").is_some();
    if !onnx {
        cmd.args(["--workspace", "--exclude", ONNX_PACKAGE]);
    }
    // The outer build's flags and wrappers (clippy, coverage) are not meant for the guests.
    for var in [
        "RUSTFLAGS",
        "CARGO_ENCODED_RUSTFLAGS",
        "RUSTC_WRAPPER",
        "RUSTC_WORKSPACE_WRAPPER",
        "CARGO_TARGET_DIR",
        "CARGO_BUILD_TARGET",
        "CARGO_BUILD_RUSTFLAGS",
        "CARGO_PRIMARY_PACKAGE",
        "CARGO_ENCODED_RUSTDOCFLAGS",
    ] {
        cmd.env_remove(var);
    }
    // The one wrapper meant for the guests: scripts/test.sh names clippy-driver here, so the
    // plugins' lints run inside this build instead of a second compile of tract in check mode.
    if let Some(wrapper) = std::env::var_os(GUEST_WRAPPER) {
        cmd.env("RUSTC_WORKSPACE_WRAPPER", wrapper);
    }
    let output = cmd.output().unwrap_or_else(|e| fail(&format!("could not run cargo to build the plugins: {e}")));
    if !output.status.success() {
        fail(&format!(
            "building the plugins workspace (plugins/) for {TARGET} failed:\n{}",
            String::from_utf8_lossy(&output.stderr)
        ));
    }
    let wasm_dir = target_dir.join(TARGET).join("release");

    let mut entries = String::new();
    for m in &members {
        if m.starts_with("fixtures/") || (m == ONNX_MEMBER && !onnx) {
            continue;
        }
        let dir = plugins.join(m);
        let crate_name = package_name(&dir.join("Cargo.toml"));
        let wasm = wasm_dir.join(format!("{}.wasm", crate_name.replace('-', "_")));
        let manifest = dir.join("plugin.toml");
        if !wasm.is_file() {
            fail(&format!("plugin {m} built, but {} is missing", wasm.display()));
        }
        if !manifest.is_file() {
            fail(&format!("plugin {m} has no plugin.toml manifest"));
        }
        entries.push_str(&format!(
            "    (include_str!({:?}), {:?}, include_bytes!({:?})),\n",
            manifest.display().to_string(),
            format!("plugins/{m}/plugin.toml"),
            wasm.display().to_string()
        ));
    }
    let code = format!("&[\n{entries}]\n");
    std::fs::write(out_dir.join("builtin_plugins.rs"), code)
        .unwrap_or_else(|e| fail(&format!("writing builtin_plugins.rs: {e}")));
    println!("cargo:rustc-env=L2D2_PLUGIN_BUILD_DIR={}", wasm_dir.display());
    println!("cargo:rustc-env=L2D2_PLUGINS_SRC={}", plugins.display());
}

fn fail(msg: &str) -> ! {
    eprintln!("error: {msg}");
    println!("cargo:warning={}", msg.lines().next().unwrap_or(msg));
    std::process::exit(1);
}

fn check_target() {
    let rustc = std::env::var("RUSTC").unwrap_or_else(|_| "rustc".into());
    let out = Command::new(&rustc).args(["--print", "target-libdir", "--target", TARGET]).output();
    let installed = match out {
        Ok(o) if o.status.success() => {
            let dir = PathBuf::from(String::from_utf8_lossy(&o.stdout).trim());
            dir.is_dir() && std::fs::read_dir(&dir).map(|mut d| d.next().is_some()).unwrap_or(false)
        }
        _ => false,
    };
    if !installed {
        fail(&format!(
            "the {TARGET} target is not installed, and l2d2's built-in plugins are WebAssembly components built for it.\n\
             Install it with:\n\n    rustup target add {TARGET}\n"
        ));
    }
}

/// Member paths listed in `[workspace] members = [...]`.
fn workspace_members(manifest: &Path) -> Vec<String> {
    let text =
        std::fs::read_to_string(manifest).unwrap_or_else(|e| fail(&format!("reading {}: {e}", manifest.display())));
    let start = text.find("members").unwrap_or_else(|| fail("plugins/Cargo.toml lists no members"));
    let open = start + text[start..].find('[').unwrap_or_else(|| fail("plugins/Cargo.toml: malformed members"));
    let close = open + text[open..].find(']').unwrap_or_else(|| fail("plugins/Cargo.toml: malformed members"));
    text[open + 1..close]
        .split(',')
        .map(|s| s.trim().trim_matches('"').to_string())
        .filter(|s| !s.is_empty() && !s.starts_with('#'))
        .collect()
}

fn package_name(manifest: &Path) -> String {
    let text =
        std::fs::read_to_string(manifest).unwrap_or_else(|e| fail(&format!("reading {}: {e}", manifest.display())));
    text.lines()
        .find_map(|l| l.trim().strip_prefix("name = ").map(|v| v.trim().trim_matches('"').to_string()))
        .unwrap_or_else(|| fail(&format!("{} has no package name", manifest.display())))
}
