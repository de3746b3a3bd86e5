//! Perception on the drawing camera's 1080 x 810 images: the `color`, `learned` and `onnx`
//! segmenter plugins on a flat and a photo-like render, the photo-like style itself, and synthetic scene variation (the
//! one-off fill of the objects' pixels, then one synthetic image).

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use l2d2::plugin::{Plugins, PluginsOptions};
use l2d2::render::photo::PhotoStyle;
use l2d2::render::raster::INSTANCE_ROBOT;
use l2d2::render::{Pose3d, Renderer};
use l2d2::scene::Scene;
use l2d2::segmentation::{Choice, Mask, choose};
use l2d2::synth::{SourceObject, Synthesizer, table_corners, table_region};
use l2d2::workbench::Workbench;

fn perception(c: &mut Criterion) {
    let bench = Workbench::new(Scene::builtin_default(), Plugins::new(&PluginsOptions::default()).expect("plugins"));
    let (_, camera) = bench.drawing_camera().expect("camera");
    let renderer = Renderer::new(bench.scene(), camera);
    let mut env = bench.env("pick-place").expect("task");
    let specs = env.info().objects.clone();
    let obs = env.reset(2).expect("scene");
    let canvas = renderer.render(&Pose3d {
        q: &obs.q,
        gripper_opening: obs.robot.gripper_opening,
        specs: &specs,
        objects: &obs.objects,
    });
    let flat = canvas.to_rgba();
    let photo = PhotoStyle::sample(2).apply(&flat, 2);
    let prompts: Vec<String> = specs.iter().map(|s| s.prompt.clone()).collect();
    let mut seg = bench.segmenter("color").expect("segmenter");
    c.bench_function("color segmenter, 1080x810, 2 prompts, flat", |b| {
        b.iter(|| black_box(seg.segment(black_box(&flat), &prompts).expect("segment")))
    });
    c.bench_function("color segmenter, 1080x810, 2 prompts, photo-like", |b| {
        b.iter(|| black_box(seg.segment(black_box(&photo), &prompts).expect("segment")))
    });
    c.bench_function("photo-like style, 1080x810", |b| b.iter(|| black_box(PhotoStyle::sample(3).apply(&flat, 3))));
    // `onnx` is built in only with the `onnx` feature: `cargo bench -p l2d2 --features onnx`.
    for name in ["learned", "onnx"].into_iter().filter(|n| *n != "onnx" || l2d2::plugin::registry::ONNX_BUILT_IN) {
        let mut model = bench.segmenter(name).expect("segmenter");
        c.bench_function(&format!("{name} segmenter, 1080x810, 2 prompts, flat"), |b| {
            b.iter(|| black_box(model.segment(black_box(&flat), &prompts).expect("segment")))
        });
        c.bench_function(&format!("{name} segmenter, 1080x810, 2 prompts, photo-like"), |b| {
            b.iter(|| black_box(model.segment(black_box(&photo), &prompts).expect("segment")))
        });
    }

    let dets = seg.segment(&flat, &prompts).expect("segment");
    let objects: Vec<SourceObject> = (0..prompts.len())
        .filter(|&k| specs[k].movable)
        .map(|k| match choose(&dets, k) {
            Choice::Found(d) => SourceObject { prompt: prompts[k].clone(), mask: d.mask.clone() },
            _ => panic!("{} not found", prompts[k]),
        })
        .collect();
    let keep_out = Mask { width: canvas.width, height: canvas.height, data: canvas.instance_pixels(INSTANCE_ROBOT) };
    let (table, footprint) = table_corners(bench.scene());
    let region = table_region(&camera, &table, &footprint);
    c.bench_function("synth: prepare (segmented objects filled in), 1080x810", |b| {
        b.iter(|| black_box(Synthesizer::new(&flat, objects.clone(), &region, &keep_out, None).expect("synth")))
    });
    let synth = Synthesizer::new(&flat, objects.clone(), &region, &keep_out, None).expect("synth");
    let mut seed = 0u64;
    c.bench_function("synth: one synthetic image, 1080x810", |b| {
        b.iter(|| {
            seed += 1;
            black_box(synth.sample(seed).expect("image"))
        })
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = perception
}
criterion_main!(benches);
