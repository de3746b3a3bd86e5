//! `push` (paper Section 5.1): a blue bowl placed away from the table's centre; reach it and
//! push it into the centre region. Success: reach 50%, push 50%.

use l2d2_sdk::prelude::*;

const RADIUS: f64 = 0.08;
const HEIGHT: f64 = 0.06;
/// The bowl's centre must end within this distance of the table centre.
const CENTRE_REGION_M: f64 = 0.1;

#[derive(Default)]
struct Push;

fn bowl() -> ObjectSpec {
    ObjectSpec {
        name: "bowl".into(),
        prompt: "blue bowl".into(),
        shape: Shape::Bowl(BowlShape { radius: RADIUS, height: HEIGHT, wall: 0.006 }),
        color: Rgb { r: 35, g: 75, b: 205 },
        movable: true,
    }
}

/// A bowl position 0.2-0.3 m from the centre, inside the table area.
fn away_from_centre(rng: &mut SplitMix, cell: &Workcell) -> Vec3 {
    let centre = table_centre(cell);
    let (lo, hi) = table_area(cell, RADIUS + 0.02);
    loop {
        let a = rng.range(0.0, std::f64::consts::TAU);
        let r = rng.range(0.2, 0.3);
        let p = Vec3::new(centre.x + r * a.cos(), centre.y + r * a.sin(), cell.table_top_z + HEIGHT * 0.5);
        if p.x > lo.x && p.x < hi.x && p.y > lo.y && p.y < hi.y {
            return p;
        }
    }
}

impl Task for Push {
    fn info(&self) -> Result<TaskInfo> {
        Ok(TaskInfo {
            name: "push".into(),
            description: "Reach the blue bowl placed away from the table centre and push it into the centre region (reach 50%, push 50%)."
                .into(),
            objects: vec![bowl()],
            dynamics: vec!["push-contact".into()],
            horizon_s: 15.0,
            segments: vec![SegmentInfo { name: "reach".into(), weight: 0.5 }, SegmentInfo { name: "push".into(), weight: 0.5 }],
            stroke_points: 100,
        })
    }

    fn sample_scene(&mut self, seed: u64, cell: &Workcell) -> Result<Vec<ObjectState>> {
        let mut rng = SplitMix::new(seed);
        Ok(vec![ObjectState::resting(away_from_centre(&mut rng, cell))])
    }

    fn expert_plan(&mut self, cell: &Workcell, _robot: &RobotState, objects: &[ObjectState]) -> Result<Vec<Keyframe>> {
        let c = table_centre(cell);
        Ok(push_keyframes(cell, objects[0].pose.position, Vec3::new(c.x, c.y, objects[0].pose.position.z), RADIUS))
    }

    fn score(&mut self, cell: &Workcell, rollout: &[Frame]) -> Result<Vec<SegmentScore>> {
        let top = cell.table_top_z;
        let reached = ever(rollout, |f| {
            let b = f.objects[0].pose.position;
            f.robot.tcp.position.distance_xy(b) < RADIUS + 0.03 && f.robot.tcp.position.z < top + HEIGHT + 0.02
        });
        let centre = table_centre(cell);
        let pushed = final_state(rollout, 0).is_some_and(|s| s.pose.position.distance_xy(centre) < CENTRE_REGION_M);
        Ok(vec![segment("reach", 0.5, reached), segment("push", 0.5, pushed)])
    }
}

l2d2_sdk::export_task!(Push);
