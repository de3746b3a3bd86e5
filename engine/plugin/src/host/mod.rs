//! The wasmtime host: one `Engine` and one `Linker` per kind, a `Store` per plugin instance,
//! the sandbox and its limits (deadline, the instance's time budget, memory cap, optional fuel,
//! no ambient capabilities, captured output), and the mapping of every failure to a named
//! [`PluginError`]. Compiling and caching components is in `compile`, the host imports plugins
//! call in `imports`.

use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use wasmtime::component::{Component, HasSelf, Linker, ResourceTable};
use wasmtime::{Config, Engine, ResourceLimiter, Store, Trap, UpdateDeadline};
use wasmtime_wasi::{WasiCtx, WasiCtxBuilder, WasiCtxView, WasiView};

use super::bindings;
use super::error::{PluginError, PluginErrorKind};
use super::manifest::{Capability, InterfaceVersion, PluginKind};
use super::output::{CapturedOutput, OutputBudget};
use super::registry::PluginEntry;
use l2d2_core::camera::Camera;
use l2d2_core::log::{self, Level};
use l2d2_core::robot::Robot;

mod compile;
mod imports;

/// Sandbox limits of every plugin call.
#[derive(Debug, Clone, PartialEq)]
pub struct SandboxConfig {
    /// Wall-clock time a call may spend in plugin code (time in host imports, e.g. training a
    /// learned model, does not count).
    pub timeout: Duration,
    /// Largest linear memory of one instance.
    pub memory_bytes: usize,
    /// Largest linear memory of all live instances of this host together: a task that lists
    /// 16 rules, each within its own cap, cannot make the engine hold 16 caps' worth.
    pub total_memory_bytes: usize,
    /// Fuel per call, for deterministic limits in tests (`None`: no fuel metering).
    pub fuel: Option<u64>,
    /// Bytes of stdout, of stderr and of `log` lines kept per call (the rest is dropped and counted).
    pub output_cap_bytes: usize,
    /// Where compiled components are cached (`None`: no disk cache).
    pub cache_dir: Option<PathBuf>,
    /// Time one instance may spend over its life, all calls together, its own code and the
    /// engine's work for it (training, prediction, kinematics) alike: a plugin that stays just
    /// under the per-call deadline, or loops over cheap fits, cannot make a command run for
    /// hours.
    pub instance_budget: Duration,
    /// Largest component file the engine compiles.
    pub max_component_bytes: usize,
    /// Longest a component may take to compile.
    pub compile_timeout: Duration,
}

impl Default for SandboxConfig {
    fn default() -> Self {
        Self {
            timeout: Duration::from_millis(1500),
            memory_bytes: 64 << 20,
            total_memory_bytes: 512 << 20,
            fuel: None,
            output_cap_bytes: 64 << 10,
            cache_dir: default_cache_dir(),
            instance_budget: Duration::from_secs(600),
            // Admits a plugin that carries a model runtime (tract-onnx builds to about 20 MB).
            max_component_bytes: 128 << 20,
            compile_timeout: Duration::from_secs(300),
        }
    }
}

/// `$L2D2_CACHE_DIR`, else `$XDG_CACHE_HOME/l2d2/components`, else `~/.cache/l2d2/components`.
pub fn default_cache_dir() -> Option<PathBuf> {
    if let Some(d) = std::env::var_os("L2D2_CACHE_DIR") {
        return Some(PathBuf::from(d));
    }
    let base = std::env::var_os("XDG_CACHE_HOME")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".cache")))?;
    Some(base.join("l2d2").join("components"))
}

/// What the engine exposes to plugins through host imports (built once per command by
/// [`l2d2_workcell::workbench::Workbench`]).
#[derive(Debug, Clone, Default)]
pub struct HostContext {
    /// Cameras by name; the drawing camera is "main".
    pub cameras: Vec<(String, Camera)>,
    /// The robot, for forward and inverse kinematics.
    pub robot: Option<Robot>,
    /// Where the `learned-model` resource's networks come from (none: plugins that ask for
    /// a model are told the engine offers none).
    pub models: Option<Arc<dyn crate::models::ModelBackend>>,
}

/// Capabilities the user granted, per plugin name.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Grants {
    granted: HashMap<String, Vec<Capability>>,
    all: Vec<String>,
}

impl Grants {
    /// Parses `--grant` values: `NAME` (everything its manifest asks for) or `NAME=CAP`.
    pub fn parse(values: &[String]) -> Result<Self, String> {
        let mut g = Self::default();
        for v in values {
            match v.split_once('=') {
                None => g.all.push(v.clone()),
                Some((name, cap)) => {
                    let c = Capability::parse(cap).ok_or_else(|| {
                        format!("--grant {v}: unknown capability '{cap}' (known: clock, random, env, read:DIR)")
                    })?;
                    g.granted.entry(name.to_string()).or_default().push(c);
                }
            }
        }
        Ok(g)
    }

    /// The plugin names granted anything, in the order given, each once.
    pub fn names(&self) -> Vec<&str> {
        let mut names: Vec<&str> = self.all.iter().map(String::as_str).collect();
        let mut rest: Vec<&str> = self.granted.keys().map(String::as_str).collect();
        rest.sort_unstable();
        for n in rest {
            if !names.contains(&n) {
                names.push(n);
            }
        }
        names
    }

    /// Whether `plugin` may have `cap`.
    pub fn allows(&self, plugin: &str, cap: &Capability) -> bool {
        self.all.iter().any(|n| n == plugin) || self.granted.get(plugin).is_some_and(|c| c.contains(cap))
    }
}

/// A refused memory growth: how large the instance asked to be, and, when the cap of all
/// instances together refused it, how much they held then.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Refusal {
    desired: usize,
    pool_in_use: Option<usize>,
}

/// Tracks memory growth against the instance's cap and the host's cap for all instances
/// together, and remembers a refusal, so the trap that follows is reported as out-of-memory.
/// What the instance holds goes back to the pool when its store is dropped.
#[derive(Debug)]
pub(crate) struct MemoryLimiter {
    max_bytes: usize,
    pool: Arc<std::sync::atomic::AtomicUsize>,
    pool_max: usize,
    held: usize,
    pub(crate) refused: Option<Refusal>,
}

impl ResourceLimiter for MemoryLimiter {
    fn memory_growing(&mut self, current: usize, desired: usize, _maximum: Option<usize>) -> wasmtime::Result<bool> {
        use std::sync::atomic::Ordering;
        if desired > self.max_bytes {
            self.refused = Some(Refusal { desired, pool_in_use: None });
            return Ok(false);
        }
        let more = desired.saturating_sub(current);
        let grown = self.pool.fetch_update(Ordering::SeqCst, Ordering::SeqCst, |used| {
            (used.saturating_add(more) <= self.pool_max).then_some(used + more)
        });
        match grown {
            Ok(_) => {
                self.held += more;
                Ok(true)
            }
            Err(used) => {
                self.refused = Some(Refusal { desired, pool_in_use: Some(used) });
                Ok(false)
            }
        }
    }

    fn table_growing(&mut self, _current: usize, desired: usize, _maximum: Option<usize>) -> wasmtime::Result<bool> {
        Ok(desired <= 1_000_000)
    }
}

impl Drop for MemoryLimiter {
    fn drop(&mut self) {
        self.pool.fetch_sub(self.held, std::sync::atomic::Ordering::SeqCst);
    }
}

/// What one instance's learned models take from the engine. Its parameters are also booked
/// in the host's pool of all instances, and go back to it when the instance's store is dropped.
#[derive(Debug, Default)]
struct ModelUsage {
    live: usize,
    parameters: usize,
    fit_work: f64,
    pool: Arc<std::sync::atomic::AtomicUsize>,
}

impl Drop for ModelUsage {
    fn drop(&mut self) {
        self.pool.fetch_sub(self.parameters, std::sync::atomic::Ordering::SeqCst);
    }
}

/// Per-store state: WASI context, resources, limits, captured output and the host services.
pub struct HostState {
    wasi: WasiCtx,
    table: ResourceTable,
    pub(crate) limiter: MemoryLimiter,
    stdout: CapturedOutput,
    stderr: CapturedOutput,
    /// The current call's stderr, kept for the panic message of a failure.
    last_stderr: String,
    /// What the instance may still send to the engine's log.
    output: OutputBudget,
    /// Bytes of the `log` import the current call wrote, and dropped.
    log_bytes: usize,
    log_dropped: usize,
    /// The per-call cap of each stream and of the log import.
    output_cap: usize,
    /// The learned models the instance holds, and the training it has had done.
    models: ModelUsage,
    plugin: String,
    ctx: Arc<HostContext>,
    call_started: Instant,
    host_time: Duration,
    timeout: Duration,
    /// What is left of the instance's budget at the start of this call: its own code and the
    /// engine's work for it (training, prediction) together may not pass it.
    budget_left: Duration,
}

impl WasiView for HostState {
    fn ctx(&mut self) -> WasiCtxView<'_> {
        WasiCtxView { ctx: &mut self.wasi, table: &mut self.table }
    }
}

impl HostState {
    fn camera(&self, name: &str) -> Option<&Camera> {
        self.ctx.cameras.iter().find(|(n, _)| n == name).map(|(_, c)| c)
    }

    /// The instant the instance's budget runs out, counting the engine's work for it.
    fn budget_end(&self) -> Instant {
        self.call_started + self.budget_left
    }

    /// Refuses engine work (a fit, a prediction, a new model) once the instance's budget is
    /// spent; a plugin that ignores the refusal then runs into its per-call deadline.
    fn check_budget(&self) -> Result<(), String> {
        if Instant::now() >= self.budget_end() {
            return Err(format!(
                "this plugin's time budget is spent (its own code and the engine's work for it, {:.1} s left at the start of this call): no more engine work in this run",
                self.budget_left.as_secs_f64()
            ));
        }
        Ok(())
    }

    /// Runs a host import and books its time so it does not count against the per-call
    /// deadline (it still counts against the instance's budget).
    fn timed<R>(&mut self, f: impl FnOnce(&mut Self) -> R) -> R {
        let t = Instant::now();
        let r = f(self);
        self.host_time += t.elapsed();
        r
    }

    /// Sends what the call printed to the engine's log, every line tagged as the plugin's,
    /// within the instance's budget; one note says what was dropped.
    fn forward_output(&mut self) {
        let source = |stream: &str| format!("plugin {} {stream}", self.plugin);
        let mut dropped = std::mem::take(&mut self.log_dropped);
        self.log_bytes = 0;
        self.last_stderr.clear();
        for (pipe, stream) in [(self.stdout.clone(), "stdout"), (self.stderr.clone(), "stderr")] {
            let (bytes, lost) = pipe.take();
            dropped += lost;
            if stream == "stderr" {
                self.last_stderr = String::from_utf8_lossy(&bytes).into_owned();
            }
            let ok = self.output.admit(bytes.len());
            dropped += bytes.len() - ok;
            if ok > 0 {
                let text = String::from_utf8_lossy(&bytes[..ok]);
                log::write(Level::Info, &source(stream), text.trim_end());
            }
        }
        if dropped > 0 {
            self.output.dropped += dropped;
            if !self.output.noted || self.output.forwarded < super::output::RUN_CAP_BYTES {
                log::write(
                    Level::Warn,
                    &source("output"),
                    &format!(
                        "{dropped} bytes of output dropped ({} in all): at most {} KiB a call and {} KiB an instance reach the log",
                        self.output.dropped,
                        self.output_cap >> 10,
                        super::output::RUN_CAP_BYTES >> 10
                    ),
                );
                self.output.noted = true;
            }
        }
    }

    fn stderr_text(&self) -> String {
        self.last_stderr.clone()
    }
}

/// A world the host can instantiate.
pub(crate) trait WorldBinding: Sized + Send + 'static {
    /// Pre-instantiated component.
    type Pre: Clone + Send + Sync + 'static;
    /// The kind this world serves.
    const KIND: PluginKind;
    /// The interface version it was generated from.
    const VERSION: InterfaceVersion;
    fn pre(linker: &Linker<HostState>, component: &Component) -> wasmtime::Result<Self::Pre>;
    fn instantiate(pre: &Self::Pre, store: &mut Store<HostState>) -> wasmtime::Result<Self>;
}

macro_rules! world_binding {
    ($ty:ty, $pre:ty, $kind:expr, $version:expr) => {
        impl WorldBinding for $ty {
            type Pre = $pre;
            const KIND: PluginKind = $kind;
            const VERSION: InterfaceVersion = $version;
            fn pre(linker: &Linker<HostState>, component: &Component) -> wasmtime::Result<Self::Pre> {
                <$pre>::new(linker.instantiate_pre(component)?)
            }
            fn instantiate(pre: &Self::Pre, store: &mut Store<HostState>) -> wasmtime::Result<Self> {
                pre.instantiate(store)
            }
        }
    };
}

use InterfaceVersion::{V0_1, V0_2, V0_3};
/// The world bindings of one version: `(module path prefix, version)`.
macro_rules! version_bindings {
    ($($m:ident)::*, $v:expr) => {
        world_binding!($($m)::*::task::Task, $($m)::*::task::TaskPre<HostState>, PluginKind::Task, $v);
        world_binding!($($m)::*::dynamics::Dynamics, $($m)::*::dynamics::DynamicsPre<HostState>, PluginKind::Dynamics, $v);
        world_binding!($($m)::*::segmenter::Segmenter, $($m)::*::segmenter::SegmenterPre<HostState>, PluginKind::Segmenter, $v);
        world_binding!($($m)::*::baseline::Baseline, $($m)::*::baseline::BaselinePre<HostState>, PluginKind::Baseline, $v);
    };
}
version_bindings!(bindings, V0_3);
version_bindings!(bindings::v0_2, V0_2);
version_bindings!(bindings::v0_1, V0_1);

struct Shared {
    engine: Engine,
    linkers: HashMap<PluginKind, Linker<HostState>>,
    config: SandboxConfig,
    memo: Mutex<HashMap<String, (Component, InterfaceVersion)>>,
    /// Linear memory all live instances hold, bytes (see `SandboxConfig::total_memory_bytes`).
    memory_pool: Arc<std::sync::atomic::AtomicUsize>,
    /// Parameters of the learned models all live instances hold (see
    /// [`crate::models::MAX_TOTAL_PARAMETERS`]).
    model_pool: Arc<std::sync::atomic::AtomicUsize>,
}

/// The plugin host. Cheap to clone; one per process is enough.
#[derive(Clone)]
pub struct PluginHost {
    shared: Arc<Shared>,
}

impl std::fmt::Debug for PluginHost {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PluginHost").field("config", &self.shared.config).finish()
    }
}

const TICK: Duration = Duration::from_millis(5);

fn host_error(call: &str, e: impl std::fmt::Display) -> PluginError {
    PluginError::invalid("engine", call, e.to_string())
}

/// Adds one world's imports for every supported interface version to a linker.
macro_rules! link_every_version {
    ($l:ident, $world:ident :: $ty:ident) => {
        bindings::$world::$ty::add_to_linker::<HostState, HasSelf<HostState>>(&mut $l, |s| s)
            .and_then(|_| bindings::v0_2::$world::$ty::add_to_linker::<HostState, HasSelf<HostState>>(&mut $l, |s| s))
            .and_then(|_| bindings::v0_1::$world::$ty::add_to_linker::<HostState, HasSelf<HostState>>(&mut $l, |s| s))
    };
}

impl PluginHost {
    /// Starts a host with these limits (and its epoch ticker thread).
    pub fn new(config: SandboxConfig) -> Result<Self, PluginError> {
        let mut cfg = Config::new();
        cfg.epoch_interruption(true);
        cfg.consume_fuel(config.fuel.is_some());
        let engine = Engine::new(&cfg).map_err(|e| host_error("start", e))?;
        let mut linkers = HashMap::new();
        for kind in PluginKind::ALL {
            let mut l: Linker<HostState> = Linker::new(&engine);
            wasmtime_wasi::p2::add_to_linker_sync(&mut l).map_err(|e| host_error("start", e))?;
            // Every supported version's imports, side by side (their instance names differ).
            let r = match kind {
                PluginKind::Task => link_every_version!(l, task::Task),
                PluginKind::Dynamics => link_every_version!(l, dynamics::Dynamics),
                PluginKind::Segmenter => link_every_version!(l, segmenter::Segmenter),
                PluginKind::Baseline => link_every_version!(l, baseline::Baseline),
            };
            r.map_err(|e| host_error("start", e))?;
            linkers.insert(kind, l);
        }
        let weak = engine.weak();
        std::thread::Builder::new()
            .name("l2d2-epoch".into())
            .spawn(move || {
                loop {
                    std::thread::sleep(TICK);
                    match weak.upgrade() {
                        Some(e) => e.increment_epoch(),
                        None => break,
                    }
                }
            })
            .map_err(|e| host_error("start", e))?;
        Ok(Self {
            shared: Arc::new(Shared {
                engine,
                linkers,
                config,
                memo: Mutex::new(HashMap::new()),
                memory_pool: Arc::new(std::sync::atomic::AtomicUsize::new(0)),
                model_pool: Arc::new(std::sync::atomic::AtomicUsize::new(0)),
            }),
        })
    }

    /// Linear memory all live plugin instances of this host hold together, bytes.
    pub fn memory_in_use(&self) -> usize {
        self.shared.memory_pool.load(std::sync::atomic::Ordering::SeqCst)
    }

    /// The limits in force.
    pub fn config(&self) -> &SandboxConfig {
        &self.shared.config
    }

    /// Instantiates a plugin of world `W` in a fresh sandbox.
    pub(crate) fn instantiate<W: WorldBinding>(
        &self,
        entry: &PluginEntry,
        ctx: Arc<HostContext>,
        grants: &Grants,
    ) -> Result<Sandboxed<W>, PluginError> {
        let name = entry.manifest.name.clone();
        if entry.manifest.kind != W::KIND {
            return Err(PluginError::invalid(
                &name,
                "load",
                format!("plugin '{name}' is a {} plugin, not a {}", entry.manifest.kind.as_str(), W::KIND.as_str()),
            ));
        }
        for cap in &entry.manifest.capabilities {
            if !grants.allows(&name, cap) {
                return Err(PluginError::invalid(
                    &name,
                    "load",
                    format!(
                        "plugin '{name}' asks for capability '{c}'; grant it with --grant {name}={c} (or --grant {name} for all it asks)",
                        c = cap.as_string()
                    ),
                ));
            }
        }
        let (component, version) = self.component(entry)?;
        if version != W::VERSION {
            return Err(PluginError::invalid(
                &name,
                "load",
                format!("internal: a {} component was instantiated as {}", version.as_str(), W::VERSION.as_str()),
            ));
        }
        let linker = &self.shared.linkers[&W::KIND];
        let pre = W::pre(linker, &component).map_err(|e| {
            PluginError::invalid(
                &name,
                "load",
                format!("the component does not fit the '{}' world: {}", W::KIND.as_str(), e.root_cause()),
            )
        })?;
        let template =
            StoreTemplate { name: name.clone(), ctx, caps: entry.manifest.capabilities.clone(), dir: entry.dir() };
        let mut store = self.new_store(&template)?;
        let world = W::instantiate(&pre, &mut store).map_err(|e| self.classify(&mut store, e, &name, "instantiate"))?;
        Ok(Sandboxed { spent: Duration::ZERO, store, world, pre, live: true, host: self.clone(), template })
    }

    fn new_store(&self, t: &StoreTemplate) -> Result<Store<HostState>, PluginError> {
        let cfg = &self.shared.config;
        let stdout = CapturedOutput::new(cfg.output_cap_bytes);
        let stderr = CapturedOutput::new(cfg.output_cap_bytes);
        let mut b = WasiCtxBuilder::new();
        b.stdout(stdout.clone()).stderr(stderr.clone());
        if !t.caps.contains(&Capability::Clock) {
            b.wall_clock(FrozenClock).monotonic_clock(FrozenClock);
        }
        if !t.caps.contains(&Capability::Random) {
            b.secure_random(wasmtime_wasi::Deterministic::new(vec![0x5a, 0x17, 0xc3, 0x88]));
            b.insecure_random(wasmtime_wasi::Deterministic::new(vec![0x3c, 0x91, 0x02, 0xee]));
            b.insecure_random_seed(0x1d2d);
        }
        if t.caps.contains(&Capability::Env) {
            b.inherit_env();
        }
        for cap in &t.caps {
            if let Capability::Read(dir) = cap {
                let base = t.dir.clone().ok_or_else(|| {
                    PluginError::invalid(
                        &t.name,
                        "load",
                        format!("capability read:{dir} needs a plugin folder; built-in plugins have none"),
                    )
                })?;
                let granted = resolve_grant(&base, dir).map_err(|m| PluginError::invalid(&t.name, "load", m))?;
                b.preopened_dir(granted, dir, wasmtime_wasi::FsPerms::ReadOnly).map_err(|e| {
                    PluginError::invalid(
                        &t.name,
                        "load",
                        format!("cannot open read:{dir} at {}: {e}", base.join(dir).display()),
                    )
                })?;
            }
        }
        let state = HostState {
            wasi: b.build(),
            table: ResourceTable::new(),
            limiter: MemoryLimiter {
                max_bytes: cfg.memory_bytes,
                pool: self.shared.memory_pool.clone(),
                pool_max: cfg.total_memory_bytes,
                held: 0,
                refused: None,
            },
            stdout,
            stderr,
            last_stderr: String::new(),
            output: OutputBudget::new(),
            log_bytes: 0,
            log_dropped: 0,
            output_cap: cfg.output_cap_bytes,
            models: ModelUsage { pool: self.shared.model_pool.clone(), ..ModelUsage::default() },
            plugin: t.name.clone(),
            ctx: t.ctx.clone(),
            call_started: Instant::now(),
            host_time: Duration::ZERO,
            timeout: cfg.timeout,
            budget_left: cfg.instance_budget,
        };
        let mut store = Store::new(&self.shared.engine, state);
        store.limiter(|s| &mut s.limiter);
        if let Some(fuel) = cfg.fuel {
            // Instantiation runs guest code too.
            let _ = store.set_fuel(fuel);
        }
        store.epoch_deadline_callback(|ctx| {
            let s = ctx.data();
            let spent = s.call_started.elapsed().saturating_sub(s.host_time);
            // The per-call deadline counts the plugin's own code; the budget counts everything.
            if spent >= s.timeout || s.call_started.elapsed() >= s.budget_left {
                return Ok(UpdateDeadline::Interrupt);
            }
            let left = (s.timeout - spent).as_millis() as u64 / TICK.as_millis() as u64;
            Ok(UpdateDeadline::Continue(left.max(1)))
        });
        store.set_epoch_deadline(deadline_ticks(cfg.timeout));
        Ok(store)
    }

    /// Names a failure: timeout, out of memory, panic (with the plugin's message), trap.
    fn classify(&self, store: &mut Store<HostState>, err: wasmtime::Error, plugin: &str, call: &str) -> PluginError {
        let state = store.data_mut();
        state.forward_output();
        let stderr = state.stderr_text();
        // A panic is the plugin's own story even after a refused growth it handled.
        let refused = state.limiter.refused.take();
        if stderr.contains("panicked at") {
            return PluginError::new(PluginErrorKind::Panic, plugin, call, panic_message(&stderr));
        }
        if let Some(r) = refused {
            let mib = |b: usize| b as f64 / 1048576.0;
            let why = match r.pool_in_use {
                None => format!("over the {:.1} MiB cap of one instance", mib(self.shared.config.memory_bytes)),
                Some(used) => format!(
                    "while all plugin instances together held {:.1} MiB of the {:.1} MiB they may hold",
                    mib(used),
                    mib(self.shared.config.total_memory_bytes)
                ),
            };
            return PluginError::new(
                PluginErrorKind::OutOfMemory,
                plugin,
                call,
                format!("tried to grow its memory to {:.1} MiB, {why}", mib(r.desired)),
            );
        }
        match err.downcast_ref::<Trap>() {
            Some(Trap::Interrupt) => PluginError::new(
                PluginErrorKind::Timeout,
                plugin,
                call,
                format!("did not return within its {} ms deadline", self.shared.config.timeout.as_millis()),
            ),
            Some(Trap::OutOfFuel) => PluginError::new(
                PluginErrorKind::Timeout,
                plugin,
                call,
                format!("ran out of fuel ({} units per call)", self.shared.config.fuel.unwrap_or(0)),
            ),
            Some(Trap::UnreachableCodeReached) if stderr.contains("panicked at") => {
                PluginError::new(PluginErrorKind::Panic, plugin, call, panic_message(&stderr))
            }
            Some(Trap::UnreachableCodeReached) if stderr.contains("memory allocation of") => {
                PluginError::new(PluginErrorKind::OutOfMemory, plugin, call, stderr.trim().to_string())
            }
            Some(t) => PluginError::new(PluginErrorKind::Trap, plugin, call, t.to_string()),
            None => PluginError::new(PluginErrorKind::Trap, plugin, call, format!("{}", err.root_cause())),
        }
    }
}

/// The folder a `read:DIR` grant opens: `DIR` inside the plugin's folder, itself no symbolic
/// link, and still inside the plugin's folder once every link above it is resolved.
fn resolve_grant(base: &std::path::Path, dir: &str) -> Result<PathBuf, String> {
    let path = base.join(dir);
    let meta = std::fs::symlink_metadata(&path)
        .map_err(|e| format!("capability read:{dir}: cannot open {}: {e}", path.display()))?;
    if meta.file_type().is_symlink() {
        return Err(format!(
            "capability read:{dir}: {} is a symbolic link; a granted folder must be a real folder inside the plugin's folder",
            path.display()
        ));
    }
    if !meta.is_dir() {
        return Err(format!("capability read:{dir}: {} is not a folder", path.display()));
    }
    let (real, root) = match (path.canonicalize(), base.canonicalize()) {
        (Ok(r), Ok(b)) => (r, b),
        (Err(e), _) | (_, Err(e)) => {
            return Err(format!("capability read:{dir}: cannot resolve {}: {e}", path.display()));
        }
    };
    if !real.starts_with(&root) {
        return Err(format!(
            "capability read:{dir}: {} resolves to {}, outside the plugin's folder {}",
            path.display(),
            real.display(),
            root.display()
        ));
    }
    Ok(real)
}

fn deadline_ticks(timeout: Duration) -> u64 {
    (timeout.as_millis() as u64 / TICK.as_millis() as u64).max(1)
}

/// The panic text from a Rust guest's stderr: the lines after "panicked at file:line:col:".
fn panic_message(stderr: &str) -> String {
    let Some(i) = stderr.find("panicked at") else { return stderr.trim().to_string() };
    let rest = &stderr[i..];
    let mut lines = rest.lines();
    let head = lines.next().unwrap_or_default();
    let location = head.trim_start_matches("panicked at").trim().trim_end_matches(':');
    let msg: Vec<&str> = lines.take_while(|l| !l.starts_with("note:")).collect();
    format!("panicked at {location}: {}", msg.join(" ").trim())
}

/// A clock that always reads zero: plugins get no time source unless granted `clock`.
struct FrozenClock;

impl wasmtime_wasi::HostWallClock for FrozenClock {
    fn resolution(&self) -> Duration {
        Duration::from_secs(1)
    }
    fn now(&self) -> Duration {
        Duration::ZERO
    }
}

impl wasmtime_wasi::HostMonotonicClock for FrozenClock {
    fn resolution(&self) -> u64 {
        1_000_000_000
    }
    fn now(&self) -> u64 {
        0
    }
}

struct StoreTemplate {
    name: String,
    ctx: Arc<HostContext>,
    caps: Vec<Capability>,
    dir: Option<PathBuf>,
}

/// One plugin instance in its sandbox. After a failed call the store is discarded and the next
/// call starts a fresh instance, so one bad call never poisons the engine.
pub(crate) struct Sandboxed<W: WorldBinding> {
    /// Plugin time spent in calls so far, across revivals (bounded by the instance budget).
    spent: Duration,
    store: Store<HostState>,
    world: W,
    pre: W::Pre,
    live: bool,
    host: PluginHost,
    template: StoreTemplate,
}

impl<W: WorldBinding> Sandboxed<W> {
    /// Whether the last call failed (state held in the instance is gone).
    pub fn was_reset(&self) -> bool {
        !self.live
    }

    fn revive(&mut self) -> Result<(), PluginError> {
        if self.live {
            return Ok(());
        }
        let mut store = self.host.new_store(&self.template)?;
        let world = W::instantiate(&self.pre, &mut store)
            .map_err(|e| self.host.classify(&mut store, e, &self.template.name, "instantiate"))?;
        self.store = store;
        self.world = world;
        self.live = true;
        Ok(())
    }

    /// Runs one call under the sandbox limits. `hot` calls (the per-step dynamics call) skip
    /// forwarding captured output; it is forwarded on the next ordinary call or a failure.
    pub fn call<R>(
        &mut self,
        call: &str,
        hot: bool,
        f: impl FnOnce(&W, &mut Store<HostState>) -> wasmtime::Result<R>,
    ) -> Result<R, PluginError> {
        // Copied out: the call needs `self` mutably.
        let (timeout, budget, fuel) = {
            let c = self.host.config();
            (c.timeout, c.instance_budget, c.fuel)
        };
        if self.spent >= budget {
            return Err(PluginError::new(
                PluginErrorKind::Timeout,
                self.template.name.as_str(),
                call,
                format!(
                    "has spent {:.1} s in calls (its own code and the engine's work for it), its budget for one run ({:.0} s): the command stops here",
                    self.spent.as_secs_f64(),
                    budget.as_secs_f64()
                ),
            ));
        }
        self.revive()?;
        // The call's deadline: the per-call one, or what is left of the budget.
        let deadline = timeout.min(budget - self.spent);
        {
            let s = self.store.data_mut();
            s.call_started = Instant::now();
            s.host_time = Duration::ZERO;
            s.timeout = deadline;
            s.budget_left = budget - self.spent;
            // A refusal an earlier call handled says nothing about this call's failure.
            s.limiter.refused = None;
        }
        self.store.set_epoch_deadline(deadline_ticks(deadline));
        if let Some(fuel) = fuel {
            let _ = self.store.set_fuel(fuel);
        }
        let result = f(&self.world, &mut self.store);
        // The engine's work for the plugin counts too: a loop of tiny fits cannot outlast it.
        self.spent += self.store.data().call_started.elapsed();
        match result {
            Ok(v) => {
                if !hot {
                    self.store.data_mut().forward_output();
                }
                Ok(v)
            }
            Err(e) => {
                self.live = false;
                let mut err = self.host.classify(&mut self.store, e, &self.template.name, call);
                if err.kind == PluginErrorKind::Timeout && (deadline < timeout || self.spent >= budget) {
                    err.message = format!(
                        "ran out of its budget for one run: {:.1} s in calls (its own code and the engine's work for it), {:.0} s allowed",
                        self.spent.as_secs_f64(),
                        budget.as_secs_f64()
                    );
                }
                Err(err)
            }
        }
    }
}

/// Timing hooks for `cargo bench` (not a stable API): the stages of loading a component.
#[doc(hidden)]
pub mod probe {
    use super::*;

    /// A compiled component.
    pub struct Compiled(Component);
    /// A component linked and ready to instantiate.
    pub struct Ready(bindings::dynamics::DynamicsPre<HostState>);

    /// Compiles a plugin's component from scratch (no memory or disk cache).
    pub fn compile(host: &PluginHost, entry: &PluginEntry) -> Result<Compiled, PluginError> {
        let bytes = entry.wasm_bytes(host.shared.config.max_component_bytes)?;
        Component::new(&host.shared.engine, &bytes[..]).map(Compiled).map_err(|e| host_error("compile", e))
    }

    /// The compiled form as the disk cache stores it.
    pub fn serialize(c: &Compiled) -> Vec<u8> {
        c.0.serialize().unwrap_or_default()
    }

    /// Loads bytes produced by [`serialize`] with this host.
    pub fn deserialize(host: &PluginHost, bytes: &[u8]) -> Result<Compiled, PluginError> {
        // SAFETY: only bytes from `serialize` above reach here (benchmark code).
        unsafe { Component::deserialize(&host.shared.engine, bytes) }
            .map(Compiled)
            .map_err(|e| host_error("deserialize", e))
    }

    /// Links a dynamics-rule component.
    pub fn link_dynamics(host: &PluginHost, c: &Compiled) -> Result<Ready, PluginError> {
        let linker = &host.shared.linkers[&PluginKind::Dynamics];
        bindings::dynamics::Dynamics::pre(linker, &c.0).map(Ready).map_err(|e| host_error("link", e))
    }

    /// Instantiates a linked component in a fresh store.
    pub fn instantiate(host: &PluginHost, ready: &Ready) -> Result<(), PluginError> {
        let t = StoreTemplate { name: "probe".into(), ctx: Arc::new(HostContext::default()), caps: vec![], dir: None };
        let mut store = host.new_store(&t)?;
        ready.0.instantiate(&mut store).map(|_| ()).map_err(|e| host_error("instantiate", e))
    }
}
