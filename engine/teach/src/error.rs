//! The engine's error: what failed, by kind, so a message never blames a plugin for work the
//! engine itself did (training, aggregation, saving, the scene).

use std::path::PathBuf;

use l2d2_core::scene::SceneError;
use l2d2_plugin::PluginError;

/// A failure of the engine's own pipeline (experiments, methods, teaching).
#[derive(Debug, thiserror::Error)]
pub enum EngineError {
    /// A plugin failed (it is named in the error).
    #[error(transparent)]
    Plugin(#[from] PluginError),
    /// The scene cannot serve this work (e.g. no drawing camera).
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// Training a network failed.
    #[error("training {what}: {source}")]
    Learning {
        /// What was being trained, e.g. "the mapping" or "the Teleop policy".
        what: String,
        /// Why: the learning layer's error, kept whole for callers that match on it.
        source: l2d2_learn::LearnError,
    },
    /// A teaching folder could not be read or written (the error names the file).
    #[error(transparent)]
    Folder(#[from] crate::teaching::TeachingError),
    /// Turning a drawing into a demonstration failed.
    #[error("aggregating a drawing: {0}")]
    Aggregation(String),
    /// A simulated teacher could not teach.
    #[error("teaching: {0}")]
    Teaching(String),
    /// Writing a result failed.
    #[error("cannot write {}: {source}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// Why: the writer's own error (I/O, a chart, a checkpoint), kept whole.
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// A failure while working on one demonstration or drawing, with which one.
    #[error("{what}: {source}")]
    In {
        /// Which, e.g. "drawing 'lift-3'" or "physical demonstration 2 of 10".
        what: String,
        /// What failed.
        source: Box<EngineError>,
    },
    /// A worker thread panicked (a bug in the engine).
    #[error("a worker thread panicked: {0}")]
    Worker(String),
}

impl EngineError {
    /// A training failure of `what`.
    pub fn learning(what: impl Into<String>, source: l2d2_learn::LearnError) -> Self {
        Self::Learning { what: what.into(), source }
    }

    /// Writing `path` failed with `source`.
    pub fn write(path: impl Into<PathBuf>, source: impl Into<Box<dyn std::error::Error + Send + Sync>>) -> Self {
        Self::Write { path: path.into(), source: source.into() }
    }

    /// This error, said to have happened while working on `what`.
    pub fn within(self, what: impl Into<String>) -> Self {
        Self::In { what: what.into(), source: Box::new(self) }
    }
}
