//! Helpers for task plugins (keyframes, segment scores, questions asked of a rollout) and for
//! baselines (a trajectory from predicted positions and a drawing's gripper marks).

use crate::types::{
    Frame, GripperAction, GripperEvent, Keyframe, ObjectState, Pose, Quat, RobotState, SegmentScore, Vec3, Workcell,
};

/// Robot states through `positions` (one per drawing point, in order) with the TCP pointing
/// down; the gripper is closed from each close mark of `marks` until the next open mark, its
/// fingers `open_width` apart while open.
pub fn trajectory_with_marks(
    positions: impl IntoIterator<Item = Vec3>,
    marks: &[GripperEvent],
    open_width: f64,
) -> Vec<RobotState> {
    let mut closed = false;
    positions
        .into_iter()
        .enumerate()
        .map(|(i, p)| {
            if let Some(g) = marks.iter().rev().find(|g| g.index as usize <= i) {
                closed = g.action == GripperAction::Close;
            }
            RobotState {
                tcp: Pose::new(p, Quat::DOWN),
                gripper_opening: if closed { 0.0 } else { open_width },
                gripper_closed: closed,
            }
        })
        .collect()
}

/// A keyframe moving the TCP to `position` with `orientation`.
pub fn keyframe(position: Vec3, orientation: Quat, gripper: GripperAction, speed: f64, dwell: f64) -> Keyframe {
    Keyframe { tcp: Pose::new(position, orientation), gripper, speed, dwell }
}

/// A segment score; `done` true scores 1, false 0.
pub fn segment(name: &str, weight: f64, done: bool) -> SegmentScore {
    SegmentScore { name: name.into(), weight, score: if done { 1.0 } else { 0.0 } }
}

/// Whether `pred` holds in any frame of the rollout.
pub fn ever(rollout: &[Frame], pred: impl Fn(&Frame) -> bool) -> bool {
    rollout.iter().any(pred)
}

/// The first frame index at which `pred` holds.
pub fn first(rollout: &[Frame], pred: impl Fn(&Frame) -> bool) -> Option<usize> {
    rollout.iter().position(pred)
}

/// The last frame's state of object `i`.
pub fn final_state(rollout: &[Frame], i: usize) -> Option<&ObjectState> {
    rollout.last().and_then(|f| f.objects.get(i))
}

/// Uniform sampling bounds for object centres on the table inside W, `inset` metres from
/// W's edges.
pub fn table_area(cell: &Workcell, inset: f64) -> (Vec3, Vec3) {
    (
        Vec3::new(cell.workspace_min.x + inset, cell.workspace_min.y + inset, cell.table_top_z),
        Vec3::new(cell.workspace_max.x - inset, cell.workspace_max.y - inset, cell.table_top_z),
    )
}

/// The centre of W's footprint on the table: the "centre region" the push tasks aim for.
pub fn table_centre(cell: &Workcell) -> Vec3 {
    Vec3::new(
        0.5 * (cell.workspace_min.x + cell.workspace_max.x),
        0.5 * (cell.workspace_min.y + cell.workspace_max.y),
        cell.table_top_z,
    )
}

/// Keyframes that push an object of footprint `radius` from `from` to `to` along the table
/// with closed fingers: above the far side, down, push, up.
pub fn push_keyframes(cell: &Workcell, from: Vec3, to: Vec3, radius: f64) -> Vec<Keyframe> {
    let d = Vec3::new(to.x - from.x, to.y - from.y, 0.0).normalized();
    let low = cell.table_top_z + 0.025;
    let behind = from - d * (radius + 0.045);
    let end = to - d * (radius + 0.012);
    vec![
        keyframe(Vec3::new(behind.x, behind.y, low + 0.12), Quat::DOWN, GripperAction::Close, 0.3, 0.4),
        keyframe(Vec3::new(behind.x, behind.y, low), Quat::DOWN, GripperAction::Close, 0.15, 0.0),
        keyframe(Vec3::new(end.x, end.y, low), Quat::DOWN, GripperAction::Close, 0.12, 0.2),
        keyframe(Vec3::new(end.x, end.y, low + 0.15), Quat::DOWN, GripperAction::Close, 0.2, 0.2),
    ]
}

/// Keyframes that pick an object whose grasp point is `at`: above it with the gripper open,
/// down, close, and lift to height `lift_z`.
pub fn pick_keyframes(at: Vec3, lift_z: f64) -> Vec<Keyframe> {
    vec![
        keyframe(Vec3::new(at.x, at.y, at.z + 0.12), Quat::DOWN, GripperAction::Open, 0.3, 0.2),
        keyframe(Vec3::new(at.x, at.y, at.z + 0.002), Quat::DOWN, GripperAction::Close, 0.15, 0.6),
        keyframe(Vec3::new(at.x, at.y, lift_z), Quat::DOWN, GripperAction::Close, 0.2, 0.2),
    ]
}
