//! Finding plugins: the built-in ones compiled into the binary, and folders given with
//! `--plugins DIR` or `L2D2_PLUGIN_PATH`. A plugin is `NAME.wasm` with its manifest
//! `NAME.toml` beside it (or `plugin.toml` in a folder holding one `.wasm`). A user plugin may
//! replace a built-in of the same name and kind only when asked to.

use std::borrow::Cow;
use std::path::{Path, PathBuf};

use super::error::{PluginError, PluginErrorKind};
use super::manifest::{Manifest, PluginKind};

/// Where a plugin came from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum PluginSource {
    /// Compiled into the `l2d2` binary.
    Builtin,
    /// A `.wasm` file.
    File(PathBuf),
}

#[derive(Debug, Clone)]
enum WasmSource {
    Static(&'static [u8]),
    File(PathBuf),
}

/// A discovered plugin: its manifest and where its component is.
#[derive(Debug, Clone)]
pub struct PluginEntry {
    /// The validated manifest.
    pub manifest: Manifest,
    /// Where it came from.
    pub source: PluginSource,
    wasm: WasmSource,
}

impl PluginEntry {
    /// The component bytes, refusing more than `max` (a device such as /dev/zero has no size
    /// to check beforehand).
    pub fn wasm_bytes(&self, max: usize) -> Result<Cow<'static, [u8]>, PluginError> {
        match &self.wasm {
            WasmSource::Static(b) => Ok(Cow::Borrowed(b)),
            WasmSource::File(p) => {
                let fail = |m: String| PluginError::invalid(&self.manifest.name, "load", m);
                l2d2_core::files::read_bytes_capped(p, max as u64).map(Cow::Owned).map_err(|e| match e.kind() {
                    std::io::ErrorKind::InvalidData => fail(format!(
                        "{} is larger than {:.1} MiB, the most the engine compiles",
                        p.display(),
                        max as f64 / 1048576.0
                    )),
                    _ => fail(format!("cannot read {}: {e}", p.display())),
                })
            }
        }
    }

    /// The component's size in bytes, when it can be known without reading it.
    pub fn wasm_size(&self) -> Option<u64> {
        match &self.wasm {
            WasmSource::Static(b) => Some(b.len() as u64),
            WasmSource::File(p) => std::fs::metadata(p).ok().filter(|m| m.is_file()).map(|m| m.len()),
        }
    }

    /// The file or "built-in plugin 'name'".
    pub fn origin(&self) -> String {
        match &self.source {
            PluginSource::Builtin => format!("built-in plugin '{}'", self.manifest.name),
            PluginSource::File(p) => p.display().to_string(),
        }
    }

    /// The plugin's folder (for `read:` capabilities); none for built-ins.
    pub fn dir(&self) -> Option<PathBuf> {
        match &self.source {
            PluginSource::Builtin => None,
            PluginSource::File(p) => p.parent().map(Path::to_path_buf),
        }
    }

    /// Reads a plugin from a `.wasm` file and its manifest.
    pub fn from_file(wasm: &Path) -> Result<Self, PluginError> {
        let shown = wasm.display().to_string();
        if !wasm.is_file() {
            return Err(PluginError::invalid(&shown, "load", format!("{shown}: no such file")));
        }
        let manifest_path = manifest_for(wasm).ok_or_else(|| {
            PluginError::invalid(
                &shown,
                "manifest",
                format!("{shown} has no manifest: put {} beside it", wasm.with_extension("toml").display()),
            )
        })?;
        let text = l2d2_core::files::read_input(&manifest_path).map_err(|e| {
            PluginError::invalid(&shown, "manifest", format!("cannot read {}: {e}", manifest_path.display()))
        })?;
        let manifest = Manifest::parse(&text, &manifest_path.display().to_string())?;
        Ok(Self {
            manifest,
            source: PluginSource::File(wasm.to_path_buf()),
            wasm: WasmSource::File(wasm.to_path_buf()),
        })
    }
}

fn manifest_for(wasm: &Path) -> Option<PathBuf> {
    let beside = wasm.with_extension("toml");
    if beside.is_file() {
        return Some(beside);
    }
    let dir = wasm.parent()?;
    let folder = dir.join("plugin.toml");
    let wasm_count = std::fs::read_dir(dir)
        .ok()?
        .filter_map(Result::ok)
        .filter(|e| e.path().extension().is_some_and(|x| x == "wasm"))
        .count();
    (folder.is_file() && wasm_count == 1).then_some(folder)
}

/// Where to look and what may replace a built-in.
#[derive(Debug, Clone, Default)]
pub struct DiscoveryOptions {
    /// Folders from `--plugins`.
    pub dirs: Vec<PathBuf>,
    /// Also read `L2D2_PLUGIN_PATH` (colon-separated folders).
    pub use_env: bool,
    /// Names of built-ins a user plugin may replace (`--override NAME`).
    pub overrides: Vec<String>,
}

/// The plugins the engine can see.
#[derive(Debug, Clone)]
pub struct Registry {
    entries: Vec<PluginEntry>,
    /// Plugins in the folders that could not be read (bad manifest, unreadable file); the
    /// rest are still usable.
    pub problems: Vec<PluginError>,
}

impl Registry {
    /// Only the built-in plugins.
    pub fn builtin() -> Self {
        let entries = l2d2_builtins::BUILTINS
            .iter()
            .map(|(manifest, origin, wasm)| PluginEntry {
                manifest: Manifest::parse(manifest, origin).expect("built-in manifests are checked by the build"),
                source: PluginSource::Builtin,
                wasm: WasmSource::Static(wasm),
            })
            .collect();
        Self { entries, problems: Vec::new() }
    }

    /// Built-ins plus the plugins in the given folders.
    pub fn discover(opts: &DiscoveryOptions) -> Result<Self, PluginError> {
        let mut reg = Self::builtin();
        let mut dirs = opts.dirs.clone();
        if opts.use_env
            && let Some(p) = std::env::var_os("L2D2_PLUGIN_PATH")
        {
            dirs.extend(std::env::split_paths(&p).filter(|d| !d.as_os_str().is_empty()));
        }
        for dir in &dirs {
            let listing = std::fs::read_dir(dir).map_err(|e| {
                PluginError::invalid(
                    &dir.display().to_string(),
                    "discover",
                    format!("cannot read plugin folder {}: {e}", dir.display()),
                )
            })?;
            let mut files: Vec<PathBuf> = listing
                .filter_map(Result::ok)
                .flat_map(|e| {
                    let p = e.path();
                    if p.is_dir() {
                        // One level down: a plugin in its own folder.
                        std::fs::read_dir(&p)
                            .into_iter()
                            .flatten()
                            .filter_map(Result::ok)
                            .map(|e| e.path())
                            .collect::<Vec<_>>()
                    } else {
                        vec![p]
                    }
                })
                .filter(|p| p.extension().is_some_and(|x| x == "wasm"))
                .collect();
            files.sort();
            for f in files {
                match PluginEntry::from_file(&f) {
                    Ok(e) => reg.add_user(e, &opts.overrides)?,
                    Err(e) => reg.problems.push(e),
                }
            }
        }
        Ok(reg)
    }

    fn add_user(&mut self, entry: PluginEntry, overrides: &[String]) -> Result<(), PluginError> {
        let (kind, name) = (entry.manifest.kind, entry.manifest.name.clone());
        if let Some(i) = self.entries.iter().position(|e| e.manifest.kind == kind && e.manifest.name == name) {
            let existing = &self.entries[i];
            match existing.source {
                PluginSource::Builtin if overrides.iter().any(|o| o == &name) => {
                    self.entries[i] = entry;
                    return Ok(());
                }
                PluginSource::Builtin => {
                    return Err(PluginError::invalid(
                        &name,
                        "discover",
                        format!(
                            "{} is a {} plugin named '{name}', like a built-in one; pass --override {name} to use it instead",
                            entry.origin(),
                            kind.as_str()
                        ),
                    ));
                }
                PluginSource::File(_) => {
                    return Err(PluginError::invalid(
                        &name,
                        "discover",
                        format!(
                            "two {} plugins are named '{name}': {} and {}",
                            kind.as_str(),
                            existing.origin(),
                            entry.origin()
                        ),
                    ));
                }
            }
        }
        self.entries.push(entry);
        Ok(())
    }

    /// Every plugin, built-ins first.
    pub fn entries(&self) -> &[PluginEntry] {
        &self.entries
    }

    /// The plugin of `kind` named `name`.
    pub fn find(&self, kind: PluginKind, name: &str) -> Result<&PluginEntry, PluginError> {
        self.entries.iter().find(|e| e.manifest.kind == kind && e.manifest.name == name).ok_or_else(|| {
            // A plugin of that name that could not be read: its own error says why.
            if let Some(p) = self.problems.iter().find(|p| p.plugin == name) {
                return p.clone();
            }
            let known: Vec<&str> =
                self.entries.iter().filter(|e| e.manifest.kind == kind).map(|e| e.manifest.name.as_str()).collect();
            let mut problem =
                self.problems.iter().find(|p| p.plugin.contains(name)).map(|p| format!(" ({p})")).unwrap_or_default();
            if kind == PluginKind::Segmenter && name == "onnx" && !ONNX_BUILT_IN {
                problem = " (this l2d2 was built without it: `cargo build --release --features onnx`)".into();
            }
            if let Some(hint) = self.file_named(name).map(|e| manifest_hint(e, name)) {
                problem = format!(" ({hint})");
            }
            PluginError::new(
                PluginErrorKind::NotFound,
                name,
                "find",
                format!("no {} plugin named '{name}'{problem}; known: {}", kind.as_str(), known.join(", ")),
            )
        })
    }
}

impl Registry {
    /// A plugin whose file (or folder) is called `name` although its manifest names it
    /// otherwise: the usual cause of "no plugin named ..." for an author.
    pub fn file_named(&self, name: &str) -> Option<&PluginEntry> {
        self.entries.iter().find(|e| match &e.source {
            PluginSource::File(p) => {
                e.manifest.name != name
                    && (p.file_stem().is_some_and(|s| s == name)
                        || (p.file_name().is_some_and(|f| f == "plugin.wasm" || f == "model.wasm")
                            && p.parent().and_then(|d| d.file_name()).is_some_and(|d| d == name)))
            }
            PluginSource::Builtin => false,
        })
    }
}

/// What to say of a plugin found by its file name, not its manifest's.
pub fn manifest_hint(e: &PluginEntry, name: &str) -> String {
    let file = match &e.source {
        PluginSource::File(p) => p.display().to_string(),
        PluginSource::Builtin => name.to_string(),
    };
    format!(
        "{file} is there, but its manifest names it '{}': commands find a plugin by its manifest's `name`, which must also equal the name its component reports",
        e.manifest.name
    )
}

pub use l2d2_builtins::{BUILD_DIR, ONNX_BUILT_IN};
