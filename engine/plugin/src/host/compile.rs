//! Components: compiled within bounds (size, time), cached on disk and in memory, and checked
//! against the interface versions the engine supports.

use sha2::{Digest, Sha256};
use wasmtime::component::Component;

use super::{PluginHost, host_error};
use crate::error::{PluginError, PluginErrorKind};
use crate::manifest::InterfaceVersion;
use crate::registry::PluginEntry;
use l2d2_core::log::{self, Level};

impl PluginHost {
    /// Compiles (or fetches from the cache) and checks a plugin's component: a component, of
    /// the manifest's world, built for a supported interface version (which it returns).
    pub(crate) fn component(&self, entry: &PluginEntry) -> Result<(Component, InterfaceVersion), PluginError> {
        let name = &entry.manifest.name;
        let max = self.shared.config.max_component_bytes;
        if let Some(size) = entry.wasm_size()
            && size > max as u64
        {
            return Err(PluginError::invalid(
                name,
                "load",
                format!(
                    "{} is {:.1} MiB; the engine compiles components of at most {:.1} MiB",
                    entry.origin(),
                    size as f64 / 1048576.0,
                    max as f64 / 1048576.0
                ),
            ));
        }
        let bytes = entry.wasm_bytes(max)?;
        if bytes.len() < 8 || &bytes[0..4] != b"\0asm" {
            return Err(PluginError::invalid(name, "load", format!("{} is not a WebAssembly file", entry.origin())));
        }
        if bytes[4..8] == [1, 0, 0, 0] {
            return Err(PluginError::invalid(
                name,
                "load",
                format!(
                    "{} is a core WebAssembly module, not a component: build it with `cargo build --target wasm32-wasip2` against l2d2-sdk",
                    entry.origin()
                ),
            ));
        }
        let digest = Sha256::digest(&bytes[..]);
        let mut h = std::collections::hash_map::DefaultHasher::new();
        std::hash::Hash::hash(&self.shared.engine.precompile_compatibility_hash(), &mut h);
        let key = format!("{}-{:016x}", hex(&digest), std::hash::Hasher::finish(&h));
        if let Some(c) = self.shared.memo.lock().ok().and_then(|m| m.get(&key).cloned()) {
            return Ok(c);
        }
        let component = self.compile_cached(&key, &bytes, name, &entry.origin())?;
        let version = self.check_interface(&component, entry)?;
        if let Ok(mut m) = self.shared.memo.lock() {
            m.insert(key, (component.clone(), version));
        }
        Ok((component, version))
    }

    fn compile_cached(&self, key: &str, bytes: &[u8], name: &str, origin: &str) -> Result<Component, PluginError> {
        let engine = &self.shared.engine;
        let file = self.shared.config.cache_dir.as_ref().map(|d| d.join(format!("{key}.cwasm")));
        if let Some(f) = &file
            && f.exists()
        {
            // SAFETY: the file is ours: written by `serialize` below under a key that includes
            // the sha256 of the source and the engine's compatibility hash; wasmtime also
            // re-checks version and settings and fails cleanly on a mismatch.
            match unsafe { Component::deserialize_file(engine, f) } {
                Ok(c) => return Ok(c),
                Err(e) => log::write(
                    Level::Debug,
                    "plugin-cache",
                    &format!("ignoring stale cache entry {}: {e}", f.display()),
                ),
            }
        }
        let component = self.compile_bounded(bytes, name, origin)?;
        if let Some(f) = &file {
            match component.serialize() {
                Ok(data) => {
                    if let Err(e) = l2d2_core::files::write_atomic(f, &data) {
                        log::write(Level::Debug, "plugin-cache", &format!("cannot write {}: {e}", f.display()));
                    }
                }
                Err(e) => log::write(Level::Debug, "plugin-cache", &format!("cannot serialise {name}: {e}")),
            }
        }
        Ok(component)
    }

    /// Compiles on a worker thread and gives up after the compile timeout, so a small file that
    /// takes minutes to compile cannot hold a command (the abandoned compile finishes on its own
    /// thread and is dropped).
    fn compile_bounded(&self, bytes: &[u8], name: &str, origin: &str) -> Result<Component, PluginError> {
        let engine = self.shared.engine.clone();
        let owned = bytes.to_vec();
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::Builder::new()
            .name(format!("l2d2-compile-{name}"))
            .spawn(move || {
                let _ = tx.send(Component::new(&engine, &owned));
            })
            .map_err(|e| host_error("compile", e))?;
        let limit = self.shared.config.compile_timeout;
        match rx.recv_timeout(limit) {
            Ok(Ok(c)) => Ok(c),
            Ok(Err(e)) => Err(PluginError::invalid(
                name,
                "load",
                format!("{origin} is not a valid component: {}", e.root_cause()),
            )),
            Err(_) => Err(PluginError::new(
                PluginErrorKind::Timeout,
                name,
                "load",
                format!("{origin} did not compile within {:.1} s; the engine gives up on it", limit.as_secs_f64()),
            )),
        }
    }

    fn check_interface(&self, component: &Component, entry: &PluginEntry) -> Result<InterfaceVersion, PluginError> {
        let name = &entry.manifest.name;
        let ty = component.component_type();
        let mut ours = Vec::new();
        for (export, _) in ty.exports(&self.shared.engine) {
            if let Some(rest) = export.strip_prefix("l2d2:plugin/") {
                let (iface, version) = rest.split_once('@').unwrap_or((rest, ""));
                ours.push((iface.to_string(), version.to_string()));
            }
        }
        let Some((_, version)) = ours.first() else {
            return Err(PluginError::invalid(
                name,
                "load",
                format!("{} exports no l2d2:plugin interface: it was not built against l2d2-sdk", entry.origin()),
            ));
        };
        let claimed = &entry.manifest.interface;
        let Some(found) = InterfaceVersion::of(version) else {
            let manifest_says = if InterfaceVersion::of(claimed) == InterfaceVersion::of(version) {
                String::new()
            } else {
                format!(", although the field `interface` of its manifest says {claimed}")
            };
            return Err(PluginError::new(
                PluginErrorKind::Incompatible,
                name.as_str(),
                "load",
                format!(
                    "{} was built for interface l2d2:plugin@{version}{manifest_says}; this engine loads {}: rebuild it against l2d2-sdk {}",
                    entry.origin(),
                    InterfaceVersion::supported_list(),
                    crate::manifest::INTERFACE_VERSION
                ),
            ));
        };
        if InterfaceVersion::of(claimed) != Some(found) {
            return Err(PluginError::invalid(
                name,
                "load",
                format!(
                    "the field `interface` of the manifest of {} says {claimed}, but the component was built for l2d2:plugin@{version}: set `interface = \"{version}\"`",
                    entry.origin()
                ),
            ));
        }
        let want = entry.manifest.kind.export_interface();
        if !ours.iter().any(|(i, _)| i == want) {
            let found: Vec<String> = ours.iter().map(|(i, v)| format!("l2d2:plugin/{i}@{v}")).collect();
            return Err(PluginError::invalid(
                name,
                "load",
                format!(
                    "wrong world: the manifest says kind '{}', which exports l2d2:plugin/{want}, but the component exports {}",
                    entry.manifest.kind.as_str(),
                    found.join(", ")
                ),
            ));
        }
        Ok(found)
    }

    /// The interface version a plugin's component was built for (compiling it if needed).
    pub(crate) fn version(&self, entry: &PluginEntry) -> Result<InterfaceVersion, PluginError> {
        self.component(entry).map(|(_, v)| v)
    }
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}
