//! `set-table` (paper Section 5.3, long horizon): push the blue bowl (placed at random) to the
//! table centre, then pick the red can (at a fixed place) and put it down next to the bowl.
//! Success: the first half is reach 1/2 and push 1/2 of it; the second half is reach,
//! grasp-lift and place, a third of it each.

use l2d2_sdk::prelude::*;

const BOWL_R: f64 = 0.08;
const BOWL_H: f64 = 0.06;
const CAN_R: f64 = 0.033;
const CAN_H: f64 = 0.11;
const CAN_XY: (f64, f64) = (-0.32, 0.84);
const CENTRE_REGION_M: f64 = 0.1;
/// "Next to the bowl": the can's centre within this gap beyond touching the bowl.
const NEXT_TO_M: f64 = 0.12;

#[derive(Default)]
struct SetTable;

impl Task for SetTable {
    fn info(&self) -> Result<TaskInfo> {
        Ok(TaskInfo {
            name: "set-table".into(),
            description: "Push the blue bowl to the table centre, then pick the red can and place it next to the bowl."
                .into(),
            objects: vec![
                ObjectSpec {
                    name: "bowl".into(),
                    prompt: "blue bowl".into(),
                    shape: Shape::Bowl(BowlShape { radius: BOWL_R, height: BOWL_H, wall: 0.006 }),
                    color: Rgb { r: 35, g: 75, b: 205 },
                    movable: true,
                },
                ObjectSpec {
                    name: "can".into(),
                    prompt: "red can".into(),
                    shape: Shape::Cylinder(CylinderShape { radius: CAN_R, height: CAN_H }),
                    color: Rgb { r: 205, g: 35, b: 35 },
                    movable: true,
                },
            ],
            dynamics: vec!["push-contact".into(), "grasp-attach".into()],
            horizon_s: 32.0,
            segments: vec![
                SegmentInfo { name: "reach-bowl".into(), weight: 0.25 },
                SegmentInfo { name: "push-bowl".into(), weight: 0.25 },
                SegmentInfo { name: "reach-can".into(), weight: 0.5 / 3.0 },
                SegmentInfo { name: "grasp-lift-can".into(), weight: 0.5 / 3.0 },
                SegmentInfo { name: "place-can".into(), weight: 0.5 / 3.0 },
            ],
            stroke_points: 200,
        })
    }

    fn sample_scene(&mut self, seed: u64, cell: &Workcell) -> Result<Vec<ObjectState>> {
        let mut rng = SplitMix::new(seed);
        let centre = table_centre(cell);
        let (lo, hi) = table_area(cell, BOWL_R + 0.02);
        let can = Vec3::new(CAN_XY.0, CAN_XY.1, cell.table_top_z + CAN_H * 0.5);
        Ok(loop {
            let a = rng.range(0.0, std::f64::consts::TAU);
            let r = rng.range(0.2, 0.3);
            let p = Vec3::new(centre.x + r * a.cos(), centre.y + r * a.sin(), cell.table_top_z + BOWL_H * 0.5);
            let inside = p.x > lo.x && p.x < hi.x && p.y > lo.y && p.y < hi.y;
            // The bowl starts clear of the can, and its way to the centre does not cross it.
            let clear = p.distance_xy(can) > BOWL_R + CAN_R + 0.12;
            if inside && clear {
                break vec![ObjectState::resting(p), ObjectState::resting(can)];
            }
        })
    }

    fn expert_plan(&mut self, cell: &Workcell, _robot: &RobotState, objects: &[ObjectState]) -> Result<Vec<Keyframe>> {
        let c = table_centre(cell);
        let bowl_to = Vec3::new(c.x, c.y, objects[0].pose.position.z);
        let mut plan = push_keyframes(cell, objects[0].pose.position, bowl_to, BOWL_R);
        if let Some(last) = plan.last_mut() {
            last.gripper = GripperAction::Open;
        }
        let can = objects[1].pose.position;
        let grasp = Vec3::new(can.x, can.y, cell.table_top_z + CAN_H * 0.6);
        let carry_z = cell.table_top_z + CAN_H + 0.12;
        plan.extend(pick_keyframes(grasp, carry_z));
        // Next to the bowl, on the robot's side of it.
        let place = Vec3::new(bowl_to.x, bowl_to.y - (BOWL_R + CAN_R + 0.05), grasp.z);
        plan.push(keyframe(Vec3::new(place.x, place.y, carry_z), Quat::DOWN, GripperAction::Close, 0.25, 0.0));
        plan.push(keyframe(Vec3::new(place.x, place.y, place.z + 0.005), Quat::DOWN, GripperAction::Open, 0.12, 0.6));
        plan.push(keyframe(Vec3::new(place.x, place.y, carry_z), Quat::DOWN, GripperAction::Open, 0.2, 0.2));
        Ok(plan)
    }

    fn score(&mut self, cell: &Workcell, rollout: &[Frame]) -> Result<Vec<SegmentScore>> {
        let top = cell.table_top_z;
        let centre = table_centre(cell);
        let reach_bowl = ever(rollout, |f| {
            f.robot.tcp.position.distance_xy(f.objects[0].pose.position) < BOWL_R + 0.03
                && f.robot.tcp.position.z < top + BOWL_H + 0.02
        });
        let bowl_end = final_state(rollout, 0).map(|s| s.pose.position);
        let push_bowl = bowl_end.is_some_and(|b| b.distance_xy(centre) < CENTRE_REGION_M);
        let reach_can = ever(rollout, |f| f.robot.tcp.position.distance_xy(f.objects[1].pose.position) < 0.03);
        let lift_can = ever(rollout, |f| f.objects[1].held && f.objects[1].pose.position.z - CAN_H * 0.5 - top > 0.05);
        let place_can = final_state(rollout, 1).zip(bowl_end).is_some_and(|(can, bowl)| {
            let d = can.pose.position.distance_xy(bowl);
            let standing = (can.pose.position.z - CAN_H * 0.5 - top).abs() < 0.01 && can.pose.z_axis().z > 0.95;
            !can.held && standing && d > BOWL_R + CAN_R - 0.005 && d < BOWL_R + CAN_R + NEXT_TO_M
        });
        Ok(vec![
            segment("reach-bowl", 0.25, reach_bowl),
            segment("push-bowl", 0.25, push_bowl),
            segment("reach-can", 0.5 / 3.0, reach_can),
            segment("grasp-lift-can", 0.5 / 3.0, lift_can),
            segment("place-can", 0.5 / 3.0, place_can),
        ])
    }
}

l2d2_sdk::export_task!(SetTable);
