//! `pick-place` (paper Section 5.2): a yellow block anywhere on the table, a green bin at a
//! fixed place; reach the block, grasp and lift it, carry it and drop it into the bin.
//! Success: reach, grasp-lift, carry-drop, a third each.

use l2d2_sdk::prelude::*;

const BLOCK: f64 = 0.045;
const BIN: Vec3 = Vec3::new(0.24, 0.2, 0.12);
const WALL: f64 = 0.01;
/// The bin's fixed position on the table (x, y), robot base frame.
const BIN_XY: (f64, f64) = (0.28, 0.86);

#[derive(Default)]
struct PickPlace;

fn bin_state(cell: &Workcell) -> ObjectState {
    ObjectState::resting(Vec3::new(BIN_XY.0, BIN_XY.1, cell.table_top_z + BIN.z * 0.5))
}

impl Task for PickPlace {
    fn info(&self) -> Result<TaskInfo> {
        Ok(TaskInfo {
            name: "pick-place".into(),
            description:
                "Reach the yellow block, grasp and lift it, carry it and drop it into the green bin (1/3 each).".into(),
            objects: vec![
                ObjectSpec {
                    name: "block".into(),
                    prompt: "yellow block".into(),
                    shape: Shape::Box(Vec3::new(BLOCK, BLOCK, BLOCK)),
                    color: Rgb { r: 225, g: 195, b: 30 },
                    movable: true,
                },
                ObjectSpec {
                    name: "bin".into(),
                    prompt: "green bin".into(),
                    shape: Shape::Bin(BinShape { size: BIN, wall: WALL }),
                    color: Rgb { r: 40, g: 150, b: 60 },
                    movable: false,
                },
            ],
            dynamics: vec!["grasp-attach".into()],
            horizon_s: 16.0,
            segments: vec![
                SegmentInfo { name: "reach".into(), weight: 1.0 / 3.0 },
                SegmentInfo { name: "grasp-lift".into(), weight: 1.0 / 3.0 },
                SegmentInfo { name: "carry-drop".into(), weight: 1.0 / 3.0 },
            ],
            stroke_points: 100,
        })
    }

    fn sample_scene(&mut self, seed: u64, cell: &Workcell) -> Result<Vec<ObjectState>> {
        let mut rng = SplitMix::new(seed);
        let (lo, hi) = table_area(cell, 0.07);
        let bin = bin_state(cell);
        Ok(loop {
            let p = Vec3::new(rng.range(lo.x, hi.x), rng.range(lo.y, hi.y), cell.table_top_z + BLOCK * 0.5);
            // Keep the block clear of the bin.
            if (p.x - BIN_XY.0).abs() > BIN.x * 0.5 + 0.08 || (p.y - BIN_XY.1).abs() > BIN.y * 0.5 + 0.08 {
                break vec![ObjectState::resting(p), bin];
            }
        })
    }

    fn expert_plan(&mut self, cell: &Workcell, _robot: &RobotState, objects: &[ObjectState]) -> Result<Vec<Keyframe>> {
        let carry_z = cell.table_top_z + BIN.z + 0.16;
        let mut plan = pick_keyframes(objects[0].pose.position, carry_z);
        let over = objects[1].pose.position;
        plan.push(keyframe(Vec3::new(over.x, over.y, carry_z), Quat::DOWN, GripperAction::Open, 0.25, 0.8));
        Ok(plan)
    }

    fn score(&mut self, cell: &Workcell, rollout: &[Frame]) -> Result<Vec<SegmentScore>> {
        let block = Shape::Box(Vec3::new(BLOCK, BLOCK, BLOCK));
        let reached = ever(rollout, |f| distance_to_object(&block, &f.objects[0], f.robot.tcp.position) < 0.02);
        let lifted = ever(rollout, |f| {
            f.objects[0].held && f.objects[0].pose.position.z - BLOCK * 0.5 - cell.table_top_z > 0.05
        });
        let bin_shape = Shape::Bin(BinShape { size: BIN, wall: WALL });
        let dropped = final_state(rollout, 0)
            .zip(final_state(rollout, 1))
            .is_some_and(|(block, bin)| !block.held && in_container(&bin_shape, bin, block.pose.position));
        Ok(vec![
            segment("reach", 1.0 / 3.0, reached),
            segment("grasp-lift", 1.0 / 3.0, lifted),
            segment("carry-drop", 1.0 / 3.0, dropped),
        ])
    }
}

l2d2_sdk::export_task!(PickPlace);
