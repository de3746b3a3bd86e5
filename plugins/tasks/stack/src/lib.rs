//! `stack`: a red cube and a larger blue cube lie apart on the table; pick the red one and put
//! it down on top of the blue one. Written only from the SDK's documentation, as a task
//! author would: the engine's support physics makes the released cube rest on the other.
//! Success: reach, grasp-lift and stacked, a third each.

use l2d2_sdk::prelude::*;

/// Edge of the red cube (the one picked), m.
const RED: f64 = 0.045;
/// Edge of the blue cube (the base), m.
const BLUE: f64 = 0.06;
/// Centres at least this far apart, m, so the gripper can reach either alone.
const MIN_GAP_M: f64 = 0.16;
/// The red cube is released this far above the blue cube's top, m.
const RELEASE_ABOVE_M: f64 = 0.006;

#[derive(Default)]
struct Stack;

fn cube(size: f64) -> Shape {
    Shape::Box(Vec3::new(size, size, size))
}

impl Task for Stack {
    fn info(&self) -> Result<TaskInfo> {
        Ok(TaskInfo {
            name: "stack".into(),
            description:
                "Pick the red cube and put it down on top of the blue cube (reach, grasp-lift, stacked: a third each)."
                    .into(),
            objects: vec![
                ObjectSpec {
                    name: "red-cube".into(),
                    prompt: "red cube".into(),
                    shape: cube(RED),
                    color: Rgb { r: 205, g: 35, b: 35 },
                    movable: true,
                },
                ObjectSpec {
                    name: "blue-cube".into(),
                    prompt: "blue cube".into(),
                    shape: cube(BLUE),
                    color: Rgb { r: 35, g: 75, b: 205 },
                    movable: true,
                },
            ],
            dynamics: vec!["grasp-attach".into()],
            horizon_s: 16.0,
            segments: vec![
                SegmentInfo { name: "reach".into(), weight: 1.0 / 3.0 },
                SegmentInfo { name: "grasp-lift".into(), weight: 1.0 / 3.0 },
                SegmentInfo { name: "stacked".into(), weight: 1.0 / 3.0 },
            ],
            stroke_points: 100,
        })
    }

    fn sample_scene(&mut self, seed: u64, cell: &Workcell) -> Result<Vec<ObjectState>> {
        let mut rng = SplitMix::new(seed);
        let (lo, hi) = table_area(cell, 0.08);
        ensure!(
            hi.x - lo.x > MIN_GAP_M || hi.y - lo.y > MIN_GAP_M,
            "the working region's table area ({:.2} x {:.2} m) is too small to place two cubes {MIN_GAP_M} m apart",
            hi.x - lo.x,
            hi.y - lo.y
        );
        let mut place =
            |size: f64| Vec3::new(rng.range(lo.x, hi.x), rng.range(lo.y, hi.y), cell.table_top_z + size * 0.5);
        for _ in 0..1000 {
            let (red, blue) = (place(RED), place(BLUE));
            if red.distance_xy(blue) >= MIN_GAP_M {
                return Ok(vec![ObjectState::resting(red), ObjectState::resting(blue)]);
            }
        }
        bail!("found no two places {MIN_GAP_M} m apart in 1000 tries")
    }

    fn expert_plan(&mut self, cell: &Workcell, _robot: &RobotState, objects: &[ObjectState]) -> Result<Vec<Keyframe>> {
        let [red, blue] = objects else { bail!("expected 2 objects (red cube, blue cube), got {}", objects.len()) };
        let carry_z = cell.table_top_z + BLUE + RED + 0.12;
        let mut plan = pick_keyframes(red.pose.position, carry_z);
        let b = blue.pose.position;
        // The TCP holds the red cube at its centre: release with its bottom just above the top.
        let release_z = b.z + BLUE * 0.5 + RED * 0.5 + RELEASE_ABOVE_M;
        plan.extend([
            keyframe(Vec3::new(b.x, b.y, carry_z), Quat::DOWN, GripperAction::Close, 0.25, 0.2),
            keyframe(Vec3::new(b.x, b.y, release_z), Quat::DOWN, GripperAction::Close, 0.1, 0.3),
            keyframe(Vec3::new(b.x, b.y, release_z), Quat::DOWN, GripperAction::Open, 0.1, 0.5),
            keyframe(Vec3::new(b.x, b.y, carry_z), Quat::DOWN, GripperAction::Open, 0.2, 0.0),
        ]);
        Ok(plan)
    }

    fn score(&mut self, cell: &Workcell, rollout: &[Frame]) -> Result<Vec<SegmentScore>> {
        let red = cube(RED);
        let reached = ever(rollout, |f| distance_to_object(&red, &f.objects[0], f.robot.tcp.position) < 0.02);
        let lifted =
            ever(rollout, |f| f.objects[0].held && f.objects[0].pose.position.z - RED * 0.5 - cell.table_top_z > 0.05);
        let stacked = final_state(rollout, 0).zip(final_state(rollout, 1)).is_some_and(|(r, b)| {
            let (r, b) = (r.pose.position, b.pose.position);
            let on_top = (r.z - RED * 0.5 - (b.z + BLUE * 0.5)).abs() < 0.005;
            let over = (r.x - b.x).abs() < BLUE * 0.5 && (r.y - b.y).abs() < BLUE * 0.5;
            let base_down = (b.z - BLUE * 0.5 - cell.table_top_z).abs() < 0.005;
            !final_state(rollout, 0).is_some_and(|s| s.held) && on_top && over && base_down
        });
        Ok(vec![
            segment("reach", 1.0 / 3.0, reached),
            segment("grasp-lift", 1.0 / 3.0, lifted),
            segment("stacked", 1.0 / 3.0, stacked),
        ])
    }
}

l2d2_sdk::export_task!(Stack);
