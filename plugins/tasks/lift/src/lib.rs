//! `lift` (paper Section 5.1): a red cube anywhere on the table; reach it, grasp it and lift it
//! above a height threshold. Success: reach 50%, lift 50%.

use l2d2_sdk::prelude::*;

const CUBE: f64 = 0.05;
/// The cube's bottom must rise this far above the table.
const LIFT_THRESHOLD_M: f64 = 0.15;
/// The TCP must come this close to the cube's surface to count as reaching it (the distance
/// at which closing the gripper grasps it).
const REACH_M: f64 = 0.02;

#[derive(Default)]
struct Lift;

impl Task for Lift {
    fn info(&self) -> Result<TaskInfo> {
        Ok(TaskInfo {
            name: "lift".into(),
            description:
                "Reach the red cube anywhere on the table, grasp it and lift it above 15 cm (reach 50%, lift 50%)."
                    .into(),
            objects: vec![ObjectSpec {
                name: "cube".into(),
                prompt: "red cube".into(),
                shape: Shape::Box(Vec3::new(CUBE, CUBE, CUBE)),
                color: Rgb { r: 205, g: 35, b: 35 },
                movable: true,
            }],
            dynamics: vec!["grasp-attach".into()],
            horizon_s: 12.0,
            segments: vec![
                SegmentInfo { name: "reach".into(), weight: 0.5 },
                SegmentInfo { name: "lift".into(), weight: 0.5 },
            ],
            stroke_points: 100,
        })
    }

    fn sample_scene(&mut self, seed: u64, cell: &Workcell) -> Result<Vec<ObjectState>> {
        let mut rng = SplitMix::new(seed);
        let (lo, hi) = table_area(cell, 0.08);
        let p = Vec3::new(rng.range(lo.x, hi.x), rng.range(lo.y, hi.y), cell.table_top_z + CUBE * 0.5);
        Ok(vec![ObjectState::resting(p)])
    }

    fn expert_plan(&mut self, cell: &Workcell, _robot: &RobotState, objects: &[ObjectState]) -> Result<Vec<Keyframe>> {
        let mut plan = pick_keyframes(objects[0].pose.position, cell.table_top_z + 0.28);
        if let Some(last) = plan.last_mut() {
            last.dwell = 0.5;
        }
        Ok(plan)
    }

    fn score(&mut self, cell: &Workcell, rollout: &[Frame]) -> Result<Vec<SegmentScore>> {
        let cube = Shape::Box(Vec3::new(CUBE, CUBE, CUBE));
        let reached = ever(rollout, |f| distance_to_object(&cube, &f.objects[0], f.robot.tcp.position) < REACH_M);
        let lifted = ever(rollout, |f| f.objects[0].pose.position.z - CUBE * 0.5 - cell.table_top_z > LIFT_THRESHOLD_M);
        Ok(vec![segment("reach", 0.5, reached), segment("lift", 0.5, lifted)])
    }
}

l2d2_sdk::export_task!(Lift);
