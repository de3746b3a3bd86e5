//! `scoop` (paper Section 5.2): the robot starts with a spoon in its gripper; reach into the
//! blue bowl and scoop its contents by rotating the spoon. Success: reach 50%, scoop 50%.

use l2d2_sdk::prelude::*;

const RADIUS: f64 = 0.085;
const HEIGHT: f64 = 0.07;
const WALL: f64 = 0.006;
/// Distance from the TCP to the scoop's centre along the tool axis.
const SPOON_REACH: f64 = 0.15;
/// The spoon must end holding at least this much.
const SCOOPED: f64 = 0.5;

#[derive(Default)]
struct Scoop;

fn bowl_shape() -> Shape {
    Shape::Bowl(BowlShape { radius: RADIUS, height: HEIGHT, wall: WALL })
}

/// The spoon hangs below the TCP along the tool axis, handle up, scoop opening along tool x.
fn grasp() -> Pose {
    Pose::new(Vec3::new(0.0, 0.0, SPOON_REACH), Quat::from_axis_angle(Vec3::X, std::f64::consts::PI))
}

/// The gripper pointing down, tilted by `angle` so the scoop's opening turns up.
fn tilted(angle: f64) -> Quat {
    Quat::from_axis_angle(Vec3::Y, -angle) * Quat::DOWN
}

/// The TCP position that puts the scoop's centre at `spoon` with the gripper at `q`.
fn tcp_for(spoon: Vec3, q: Quat) -> Vec3 {
    spoon - q.rotate(Vec3::new(0.0, 0.0, SPOON_REACH))
}

impl Task for Scoop {
    fn info(&self) -> Result<TaskInfo> {
        Ok(TaskInfo {
            name: "scoop".into(),
            description: "With a spoon in the gripper, reach into the blue bowl and scoop its contents by rotating (reach 50%, scoop 50%)."
                .into(),
            objects: vec![
                ObjectSpec {
                    name: "spoon".into(),
                    prompt: "silver spoon".into(),
                    shape: Shape::Spoon(SpoonShape { handle_length: 0.13, handle_radius: 0.006, scoop_radius: 0.022 }),
                    color: Rgb { r: 180, g: 182, b: 188 },
                    movable: true,
                },
                ObjectSpec { name: "bowl".into(), prompt: "blue bowl".into(), shape: bowl_shape(), color: Rgb { r: 35, g: 75, b: 205 }, movable: true },
            ],
            dynamics: vec!["scoop".into()],
            horizon_s: 14.0,
            segments: vec![SegmentInfo { name: "reach".into(), weight: 0.5 }, SegmentInfo { name: "scoop".into(), weight: 0.5 }],
            stroke_points: 100,
        })
    }

    fn sample_scene(&mut self, seed: u64, cell: &Workcell) -> Result<Vec<ObjectState>> {
        let mut rng = SplitMix::new(seed);
        let (lo, hi) = table_area(cell, RADIUS + 0.04);
        let bowl = Vec3::new(rng.range(lo.x, hi.x), rng.range(lo.y, hi.y), cell.table_top_z + HEIGHT * 0.5);
        // The spoon starts in the gripper above the home position; the engine places it at
        // the TCP using the grasp offset.
        let g = grasp();
        let spoon = ObjectState { pose: Pose::IDENTITY * g, held: true, grasp: g, fill: 0.0 };
        let mut bowl_state = ObjectState::resting(bowl);
        bowl_state.fill = 1.0;
        Ok(vec![spoon, bowl_state])
    }

    fn expert_plan(&mut self, cell: &Workcell, _robot: &RobotState, objects: &[ObjectState]) -> Result<Vec<Keyframe>> {
        let b = objects[1].pose.position;
        let floor = cell.table_top_z + WALL;
        let dip = floor + 0.02;
        let start = Vec3::new(b.x - 0.035, b.y, dip);
        let mut plan = vec![
            keyframe(
                tcp_for(Vec3::new(start.x, start.y, b.z + HEIGHT + 0.08), tilted(0.0)),
                tilted(0.0),
                GripperAction::Close,
                0.3,
                0.2,
            ),
            keyframe(tcp_for(start, tilted(0.0)), tilted(0.0), GripperAction::Close, 0.12, 0.1),
        ];
        // Sweep across the bowl while turning the scoop up.
        for k in 1..=4 {
            let t = k as f64 / 4.0;
            let a = t * 1.2;
            let spoon = Vec3::new(b.x - 0.035 + 0.05 * t, b.y, dip + 0.012 * t);
            plan.push(keyframe(tcp_for(spoon, tilted(a)), tilted(a), GripperAction::Close, 0.08, 0.0));
        }
        let lifted = Vec3::new(b.x + 0.015, b.y, b.z + HEIGHT + 0.1);
        plan.push(keyframe(tcp_for(lifted, tilted(1.2)), tilted(1.2), GripperAction::Close, 0.12, 0.5));
        Ok(plan)
    }

    fn score(&mut self, _cell: &Workcell, rollout: &[Frame]) -> Result<Vec<SegmentScore>> {
        let bowl = bowl_shape();
        let reached = ever(rollout, |f| in_container(&bowl, &f.objects[1], f.objects[0].pose.position));
        let scooped = final_state(rollout, 0).zip(final_state(rollout, 1)).is_some_and(|(spoon, b)| {
            spoon.fill >= SCOOPED && spoon.pose.position.z > b.pose.position.z + HEIGHT * 0.5
        });
        Ok(vec![segment("reach", 0.5, reached), segment("scoop", 0.5, scooped)])
    }
}

l2d2_sdk::export_task!(Scoop);
