//! The composition root: what one command works with, built once at its start and shared by
//! all its worker threads. The scene, the drawing camera (chosen once), the context plugins
//! see through host imports, and one [`Plugins`] (registry, compiled components, sandbox host
//! and its memory pool). Lower layers take these parts as arguments and never build them.

use std::sync::Arc;

use crate::sim::Env;
use l2d2_core::camera::Camera;
use l2d2_core::scene::{Scene, SceneError};
use l2d2_plugin::{Baseline, DynamicsRule, HostContext, PluginError, Plugins, Segmenter, Task};

/// The scene, its drawing camera, the plugins and the host context of one command.
pub struct Workbench {
    scene: Scene,
    drawing: Option<(String, Camera)>,
    host: Arc<HostContext>,
    plugins: Plugins,
}

impl Workbench {
    /// Chooses the drawing camera (as the scene's `camera.select` says) and builds the host
    /// context once. A scene without a drawing camera still makes a workbench: the commands
    /// that need one get the scene's error from [`Workbench::drawing_camera`].
    pub fn new(scene: Scene, plugins: Plugins) -> Self {
        let drawing = scene.drawing_camera().ok();
        let host = Arc::new(host_context(&scene));
        Self { scene, drawing, host, plugins }
    }

    /// The workcell.
    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// The drawing camera's name and model, as chosen when the workbench was built.
    pub fn drawing_camera(&self) -> Result<(&str, Camera), SceneError> {
        match &self.drawing {
            Some((name, camera)) => Ok((name, *camera)),
            // Not chosen: ask the scene again for its reason (the choice is deterministic,
            // so it fails the same way).
            None => Err(match self.scene.drawing_camera() {
                Err(e) => e,
                Ok((name, _)) => SceneError::Invalid {
                    path: self.scene.path.display().to_string(),
                    field: "camera.select".into(),
                    expected: "the same drawing camera on every choice".into(),
                    found: format!("none when the command started, '{name}' later"),
                },
            }),
        }
    }

    /// What plugins may ask of the scene (its cameras, the drawing camera as "main", and its
    /// robot): one context for every plugin instance of the command.
    pub fn host(&self) -> &Arc<HostContext> {
        &self.host
    }

    /// The discovered plugins.
    pub fn plugins(&self) -> &Plugins {
        &self.plugins
    }

    /// Loads a task plugin.
    pub fn task(&self, name: &str) -> Result<Box<dyn Task>, PluginError> {
        self.plugins.task(name, self.host.clone())
    }

    /// Loads a dynamics rule.
    pub fn dynamics(&self, name: &str) -> Result<Box<dyn DynamicsRule>, PluginError> {
        self.plugins.dynamics(name, self.host.clone())
    }

    /// Loads a segmenter (native libraries first, then WASM plugins).
    pub fn segmenter(&self, name: &str) -> Result<Box<dyn Segmenter>, PluginError> {
        self.plugins.segmenter(name, self.host.clone())
    }

    /// Loads a baseline plugin.
    pub fn baseline(&self, name: &str) -> Result<Box<dyn Baseline>, PluginError> {
        self.plugins.baseline(name, self.host.clone())
    }

    /// The simulator with task `name` and its rules.
    pub fn env(&self, task: &str) -> Result<Env, PluginError> {
        Env::new(&self.scene, &self.plugins, &self.host, task)
    }

    /// The simulator with an already loaded task.
    pub fn env_with(&self, task: Box<dyn Task>) -> Result<Env, PluginError> {
        Env::with_task(&self.scene, &self.plugins, &self.host, task)
    }
}

/// What plugins may ask of `scene`: its candidate cameras, its drawing camera as "main" (when
/// it has one; the scene keeps its choice), its `camera.second_view` as "second", its robot, and the engine's learned models. [`Workbench::new`] builds the one
/// context of a command with it; a test or a tool that loads a plugin alone can too.
pub fn host_context(scene: &Scene) -> HostContext {
    let mut cameras = Vec::with_capacity(scene.candidates.len() + 1);
    if let Ok((_, main)) = scene.drawing_camera() {
        cameras.push(("main".to_string(), main));
    }
    if let Some(second) = scene.second_view.as_ref().and_then(|n| scene.candidate(n)) {
        cameras.push(("second".to_string(), second));
    }
    cameras.extend(scene.candidates.iter().cloned());
    HostContext {
        cameras,
        robot: Some(scene.robot.clone()),
        models: Some(Arc::new(crate::learned_models::EngineModels)),
    }
}
