//! Logging to the engine: each line is shown tagged with the plugin's name (`[my-task] ...`)
//! when the engine runs with `-v` (debug) or always (info and above). The engine caps how
//! much a plugin may log; lines past the cap are dropped and counted.

/// Logs a line built like `format!` at debug level.
#[macro_export]
macro_rules! debug {
    ($($arg:tt)*) => { $crate::host::log($crate::host::LogLevel::Debug, &::std::format!($($arg)*)) };
}

/// Logs a line built like `format!` at info level.
#[macro_export]
macro_rules! info {
    ($($arg:tt)*) => { $crate::host::log($crate::host::LogLevel::Info, &::std::format!($($arg)*)) };
}

/// Logs a line built like `format!` at warn level.
#[macro_export]
macro_rules! warn {
    ($($arg:tt)*) => { $crate::host::log($crate::host::LogLevel::Warn, &::std::format!($($arg)*)) };
}

/// Logs a line built like `format!` at error level.
#[macro_export]
macro_rules! error {
    ($($arg:tt)*) => { $crate::host::log($crate::host::LogLevel::Error, &::std::format!($($arg)*)) };
}
