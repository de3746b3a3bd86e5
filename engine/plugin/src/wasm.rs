//! WebAssembly adapters: each implements one engine trait on top of a sandboxed component,
//! converting records and checking every output.

use std::sync::Arc;

use wasmtime::component::ResourceAny;

use super::bindings::baseline::exports::l2d2::plugin::baseline_api as bapi;
use super::bindings::v0_1;
use super::bindings::v0_1::baseline::exports::l2d2::plugin::baseline_api as bapi1;
use super::bindings::v0_2;
use super::bindings::v0_2::baseline::exports::l2d2::plugin::baseline_api as bapi2;
use super::bindings::{self, wit};
use super::convert::{self, Invalid};
use super::error::PluginError;
use super::host::{Grants, HostContext, PluginHost};
use super::registry::PluginEntry;
use super::versions::{AnyVersion, each_version};
use super::{
    Baseline, BaselineExample, BaselineInfo, Detection, DynamicsRule, Mask, Segmenter, StepOutcome, Task, TeacherInput,
    TeacherInputs,
};
use l2d2_core::camera::Pixel;
use l2d2_core::sketch::Drawing;
use l2d2_core::world::{Frame, Keyframe, ObjectSpec, ObjectState, RobotState, SegmentScore, TaskInfo, Workcell};

fn bad(plugin: &str, call: &str) -> impl FnOnce(Invalid) -> PluginError {
    move |m| PluginError::bad_output(plugin, call, m)
}

/// An error the plugin returned, named as its own.
fn reported<T>(r: Result<T, String>, plugin: &str, call: &str) -> Result<T, PluginError> {
    r.map_err(|m| PluginError::reported(plugin, call, m.chars().take(MAX_MESSAGE_CHARS).collect::<String>()))
}

/// Most characters of a plugin's error message the engine keeps.
const MAX_MESSAGE_CHARS: usize = 4096;
/// Most dynamics rules a task may list.
pub(crate) const MAX_RULES: usize = 16;
/// Most success segments a task may list.
const MAX_SEGMENTS: usize = 32;
/// Most characters of a name or a prompt.
const MAX_NAME_CHARS: usize = 200;
/// Most characters of a description.
const MAX_DESCRIPTION_CHARS: usize = 2000;

/// The name a component reports must be the manifest's: one plugin, one name everywhere.
fn check_identity(manifest_name: &str, reported_name: &str, origin: &str) -> Result<(), PluginError> {
    if manifest_name == reported_name {
        return Ok(());
    }
    Err(PluginError::invalid(
        manifest_name,
        "info",
        format!(
            "the manifest of {origin} names the plugin '{manifest_name}', but the component reports the name '{}': make them equal",
            reported_name.chars().take(MAX_NAME_CHARS).collect::<String>()
        ),
    ))
}

fn check_text(what: &str, text: &str, max: usize) -> Result<(), Invalid> {
    let n = text.chars().count();
    if n > max {
        return Err(format!("{what} has {n} characters; at most {max} are allowed"));
    }
    Ok(())
}

/// A task component of any supported interface version.
type TaskWorld = AnyVersion<v0_1::task::Task, v0_2::task::Task, bindings::task::Task>;

/// A task component.
pub(crate) struct WasmTask {
    world: TaskWorld,
    name: String,
    info: TaskInfo,
}

/// `task-info` of any version, before checking.
struct RawTaskInfo {
    name: String,
    description: String,
    objects: Vec<wit::ObjectSpec>,
    dynamics: Vec<String>,
    horizon_s: f64,
    segments: Vec<(String, f64)>,
    stroke_points: u32,
}

/// Any version's `task-info` (the same fields, generated once per version) as a [`RawTaskInfo`].
macro_rules! raw_task_info {
    ($i:expr) => {{
        let i = $i;
        RawTaskInfo {
            name: i.name,
            description: i.description,
            objects: i.objects,
            dynamics: i.dynamics,
            horizon_s: i.horizon_s,
            segments: i.segments.into_iter().map(|s| (s.name, s.weight)).collect(),
            stroke_points: i.stroke_points,
        }
    }};
}

fn convert_task_info(i: RawTaskInfo) -> Result<TaskInfo, Invalid> {
    if i.name.trim().is_empty() {
        return Err("info.name is empty".into());
    }
    check_text("info.name", &i.name, MAX_NAME_CHARS)?;
    check_text("info.description", &i.description, MAX_DESCRIPTION_CHARS)?;
    // Bounded before any work that grows faster than the list.
    if i.objects.len() > 64 {
        return Err(format!("info.objects: at most 64 objects, found {}", i.objects.len()));
    }
    if i.dynamics.len() > MAX_RULES {
        return Err(format!("info.dynamics: at most {MAX_RULES} rules, found {}", i.dynamics.len()));
    }
    if i.segments.len() > MAX_SEGMENTS {
        return Err(format!("info.segments: at most {MAX_SEGMENTS} segments, found {}", i.segments.len()));
    }
    for (k, o) in i.objects.iter().enumerate() {
        check_text(&format!("info.objects[{k}].name"), &o.name, MAX_NAME_CHARS)?;
        check_text(&format!("info.objects[{k}].prompt"), &o.prompt, MAX_NAME_CHARS)?;
    }
    for (k, r) in i.dynamics.iter().enumerate() {
        check_text(&format!("info.dynamics[{k}]"), r, MAX_NAME_CHARS)?;
    }
    for (k, (n, _)) in i.segments.iter().enumerate() {
        check_text(&format!("info.segments[{k}].name"), n, MAX_NAME_CHARS)?;
        // Scores are reported by segment name (a JSON map), so two of one name would lose one.
        if let Some(j) = i.segments[..k].iter().position(|(p, _)| p == n) {
            return Err(format!(
                "info.segments[{k}] and info.segments[{j}] are both named '{n}': segment names must differ"
            ));
        }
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
    if !(i.horizon_s.is_finite() && i.horizon_s > 0.0 && i.horizon_s <= 600.0) {
        return Err(format!("info.horizon-s must be within (0, 600] s, found {}", i.horizon_s));
    }
    if i.segments.is_empty() {
        return Err("info.segments is empty: a task needs at least one success segment".into());
    }
    let total: f64 = i.segments.iter().map(|s| s.1).sum();
    if i.segments.iter().any(|s| !(s.1.is_finite() && s.1 > 0.0)) || (total - 1.0).abs() > 1e-6 {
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
        segments: i.segments,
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
        let name = entry.manifest.name.clone();
        let mut world = TaskWorld::instantiate(host, entry, ctx, grants)?;
        let raw = each_version!(&mut world, |sb|
            v0_1 => raw_task_info!(sb.call("info", false, |w, s| w.l2d2_plugin_task_api().call_info(s))?),
            since_v0_2 => {
                let i = sb.call("info", false, |w, s| w.l2d2_plugin_task_api().call_info(s))?;
                raw_task_info!(reported(i, &name, "info")?)
            }
        );
        check_identity(&name, &raw.name, &entry.origin())?;
        let info = convert_task_info(raw).map_err(bad(&name, "info"))?;
        Ok(Self { world, name, info })
    }
}

/// Calls a task-api function on any version: 0.1 returns the value, 0.2 and later a result.
macro_rules! task_call {
    ($self:ident, $call:literal, $method:ident ( $($arg:expr),* )) => {
        each_version!(&mut $self.world, |sb|
            v0_1 => sb.call($call, false, |w, s| w.l2d2_plugin_task_api().$method(s, $($arg),*)),
            since_v0_2 => {
                let r = sb.call($call, false, |w, s| w.l2d2_plugin_task_api().$method(s, $($arg),*))?;
                reported(r, &$self.name, $call)
            }
        )
    };
}

impl Task for WasmTask {
    fn info(&self) -> &TaskInfo {
        &self.info
    }

    fn sample_scene(&mut self, seed: u64, cell: &Workcell) -> Result<Vec<ObjectState>, PluginError> {
        let c = convert::workcell(cell);
        let raw = task_call!(self, "sample-scene", call_sample_scene(seed, c))?;
        convert::from_object_states(&raw, self.info.objects.len(), "sample-scene")
            .map_err(bad(&self.name, "sample-scene"))
    }

    fn expert_plan(
        &mut self,
        cell: &Workcell,
        robot: &RobotState,
        objects: &[ObjectState],
    ) -> Result<Vec<Keyframe>, PluginError> {
        let (c, r, o) = (convert::workcell(cell), convert::robot_state(robot), convert::object_states(objects));
        let raw = task_call!(self, "expert-plan", call_expert_plan(c, r, &o))?;
        convert::from_keyframes(&raw).map_err(bad(&self.name, "expert-plan"))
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
        let raw = task_call!(self, "score", call_score(c, &frames))?;
        convert::from_segment_scores(&raw, &self.info).map_err(bad(&self.name, "score"))
    }
}

/// A dynamics-rule component of any supported interface version.
type DynamicsWorld = AnyVersion<v0_1::dynamics::Dynamics, v0_2::dynamics::Dynamics, bindings::dynamics::Dynamics>;

/// Calls a `rule` method that has the same signature in every version.
macro_rules! rule_call {
    ($self:ident, $call:literal, $hot:expr, $method:ident ( $($arg:expr),* )) => {
        each_version!(&mut $self.world, |sb| sb.call($call, $hot, |w, s| w.l2d2_plugin_dynamics_api().rule().$method(s, $($arg),*)))
    };
}

/// A dynamics-rule component.
pub(crate) struct WasmDynamics {
    world: DynamicsWorld,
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
        let mut world = DynamicsWorld::instantiate(host, entry, ctx, grants)?;
        let reported_name = each_version!(&mut world, |sb| sb
            .call("info", false, |w, s| w.l2d2_plugin_dynamics_api().call_info(s))?
            .name);
        let name = entry.manifest.name.clone();
        check_identity(&name, &reported_name, &entry.origin())?;
        Ok(Self { world, name, rule: None, objects: 0, buffer: Vec::new() })
    }

    fn handle(&self, call: &str) -> Result<ResourceAny, PluginError> {
        match self.rule {
            Some(h) if !self.world.was_reset() => Ok(h),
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
        if let Some(old) = self.rule.take() {
            self.world.drop_resource(old)?;
        }
        let c = convert::workcell(cell);
        let sp: Vec<wit::ObjectSpec> = specs.iter().map(convert::object_spec).collect();
        let st = convert::object_states(states);
        let r = convert::robot_state(robot);
        let h = each_version!(&mut self.world, |sb|
            v0_1 => sb.call("start", false, |w, s| w.l2d2_plugin_dynamics_api().rule().call_constructor(s, c, &sp, &st, r))?,
            since_v0_2 => {
                let made =
                    sb.call("start", false, |w, s| w.l2d2_plugin_dynamics_api().rule().call_create(s, c, &sp, &st, r))?;
                reported(made, &self.name, "start")?
            }
        );
        self.rule = Some(h);
        self.objects = specs.len();
        Ok(())
    }

    fn set_states(&mut self, states: &[ObjectState]) -> Result<(), PluginError> {
        let h = self.handle("set-states")?;
        self.buffer.clear();
        self.buffer.extend(states.iter().map(convert::object_state));
        let buf = &self.buffer;
        rule_call!(self, "set-states", true, call_set_states(h, buf))
    }

    fn step(&mut self, robot: &RobotState, dt: f64) -> Result<StepOutcome, PluginError> {
        let h = self.handle("step")?;
        let r = convert::robot_state(robot);
        each_version!(&mut self.world, |sb|
            v0_1 => {
                let changed =
                    sb.call("step", true, |w, s| w.l2d2_plugin_dynamics_api().rule().call_step(s, h, r, dt))?;
                Ok(StepOutcome { changed, claimed: 0 })
            },
            since_v0_2 => {
                let o = sb.call("step", true, |w, s| w.l2d2_plugin_dynamics_api().rule().call_step(s, h, r, dt))?;
                let o = reported(o, &self.name, "step")?;
                Ok(StepOutcome { changed: o.changed, claimed: o.claimed })
            }
        )
    }

    fn states(&mut self, out: &mut Vec<ObjectState>) -> Result<(), PluginError> {
        let h = self.handle("states")?;
        let raw = rule_call!(self, "states", true, call_states(h))?;
        *out = convert::from_object_states(&raw, self.objects, "states").map_err(bad(&self.name, "states"))?;
        Ok(())
    }
}

/// A segmenter component of any supported interface version.
type SegmenterWorld =
    AnyVersion<v0_1::segmenter::Segmenter, v0_2::segmenter::Segmenter, bindings::segmenter::Segmenter>;

/// A segmenter component.
pub(crate) struct WasmSegmenter {
    world: SegmenterWorld,
    name: String,
    /// The most pixels an image may have as the segmenter gets it (see
    /// [`SEGMENT_BYTES_PER_PIXEL`]); a larger one is shrunk first.
    max_pixels: u64,
}

/// Sandbox memory a segmenter is taken to need per image pixel: the image itself (4 bytes),
/// its masks and working copies (the built-in color segmenter needed 71 MiB for 2.1 megapixels,
/// about 35 bytes a pixel). An image with more pixels than the instance's memory cap allows at
/// this rate (1.4 megapixels at the default 64 MiB) is shrunk for the segmenter and its
/// detections scaled back, so a 12-megapixel photo is segmented instead of ending out of memory.
pub const SEGMENT_BYTES_PER_PIXEL: u64 = 48;

impl WasmSegmenter {
    pub fn load(
        host: &PluginHost,
        entry: &PluginEntry,
        ctx: Arc<HostContext>,
        grants: &Grants,
    ) -> Result<Self, PluginError> {
        let mut world = SegmenterWorld::instantiate(host, entry, ctx, grants)?;
        let reported_name = each_version!(&mut world, |sb| sb
            .call("info", false, |w, s| w.l2d2_plugin_segmenter_api().call_info(s))?
            .name);
        let name = entry.manifest.name.clone();
        check_identity(&name, &reported_name, &entry.origin())?;
        let max_pixels = host.config().memory_bytes as u64 / SEGMENT_BYTES_PER_PIXEL;
        Ok(Self { world, name, max_pixels })
    }

    /// The component's detections for an image it can hold.
    fn segment_as_given(
        &mut self,
        image: &image::RgbaImage,
        prompts: &[String],
    ) -> Result<Vec<Detection>, PluginError> {
        let img = wit::Image { width: image.width(), height: image.height(), rgba: image.as_raw().clone() };
        let raw = each_version!(&mut self.world, |sb| sb
            .call("segment", false, |w, s| w.l2d2_plugin_segmenter_api().call_segment(s, &img, prompts))?);
        let dets = reported(raw, &self.name, "segment")?;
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

/// The size an image of `width` x `height` is shrunk to so it has at most `max_pixels`
/// (aspect kept), or None when it already fits.
pub(crate) fn shrunk_size(width: u32, height: u32, max_pixels: u64) -> Option<(u32, u32)> {
    let pixels = u64::from(width) * u64::from(height);
    if pixels <= max_pixels {
        return None;
    }
    let f = (max_pixels as f64 / pixels as f64).sqrt();
    let side = |s: u32| ((f64::from(s) * f).floor() as u32).max(1);
    Some((side(width), side(height)))
}

/// A detection on a shrunk image, scaled back to the `width` x `height` original: the mask
/// by nearest neighbour, the centroid and box by the size ratio.
pub(crate) fn scaled_back(d: Detection, width: u32, height: u32) -> Detection {
    let (sx, sy) = (f64::from(width) / f64::from(d.mask.width), f64::from(height) / f64::from(d.mask.height));
    let scale = |p: Pixel| Pixel::new((p.u * sx).min(f64::from(width)), (p.v * sy).min(f64::from(height)));
    Detection {
        mask: d.mask.resized(width, height),
        centroid: scale(d.centroid),
        bbox: (scale(d.bbox.0), scale(d.bbox.1)),
        ..d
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
        let Some((w, h)) = shrunk_size(image.width(), image.height(), self.max_pixels) else {
            return self.segment_as_given(image, prompts);
        };
        let small = image::imageops::resize(image, w, h, image::imageops::FilterType::Triangle);
        let dets = self.segment_as_given(&small, prompts)?;
        Ok(dets.into_iter().map(|d| scaled_back(d, image.width(), image.height())).collect())
    }
}

/// A baseline component of any supported interface version.
type BaselineWorld = AnyVersion<v0_1::baseline::Baseline, v0_2::baseline::Baseline, bindings::baseline::Baseline>;

/// A baseline component.
pub(crate) struct WasmBaseline {
    world: BaselineWorld,
    name: String,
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

/// The baseline-api records are the same in every version but generated once per version:
/// one set of conversions (`From`), instantiated for each, so a call is written once for all
/// versions (the target type is inferred from the version's binding).
macro_rules! baseline_records {
    ($m:ident) => {
        impl From<&TeacherInputs> for $m::TeacherInputs {
            fn from(t: &TeacherInputs) -> Self {
                $m::TeacherInputs {
                    drawing: drawing(&t.drawing),
                    second_drawing: t.second_drawing.as_ref().map(drawing),
                    heights: t
                        .heights
                        .iter()
                        .map(|(i, h)| $m::KeypointHeight { index: *i as u32, height: *h })
                        .collect(),
                    object_pixels: t.object_pixels.iter().map(convert::pixel).collect(),
                }
            }
        }

        impl From<&BaselineExample> for $m::Example {
            fn from(e: &BaselineExample) -> Self {
                $m::Example {
                    inputs: (&e.inputs).into(),
                    trajectory: e.trajectory.iter().map(convert::robot_state).collect(),
                }
            }
        }

        impl From<$m::BaselineInfo> for BaselineInfo {
            fn from(i: $m::BaselineInfo) -> Self {
                let inputs = i
                    .inputs
                    .iter()
                    .map(|x| match x {
                        $m::TeacherInput::Drawing => TeacherInput::Drawing,
                        $m::TeacherInput::SecondViewDrawing => TeacherInput::SecondViewDrawing,
                        $m::TeacherInput::KeypointHeights => TeacherInput::KeypointHeights,
                        $m::TeacherInput::Rotations => TeacherInput::Rotations,
                        $m::TeacherInput::GripperMarks => TeacherInput::GripperMarks,
                    })
                    .collect();
                BaselineInfo {
                    name: i.name,
                    description: i.description,
                    inputs,
                    second_camera: i.second_camera,
                    training_demos: i.training_demos,
                    rollout_required: i.rollout_required,
                }
            }
        }
    };
}

baseline_records!(bapi);
baseline_records!(bapi2);
baseline_records!(bapi1);

impl WasmBaseline {
    pub fn load(
        host: &PluginHost,
        entry: &PluginEntry,
        ctx: Arc<HostContext>,
        grants: &Grants,
    ) -> Result<Self, PluginError> {
        let name = entry.manifest.name.clone();
        let mut world = BaselineWorld::instantiate(host, entry, ctx, grants)?;
        let info: BaselineInfo = each_version!(&mut world, |sb| sb
            .call("info", false, |w, s| w.l2d2_plugin_baseline_api().call_info(s))?
            .into());
        check_identity(&name, &info.name, &entry.origin())?;
        if info.inputs.contains(&TeacherInput::SecondViewDrawing) && info.second_camera.is_none() {
            return Err(PluginError::bad_output(
                &name,
                "info",
                "asks for a second-view drawing but names no second camera",
            ));
        }
        Ok(Self { world, name, info, method: None })
    }
}

impl Baseline for WasmBaseline {
    fn info(&self) -> &BaselineInfo {
        &self.info
    }

    fn fit(&mut self, seed: u64, examples: &[BaselineExample]) -> Result<f64, PluginError> {
        if let Some(old) = self.method.take() {
            self.world.drop_resource(old)?;
        }
        let name = &self.name;
        let h = each_version!(&mut self.world, |sb|
            v0_1 => sb.call("new", false, |w, s| w.l2d2_plugin_baseline_api().method().call_constructor(s, seed))?,
            since_v0_2 => {
                let h = sb.call("new", false, |w, s| w.l2d2_plugin_baseline_api().method().call_create(s, seed))?;
                reported(h, name, "new")?
            }
        );
        self.method = Some(h);
        let report = each_version!(&mut self.world, |sb| {
            let ex: Vec<_> = examples.iter().map(Into::into).collect();
            reported(
                sb.call("fit", false, |w, s| w.l2d2_plugin_baseline_api().method().call_fit(s, h, &ex))?,
                name,
                "fit",
            )?
        });
        Ok(report.final_loss)
    }

    fn reconstruct(&mut self, inputs: &TeacherInputs) -> Result<Vec<RobotState>, PluginError> {
        let h = match self.method {
            Some(h) if !self.world.was_reset() => h,
            _ => {
                return Err(PluginError::invalid(
                    &self.name,
                    "reconstruct",
                    "the method is not fitted: call fit first",
                ));
            }
        };
        let r = each_version!(&mut self.world, |sb| {
            let t = inputs.into();
            sb.call("reconstruct", false, |w, s| w.l2d2_plugin_baseline_api().method().call_reconstruct(s, h, &t))?
        });
        let states = reported(r, &self.name, "reconstruct")?;
        if states.is_empty() {
            return Err(PluginError::bad_output(&self.name, "reconstruct", "the trajectory is empty"));
        }
        states
            .iter()
            .enumerate()
            .map(|(i, s)| convert::from_robot_state(s, &format!("trajectory[{i}]")))
            .collect::<Result<_, _>>()
            .map_err(bad(&self.name, "reconstruct"))
    }
}

#[cfg(test)]
mod shrink_tests {
    use super::*;

    #[test]
    fn only_images_over_the_pixel_budget_are_shrunk_and_detections_come_back_at_full_size() {
        let budget = (64u64 << 20) / SEGMENT_BYTES_PER_PIXEL;
        assert_eq!(shrunk_size(1280, 960, budget), None, "1.2 megapixels fit the default cap");
        assert!(shrunk_size(1920, 1080, budget).is_some(), "full HD is shrunk");
        let (w, h) = shrunk_size(8192, 8192, budget).unwrap();
        assert!(u64::from(w) * u64::from(h) <= budget && w == h && w > 1100, "{w} x {h}");
        let (w, h) = shrunk_size(4000, 3000, budget).unwrap();
        assert!((f64::from(w) / f64::from(h) - 4.0 / 3.0).abs() < 0.01, "aspect kept: {w} x {h}");
        let mut mask = Mask::empty(10, 10);
        mask.data[5 * 10 + 5] = 1;
        let d = Detection {
            prompt_index: 0,
            label: "cube".into(),
            score: 0.9,
            mask,
            centroid: Pixel::new(5.5, 5.5),
            bbox: (Pixel::new(5.0, 5.0), Pixel::new(6.0, 6.0)),
        };
        let big = scaled_back(d, 40, 20);
        assert_eq!((big.mask.width, big.mask.height, big.mask.area()), (40, 20, 8));
        assert_eq!(big.centroid, Pixel::new(22.0, 11.0));
        assert_eq!(big.bbox, (Pixel::new(20.0, 10.0), Pixel::new(24.0, 12.0)));
        assert!(check_detection(big, 40, 20, 1).is_ok());
    }
}
