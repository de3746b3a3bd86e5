//! The teaching methods the paper compares (Section 5): L2D2 (drawings grounded by a few
//! physical demonstrations, Algorithms 1 and 2 with Eq. 10-11), its ablations L2D2-D (drawings
//! only) and Teleop-min (only L2D2's few physical demonstrations), and Teleop (all physical).
//! Every method trains the same policy architecture with the same number of gradient steps.

use std::sync::Arc;

use nalgebra::Point3;
use serde::{Deserialize, Serialize};

use crate::aggregate::{Aggregator, Lifting};
use crate::anchor::{StageProfile, TcpSample};
use crate::error::EngineError;
use crate::teacher::{PhysicalDemo, TimeModel, demonstration_from_recording};
use l2d2_core::camera::{Camera, Pixel};
use l2d2_core::demo::{Demonstration, ImageSize, Rows};
use l2d2_core::scene::Scene;
use l2d2_core::sketch::{Drawing, Smoothing};
use l2d2_core::world::{ObjectSpec, ObjectState};
use l2d2_learn::mapping::{MappingNet, PixelPairs};
use l2d2_learn::policy::{Policy, PolicyConfig};
use l2d2_learn::stage::{StageCorrection, StageCorrectionConfig};
use l2d2_plugin::Plugins;
use l2d2_workcell::perception::{ObjectPositions, Perception, PerceptionMode};
use l2d2_workcell::render::Renderer;

/// A teaching method.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, PartialOrd, Ord)]
pub enum Method {
    /// Drawings + a few physical demonstrations, grounded (the paper's method).
    #[serde(rename = "L2D2")]
    L2d2,
    /// Drawings only.
    #[serde(rename = "L2D2-D")]
    L2d2Drawings,
    /// Physical demonstrations only, as many as L2D2 has drawings and physical together.
    #[serde(rename = "Teleop")]
    Teleop,
    /// Only L2D2's few physical demonstrations.
    #[serde(rename = "Teleop-min")]
    TeleopMin,
    /// Beyond the paper: L2D2 with stage-aware grounding (see [`l2d2_learn::stage`]): the
    /// drawings' points corrected by what the few physical demonstrations show of each stage.
    #[serde(rename = "L2D2-S")]
    L2d2Staged,
    /// Beyond the paper: L2D2 with anchored lifting (see [`crate::anchor`]): each drawn point
    /// where its pixel's ray meets the height the few physical demonstrations show for its
    /// stage, objects on the table where their rays meet it; one policy on the drawings and
    /// the physical demonstrations together, fewer than [`crate::shift::SCENES_WANTED`] topped
    /// up with copies in shifted scenes where the outcome moves with the objects.
    #[serde(rename = "L2D2-A")]
    L2d2Anchored,
}

impl Method {
    /// The paper's four, in report order.
    pub const PAPER: [Method; 4] = [Method::L2d2, Method::Teleop, Method::L2d2Drawings, Method::TeleopMin];

    /// Every built-in method.
    pub const ALL: [Method; 6] = [
        Method::L2d2,
        Method::Teleop,
        Method::L2d2Drawings,
        Method::TeleopMin,
        Method::L2d2Staged,
        Method::L2d2Anchored,
    ];

    /// What the product trains unless told otherwise (`l2d2 train`, the web app's Train
    /// button): L2D2-A, ahead of the paper's L2D2 in every measurement so far (docs/reproducing.md, "Beyond
    /// the paper: anchored drawings").
    pub const DEFAULT: Method = Method::L2d2Anchored;

    /// Every built-in method, the default first (the order a person picks from).
    pub fn product_order() -> impl Iterator<Item = Method> {
        std::iter::once(Self::DEFAULT).chain(Self::ALL.into_iter().filter(|m| *m != Self::DEFAULT))
    }

    /// The paper's name.
    pub fn label(&self) -> &'static str {
        match self {
            Method::L2d2 => "L2D2",
            Method::L2d2Drawings => "L2D2-D",
            Method::Teleop => "Teleop",
            Method::TeleopMin => "Teleop-min",
            Method::L2d2Staged => "L2D2-S",
            Method::L2d2Anchored => "L2D2-A",
        }
    }

    /// Looks a method up by its paper name, ignoring case (`l2d2`, `L2D2-D`, `teleop-min`).
    pub fn from_name(name: &str) -> Option<Method> {
        Self::ALL.into_iter().find(|m| m.label().eq_ignore_ascii_case(name.trim()))
    }

    /// Whether the method learns from drawings.
    pub fn uses_drawings(&self) -> bool {
        matches!(self, Method::L2d2 | Method::L2d2Drawings | Method::L2d2Staged | Method::L2d2Anchored)
    }
}

/// How many times L2D2-A counts each physical demonstration beside the anchored drawings.
pub const PHYSICAL_WEIGHT: usize = 2;

/// The paper's sketch baselines, when installed as plugins: (plugin name, paper name).
pub const PAPER_BASELINES: [(&str, &str); 2] = [("rt-traj", "RT-Traj"), ("s2s", "S2S")];

/// A method an experiment runs: built in, or a baseline plugin by its name. Written as the
/// paper's name (`L2D2`, `RT-Traj`) or, for a lab's own plugin, the plugin's name.
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum MethodId {
    /// One of the engine's methods.
    Builtin(Method),
    /// A `baseline` plugin, by its (lowercase) plugin name.
    Baseline(String),
}

impl MethodId {
    /// Reads a name as the command line gives it: a built-in method (any case), a paper
    /// baseline's name (`RT-Traj` is plugin `rt-traj`), or any other baseline plugin's name.
    pub fn parse(name: &str) -> Self {
        let name = name.trim();
        match Method::from_name(name) {
            Some(m) => Self::Builtin(m),
            None => Self::Baseline(name.to_ascii_lowercase()),
        }
    }

    /// The name reports use: the paper's where it has one, else the plugin's.
    pub fn label(&self) -> &str {
        match self {
            Self::Builtin(m) => m.label(),
            Self::Baseline(n) => PAPER_BASELINES.iter().find(|(p, _)| p == n).map_or(n.as_str(), |(_, l)| l),
        }
    }

    /// Whether this is built-in method `m`.
    pub fn is(&self, m: Method) -> bool {
        *self == Self::Builtin(m)
    }

    /// Whether the method learns from L2D2's drawings.
    pub fn uses_drawings(&self) -> bool {
        matches!(self, Self::Builtin(m) if m.uses_drawings())
    }
}

impl From<Method> for MethodId {
    fn from(m: Method) -> Self {
        Self::Builtin(m)
    }
}

impl Serialize for MethodId {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Self::Builtin(m) => s.serialize_str(m.label()),
            Self::Baseline(n) => s.serialize_str(n),
        }
    }
}

impl<'de> Deserialize<'de> for MethodId {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let name = String::deserialize(d)?;
        Ok(Self::parse(&name))
    }
}

/// One drawing with what perception found in its image.
#[derive(Debug, Clone, PartialEq)]
pub struct DrawnScene {
    /// The teacher's drawing.
    pub drawing: Drawing,
    /// The tracked objects' centroids in the image (from the segmenter).
    pub object_pixels: Vec<Pixel>,
    /// Objects not tracked (a spoon in the gripper) and their states.
    pub untracked: Vec<(usize, ObjectState)>,
    /// Every object's state in the scene the image shows (where a baseline's reconstruction
    /// is rolled out).
    pub scene: Vec<ObjectState>,
    /// What the drawer meant, kept only to measure how much of it survives reconstruction;
    /// no learner ever sees it.
    pub intent: Intent,
}

/// What a drawer intended, for diagnostics only.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Intent {
    /// TCP positions where the plan opens or closes the gripper, in order.
    pub gripper_points: Vec<Point3<f64>>,
    /// How far the first tracked object travels when the plan is executed, m.
    pub object_travel_m: f64,
    /// The stroke point each plan keyframe was drawn at, with the height above the table the
    /// drawer meant there (m): what a person types as RT-Traj's key-point heights.
    pub keypoints: Vec<(usize, f64)>,
}

/// How much of the drawers' intent survives reconstruction with one mapping.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ReconstructionDiagnostics {
    /// Mean distance between the reconstructed TCP at the gripper buttons and where the plan
    /// opens or closes, mm.
    pub gripper_point_error_mm: f64,
    /// The height part of that error (mean absolute), mm.
    pub gripper_point_height_error_mm: f64,
    /// Mean travel of the first tracked object in the reconstructed demonstrations (moved by
    /// the dynamics rules), m.
    pub object_travel_reconstructed_m: f64,
    /// Mean travel of the same object when the plans are executed, m.
    pub object_travel_intended_m: f64,
}

/// Compares reconstructed drawings with what the drawers intended.
pub fn diagnose(drawings: &[DrawnScene], demos: &[Demonstration]) -> ReconstructionDiagnostics {
    let (mut err, mut dz, mut n) = (0.0, 0.0, 0usize);
    let (mut rec, mut int) = (0.0, 0.0);
    for (d, demo) in drawings.iter().zip(demos) {
        let events: Vec<usize> =
            (1..demo.states.len()).filter(|&i| demo.states[i].closed != demo.states[i - 1].closed).collect();
        for (k, p) in events.iter().zip(&d.intent.gripper_points) {
            let e = demo.states[*k].tcp - p;
            err += e.norm();
            dz += e.z.abs();
            n += 1;
        }
        if let (Some(a), Some(b)) = (demo.states.first(), demo.states.last())
            && let (Some(oa), Some(ob)) = (a.rule_objects.first(), b.rule_objects.first())
        {
            rec += (ob - oa).norm();
        }
        int += d.intent.object_travel_m;
    }
    let m = drawings.len().max(1) as f64;
    ReconstructionDiagnostics {
        gripper_point_error_mm: if n > 0 { err / n as f64 * 1e3 } else { f64::NAN },
        gripper_point_height_error_mm: if n > 0 { dz / n as f64 * 1e3 } else { f64::NAN },
        object_travel_reconstructed_m: rec / m,
        object_travel_intended_m: int / m,
    }
}

/// Passing reconstructions needed before the failing ones are left out. Below it each drawing's
/// approach is worth more than its ending costs: with 10 push drawings and 2 physical
/// demonstrations (3 folders, 3 to 7 passing) leaving them out scored 0.45 against 0.53; with
/// 50 and 10 (about 31 passing) 0.88 against 0.82 (docs/reproducing.md).
pub const MIN_PASSING: usize = 20;

/// The drawings whose reconstruction fails the task's success test (L2D2-A).
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct FailingDrawings {
    /// The ids of the images they were drawn on, in the data's order.
    pub images: Vec<String>,
    /// Whether training left them out ([`MIN_PASSING`] others passed) or kept them.
    pub left_out: bool,
}

impl FailingDrawings {
    /// No drawing failed.
    pub fn is_empty(&self) -> bool {
        self.images.is_empty()
    }
}

/// The reconstructions to teach and the drawings that fail the task's test. A drawn path that,
/// under the dynamics rules, leaves the task undone (a push that slides off the bowl) teaches
/// the policy to ignore where the objects went; such drawings are left out when at least
/// [`MIN_PASSING`] others pass. Unscored reconstructions all pass.
fn passing(scored: &[(Demonstration, Option<f64>)], drawings: &[DrawnScene]) -> (Vec<Demonstration>, FailingDrawings) {
    let pass = |s: &Option<f64>| s.is_none_or(|s| s >= 1.0 - 1e-9);
    let images: Vec<String> =
        scored.iter().zip(drawings).filter(|((_, s), _)| !pass(s)).map(|(_, d)| d.drawing.image.id.clone()).collect();
    let left_out = !images.is_empty() && scored.len() - images.len() >= MIN_PASSING;
    let taught = scored.iter().filter(|(_, s)| !left_out || pass(s)).map(|(d, _)| d.clone()).collect();
    (taught, FailingDrawings { images, left_out })
}

/// Mixed into the perception seed of drawn reconstructions (physical demonstrations use the
/// plain seed), so their perception noise is their own.
const DRAWN_PERCEPTION: u64 = 0xd7a3_5e11;

/// What the teachers produced for one task.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TeachingData {
    /// Drawings (L2D2, L2D2-D).
    pub drawings: Vec<DrawnScene>,
    /// Physical demonstrations; the first `few` are L2D2's (and Teleop-min's), all of them are
    /// Teleop's.
    pub physical: Vec<PhysicalDemo>,
    /// How many physical demonstrations L2D2 gets.
    pub few: usize,
    /// The sketch baselines' drawings (the same person drawing the same scenes as L2D2's,
    /// as many as Teleop gets physical demonstrations).
    pub sketches: Vec<DrawnScene>,
    /// Who drew each sketch (a user study's participants); empty: the experiment's one teacher.
    pub sketch_people: Vec<crate::teacher::Person>,
}

/// Everything the methods share for one task and training seed.
pub struct Context<'a> {
    /// The workcell.
    pub scene: &'a Scene,
    /// Plugins (the task's rules, the segmenter).
    pub plugins: &'a Plugins,
    /// The context every plugin instance sees (the command's one, from its workbench).
    pub host: &'a Arc<l2d2_plugin::HostContext>,
    /// The task's name (its plugin scores reconstructions, L2D2-A).
    pub task: &'a str,
    /// The task's rules, by name.
    pub rules: &'a [String],
    /// The drawing camera.
    pub camera: Camera,
    /// The task's objects.
    pub specs: &'a [ObjectSpec],
    /// Tracked objects.
    pub tracked: &'a [usize],
    /// What each object holds as the task's scenes begin (see [`crate::training::TaskParts`]).
    pub fills: &'a [f64],
    /// The task-agnostic f_phi.
    pub mapping: &'a MappingNet,
    /// Policy settings.
    pub policy: &'a PolicyConfig,
    /// Points per drawing.
    pub points: usize,
    /// Seconds between the states kept of a physical demonstration (the rollout's step).
    pub step_s: f64,
    /// Stroke smoothing.
    pub smoothing: Smoothing,
    /// How physical demonstrations' objects are perceived.
    pub perception: PerceptionMode,
    /// The segmenter plugin's name (image perception).
    pub segmenter: &'a str,
    /// Teaching-time model.
    pub time: &'a TimeModel,
    /// Seed for everything random in training.
    pub seed: u64,
}

/// A trained method.
#[derive(Debug, Clone)]
pub struct Trained {
    /// The policy.
    pub policy: Policy,
    /// The mapping its object features use at test time.
    pub mapping: MappingNet,
    /// Modelled teaching time, s.
    pub teaching_time_s: f64,
    /// Demonstrations it learned from (drawings, physical).
    pub demonstrations: (usize, usize),
    /// For the drawing methods: how much of the drawers' intent survived reconstruction.
    pub diagnostics: Option<ReconstructionDiagnostics>,
    /// How its rollouts' perception places the objects it sees (as its training data did).
    pub objects: ObjectPositions,
    /// L2D2-A: the drawings whose reconstruction fails the task's success test under its
    /// dynamics rules (see [`Context::aggregate_scored`]), and whether they were left out.
    pub failing: FailingDrawings,
}

impl Context<'_> {
    /// The drawing camera's image size.
    pub fn image(&self) -> ImageSize {
        ImageSize { width: f64::from(self.camera.intrinsics.width), height: f64::from(self.camera.intrinsics.height) }
    }

    /// Algorithm 2's aggregation of every drawing with mapping `m`.
    pub fn aggregate(&self, drawings: &[DrawnScene], m: &MappingNet) -> Result<Vec<Demonstration>, EngineError> {
        self.aggregate_with(drawings, m, Lifting::Mapping)
    }

    /// Aggregation with mapping `m` (for the objects' features) and `lifting` for the stroke.
    pub fn aggregate_with(
        &self,
        drawings: &[DrawnScene],
        m: &MappingNet,
        lifting: Lifting<'_>,
    ) -> Result<Vec<Demonstration>, EngineError> {
        Ok(self.aggregate_scored(drawings, m, lifting, false)?.into_iter().map(|(d, _)| d).collect())
    }

    /// As [`Context::aggregate_with`]; with `score`, each reconstruction also gets the task's
    /// own success (0 to 1) on the frames its aggregation simulated with the dynamics rules.
    /// L2D2-A's objects are perceived in every state as its physical demonstrations' are (the
    /// state rendered and segmented, in image perception).
    /// Only the reconstruction is scored: the engine's model of what the drawn path does to
    /// the objects it placed from the image, nothing the drawer did not draw.
    pub fn aggregate_scored(
        &self,
        drawings: &[DrawnScene],
        m: &MappingNet,
        lifting: Lifting<'_>,
        score: bool,
    ) -> Result<Vec<(Demonstration, Option<f64>)>, EngineError> {
        let mut task = if score { Some(self.plugins.task(self.task, self.host.clone())?) } else { None };
        let ctx = self.host.clone();
        let mut rules = l2d2_workcell::sim::RuleChain::new(
            self.rules.iter().map(|r| self.plugins.dynamics(r, ctx.clone())).collect::<Result<Vec<_>, _>>()?,
        );
        let cell = self.scene.workcell();
        // L2D2-A's reconstructions are perceived as its physical demonstrations and its
        // rollouts are: each simulated state rendered (the arm at the lifted TCP by inverse
        // kinematics) and segmented, so a cube that the gripper and the held cube hide as they
        // come down onto it moves in the policy's input as it will when the policy runs.
        let anchored = matches!(lifting, Lifting::Anchored { .. });
        let mut segmenter = match (anchored, self.perception) {
            (true, PerceptionMode::Image { .. }) => Some(self.plugins.segmenter(self.segmenter, ctx.clone())?),
            _ => None,
        };
        let renderer = segmenter.is_some().then(|| Renderer::new(self.scene, self.camera));
        let positions = ObjectPositions::on_table(cell.table_top_z, self.specs, self.tracked);
        let mut agg = Aggregator {
            mapping: m,
            camera: &self.camera,
            cell: &cell,
            specs: self.specs,
            tracked: self.tracked,
            fills: self.fills,
            rules: &mut rules,
            points: self.points,
            smoothing: self.smoothing,
            lifting,
        };
        drawings
            .iter()
            .enumerate()
            .map(|(i, d)| {
                let within = |e: EngineError| e.within(format!("drawing '{}'", d.drawing.image.id));
                let (mut demo, frames) = agg
                    .aggregate_recorded(&d.drawing, &d.object_pixels, &d.untracked)
                    .map_err(|e| match e {
                        crate::aggregate::AggregateError::Rule(p) => EngineError::Plugin(p),
                        other => EngineError::Aggregation(other.to_string()),
                    })
                    .map_err(within)?;
                if anchored {
                    let mut p = self.perceiver(
                        renderer.as_ref(),
                        segmenter.as_deref_mut().map(|s| s as &mut dyn l2d2_plugin::Segmenter),
                        &positions,
                        self.seed ^ DRAWN_PERCEPTION ^ (i as u64).wrapping_mul(7919),
                    );
                    let mut q = self.scene.home.clone();
                    for (state, frame) in demo.states.iter_mut().zip(&frames) {
                        // An unreachable state keeps the arm where it last was.
                        if let Ok(next) = self.scene.robot.ik_tcp(&frame.robot.tcp, &q) {
                            q = next;
                        }
                        p.observe(&q, frame.robot.gripper_opening, self.specs, &frame.objects)
                            .map_err(|e| within(EngineError::Plugin(e)))?;
                        state.objects = p.features(m);
                    }
                }
                let success = match task.as_mut() {
                    Some(t) => Some(l2d2_core::world::success(
                        &t.score(&cell, &frames).map_err(|e| within(EngineError::Plugin(e)))?,
                    )),
                    None => None,
                };
                Ok((demo, success))
            })
            .collect()
    }

    /// Perception of one demonstration's states as this context's rollouts perceive theirs
    /// (`renderer` and `segmenter` for image perception), objects placed by `positions`, its
    /// noise seeded by `seed`.
    fn perceiver<'s>(
        &self,
        renderer: Option<&Renderer>,
        segmenter: Option<&'s mut dyn l2d2_plugin::Segmenter>,
        positions: &ObjectPositions,
        seed: u64,
    ) -> Perception<'s> {
        let renderer = renderer.map(|r| r.with_camera(self.camera));
        Perception::new(self.perception, self.camera, renderer, segmenter, self.specs, self.tracked.to_vec(), seed)
            .with_positions(positions.clone())
    }

    /// Physical demonstrations as policy data, their objects perceived through `m` and placed
    /// by `positions`.
    pub fn physical(
        &self,
        demos: &[PhysicalDemo],
        m: &MappingNet,
        positions: &ObjectPositions,
    ) -> Result<Vec<Demonstration>, EngineError> {
        let ctx = self.host.clone();
        let mut segmenter = match self.perception {
            PerceptionMode::Image { .. } => Some(self.plugins.segmenter(self.segmenter, ctx)?),
            PerceptionMode::Projected { .. } => None,
        };
        let renderer =
            matches!(self.perception, PerceptionMode::Image { .. }).then(|| Renderer::new(self.scene, self.camera));
        demos
            .iter()
            .enumerate()
            .map(|(i, d)| {
                let mut p = self.perceiver(
                    renderer.as_ref(),
                    segmenter.as_deref_mut().map(|s| s as &mut dyn l2d2_plugin::Segmenter),
                    positions,
                    self.seed ^ (i as u64 * 7919),
                );
                demonstration_from_recording(d, self.step_s, self.specs, &mut p, m).map_err(|e| {
                    EngineError::Plugin(e).within(format!("physical demonstration {} of {}", i + 1, demos.len()))
                })
            })
            .collect()
    }

    /// f_phi fine-tuned on the TCP positions of physical demonstrations (Eq. 10): each
    /// recorded TCP position paired with where it appears in the image.
    pub fn grounded_mapping(&self, demos: &[PhysicalDemo]) -> Result<MappingNet, l2d2_learn::LearnError> {
        let mut pairs = PixelPairs::default();
        for d in demos {
            for f in d.frames.iter().step_by(5) {
                let p = f.tcp.translation.vector.into();
                if let Some(px) = self.camera.project(&p).pixel()
                    && self.camera.in_image(&px)
                {
                    pairs.pixels.push(px);
                    pairs.positions.push(p);
                }
            }
        }
        self.mapping.fine_tune(&pairs, self.seed)
    }

    /// Trains `method` on `data`.
    pub fn train(&self, method: Method, data: &TeachingData) -> Result<Trained, EngineError> {
        let err = |m: l2d2_learn::LearnError| EngineError::learning(format!("the {} policy", method.label()), m);
        let image = self.image();
        let few = &data.physical[..data.few.min(data.physical.len())];
        let drawing_time: f64 = data.drawings.iter().map(|d| self.time.drawing_s(&d.drawing)).sum();
        let physical_time = |demos: &[PhysicalDemo]| -> f64 {
            demos.iter().map(|d| self.time.physical_s(d.attempts, d.robot_time_s)).sum()
        };
        let cfg = self.policy;
        let seed = self.seed ^ (method as u64 + 1).wrapping_mul(0x9e37);
        match method {
            Method::L2d2Drawings => {
                let demos = self.aggregate(&data.drawings, self.mapping)?;
                let (policy, _) =
                    Policy::train(&Rows::of(&demos, image, &cfg.rows(seed)), cfg, seed, |_| {}).map_err(err)?;
                Ok(Trained {
                    policy,
                    mapping: self.mapping.clone(),
                    teaching_time_s: drawing_time,
                    demonstrations: (demos.len(), 0),
                    diagnostics: Some(diagnose(&data.drawings, &demos)),
                    objects: ObjectPositions::Mapping,
                    failing: FailingDrawings::default(),
                })
            }
            Method::Teleop | Method::TeleopMin => {
                let demos_src = if method == Method::Teleop { &data.physical[..] } else { few };
                let demos = self.physical(demos_src, self.mapping, &ObjectPositions::Mapping)?;
                let (policy, _) =
                    Policy::train(&Rows::of(&demos, image, &cfg.rows(seed)), cfg, seed, |_| {}).map_err(err)?;
                Ok(Trained {
                    policy,
                    mapping: self.mapping.clone(),
                    teaching_time_s: physical_time(demos_src),
                    demonstrations: (0, demos.len()),
                    diagnostics: None,
                    objects: ObjectPositions::Mapping,
                    failing: FailingDrawings::default(),
                })
            }
            Method::L2d2 | Method::L2d2Staged | Method::L2d2Anchored => {
                // Ground f_phi in the physical data, re-aggregate the drawings with it, then
                // train theta' on the drawings and fine-tune theta'' on the physical data.
                let grounded = self.grounded_mapping(few).map_err(err)?;
                let (correction, profile) = match method {
                    Method::L2d2Staged => {
                        let recordings: Vec<Vec<(Point3<f64>, bool)>> = few
                            .iter()
                            .map(|d| d.frames.iter().map(|f| (f.tcp.translation.vector.into(), f.closed)).collect())
                            .collect();
                        let cfg = StageCorrectionConfig::default();
                        (
                            Some(StageCorrection::fit(&recordings, &self.camera, &grounded, &cfg, seed).map_err(err)?),
                            None,
                        )
                    }
                    Method::L2d2Anchored => {
                        let recordings: Vec<Vec<TcpSample>> = few
                            .iter()
                            .map(|d| {
                                d.frames
                                    .iter()
                                    .map(|f| TcpSample {
                                        time_s: f.time,
                                        position: f.tcp.translation.vector.into(),
                                        closed: f.closed,
                                    })
                                    .collect()
                            })
                            .collect();
                        let profile = StageProfile::fit(&recordings, &self.camera)
                            .map_err(|e| EngineError::Aggregation(format!("{}: {e}", method.label())))?;
                        (None, Some(profile))
                    }
                    _ => (None, None),
                };
                let lifting = match (&correction, &profile) {
                    (Some(c), _) => Lifting::Corrected(c),
                    (_, Some(profile)) => Lifting::Anchored { profile, step_s: self.step_s },
                    _ => Lifting::Mapping,
                };
                let scored =
                    self.aggregate_scored(&data.drawings, &grounded, lifting, method == Method::L2d2Anchored)?;
                let drawn: Vec<Demonstration> = scored.iter().map(|(d, _)| d.clone()).collect();
                let (taught, failing) = passing(&scored, &data.drawings);
                let objects = if method == Method::L2d2Anchored {
                    ObjectPositions::on_table(self.scene.workcell().table_top_z, self.specs, self.tracked)
                } else {
                    ObjectPositions::Mapping
                };
                let physical = self.physical(few, &grounded, &objects)?;
                // The paper's code spent about 40% of its updates fine-tuning on the physical
                // data (500 epochs at minibatch 128 after 1000 epochs at N/10), same rate.
                // Both stages' rows set the standardisation: the physical data hold what the
                // drawings keep constant (perception noise on a fixed object's pixel).
                let policy = if method == Method::L2d2Anchored {
                    // Anchored drawings are demonstrations in their own right: one policy on
                    // all of them and the physical ones together, the physical ones counted
                    // PHYSICAL_WEIGHT times (they alone show the pause while the fingers close).
                    // Fine-tuning on the few physical ones last, as L2D2 does, forgets the
                    // drawings' scenes.
                    l2d2_core::log::write(
                        l2d2_core::log::Level::Debug,
                        "l2d2-a",
                        &format!(
                            "{} of {} reconstructions pass the task's test; {} taught",
                            drawn.len() - failing.images.len(),
                            drawn.len(),
                            taught.len()
                        ),
                    );
                    let mut all = taught;
                    for _ in 0..PHYSICAL_WEIGHT {
                        all.extend(physical.iter().cloned());
                    }
                    // A handful of demonstrations shows too few scenes to generalise from: topped
                    // up with copies in shifted scenes where the outcome moves with the objects.
                    let copies = crate::shift::shifted_copies(&all, &self.camera, &grounded, &objects, seed);
                    l2d2_core::log::write(
                        l2d2_core::log::Level::Debug,
                        "l2d2-a",
                        &format!("{} demonstrations, {} shifted copies", all.len(), copies.len()),
                    );
                    all.extend(copies);
                    Policy::train(&Rows::of(&all, image, &cfg.rows(seed)), cfg, seed, |_| {}).map_err(err)?.0
                } else {
                    let stage1_steps = cfg.steps * 3 / 5;
                    let drawn_rows = Rows::of(&drawn, image, &cfg.rows(seed));
                    let physical_rows = Rows::of(&physical, image, &cfg.rows(seed ^ 1));
                    let (theta1, _) = Policy::untrained(&[&drawn_rows, &physical_rows], cfg, seed)
                        .and_then(|p| p.fine_tune(&drawn_rows, stage1_steps, cfg.learning_rate, seed, |_| {}))
                        .map_err(err)?;
                    theta1
                        .fine_tune(&physical_rows, cfg.steps - stage1_steps, cfg.learning_rate, seed, |_| {})
                        .map_err(err)?
                        .0
                };
                Ok(Trained {
                    policy,
                    mapping: grounded,
                    teaching_time_s: drawing_time + physical_time(few),
                    demonstrations: (drawn.len(), physical.len()),
                    failing,
                    diagnostics: Some(diagnose(&data.drawings, &drawn)),
                    objects,
                })
            }
        }
    }
}

#[cfg(test)]
mod tests;
