//! The plugin boundary: per-call cost of a WASM dynamics step for a 5-object scene against the
//! same rule compiled natively into the engine, and what loading a component costs (cold
//! compile, from the serialized cache, instantiation of a pre-linked component).

use std::hint::black_box;
use std::sync::Arc;

use criterion::{Criterion, criterion_group, criterion_main};
use l2d2::plugin::host::probe;
use l2d2::plugin::{DynamicsRule, PluginError, PluginKind, Plugins, PluginsOptions, StepOutcome};
use l2d2::scene::Scene;
use l2d2::spatial::Pose;
use l2d2::world::{ObjectSpec, ObjectState, RobotState, Shape, Workcell};
use nalgebra::{Translation3, UnitQuaternion, Vector3};

/// grasp-attach written natively against the engine's trait: the same rule as the plugin.
struct NativeGraspAttach {
    specs: Vec<ObjectSpec>,
    states: Vec<ObjectState>,
}

impl DynamicsRule for NativeGraspAttach {
    fn name(&self) -> &str {
        "grasp-attach-native"
    }
    fn start(
        &mut self,
        _c: &Workcell,
        specs: &[ObjectSpec],
        states: &[ObjectState],
        _r: &RobotState,
    ) -> Result<(), PluginError> {
        self.specs = specs.to_vec();
        self.states = states.to_vec();
        Ok(())
    }
    fn set_states(&mut self, states: &[ObjectState]) -> Result<(), PluginError> {
        self.states.copy_from_slice(states);
        Ok(())
    }
    fn step(&mut self, robot: &RobotState, _dt: f64) -> Result<StepOutcome, PluginError> {
        let mut changed = 0u64;
        let holding = self.states.iter().any(|s| s.held);
        let x = robot.tcp.rotation * Vector3::x();
        for (i, (spec, s)) in self.specs.iter().zip(self.states.iter_mut()).enumerate() {
            if s.held {
                s.pose = robot.tcp * s.grasp;
                if !robot.gripper_closed {
                    s.held = false;
                    changed |= 1 << i;
                }
                continue;
            }
            if !spec.movable || holding || !robot.gripper_closed {
                continue;
            }
            let width = l2d2::sim::width_along(&spec.shape, &s.pose, &x);
            if robot.gripper_opening + 1e-9 < 0.5 * width {
                continue;
            }
            let local = s.pose.inverse_transform_point(&robot.tcp.translation.vector.into());
            let h = spec.shape.half_extents();
            let q = Vector3::new(local.x.abs() - h.x, local.y.abs() - h.y, local.z.abs() - h.z);
            let d = q.map(|v| v.max(0.0)).norm() + q.max().min(0.0);
            if d < 0.02 {
                s.held = true;
                s.grasp = robot.tcp.inverse() * s.pose;
                changed |= 1 << i;
            }
        }
        Ok(StepOutcome { changed, claimed: 0 })
    }
    fn states(&mut self, out: &mut Vec<ObjectState>) -> Result<(), PluginError> {
        out.clear();
        out.extend_from_slice(&self.states);
        Ok(())
    }
}

fn five_objects(cell: &Workcell) -> (Vec<ObjectSpec>, Vec<ObjectState>) {
    let specs: Vec<ObjectSpec> = (0..5)
        .map(|i| ObjectSpec {
            name: format!("block-{i}"),
            prompt: "red block".into(),
            shape: Shape::Box { size: [0.05, 0.05, 0.05] },
            color: [200, 30, 30],
            movable: true,
        })
        .collect();
    let states = (0..5)
        .map(|i| ObjectState::resting(Pose::translation(-0.3 + 0.15 * i as f64, 0.7, cell.table_top_z + 0.025)))
        .collect();
    (specs, states)
}

fn robot(x: f64, z: f64, closed: bool) -> RobotState {
    RobotState {
        tcp: Pose::from_parts(
            Translation3::new(x, 0.7, z),
            UnitQuaternion::from_euler_angles(std::f64::consts::PI, 0.0, 0.0),
        ),
        gripper_opening: if closed { 0.05 } else { 0.085 },
        gripper_closed: closed,
    }
}

fn bench_rule(c: &mut Criterion, label: &str, rule: &mut dyn DynamicsRule, cell: &Workcell) {
    let (specs, states) = five_objects(cell);
    let top = cell.table_top_z;
    // Resting: the gripper moves above the objects; nothing changes.
    rule.start(cell, &specs, &states, &robot(0.0, top + 0.3, false)).unwrap();
    let mut k = 0u64;
    c.bench_function(&format!("dynamics_step_5_objects_resting/{label}"), |b| {
        b.iter(|| {
            k += 1;
            let r = robot(-0.2 + (k % 100) as f64 * 0.004, top + 0.3, false);
            black_box(rule.step(black_box(&r), 0.01).unwrap())
        })
    });
    // Carrying: one object held; every step moves it and the engine reads the states back.
    rule.start(cell, &specs, &states, &robot(-0.3, top + 0.025, false)).unwrap();
    rule.step(&robot(-0.3, top + 0.025, true), 0.01).unwrap();
    let mut out = Vec::new();
    c.bench_function(&format!("dynamics_step_5_objects_carrying/{label}"), |b| {
        b.iter(|| {
            k += 1;
            let r = robot(-0.3, top + 0.025 + (k % 100) as f64 * 0.002, true);
            let outcome = rule.step(black_box(&r), 0.01).unwrap();
            if outcome.changed != 0 {
                rule.states(&mut out).unwrap();
            }
            black_box(&out);
        })
    });
}

fn benches(c: &mut Criterion) {
    let scene = Scene::builtin_default();
    let cell = scene.workcell();
    let plugins = Plugins::new(&PluginsOptions::default()).unwrap();
    let ctx = Arc::new(l2d2::workbench::host_context(&scene));
    let mut wasm = plugins.dynamics("grasp-attach", ctx.clone()).unwrap();
    bench_rule(c, "wasm", wasm.as_mut(), &cell);
    let mut native = NativeGraspAttach { specs: vec![], states: vec![] };
    bench_rule(c, "native", &mut native, &cell);

    let entry = plugins.registry.find(PluginKind::Dynamics, "grasp-attach").unwrap().clone();
    let host = plugins.host();
    let mut g = c.benchmark_group("component");
    g.sample_size(10);
    g.bench_function("compile_cold", |b| b.iter(|| black_box(probe::compile(host, &entry).unwrap())));
    let compiled = probe::compile(host, &entry).unwrap();
    let bytes = probe::serialize(&compiled);
    g.sample_size(50);
    g.bench_function("load_from_cache", |b| b.iter(|| black_box(probe::deserialize(host, &bytes).unwrap())));
    let ready = probe::link_dynamics(host, &compiled).unwrap();
    g.bench_function("instantiate_prelinked", |b| b.iter(|| probe::instantiate(host, &ready).unwrap()));
    g.finish();
}

criterion_group!(plugins, benches);
criterion_main!(plugins);
