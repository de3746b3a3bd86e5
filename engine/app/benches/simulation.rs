//! The simulator: steps per second with the WASM dynamics rules (a 2-object scene), and render
//! time per frame at full (1080 x 810) and perception (270 x 202) resolution.

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use l2d2::plugin::{Plugins, PluginsOptions};
use l2d2::render::{Pose3d, Renderer};
use l2d2::scene::Scene;
use l2d2::sim::Action;
use l2d2::sim::expert::{FollowerGains, KeyframeFollower};
use l2d2::workbench::Workbench;
use l2d2::world::GripperAction;

fn benches(c: &mut Criterion) {
    let bench = Workbench::new(Scene::builtin_default(), Plugins::new(&PluginsOptions::default()).unwrap());
    // set-table: two objects, two WASM rules (push-contact and grasp-attach) every step.
    let mut env = bench.env("set-table").unwrap();
    let scene = bench.scene();
    let obs = env.reset(3).unwrap();
    let cell = *env.sim.workcell();
    let plan = env.task.expert_plan(&cell, &obs.robot, &obs.objects).unwrap();
    // Record the expert's commands, then replay them: the benchmark measures the simulator.
    let mut follower = KeyframeFollower::new(plan, GripperAction::Open, FollowerGains::default());
    let mut actions: Vec<Action> = Vec::new();
    while !follower.done() && actions.len() < 3000 {
        let a = follower.action(&env.sim.robot_state().tcp);
        env.advance(&a).unwrap();
        actions.push(a);
    }
    let objects = obs.objects.clone();
    let mut g = c.benchmark_group("sim");
    g.throughput(Throughput::Elements(actions.len() as u64));
    g.sample_size(20);
    g.bench_function("set_table_expert_episode_steps", |b| {
        b.iter(|| {
            env.sim.reset(objects.clone()).unwrap();
            for a in &actions {
                env.sim.advance(a).unwrap();
            }
        })
    });
    g.finish();

    let (_, cam) = scene.drawing_camera().unwrap();
    let specs = env.info().objects.clone();
    let pose = Pose3d { q: &obs.q, gripper_opening: obs.robot.gripper_opening, specs: &specs, objects: &obs.objects };
    let full = Renderer::new(scene, cam);
    let small = full.with_camera(cam.with_resolution(270, 202));
    let mut g = c.benchmark_group("render");
    g.sample_size(30);
    g.bench_function("frame_1080x810", |b| b.iter(|| black_box(full.render(black_box(&pose)))));
    g.bench_function("frame_270x202", |b| b.iter(|| black_box(small.render(black_box(&pose)))));
    g.finish();
}

criterion_group!(simulation, benches);
criterion_main!(simulation);
