//! Simulated teachers standing in for people: the drawer (draws on images), the tele-operator
//! (drives the robot), the height typist (RT-Traj's key-point heights) and a model of how
//! long each takes. They must not cheat: a drawing carries only what a person puts on an
//! image, and a typed height is a person's guess from the image, with a person's error.

pub mod drawer;
pub mod heights;
pub mod teleop;
pub mod time;

pub use drawer::{DrawerProfile, draw, draw_with_keypoints};
pub use heights::{HeightProfile, type_heights};
pub use teleop::{OperatorProfile, PhysicalDemo, Recorded, settle_and_score, settle_and_score_segments, teleoperate};
pub use time::TimeModel;

/// One person's hand and eye for sketch methods: how they draw and how they judge heights.
#[derive(Debug, Clone, PartialEq)]
pub struct Person {
    /// How they draw.
    pub drawer: DrawerProfile,
    /// How well they judge heights from an image.
    pub heights: HeightProfile,
    /// Their constant height error, m (drawn once per person).
    pub height_bias: f64,
}

use l2d2_core::demo::{DemoState, Demonstration, Source};
use l2d2_core::spatial::slider_angles;
use l2d2_core::world::ObjectSpec;
use l2d2_learn::mapping::MappingNet;
use l2d2_plugin::PluginError;
use l2d2_workcell::perception::Perception;

/// Turns a recorded physical demonstration into states every `step_s` seconds of the
/// recording (the frames where the gripper command changes are always kept), the objects as
/// `perception` reports them at each. Time-based, as the paper's demonstrations were recorded:
/// the states keep how the operator slowed down near targets and paused while the gripper
/// closed.
pub fn demonstration_from_recording(
    demo: &PhysicalDemo,
    step_s: f64,
    specs: &[ObjectSpec],
    perception: &mut Perception<'_>,
    mapping: &MappingNet,
) -> Result<Demonstration, PluginError> {
    let f = &demo.frames;
    let mut picks: Vec<usize> = Vec::new();
    let mut next = 0.0;
    for (i, r) in f.iter().enumerate() {
        let changed = i > 0 && r.closed != f[i - 1].closed;
        if r.time + 1e-9 >= next || changed || i + 1 == f.len() {
            picks.push(i);
            if r.time + 1e-9 >= next {
                next += step_s;
            }
        }
    }
    // Standing still (e.g. while the gripper closes) adds states that all say "do nothing" and
    // teach a policy to stall: keep one state per pause.
    let mut kept: Vec<usize> = Vec::with_capacity(picks.len());
    for i in picks {
        if let Some(&last) = kept.last() {
            let (a, b): (&Recorded, &Recorded) = (&f[last], &f[i]);
            let still = (b.tcp.translation.vector - a.tcp.translation.vector).norm() < 1e-3
                && b.tcp.rotation.angle_to(&a.tcp.rotation) < 0.5f64.to_radians()
                && a.closed == b.closed;
            if still && i + 1 != f.len() {
                continue;
            }
        }
        kept.push(i);
    }
    let mut states = Vec::with_capacity(kept.len());
    for i in kept {
        let r = &f[i];
        perception.observe(&r.q, r.gripper_opening, specs, &r.objects)?;
        let objects = perception.features(mapping);
        let rule_objects = perception.tracked().iter().map(|&j| r.objects[j].position()).collect();
        states.push(DemoState {
            tcp: r.tcp.translation.vector.into(),
            rotation: slider_angles(&r.tcp.rotation),
            closed: r.closed,
            objects,
            rule_objects,
        });
    }
    Ok(Demonstration { states, source: Source::Physical })
}
