//! Learning tests: the ensemble fits a known function; plain-Rust inference matches burn;
//! checkpoints round-trip.

use burn::prelude::*;

use super::mlp::EnsembleMlp;
use super::*;
use l2d2_core::rng::Rng;

fn cfg(k: usize) -> MlpConfig {
    MlpConfig { inputs: 2, hidden: vec![32, 32], outputs: 3, activation: Activation::Relu, ensemble: k }
}

fn target(x: f32, y: f32) -> [f32; 3] {
    [x * y, (x * 2.0).sin(), x - 0.5 * y]
}

fn data(n: usize, seed: u64) -> (Vec<f32>, Vec<f32>) {
    let mut rng = Rng::new(seed);
    let mut xs = Vec::new();
    let mut ys = Vec::new();
    for _ in 0..n {
        let (x, y) = (rng.range(-1.0, 1.0) as f32, rng.range(-1.0, 1.0) as f32);
        xs.extend([x, y]);
        ys.extend(target(x, y));
    }
    (xs, ys)
}

#[test]
fn ensemble_fits_a_known_function_and_plain_inference_matches_burn() {
    let (xs, ys) = data(2000, 1);
    let w0 = MlpWeights::init(&cfg(3), 7);
    let opts = TrainOptions { steps: 1500, batch_size: 200, learning_rate: 3e-3, seed: 1, deadline: None };
    let (w, report) = train(
        &w0,
        &Dataset { inputs: &xs, targets: &ys, rows: 2000, bce_weights: None },
        &LossSpec::mse(3),
        &opts,
        |_| {},
    )
    .unwrap();
    assert!(report.final_loss < 0.01, "loss {}", report.final_loss);
    // Held-out error.
    let (tx, ty) = data(500, 2);
    let mut scratch = Scratch::default();
    let mut out = [0f32; 3];
    let mut spread = [0f32; 3];
    let mut err = 0.0;
    for i in 0..500 {
        w.predict(&tx[i * 2..i * 2 + 2], &mut out, Some(&mut spread), &mut scratch);
        err += (0..3).map(|j| (out[j] - ty[i * 3 + j]).powi(2)).sum::<f32>();
    }
    let rmse = (err / 1500.0).sqrt();
    assert!(rmse < 0.08, "held-out rmse {rmse}");
    // Burn forward of the same weights agrees with the plain loops.
    let device = inference_device();
    let model = EnsembleMlp::from_weights(&w, &device);
    let x = Tensor::<3>::from_data(TensorData::new(tx[..20].to_vec(), [1, 10, 2]), &device);
    let y = model.forward(x).try_into_vec_as::<f32>().unwrap(); // [3, 10, 3]
    let mut members = Vec::new();
    let mut bufs = (Vec::new(), Vec::new());
    for r in 0..10 {
        w.forward_members(&tx[r * 2..r * 2 + 2], &mut members, &mut bufs);
        for m in 0..3 {
            for j in 0..3 {
                let a = members[m * 3 + j];
                let b = y[(m * 10 + r) * 3 + j];
                assert!((a - b).abs() < 1e-4, "member {m} row {r} out {j}: {a} vs {b}");
            }
        }
    }
}

#[test]
fn training_is_deterministic_and_checkpoints_round_trip() {
    let (xs, ys) = data(300, 3);
    let w0 = MlpWeights::init(&cfg(2), 5);
    let opts = TrainOptions { steps: 60, batch_size: 50, learning_rate: 1e-3, seed: 9, deadline: None };
    let d = Dataset { inputs: &xs, targets: &ys, rows: 300, bce_weights: None };
    let (a, _) = train(&w0, &d, &LossSpec::mse(3), &opts, |_| {}).unwrap();
    let (b, _) = train(&w0, &d, &LossSpec::mse(3), &opts, |_| {}).unwrap();
    assert_eq!(a, b, "same seed, same weights");
    let dir = std::env::temp_dir().join(format!("l2d2-ckpt-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("net.bpk");
    a.save(&path).unwrap();
    let back = MlpWeights::load(&path).unwrap();
    assert_eq!(back, a);
    let e = MlpWeights::load(&dir.join("missing.bpk")).unwrap_err();
    assert!(matches!(&e, crate::LearnError::Checkpoint { path, .. } if path.ends_with("missing.json")), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bce_columns_learn_a_binary_target() {
    // Output 0: regression; output 1: the logit of (x > 0).
    let mut rng = Rng::new(4);
    let mut xs = Vec::new();
    let mut ys = Vec::new();
    for _ in 0..1000 {
        let x = rng.range(-1.0, 1.0) as f32;
        xs.push(x);
        ys.extend([2.0 * x, if x > 0.0 { 1.0 } else { 0.0 }]);
    }
    let c = MlpConfig { inputs: 1, hidden: vec![16], outputs: 2, activation: Activation::Relu, ensemble: 1 };
    let opts = TrainOptions { steps: 800, batch_size: 100, learning_rate: 1e-2, seed: 2, deadline: None };
    let (w, _) = train(
        &MlpWeights::init(&c, 1),
        &Dataset { inputs: &xs, targets: &ys, rows: 1000, bce_weights: None },
        &LossSpec { mse_columns: 1, bce_weight: 2.0 },
        &opts,
        |_| {},
    )
    .unwrap();
    let mut s = Scratch::default();
    let mut o = [0f32; 2];
    w.predict(&[0.5], &mut o, None, &mut s);
    assert!(o[1] > 2.0, "logit for x > 0: {}", o[1]);
    w.predict(&[-0.5], &mut o, None, &mut s);
    assert!(o[1] < -2.0, "logit for x < 0: {}", o[1]);
    assert!((o[0] + 1.0).abs() < 0.1);
}
