//! The options every command shares for finding and sandboxing plugins.

use std::path::PathBuf;
use std::time::Duration;

use clap::Args;

use super::CliError;
use super::args::check_within;
use l2d2_plugin::{DiscoveryOptions, Grants, Plugins, PluginsOptions, SandboxConfig};

/// Plugin discovery and sandbox options (global: valid before or after the subcommand).
#[derive(Debug, Clone, Args)]
pub struct PluginArgs {
    /// Load extra plugins from this folder (repeatable); L2D2_PLUGIN_PATH (colon-separated)
    /// adds more. A plugin is NAME.wasm with its manifest NAME.toml beside it.
    #[arg(long = "plugins", value_name = "DIR", global = true)]
    pub dirs: Vec<PathBuf>,
    /// Let a user plugin replace the built-in plugin of this name (repeatable).
    #[arg(long = "override", value_name = "NAME", global = true)]
    pub overrides: Vec<String>,
    /// Grant a plugin a capability its manifest asks for: NAME (all it asks) or NAME=CAP with
    /// CAP one of clock, random, env, read:DIR (repeatable).
    #[arg(long = "grant", value_name = "NAME[=CAP]", global = true)]
    pub grants: Vec<String>,
    /// Load a trusted native segmentation library (.so); it runs unsandboxed (repeatable).
    #[arg(long = "native-segmenter", value_name = "LIB", global = true)]
    pub native: Vec<PathBuf>,
    /// Wall-clock deadline of one plugin call, milliseconds.
    #[arg(long, value_name = "MS", default_value_t = 1500, global = true)]
    pub plugin_timeout_ms: u64,
    /// Memory cap of one plugin instance, MiB.
    #[arg(long, value_name = "MIB", default_value_t = 64, global = true)]
    pub plugin_memory_mib: usize,
    /// Memory cap of all plugin instances together, MiB (a task that lists many rules cannot
    /// make the engine hold one cap per rule).
    #[arg(long, value_name = "MIB", default_value_t = 512, global = true)]
    pub plugin_total_memory_mib: usize,
    /// Time one plugin instance may spend in all its calls together, seconds: its own code and
    /// the engine's work for it (training and querying its learned models) alike, so a plugin
    /// that stays under the per-call deadline or loops over cheap fits cannot run for hours.
    #[arg(long, value_name = "S", default_value_t = 600, global = true)]
    pub plugin_budget_s: u64,
}

impl PluginArgs {
    /// The options as the plugin layer takes them.
    pub fn options(&self) -> Result<PluginsOptions, CliError> {
        if self.plugin_timeout_ms == 0 {
            return Err(CliError::usage("--plugin-timeout-ms must be positive"));
        }
        check_within("--plugin-memory-mib", self.plugin_memory_mib, 1..=4096)?;
        // At least one instance's cap: the total bounds all instances together.
        check_within("--plugin-total-memory-mib", self.plugin_total_memory_mib, self.plugin_memory_mib..=65536)?;
        check_within("--plugin-budget-s", self.plugin_budget_s, 1..=1_000_000)?;
        Ok(PluginsOptions {
            discovery: DiscoveryOptions { dirs: self.dirs.clone(), use_env: true, overrides: self.overrides.clone() },
            grants: Grants::parse(&self.grants).map_err(CliError::usage)?,
            sandbox: Some(SandboxConfig {
                timeout: Duration::from_millis(self.plugin_timeout_ms),
                memory_bytes: self.plugin_memory_mib << 20,
                total_memory_bytes: self.plugin_total_memory_mib << 20,
                instance_budget: Duration::from_secs(self.plugin_budget_s),
                ..SandboxConfig::default()
            }),
            native_segmenters: self.native.clone(),
        })
    }

    /// Checks that a plugin name given with `option` exists (exit 2 when it does not, like any
    /// bad name on the command line).
    pub fn require(plugins: &Plugins, kind: l2d2_plugin::PluginKind, name: &str, option: &str) -> Result<(), CliError> {
        plugins.registry.find(kind, name).map(|_| ()).map_err(|e| CliError::usage(format!("{option}: {}", e.message)))
    }

    /// Discovers the plugins. A `--native-segmenter` path that is not a file is refused here,
    /// for every command, before any work.
    pub fn plugins(&self) -> Result<Plugins, CliError> {
        for lib in &self.native {
            if !lib.is_file() {
                let why = if lib.exists() { "is not a file" } else { "does not exist" };
                return Err(CliError::domain(format!("--native-segmenter: {} {why}", lib.display())));
            }
        }
        let opts = self.options()?;
        let p = Plugins::new(&opts).map_err(CliError::domain)?;
        for problem in &p.registry.problems {
            l2d2_core::log::write(l2d2_core::log::Level::Warn, "plugins", &problem.to_string());
        }
        self.check_names(&p, &opts.grants)?;
        Ok(p)
    }

    /// A `--grant` or `--override` naming no plugin is a typo that would otherwise pass in
    /// silence (the capability never reaches the plugin meant): exit 2 with the names there are.
    fn check_names(&self, plugins: &Plugins, grants: &Grants) -> Result<(), CliError> {
        let entries = plugins.registry.entries();
        let known = |name: &str| {
            entries.iter().any(|e| e.manifest.name == name)
                || plugins.registry.problems.iter().any(|p| p.plugin == name)
        };
        let list = |entries: &[l2d2_plugin::registry::PluginEntry]| {
            let mut names: Vec<&str> = entries.iter().map(|e| e.manifest.name.as_str()).collect();
            names.sort_unstable();
            names.dedup();
            names.join(", ")
        };
        if let Some(name) = grants.names().into_iter().find(|n| !known(n)) {
            return Err(CliError::usage(format!(
                "--grant {name}: no plugin is named '{name}' (plugins: {})",
                list(entries)
            )));
        }
        let builtin = l2d2_plugin::Registry::builtin();
        if let Some(name) = self.overrides.iter().find(|n| !builtin.entries().iter().any(|e| &e.manifest.name == *n)) {
            return Err(CliError::usage(format!(
                "--override {name}: no built-in plugin is named '{name}' (built-ins: {})",
                list(builtin.entries())
            )));
        }
        Ok(())
    }
}

impl PluginArgs {
    /// The command's composition root: `scene` with its drawing camera chosen once, the
    /// discovered plugins and the one host context all plugin instances see.
    pub fn workbench(&self, scene: l2d2_core::scene::Scene) -> Result<l2d2_workcell::workbench::Workbench, CliError> {
        Ok(l2d2_workcell::workbench::Workbench::new(scene, self.plugins()?))
    }
}
