//! The camera: projecting a million points, and PCA placement over 100,000 samples of W.

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use l2d2::camera::{Camera, Pixel, place, sample_box};
use l2d2::scene::Scene;

fn benches(c: &mut Criterion) {
    let scene = Scene::builtin_default();
    let (_, cam): (String, Camera) = scene.drawing_camera().expect("the example scene has a camera");
    let points = sample_box(&scene.workspace, 1_000_000, 1);
    let (mut px, mut depth): (Vec<Pixel>, Vec<f64>) = (Vec::new(), Vec::new());
    let mut g = c.benchmark_group("project");
    g.throughput(Throughput::Elements(points.len() as u64));
    g.bench_function("project_1m_points", |b| b.iter(|| cam.project_many(black_box(&points), &mut px, &mut depth)));
    g.finish();
    let mut g = c.benchmark_group("placement");
    g.sample_size(20);
    g.bench_function("pca_placement_100k_samples", |b| {
        b.iter(|| black_box(place(scene.intrinsics, &scene.candidates, &scene.workspace, 100_000, 0)))
    });
    g.finish();
}

criterion_group!(camera, benches);
criterion_main!(camera);
