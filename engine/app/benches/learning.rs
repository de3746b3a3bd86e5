//! Learning: the paper's mapping net (2-32-32-3, 6,000 points, minibatch 600, Adam) as a 5-net
//! ensemble trained as one batched model, the BC policy (16-128x4-7, same data sizes), and one
//! batch-1 policy step as a rollout runs it (plain Rust on the trained weights).

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use l2d2::demo::{DemoState, EpisodeMemory, ImageSize, features};
use l2d2::eval::rollout::{RolloutConfig, command};
use l2d2::learn::mapping::{MappingConfig, MappingNet, PixelPairs};
use l2d2::learn::policy::{Policy, PolicyConfig, PolicyScratch};
use l2d2::learn::{Activation, Dataset, LossSpec, MlpConfig, MlpWeights, Scratch, Standardizer, TrainOptions, train};
use l2d2::perception::{Perception, PerceptionMode};
use l2d2::rng::Rng;
use l2d2::scene::Scene;
use l2d2::spatial::{Pose, slider_angles};
use l2d2::world::{ObjectSpec, ObjectState, Shape};

fn data(rows: usize, inputs: usize, outputs: usize) -> (Vec<f32>, Vec<f32>) {
    let mut r = Rng::new(1);
    let x = (0..rows * inputs).map(|_| r.normal() as f32).collect();
    let y = (0..rows * outputs).map(|_| r.normal() as f32).collect();
    (x, y)
}

fn benches(c: &mut Criterion) {
    let mut g = c.benchmark_group("train_1000_steps");
    g.sample_size(10);
    let (x, y) = data(6000, 2, 3);
    let mapping = MlpConfig { inputs: 2, hidden: vec![32, 32], outputs: 3, activation: Activation::Relu, ensemble: 5 };
    let w = MlpWeights::init(&mapping, 0);
    let opts = TrainOptions { steps: 1000, batch_size: 600, learning_rate: 1e-3, seed: 0, deadline: None };
    g.bench_function("mapping_ensemble_5x_2-32-32-3_batch600", |b| {
        b.iter(|| {
            black_box(
                train(
                    &w,
                    &Dataset { inputs: &x, targets: &y, rows: 6000, bce_weights: None },
                    &LossSpec::mse(3),
                    &opts,
                    |_| {},
                )
                .unwrap(),
            )
        })
    });
    let (x, y) = data(6000, 16, 7);
    let policy = MlpConfig { inputs: 16, hidden: vec![128; 4], outputs: 7, activation: Activation::Relu, ensemble: 1 };
    let w = MlpWeights::init(&policy, 0);
    let loss = LossSpec { mse_columns: 6, bce_weight: 2.0 };
    g.bench_function("policy_16-128x4-7_batch600", |b| {
        b.iter(|| {
            black_box(
                train(&w, &Dataset { inputs: &x, targets: &y, rows: 6000, bce_weights: None }, &loss, &opts, |_| {})
                    .unwrap(),
            )
        })
    });
    g.finish();
    let mut scratch = Scratch::default();
    // 64 different inputs in turn, so the kernels meet a new pattern of zero activations
    // each call, as rollout steps far apart would.
    let (inputs, _) = data(64, 16, 1);
    let mut out = [0f32; 7];
    let mut turn = inputs.chunks(16).cycle();
    c.bench_function("policy_forward_batch1", |b| {
        b.iter(|| w.predict(black_box(turn.next().unwrap()), &mut out, None, &mut scratch))
    });
    let five = MlpWeights::init(&MlpConfig { ensemble: 5, ..policy.clone() }, 0);
    c.bench_function("policy_forward_batch1_ensemble5", |b| {
        b.iter(|| five.predict(black_box(turn.next().unwrap()), &mut out, None, &mut scratch))
    });
    c.bench_function("policy_forward_batch1_ensemble5_f16", |b| {
        b.iter(|| five.predict_f16(black_box(turn.next().unwrap()), &mut out, None, &mut scratch))
    });

    // One control step of a rollout in fast perception mode: perceive (project + noise),
    // f_phi of the centroid, build the features, run the policy, make the command.
    let scene = Scene::builtin_default();
    let (_, cam) = scene.drawing_camera().unwrap();
    let mapping_cfg = MappingConfig { steps: 20, ..MappingConfig::default() };
    let mapping = MappingNet::train(
        &PixelPairs::synthetic(&cam, &scene.workspace, 600, 0),
        &mapping_cfg,
        Some(&scene.workspace),
        0,
    )
    .unwrap();
    let specs = vec![ObjectSpec {
        name: "cube".into(),
        prompt: "red cube".into(),
        shape: Shape::Box { size: [0.05; 3] },
        color: [200, 30, 30],
        movable: true,
    }];
    // The cube moves 1 mm a step along a 25 cm line and back, as in a push, so consecutive
    // steps see nearby states.
    let path: Vec<Vec<ObjectState>> = (0..500)
        .map(|k| {
            let s = if k < 250 { k } else { 500 - k } as f64 * 0.001;
            vec![ObjectState::resting(Pose::translation(-0.05 + s, 0.7, 0.025))]
        })
        .collect();
    let tcp = scene.robot.fk_tcp(&scene.home);
    let image = ImageSize { width: 1080.0, height: 810.0 };
    for k in [1usize, 5] {
        // The features of one object: 8 + 8.
        let mlp = MlpConfig { inputs: 16, ensemble: k, ..policy.clone() };
        let pc = PolicyConfig { hidden: mlp.hidden.clone(), ensemble: k, ..PolicyConfig::default() };
        let pol = Policy {
            config: pc,
            x_norm: Standardizer::identity(12),
            y_norm: Standardizer::identity(7),
            weights: Some(MlpWeights::init(&mlp, 1)),
        };
        let mut perception =
            Perception::new(PerceptionMode::Projected { noise_px: 1.5 }, cam, None, None, &specs, vec![0], 0);
        let mut ps = PolicyScratch::default();
        let mut x = Vec::new();
        let cfg = RolloutConfig::default();
        let mut along = path.iter().cycle();
        c.bench_function(&format!("rollout_policy_step_fast_perception_ensemble{k}"), |b| {
            b.iter(|| {
                let objects = along.next().unwrap();
                perception.observe(&scene.home, 0.085, &specs, objects).unwrap();
                let feats = perception.features(&mapping);
                let rot = slider_angles(&tcp.rotation);
                let s = DemoState {
                    tcp: tcp.translation.vector.into(),
                    rotation: rot,
                    closed: false,
                    objects: feats,
                    rule_objects: vec![],
                };
                features(&s, &EpisodeMemory::default(), image, &mut x);
                let a = pol.act(&x, &mut ps);
                black_box(command(&a, &tcp.rotation, &rot, &cfg))
            })
        });
    }
}

criterion_group!(learning, benches);
criterion_main!(learning);
