//! The engine's log: lines on stderr, filtered by the `L2D2_LOG` environment variable
//! (`error`, `warn` (default), `info`, `debug`). Plugins' log calls and captured output land
//! here tagged with the plugin's name.

use std::sync::OnceLock;

/// How important a line is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Level {
    /// Something failed.
    Error,
    /// Something looks wrong.
    Warn,
    /// Progress worth knowing.
    Info,
    /// Details for debugging.
    Debug,
}

fn threshold() -> Level {
    static T: OnceLock<Level> = OnceLock::new();
    *T.get_or_init(|| match std::env::var("L2D2_LOG").as_deref() {
        Ok("error") => Level::Error,
        Ok("info") => Level::Info,
        Ok("debug") => Level::Debug,
        _ => Level::Warn,
    })
}

/// Whether lines at `level` are shown.
pub fn enabled(level: Level) -> bool {
    level <= threshold()
}

/// Writes one line tagged with `source` when `level` is enabled.
pub fn write(level: Level, source: &str, message: &str) {
    if enabled(level) {
        let tag = match level {
            Level::Error => "error",
            Level::Warn => "warn",
            Level::Info => "info",
            Level::Debug => "debug",
        };
        for line in message.lines() {
            eprintln!("[{tag} {source}] {line}");
        }
    }
}
