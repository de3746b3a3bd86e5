//! A complete l2d2 baseline method in one file: it learns where each drawn pixel lies in 3D
//! with a small network the engine trains for it (`host::LearnedModel`), from the task
//! demonstrations it is given, and turns a new drawing into the trajectory through those
//! points, with the drawing's gripper marks. Change `fit` and `reconstruct` to make your own
//! sketch method (RT-Traj and Sketch-to-Skill are written this way).

use l2d2_sdk::prelude::*;

struct PixelMap {
    seed: u64,
    model: Option<host::LearnedModel>,
}

/// Pixel coordinates scaled to about 0..1 for the network.
fn scaled(p: &Pixel) -> [f32; 2] {
    [(p.u / 1000.0) as f32, (p.v / 1000.0) as f32]
}

impl Baseline for PixelMap {
    fn info() -> BaselineInfo {
        BaselineInfo {
            name: "__NAME__".into(),
            description: "Maps drawn pixels to 3D with a network fitted on task demonstrations.".into(),
            inputs: vec![TeacherInput::Drawing, TeacherInput::GripperMarks],
            second_camera: None,
            training_demos: 20,
            rollout_required: false,
        }
    }

    fn new(seed: u64) -> Result<Self> {
        Ok(PixelMap { seed, model: None })
    }

    fn fit(&mut self, examples: &[Example]) -> Result<FitReport> {
        let (mut x, mut y) = (Vec::new(), Vec::new());
        for e in examples {
            for (p, s) in e.inputs.drawing.points.iter().zip(&e.trajectory) {
                x.extend(scaled(p));
                y.extend([s.tcp.position.x as f32, s.tcp.position.y as f32, s.tcp.position.z as f32]);
            }
        }
        ensure!(!x.is_empty(), "no drawing points to fit on");
        let spec = ModelSpec::Mlp(MlpSpec { inputs: 2, hidden: vec![64, 64], outputs: 3, activation: Activation::Relu, ensemble: 1 });
        let model = host::LearnedModel::create(&spec, self.seed)?;
        let options = FitOptions { steps: 1000, batch_size: 128, learning_rate: 3e-3, seed: self.seed };
        let report = model.fit(&x, &y, (x.len() / 2) as u32, options)?;
        l2d2_sdk::info!("fitted on {} points, final loss {:.4}", x.len() / 2, report.final_loss);
        self.model = Some(model);
        Ok(report)
    }

    fn reconstruct(&mut self, inputs: &TeacherInputs) -> Result<Vec<RobotState>> {
        let model = self.model.as_ref().context("reconstruct was called before fit")?;
        let points = &inputs.drawing.points;
        let x: Vec<f32> = points.iter().flat_map(scaled).collect();
        let y = model.predict(&x, points.len() as u32)?;
        let positions = y.chunks(3).map(|p| Vec3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2])));
        Ok(trajectory_with_marks(positions, &inputs.drawing.gripper, 0.085))
    }
}

l2d2_sdk::export_baseline!(PixelMap);
