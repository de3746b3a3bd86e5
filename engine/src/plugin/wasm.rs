//! WebAssembly adapters: each implements one engine trait on top of a sandboxed component,
//! converting records and checking every output.

use std::sync::Arc;

use wasmtime::component::ResourceAny;

use super::bindings::baseline::exports::l2d2::plugin::baseline_api as bapi;
use super::bindings::dynamics::exports::l2d2::plugin::dynamics_api as dapi;
use super::bindings::task::exports::l2d2::plugin::task_api as tapi;
use super::bindings::{self, wit};
use super::convert::{self, Invalid};
use super::error::PluginError;
use super::host::{Grants, HostContext, PluginHost, Sandboxed};
use super::registry::PluginEntry;
use super::{
    Baseline, BaselineExample, BaselineInfo, Detection, DynamicsRule, Mask, Segmenter, Task, TeacherInput,
    TeacherInputs,
};
use crate::camera::Pixel;
use crate::sketch::Drawing;
use crate::world::{Budget, Frame, Keyframe, ObjectSpec, ObjectState, RobotState, SegmentScore, TaskInfo, Workcell};

fn bad(plugin: &str, call: &str) -> impl FnOnce(Invalid) -> PluginError {
    move |m| PluginError::bad_output(plugin, call, m)
}

/// A task component.
pub(crate) struct WasmTask {
    sb: Sandboxed<bindings::task::Task>,
    info: TaskInfo,
}

fn convert_task_info(i: tapi::TaskInfo) -> Result<TaskInfo, Invalid> {
    if i.name.trim().is_empty() {
        return Err("info.name is empty".into());
    }
    let objects: Vec<ObjectSpec> = i
        .objects
        .iter()
        .enumerate()
        .map(|(k, o)| convert::from_object_spec(o, &format!("info.objects[{k}]")))
        .collect::<Result<_, _>>()?;
    for (k, o) in objects.iter().enumerate() {
        if objects[..k].iter().any(|p| p.name == o.name) {
            return Err(format!("info.objects: two objects are named '{}'", o.name));
        }
    }
    if objects.len() > 64 {
        return Err(format!("info.objects: at most 64 objects, found {}", objects.len()));
    }
    if !(i.horizon_s.is_finite() && i.horizon_s > 0.0 && i.horizon_s <= 600.0) {
        return Err(format!("info.horizon-s must be within (0, 600] s, found {}", i.horizon_s));
    }
    if i.segments.is_empty() {
        return Err("info.segments is empty: a task needs at least one success segment".into());
    }
    let total: f64 = i.segments.iter().map(|s| s.weight).sum();
    if i.segments.iter().any(|s| !(s.weight.is_finite() && s.weight > 0.0)) || (total - 1.0).abs() > 1e-6 {
        return Err(format!("info.segments weights must be positive and sum to 1, found sum {total}"));
    }
    if !(2..=10_000).contains(&i.stroke_points) {
        return Err(format!("info.stroke-points must be within 2..=10000, found {}", i.stroke_points));
    }
    Ok(TaskInfo {
        name: i.name,
        description: i.description,
        objects,
        dynamics: i.dynamics,
        horizon_s: i.horizon_s,
        budget: Budget { drawings: i.budget.drawings, physical: i.budget.physical },
        segments: i.segments.into_iter().map(|s| (s.name, s.weight)).collect(),
        stroke_points: i.stroke_points,
    })
}

impl WasmTask {
    pub fn load(
        host: &PluginHost,
        entry: &PluginEntry,
        ctx: Arc<HostContext>,
        grants: &Grants,
    ) -> Result<Self, PluginError> {
        let mut sb = host.instantiate::<bindings::task::Task>(entry, ctx, grants)?;
        let raw = sb.call("info", false, |w, s| w.l2d2_plugin_task_api().call_info(s))?;
        let name = sb.name().to_string();
        let info = convert_task_info(raw).map_err(bad(&name, "info"))?;
        Ok(Self { sb, info })
    }
}

impl Task for WasmTask {
    fn info(&self) -> &TaskInfo {
        &self.info
    }

    fn sample_scene(&mut self, seed: u64, cell: &Workcell) -> Result<Vec<ObjectState>, PluginError> {
        let c = convert::workcell(cell);
        let raw = self.sb.call("sample-scene", false, |w, s| w.l2d2_plugin_task_api().call_sample_scene(s, seed, c))?;
        convert::from_object_states(&raw, self.info.objects.len(), "sample-scene")
            .map_err(bad(self.sb.name(), "sample-scene"))
    }

    fn expert_plan(
        &mut self,
        cell: &Workcell,
        robot: &RobotState,
        objects: &[ObjectState],
    ) -> Result<Vec<Keyframe>, PluginError> {
        let (c, r, o) = (convert::workcell(cell), convert::robot_state(robot), convert::object_states(objects));
        let raw = self.sb.call("expert-plan", false, |w, s| w.l2d2_plugin_task_api().call_expert_plan(s, c, r, &o))?;
        convert::from_keyframes(&raw).map_err(bad(self.sb.name(), "expert-plan"))
    }

    fn score(&mut self, cell: &Workcell, rollout: &[Frame]) -> Result<Vec<SegmentScore>, PluginError> {
        let c = convert::workcell(cell);
        let frames: Vec<wit::Frame> = rollout
            .iter()
            .map(|f| wit::Frame {
                time: f.time,
                robot: convert::robot_state(&f.robot),
                objects: convert::object_states(&f.objects),
            })
            .collect();
        let raw = self.sb.call("score", false, |w, s| w.l2d2_plugin_task_api().call_score(s, c, &frames))?;
        convert::from_segment_scores(&raw, &self.info).map_err(bad(self.sb.name(), "score"))
    }
}

/// A dynamics-rule component.
pub(crate) struct WasmDynamics {
    sb: Sandboxed<bindings::dynamics::Dynamics>,
    name: String,
    rule: Option<ResourceAny>,
    objects: usize,
    buffer: Vec<wit::ObjectState>,
}

impl WasmDynamics {
    pub fn load(
        host: &PluginHost,
        entry: &PluginEntry,
        ctx: Arc<HostContext>,
        grants: &Grants,
    ) -> Result<Self, PluginError> {
        let mut sb = host.instantiate::<bindings::dynamics::Dynamics>(entry, ctx, grants)?;
        let info: dapi::RuleInfo = sb.call("info", false, |w, s| w.l2d2_plugin_dynamics_api().call_info(s))?;
        if info.name.trim().is_empty() {
            return Err(PluginError::bad_output(sb.name(), "info", "info.name is empty"));
        }
        let name = sb.name().to_string();
        Ok(Self { sb, name, rule: None, objects: 0, buffer: Vec::new() })
    }

    fn handle(&self, call: &str) -> Result<ResourceAny, PluginError> {
        match self.rule {
            Some(h) if !self.sb.was_reset() => Ok(h),
            _ => Err(PluginError::invalid(
                &self.name,
                call,
                "the rule has no scene: call start first (a failed call discards it)",
            )),
        }
    }
}

impl DynamicsRule for WasmDynamics {
    fn name(&self) -> &str {
        &self.name
    }

    fn start(
        &mut self,
        cell: &Workcell,
        specs: &[ObjectSpec],
        states: &[ObjectState],
        robot: &RobotState,
    ) -> Result<(), PluginError> {
        if let Some(old) = self.rule.take()
            && !self.sb.was_reset()
        {
            self.sb.call("drop", false, |_, s| old.resource_drop(s))?;
        }
        let c = convert::workcell(cell);
        let sp: Vec<wit::ObjectSpec> = specs.iter().map(convert::object_spec).collect();
        let st = convert::object_states(states);
        let r = convert::robot_state(robot);
        let h = self
            .sb
            .call("start", false, |w, s| w.l2d2_plugin_dynamics_api().rule().call_constructor(s, c, &sp, &st, r))?;
        self.rule = Some(h);
        self.objects = specs.len();
        Ok(())
    }

    fn set_states(&mut self, states: &[ObjectState]) -> Result<(), PluginError> {
        let h = self.handle("set-states")?;
        self.buffer.clear();
        self.buffer.extend(states.iter().map(convert::object_state));
        let buf = &self.buffer;
        self.sb.call("set-states", true, |w, s| w.l2d2_plugin_dynamics_api().rule().call_set_states(s, h, buf))
    }

    fn step(&mut self, robot: &RobotState, dt: f64) -> Result<u64, PluginError> {
        let h = self.handle("step")?;
        let r = convert::robot_state(robot);
        self.sb.call("step", true, |w, s| w.l2d2_plugin_dynamics_api().rule().call_step(s, h, r, dt))
    }

    fn states(&mut self, out: &mut Vec<ObjectState>) -> Result<(), PluginError> {
        let h = self.handle("states")?;
        let raw = self.sb.call("states", true, |w, s| w.l2d2_plugin_dynamics_api().rule().call_states(s, h))?;
        let name = self.name.clone();
        *out = convert::from_object_states(&raw, self.objects, "states").map_err(bad(&name, "states"))?;
        Ok(())
    }
}

/// A segmenter component.
pub(crate) struct WasmSegmenter {
    sb: Sandboxed<bindings::segmenter::Segmenter>,
    name: String,
}

impl WasmSegmenter {
    pub fn load(
        host: &PluginHost,
        entry: &PluginEntry,
        ctx: Arc<HostContext>,
        grants: &Grants,
    ) -> Result<Self, PluginError> {
        let mut sb = host.instantiate::<bindings::segmenter::Segmenter>(entry, ctx, grants)?;
        sb.call("info", false, |w, s| w.l2d2_plugin_segmenter_api().call_info(s))?;
        let name = sb.name().to_string();
        Ok(Self { sb, name })
    }
}

/// Checks a detection against the image and prompts.
pub(crate) fn check_detection(d: Detection, width: u32, height: u32, prompts: usize) -> Result<Detection, Invalid> {
    if d.prompt_index >= prompts {
        return Err(format!("prompt-index {} is out of range: {prompts} prompts were given", d.prompt_index));
    }
    if !(d.score.is_finite() && (0.0..=1.0).contains(&d.score)) {
        return Err(format!("score must be within 0..1, found {}", d.score));
    }
    let (w, h) = (f64::from(width), f64::from(height));
    let inside = |p: &Pixel| p.is_finite() && p.u >= 0.0 && p.v >= 0.0 && p.u <= w && p.v <= h;
    if !inside(&d.centroid) {
        return Err(format!("centroid ({}, {}) is outside the {width} x {height} image", d.centroid.u, d.centroid.v));
    }
    if !inside(&d.bbox.0) || !inside(&d.bbox.1) || d.bbox.0.u > d.bbox.1.u || d.bbox.0.v > d.bbox.1.v {
        return Err(format!("bbox {:?} is not a box inside the {width} x {height} image", d.bbox));
    }
    if d.mask.width != width || d.mask.height != height || d.mask.data.len() != (width * height) as usize {
        return Err(format!(
            "mask is {} x {} with {} bytes; expected {width} x {height} with {} bytes",
            d.mask.width,
            d.mask.height,
            d.mask.data.len(),
            width * height
        ));
    }
    Ok(d)
}

impl Segmenter for WasmSegmenter {
    fn name(&self) -> &str {
        &self.name
    }

    fn segment(&mut self, image: &image::RgbaImage, prompts: &[String]) -> Result<Vec<Detection>, PluginError> {
        let img = wit::Image { width: image.width(), height: image.height(), rgba: image.as_raw().clone() };
        let raw =
            self.sb.call("segment", false, |w, s| w.l2d2_plugin_segmenter_api().call_segment(s, &img, prompts))?;
        let dets =
            raw.map_err(|m| PluginError::bad_output(&self.name, "segment", format!("the segmenter reported: {m}")))?;
        dets.into_iter()
            .map(|d| {
                let det = Detection {
                    prompt_index: d.prompt_index as usize,
                    label: d.label,
                    score: d.score,
                    mask: Mask { width: d.mask.width, height: d.mask.height, data: d.mask.data },
                    centroid: convert::from_pixel(&d.centroid),
                    bbox: (convert::from_pixel(&d.bbox.min), convert::from_pixel(&d.bbox.max)),
                };
                check_detection(det, image.width(), image.height(), prompts.len()).map_err(bad(&self.name, "segment"))
            })
            .collect()
    }
}

/// A baseline component.
pub(crate) struct WasmBaseline {
    sb: Sandboxed<bindings::baseline::Baseline>,
    info: BaselineInfo,
    method: Option<ResourceAny>,
}

fn drawing(d: &Drawing) -> wit::Drawing {
    wit::Drawing {
        image_id: d.image.id.clone(),
        width: d.image.width,
        height: d.image.height,
        points: d.stroke.iter().map(convert::pixel).collect(),
        rotations: d
            .rotations
            .iter()
            .map(|r| wit::RotationKeyframe {
                index: r.index as u32,
                rotation: wit::Vec3 { x: r.rpy_rad[0], y: r.rpy_rad[1], z: r.rpy_rad[2] },
            })
            .collect(),
        gripper: d
            .gripper
            .iter()
            .map(|g| wit::GripperEvent { index: g.index as u32, action: convert::gripper_action(g.action) })
            .collect(),
    }
}

fn teacher_inputs(t: &TeacherInputs) -> bapi::TeacherInputs {
    bapi::TeacherInputs {
        drawing: drawing(&t.drawing),
        second_drawing: t.second_drawing.as_ref().map(drawing),
        heights: t.heights.iter().map(|(i, h)| bapi::KeypointHeight { index: *i as u32, height: *h }).collect(),
        object_pixels: t.object_pixels.iter().map(convert::pixel).collect(),
    }
}

impl WasmBaseline {
    pub fn load(
        host: &PluginHost,
        entry: &PluginEntry,
        ctx: Arc<HostContext>,
        grants: &Grants,
    ) -> Result<Self, PluginError> {
        let mut sb = host.instantiate::<bindings::baseline::Baseline>(entry, ctx, grants)?;
        let i = sb.call("info", false, |w, s| w.l2d2_plugin_baseline_api().call_info(s))?;
        let inputs = i
            .inputs
            .iter()
            .map(|x| match x {
                bapi::TeacherInput::Drawing => TeacherInput::Drawing,
                bapi::TeacherInput::SecondViewDrawing => TeacherInput::SecondViewDrawing,
                bapi::TeacherInput::KeypointHeights => TeacherInput::KeypointHeights,
                bapi::TeacherInput::Rotations => TeacherInput::Rotations,
                bapi::TeacherInput::GripperMarks => TeacherInput::GripperMarks,
            })
            .collect::<Vec<_>>();
        if inputs.contains(&TeacherInput::SecondViewDrawing) && i.second_camera.is_none() {
            return Err(PluginError::bad_output(
                sb.name(),
                "info",
                "asks for a second-view drawing but names no second camera",
            ));
        }
        let info = BaselineInfo {
            name: i.name,
            description: i.description,
            inputs,
            second_camera: i.second_camera,
            training_demos: i.training_demos,
            rollout_required: i.rollout_required,
        };
        Ok(Self { sb, info, method: None })
    }
}

impl Baseline for WasmBaseline {
    fn info(&self) -> &BaselineInfo {
        &self.info
    }

    fn fit(&mut self, seed: u64, examples: &[BaselineExample]) -> Result<f64, PluginError> {
        if let Some(old) = self.method.take()
            && !self.sb.was_reset()
        {
            self.sb.call("drop", false, |_, s| old.resource_drop(s))?;
        }
        let h = self.sb.call("new", false, |w, s| w.l2d2_plugin_baseline_api().method().call_constructor(s, seed))?;
        self.method = Some(h);
        let ex: Vec<bapi::Example> = examples
            .iter()
            .map(|e| bapi::Example {
                inputs: teacher_inputs(&e.inputs),
                trajectory: e.trajectory.iter().map(convert::robot_state).collect(),
            })
            .collect();
        let r = self.sb.call("fit", false, |w, s| w.l2d2_plugin_baseline_api().method().call_fit(s, h, &ex))?;
        let report =
            r.map_err(|m| PluginError::bad_output(self.sb.name(), "fit", format!("the method reported: {m}")))?;
        Ok(report.final_loss)
    }

    fn reconstruct(&mut self, inputs: &TeacherInputs) -> Result<Vec<RobotState>, PluginError> {
        let h = match self.method {
            Some(h) if !self.sb.was_reset() => h,
            _ => {
                return Err(PluginError::invalid(
                    self.sb.name(),
                    "reconstruct",
                    "the method is not fitted: call fit first",
                ));
            }
        };
        let t = teacher_inputs(inputs);
        let r = self
            .sb
            .call("reconstruct", false, |w, s| w.l2d2_plugin_baseline_api().method().call_reconstruct(s, h, &t))?;
        let states =
            r.map_err(|m| PluginError::bad_output(self.sb.name(), "reconstruct", format!("the method reported: {m}")))?;
        if states.is_empty() {
            return Err(PluginError::bad_output(self.sb.name(), "reconstruct", "the trajectory is empty"));
        }
        states
            .iter()
            .enumerate()
            .map(|(i, s)| convert::from_robot_state(s, &format!("trajectory[{i}]")))
            .collect::<Result<_, _>>()
            .map_err(bad(self.sb.name(), "reconstruct"))
    }
}
