//! Plugin failures: every one names the plugin, the call and what happened, so the engine can
//! report it and carry on.

use serde::Serialize;

/// What kind of failure.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PluginErrorKind {
    /// The call ran past its wall-clock deadline (or its fuel).
    Timeout,
    /// The plugin tried to grow its memory past the cap.
    OutOfMemory,
    /// The plugin panicked; the message is the plugin's.
    Panic,
    /// Any other WebAssembly trap.
    Trap,
    /// The call returned, but its output breaks the interface's rules (NaN, wrong lengths,
    /// out-of-range pixels, ...).
    BadOutput,
    /// The plugin returned an error of its own (a bad configuration, a scene it cannot
    /// handle); the message is the plugin's.
    Reported,
    /// Built for another major version of the interface.
    Incompatible,
    /// Not a component, the wrong world, a bad manifest, a missing capability grant.
    Invalid,
    /// No plugin of that name and kind.
    NotFound,
}

impl PluginErrorKind {
    /// The name used in JSON output.
    pub fn as_str(&self) -> &'static str {
        match self {
            Self::Timeout => "timeout",
            Self::OutOfMemory => "out_of_memory",
            Self::Panic => "panic",
            Self::Trap => "trap",
            Self::BadOutput => "bad_output",
            Self::Reported => "reported",
            Self::Incompatible => "incompatible",
            Self::Invalid => "invalid",
            Self::NotFound => "not_found",
        }
    }
}

/// A plugin failure.
#[derive(Debug, Clone, PartialEq, Serialize, thiserror::Error)]
#[error("plugin '{plugin}' failed in {call}: {kind_name}: {message}", kind_name = kind.as_str())]
pub struct PluginError {
    /// What happened.
    pub kind: PluginErrorKind,
    /// The plugin's name (or its file when the name is unknown).
    pub plugin: String,
    /// The call, e.g. `sample-scene` or `load`.
    pub call: String,
    /// Details.
    pub message: String,
}

impl PluginError {
    /// A failure of `kind` in `plugin`'s `call`.
    pub fn new(
        kind: PluginErrorKind,
        plugin: impl Into<String>,
        call: impl Into<String>,
        message: impl Into<String>,
    ) -> Self {
        Self { kind, plugin: plugin.into(), call: call.into(), message: message.into() }
    }

    /// Bad output of a call.
    pub fn bad_output(plugin: &str, call: &str, message: impl Into<String>) -> Self {
        Self::new(PluginErrorKind::BadOutput, plugin, call, message)
    }

    /// An error the plugin returned from `call`.
    pub fn reported(plugin: &str, call: &str, message: impl Into<String>) -> Self {
        Self::new(PluginErrorKind::Reported, plugin, call, message)
    }

    /// An invalid plugin.
    pub fn invalid(plugin: &str, call: &str, message: impl Into<String>) -> Self {
        Self::new(PluginErrorKind::Invalid, plugin, call, message)
    }
}
