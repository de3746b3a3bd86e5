//! The error a plugin returns: a message the engine shows with the plugin's name and the call
//! that failed (`plugin 'my-task' failed in sample-scene: reported: ...`).

use std::fmt;

/// A plugin's error: a message for the person running the engine.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Error(String);

/// `Result` with the plugin [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    /// An error with this message.
    pub fn msg(message: impl fmt::Display) -> Self {
        Self(message.to_string())
    }

    /// The message.
    pub fn message(&self) -> &str {
        &self.0
    }

    /// The message with `context` in front: `context: message`.
    pub fn context(self, context: impl fmt::Display) -> Self {
        Self(format!("{context}: {}", self.0))
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl From<String> for Error {
    fn from(s: String) -> Self {
        Self(s)
    }
}

impl From<&str> for Error {
    fn from(s: &str) -> Self {
        Self(s.to_string())
    }
}

impl From<Error> for String {
    fn from(e: Error) -> Self {
        e.0
    }
}

/// Adds context to the error of a `Result` or to a missing `Option` value.
pub trait Context<T> {
    /// On error (or `None`), an [`Error`] that starts with `context`.
    fn context(self, context: impl fmt::Display) -> Result<T>;
}

impl<T, E: fmt::Display> Context<T> for std::result::Result<T, E> {
    fn context(self, context: impl fmt::Display) -> Result<T> {
        self.map_err(|e| Error(format!("{context}: {e}")))
    }
}

impl<T> Context<T> for Option<T> {
    fn context(self, context: impl fmt::Display) -> Result<T> {
        self.ok_or_else(|| Error(context.to_string()))
    }
}

/// Returns early with an [`Error`] built like `format!`.
///
/// ```
/// # use l2d2_sdk::prelude::*;
/// fn check(n: usize) -> Result<()> {
///     if n == 0 {
///         l2d2_sdk::bail!("expected at least one object, found {n}");
///     }
///     Ok(())
/// }
/// assert!(check(0).is_err());
/// ```
#[macro_export]
macro_rules! bail {
    ($($arg:tt)*) => {
        return ::core::result::Result::Err($crate::Error::msg(::std::format!($($arg)*)))
    };
}

/// Returns early with an [`Error`] when a condition does not hold.
///
/// ```
/// # use l2d2_sdk::prelude::*;
/// fn check(radius: f64) -> Result<()> {
///     l2d2_sdk::ensure!(radius > 0.0, "radius must be positive, found {radius}");
///     Ok(())
/// }
/// assert_eq!(check(-1.0).unwrap_err().message(), "radius must be positive, found -1");
/// ```
#[macro_export]
macro_rules! ensure {
    ($cond:expr, $($arg:tt)*) => {
        if !$cond {
            $crate::bail!($($arg)*);
        }
    };
}
