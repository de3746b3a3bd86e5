//! The host imports plugins call (logging, cameras, kinematics, learned models), for the current
//! interface and, by delegation, for 0.1 and 0.2.

use wasmtime::component::Resource;

use super::HostState;
use crate::bindings::{self, wit, wit_host};
use crate::models::{
    FitSettings, MAX_PLUGIN_FIT_WORK, MAX_PLUGIN_MODELS, MAX_PLUGIN_PARAMETERS, MAX_TOTAL_PARAMETERS, ModelHandle,
    ModelRequest,
};
use l2d2_core::camera::{Pixel, Projection};
use l2d2_core::log::{self, Level};

impl wit::Host for HostState {}

impl wit_host::Host for HostState {
    fn log(&mut self, level: wit_host::LogLevel, message: String) {
        let l = match level {
            wit_host::LogLevel::Debug => Level::Debug,
            wit_host::LogLevel::Info => Level::Info,
            wit_host::LogLevel::Warn => Level::Warn,
            wit_host::LogLevel::Error => Level::Error,
        };
        // Counted against the call's and the instance's output like stdout.
        let msg: String = message.chars().take(4096).collect();
        if self.log_bytes + msg.len() > self.output_cap {
            self.log_dropped += msg.len();
            return;
        }
        self.log_bytes += msg.len();
        let ok = self.output.admit(msg.len());
        if ok < msg.len() {
            self.log_dropped += msg.len() - ok;
            return;
        }
        log::write(l, &format!("plugin {}", self.plugin), &msg);
    }

    fn cameras(&mut self) -> Vec<wit::CameraInfo> {
        self.ctx
            .cameras
            .iter()
            .map(|(name, c)| {
                let k = c.intrinsics;
                wit::CameraInfo {
                    name: name.clone(),
                    fx: k.fx,
                    fy: k.fy,
                    cx: k.cx,
                    cy: k.cy,
                    width: k.width,
                    height: k.height,
                    extrinsic: crate::convert::pose(&c.t_cr),
                }
            })
            .collect()
    }

    fn project(&mut self, camera: String, point: wit::Vec3) -> Option<wit::Pixel> {
        let cam = self.camera(&camera)?;
        match cam.project(&nalgebra::Point3::new(point.x, point.y, point.z)) {
            Projection::InFront { pixel, .. } => Some(wit::Pixel { u: pixel.u, v: pixel.v }),
            Projection::Behind { .. } => None,
        }
    }

    fn unproject(&mut self, camera: String, pixel: wit::Pixel, depth: f64) -> Result<wit::Vec3, String> {
        let cam = self.camera(&camera).ok_or_else(|| format!("no camera named '{camera}'"))?;
        if !(depth.is_finite() && depth > 0.0 && pixel.u.is_finite() && pixel.v.is_finite()) {
            return Err(format!(
                "unproject needs a finite pixel and a positive depth, got ({}, {}) at {depth}",
                pixel.u, pixel.v
            ));
        }
        let p = cam.unproject(&Pixel::new(pixel.u, pixel.v), depth);
        Ok(wit::Vec3 { x: p.x, y: p.y, z: p.z })
    }

    fn forward_kinematics(&mut self, joints: Vec<f64>) -> Result<wit::Pose, String> {
        let robot = self.ctx.robot.as_ref().ok_or("no robot in this context")?;
        robot.model.check_config(&joints).map_err(|e| e.to_string())?;
        Ok(crate::convert::pose(&robot.fk_tcp(&joints)))
    }

    fn inverse_kinematics(&mut self, tcp: wit::Pose, seed: Vec<f64>) -> Result<Vec<f64>, String> {
        self.timed(|s| {
            let robot = s.ctx.robot.as_ref().ok_or("no robot in this context")?;
            let target = crate::convert::from_pose(&tcp, "tcp")?;
            robot.ik_tcp(&target, &seed).map_err(|e| e.to_string())
        })
    }
}

impl HostState {
    /// Makes a model for the plugin, within the limits on what one plugin may hold.
    fn new_model(&mut self, request: ModelRequest, seed: u64) -> Result<Resource<ModelHandle>, String> {
        use std::sync::atomic::Ordering;
        let backend = self.ctx.models.clone().ok_or("this engine offers no learned models to plugins")?;
        self.check_budget()?;
        let handle = self.timed(|_| ModelHandle::create(&*backend, request, seed))?;
        // The engine's memory a plugin holds across calls: bounded in total, not per model,
        // and across all instances together.
        let p = handle.parameters();
        let u = &mut self.models;
        if u.live + 1 > MAX_PLUGIN_MODELS || u.parameters + p > MAX_PLUGIN_PARAMETERS {
            return Err(format!(
                "this plugin holds {} models with {} parameters; with this one ({p}) it would pass the limit of {MAX_PLUGIN_MODELS} models and {MAX_PLUGIN_PARAMETERS} parameters a plugin: drop a model first",
                u.live, u.parameters
            ));
        }
        let booked = u.pool.fetch_update(Ordering::SeqCst, Ordering::SeqCst, |used| {
            (used + p <= MAX_TOTAL_PARAMETERS).then_some(used + p)
        });
        if let Err(used) = booked {
            return Err(format!(
                "all plugin instances together hold models with {used} parameters; with this one ({p}) they would pass the {MAX_TOTAL_PARAMETERS} the engine holds for plugins"
            ));
        }
        u.live += 1;
        u.parameters += p;
        self.table.push(handle).map_err(|e| e.to_string())
    }
}

impl wit_host::HostLearnedModel for HostState {
    fn create(&mut self, spec: wit::ModelSpec, seed: u64) -> Result<Resource<ModelHandle>, String> {
        self.new_model(spec.into(), seed)
    }

    fn create_conv(&mut self, spec: wit_host::ConvSpec, seed: u64) -> Result<Resource<ModelHandle>, String> {
        self.new_model(spec.into(), seed)
    }

    fn fit(
        &mut self,
        model: Resource<ModelHandle>,
        inputs: Vec<f32>,
        targets: Vec<f32>,
        rows: u32,
        options: wit::FitOptions,
    ) -> Result<wit::FitReport, String> {
        self.check_budget()?;
        let deadline = Some(self.budget_end());
        self.timed(|s| {
            let m = s.table.get_mut(&model).map_err(|e| e.to_string())?;
            let opts = FitSettings {
                steps: options.steps as usize,
                batch_size: options.batch_size.max(1) as usize,
                learning_rate: options.learning_rate,
                seed: options.seed,
                deadline,
            };
            // Host time spent training for a plugin: bounded by the work it asks for, per
            // instance as well as per call (the per-call bound is in `ModelHandle::fit`).
            let work = m.fit_work(opts.steps, opts.batch_size.min(rows as usize));
            // (A fit over the per-call bound is refused by `fit` itself, with that message.)
            if work <= crate::models::MAX_FIT_WORK && s.models.fit_work + work > MAX_PLUGIN_FIT_WORK {
                return Err(format!(
                    "this plugin has trained {:.2e} multiply-adds; this fit ({work:.2e}) would pass the {MAX_PLUGIN_FIT_WORK:.0e} a plugin may spend",
                    s.models.fit_work
                ));
            }
            if work <= crate::models::MAX_FIT_WORK {
                s.models.fit_work += work;
            }
            let (steps, loss) = m.fit(&inputs, &targets, rows as usize, opts)?;
            Ok(wit::FitReport { steps: steps as u32, final_loss: loss })
        })
    }

    fn predict(&mut self, model: Resource<ModelHandle>, inputs: Vec<f32>, rows: u32) -> Result<Vec<f32>, String> {
        self.check_budget()?;
        self.timed(|s| {
            let m = s.table.get(&model).map_err(|e| e.to_string())?;
            m.predict(&inputs, rows as usize)
        })
    }

    fn drop(&mut self, model: Resource<ModelHandle>) -> wasmtime::Result<()> {
        let handle = self.table.delete(model)?;
        self.models.live = self.models.live.saturating_sub(1);
        self.models.parameters = self.models.parameters.saturating_sub(handle.parameters());
        self.models.pool.fetch_sub(handle.parameters(), std::sync::atomic::Ordering::SeqCst);
        Ok(())
    }
}

/// Plugins built against an older version import its `host` (`l2d2:plugin/host@0.1.0`,
/// `@0.2.0`): the same functions over the same records, answered by the current implementation.
macro_rules! older_host {
    ($v:ident) => {
        impl bindings::$v::wit_host::Host for HostState {
            fn log(&mut self, level: bindings::$v::wit_host::LogLevel, message: String) {
                use bindings::$v::wit_host::LogLevel as Old;
                let level = match level {
                    Old::Debug => wit_host::LogLevel::Debug,
                    Old::Info => wit_host::LogLevel::Info,
                    Old::Warn => wit_host::LogLevel::Warn,
                    Old::Error => wit_host::LogLevel::Error,
                };
                wit_host::Host::log(self, level, message)
            }
            fn cameras(&mut self) -> Vec<wit::CameraInfo> {
                wit_host::Host::cameras(self)
            }
            fn project(&mut self, camera: String, point: wit::Vec3) -> Option<wit::Pixel> {
                wit_host::Host::project(self, camera, point)
            }
            fn unproject(&mut self, camera: String, pixel: wit::Pixel, depth: f64) -> Result<wit::Vec3, String> {
                wit_host::Host::unproject(self, camera, pixel, depth)
            }
            fn forward_kinematics(&mut self, joints: Vec<f64>) -> Result<wit::Pose, String> {
                wit_host::Host::forward_kinematics(self, joints)
            }
            fn inverse_kinematics(&mut self, tcp: wit::Pose, seed: Vec<f64>) -> Result<Vec<f64>, String> {
                wit_host::Host::inverse_kinematics(self, tcp, seed)
            }
        }

        impl bindings::$v::wit_host::HostLearnedModel for HostState {
            fn create(&mut self, spec: wit::ModelSpec, seed: u64) -> Result<Resource<ModelHandle>, String> {
                wit_host::HostLearnedModel::create(self, spec, seed)
            }
            fn fit(
                &mut self,
                model: Resource<ModelHandle>,
                inputs: Vec<f32>,
                targets: Vec<f32>,
                rows: u32,
                options: wit::FitOptions,
            ) -> Result<wit::FitReport, String> {
                wit_host::HostLearnedModel::fit(self, model, inputs, targets, rows, options)
            }
            fn predict(
                &mut self,
                model: Resource<ModelHandle>,
                inputs: Vec<f32>,
                rows: u32,
            ) -> Result<Vec<f32>, String> {
                wit_host::HostLearnedModel::predict(self, model, inputs, rows)
            }
            fn drop(&mut self, model: Resource<ModelHandle>) -> wasmtime::Result<()> {
                wit_host::HostLearnedModel::drop(self, model)
            }
        }
    };
}

older_host!(v0_1);
older_host!(v0_2);
