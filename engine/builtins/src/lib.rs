//! # l2d2-builtins: the built-in plugins' components
//!
//! The build script builds the plugins workspace (`plugins/`) for `wasm32-wasip2` and embeds
//! every component outside `plugins/fixtures/` here; `l2d2-plugin`'s registry reads them. The
//! crate depends on nothing, so cargo runs that build at the start of a cold build, beside
//! wasmtime's and burn's compilation, instead of after them.

/// (manifest, manifest origin, component) of every built-in plugin.
pub static BUILTINS: &[(&str, &str, &[u8])] = include!(concat!(env!("OUT_DIR"), "/builtin_plugins.rs"));

/// Whether this build embeds the `onnx` segmenter (the `onnx` feature: it compiles tract, which
/// takes most of the plugins' build).
pub const ONNX_BUILT_IN: bool = cfg!(feature = "onnx");

/// Where the build script put the built plugin components (fixtures included); for tests and
/// benchmarks run from the source tree.
pub const BUILD_DIR: &str = env!("L2D2_PLUGIN_BUILD_DIR");
