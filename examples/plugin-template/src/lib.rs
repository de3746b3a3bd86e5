//! A complete l2d2 task plugin in one file: poke a purple ball that lies somewhere on the
//! table. Change the objects, the scene sampler, the expert's keyframes and the scoring to make
//! your own task.

use l2d2_sdk::prelude::*;

const BALL: f64 = 0.03;

#[derive(Default)]
struct Poke;

impl Task for Poke {
    fn info(&self) -> Result<TaskInfo> {
        Ok(TaskInfo {
            name: "poke".into(),
            description: "Poke the purple ball with the closed gripper.".into(),
            objects: vec![ObjectSpec {
                name: "ball".into(),
                prompt: "purple ball".into(),
                shape: Shape::Sphere(BALL),
                color: Rgb { r: 130, g: 50, b: 170 },
                movable: false,
            }],
            // No object dynamics: the ball stays where it is.
            dynamics: vec![],
            horizon_s: 8.0,
            segments: vec![SegmentInfo { name: "poke".into(), weight: 1.0 }],
            stroke_points: 100,
        })
    }

    fn sample_scene(&mut self, seed: u64, cell: &Workcell) -> Result<Vec<ObjectState>> {
        let mut rng = SplitMix::new(seed);
        let (lo, hi) = table_area(cell, 0.1);
        Ok(vec![ObjectState::resting(Vec3::new(rng.range(lo.x, hi.x), rng.range(lo.y, hi.y), cell.table_top_z + BALL))])
    }

    fn expert_plan(&mut self, _cell: &Workcell, _robot: &RobotState, objects: &[ObjectState]) -> Result<Vec<Keyframe>> {
        let b = objects[0].pose.position;
        Ok(vec![
            keyframe(b + Vec3::new(0.0, 0.0, 0.15), Quat::DOWN, GripperAction::Close, 0.3, 0.3),
            keyframe(b + Vec3::new(0.0, 0.0, BALL + 0.005), Quat::DOWN, GripperAction::Close, 0.15, 0.2),
            keyframe(b + Vec3::new(0.0, 0.0, 0.15), Quat::DOWN, GripperAction::Close, 0.2, 0.0),
        ])
    }

    fn score(&mut self, _cell: &Workcell, rollout: &[Frame]) -> Result<Vec<SegmentScore>> {
        let poked = ever(rollout, |f| f.robot.tcp.position.distance(f.objects[0].pose.position) < BALL + 0.015);
        Ok(vec![segment("poke", 1.0, poked)])
    }
}

l2d2_sdk::export_task!(Poke);
