//! Simulation tests: each dynamics rule, gravity, determinism, the table, the task scorers on
//! hand-made rollouts, and the renderer against the camera model.

use std::sync::Arc;

use nalgebra::{Point3, Translation3, UnitQuaternion, Vector3};

use super::expert::run_expert_env;
use super::*;
use crate::render::{Pose3d, Renderer};
use l2d2_core::world::{Frame, success};
use l2d2_plugin::{Plugins, PluginsOptions};

fn plugins() -> Plugins {
    Plugins::new(&PluginsOptions::default()).expect("built-in plugins load")
}

fn scene() -> Scene {
    Scene::builtin_default()
}

/// The context a command's workbench would give plugins for `s`.
fn host(s: &Scene) -> Arc<l2d2_plugin::HostContext> {
    Arc::new(crate::workbench::host_context(s))
}

fn down() -> UnitQuaternion<f64> {
    UnitQuaternion::from_euler_angles(std::f64::consts::PI, 0.0, 0.0)
}

fn tcp_at(x: f64, y: f64, z: f64) -> Pose {
    Pose::from_parts(Translation3::new(x, y, z), down())
}

/// Drives the TCP to `target` with the gripper as given, for at most `seconds`.
fn drive(env: &mut Env, target: &Pose, gripper: GripperAction, seconds: f64) {
    for _ in 0..(seconds / DT_S) as usize {
        let tcp = env.sim.robot_state().tcp;
        let e = l2d2_core::spatial::pose_error(&tcp, target);
        let v = Vector3::new(e[0], e[1], e[2]) * 4.0;
        let v = if v.norm() > 0.4 { v * (0.4 / v.norm()) } else { v };
        let w = Vector3::new(e[3], e[4], e[5]) * 3.0;
        env.advance(&Action { twist: Twist::new(v, w), gripper }).unwrap();
    }
}

fn cube_env(p: &Plugins, s: &Scene, at: (f64, f64)) -> Env {
    let mut env = Env::new(s, p, &host(s), "lift").unwrap();
    let z = s.table_top_z + 0.025;
    env.reset_with(vec![ObjectState::resting(Pose::translation(at.0, at.1, z))]).unwrap();
    env
}

#[test]
fn grasp_attach_attaches_only_within_distance_and_carries() {
    let (p, s) = (plugins(), scene());
    let mut env = cube_env(&p, &s, (0.1, 0.7));
    // Closing 6 cm above the cube does not pick it up.
    drive(&mut env, &tcp_at(0.1, 0.7, s.table_top_z + 0.085), GripperAction::Open, 3.0);
    drive(&mut env, &tcp_at(0.1, 0.7, s.table_top_z + 0.085), GripperAction::Close, 1.0);
    assert!(!env.sim.state().objects[0].held, "closing away from the cube must not attach it");
    // Nor does coming down with the gripper already closed.
    drive(&mut env, &tcp_at(0.1, 0.7, s.table_top_z + 0.027), GripperAction::Close, 2.0);
    assert!(!env.sim.state().objects[0].held);
    // Open, come down around it, close: attached.
    drive(&mut env, &tcp_at(0.1, 0.7, s.table_top_z + 0.1), GripperAction::Open, 2.0);
    drive(&mut env, &tcp_at(0.1, 0.7, s.table_top_z + 0.027), GripperAction::Open, 2.0);
    drive(&mut env, &tcp_at(0.1, 0.7, s.table_top_z + 0.027), GripperAction::Close, 0.6);
    assert!(env.sim.state().objects[0].held);
    // The fingers stop on the cube.
    assert!((env.sim.state().gripper_opening - 0.05).abs() < 1e-6, "{}", env.sim.state().gripper_opening);
    drive(&mut env, &tcp_at(-0.1, 0.6, s.table_top_z + 0.3), GripperAction::Close, 3.0);
    let cube = env.sim.state().objects[0].position();
    let tcp = env.sim.robot_state().tcp.translation.vector;
    assert!((cube.coords - tcp).norm() < 0.004, "the cube moves with the gripper: {cube} vs {tcp}");
}

#[test]
fn released_objects_fall_to_the_table_or_into_the_bin() {
    let (p, s) = (plugins(), scene());
    let mut env = cube_env(&p, &s, (0.0, 0.6));
    drive(&mut env, &tcp_at(0.0, 0.6, s.table_top_z + 0.027), GripperAction::Open, 3.0);
    drive(&mut env, &tcp_at(0.0, 0.6, s.table_top_z + 0.027), GripperAction::Close, 0.6);
    drive(&mut env, &tcp_at(0.0, 0.6, s.table_top_z + 0.3), GripperAction::Close, 3.0);
    assert!(env.sim.state().objects[0].position().z > s.table_top_z + 0.25);
    drive(&mut env, &tcp_at(0.0, 0.6, s.table_top_z + 0.3), GripperAction::Open, 0.6);
    let c = env.sim.state().objects[0];
    assert!(!c.held);
    assert!((c.position().z - (s.table_top_z + 0.025)).abs() < 1e-6, "landed on the table at {}", c.position().z);

    let mut pp = Env::new(&s, &p, &host(&s), "pick-place").unwrap();
    let obs = pp.reset(0).unwrap();
    let bin = obs.objects[1].position();
    let block = obs.objects[0].position();
    drive(&mut pp, &tcp_at(block.x, block.y, block.z + 0.1), GripperAction::Open, 3.0);
    drive(&mut pp, &tcp_at(block.x, block.y, block.z + 0.002), GripperAction::Open, 2.0);
    drive(&mut pp, &tcp_at(block.x, block.y, block.z + 0.002), GripperAction::Close, 0.6);
    drive(&mut pp, &tcp_at(bin.x, bin.y, s.table_top_z + 0.3), GripperAction::Close, 4.0);
    drive(&mut pp, &tcp_at(bin.x, bin.y, s.table_top_z + 0.3), GripperAction::Open, 1.0);
    let b = pp.sim.state().objects[0].position();
    // Bin floor: bottom + wall 0.01; the block's half height 0.0225.
    assert!((b.z - (s.table_top_z + 0.01 + 0.0225)).abs() < 1e-6, "in the bin at {}", b.z);
    assert!((b.x - bin.x).abs() < 0.01 && (b.y - bin.y).abs() < 0.01);
}

#[test]
fn push_contact_pushes_without_tunnelling_at_full_speed() {
    let (p, s) = (plugins(), scene());
    let cell = s.workcell();
    let info = Env::new(&s, &p, &host(&s), "push").unwrap().info().clone();
    let mut rule = p.dynamics("push-contact", host(&s)).unwrap();
    let bowl = ObjectState::resting(Pose::translation(0.0, 0.7, s.table_top_z + 0.03));
    let low = s.table_top_z + 0.025;
    let robot = |x: f64| RobotState { tcp: tcp_at(x, 0.7, low), gripper_opening: 0.0, gripper_closed: true };
    rule.start(&cell, &info.objects, &[bowl], &robot(-0.2)).unwrap();
    // One step of 35 cm straight through the bowl (35 m/s at 100 Hz): the sweep still catches it.
    let outcome = rule.step(&robot(0.15), DT_S).unwrap();
    assert_eq!(outcome, l2d2_plugin::StepOutcome { changed: 1, claimed: 0 });
    let mut out = Vec::new();
    rule.states(&mut out).unwrap();
    let c = out[0].position();
    let tip = 0.5 * s.gripper.finger_width_m.max(s.gripper.finger_thickness_m);
    assert!(c.x >= 0.15 + 0.08 + tip - 1e-9 - 0.013, "the bowl ends ahead of the fingers: {}", c.x);
    assert!((c.y - 0.7).abs() < 1e-9 && (c.z - bowl.position().z).abs() < 1e-12, "pushed straight along the table");
    // Above the bowl's rim nothing happens.
    let high =
        |x: f64| RobotState { tcp: tcp_at(x, 0.7, s.table_top_z + 0.2), gripper_opening: 0.0, gripper_closed: true };
    rule.start(&cell, &info.objects, &[bowl], &high(-0.2)).unwrap();
    assert_eq!(rule.step(&high(0.2), DT_S).unwrap(), l2d2_plugin::StepOutcome::default());
}

#[test]
fn scoop_collects_when_turned_up_and_spills_when_tipped() {
    let (p, s) = (plugins(), scene());
    let mut env = Env::new(&s, &p, &host(&s), "scoop").unwrap();
    let o = run_expert_env(&mut env, 5).unwrap();
    assert!(success(&o.scores) > 0.999, "{:?}", o.scores);
    let spoon = env.sim.state().objects[0];
    assert!(spoon.fill >= 0.5, "fill {}", spoon.fill);
    let bowl_fill = env.sim.state().objects[1].fill;
    assert!(bowl_fill < 1.0, "the bowl gave up contents: {bowl_fill}");
    // Tip the spoon over: the contents pour out.
    let tcp = env.sim.robot_state().tcp;
    let tipped = Pose::from_parts(tcp.translation, UnitQuaternion::from_euler_angles(0.0, 1.5, 0.0) * down());
    drive(&mut env, &tipped, GripperAction::Close, 3.0);
    assert!(env.sim.state().objects[0].fill < 0.05, "spilled: {}", env.sim.state().objects[0].fill);
    // A spoon dipped with its opening sideways collects nothing.
    let mut env = Env::new(&s, &p, &host(&s), "scoop").unwrap();
    let obs = env.reset(5).unwrap();
    let b = obs.objects[1].position();
    drive(&mut env, &tcp_at(b.x, b.y, s.table_top_z + 0.026 + 0.15), GripperAction::Close, 4.0);
    assert_eq!(env.sim.state().objects[0].fill, 0.0);
}

#[test]
fn same_seed_and_commands_give_bit_identical_trajectories() {
    let (p, s) = (plugins(), scene());
    let run = || {
        let mut env = Env::new(&s, &p, &host(&s), "set-table").unwrap();
        run_expert_env(&mut env, 7).unwrap();
        env.rollout().to_vec()
    };
    let (a, b) = (run(), run());
    assert_eq!(a.len(), b.len());
    let bits = |f: &Frame| {
        let mut v = vec![f.time.to_bits(), f.robot.gripper_opening.to_bits()];
        v.extend(f.robot.tcp.to_homogeneous().iter().map(|x| x.to_bits()));
        for o in &f.objects {
            v.extend(o.pose.to_homogeneous().iter().map(|x| x.to_bits()));
        }
        v
    };
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(bits(x), bits(y));
    }
}

#[test]
fn the_table_stops_the_gripper() {
    let (p, s) = (plugins(), scene());
    let mut env = cube_env(&p, &s, (0.3, 0.9));
    let mut touched = false;
    for _ in 0..300 {
        let a = Action {
            twist: Twist::new(Vector3::new(0.0, 0.0, -0.4), Vector3::new(0.0, 0.0, 0.0)),
            gripper: GripperAction::Open,
        };
        let obs = env.step(&a).unwrap();
        touched |= obs.table_contact;
        let tcp = obs.robot.tcp;
        // The fingertips' lowest corner stays at or above the table top.
        let lowest = [-1.0, 1.0]
            .iter()
            .flat_map(|sx| [-1.0, 1.0].map(move |sy| (*sx, sy)))
            .map(|(sx, sy)| {
                let half = obs.robot.gripper_opening * 0.5 + s.gripper.finger_thickness_m;
                (tcp * Point3::new(sx * half, sy * s.gripper.finger_width_m * 0.5, 0.0)).z
            })
            .fold(f64::INFINITY, f64::min);
        assert!(lowest >= s.table_top_z + TABLE_CLEARANCE_M - 1e-4, "fingers at {lowest}");
    }
    assert!(touched);
    let z = env.sim.robot_state().tcp.translation.vector.z;
    assert!((z - (s.table_top_z + TABLE_CLEARANCE_M)).abs() < 2e-3, "resting on the table: {z}");
}

fn frame(t: f64, tcp: Pose, closed: bool, objects: Vec<ObjectState>) -> Frame {
    Frame {
        time: t,
        robot: RobotState { tcp, gripper_opening: if closed { 0.0 } else { 0.085 }, gripper_closed: closed },
        objects,
    }
}

#[test]
fn scorers_give_the_paper_segments_on_hand_made_rollouts() {
    let (p, s) = (plugins(), scene());
    let cell = s.workcell();
    let ctx = host(&s);
    let top = s.table_top_z;
    let far = tcp_at(0.3, 0.5, 0.4);

    let mut lift = p.task("lift", ctx.clone()).unwrap();
    let cube = |z: f64, held: bool| ObjectState { held, ..ObjectState::resting(Pose::translation(0.0, 0.7, z)) };
    let none = vec![frame(0.0, far, false, vec![cube(top + 0.025, false)])];
    let reach = vec![none[0].clone(), frame(1.0, tcp_at(0.0, 0.7, top + 0.03), true, vec![cube(top + 0.025, false)])];
    let mut both = reach.clone();
    both.push(frame(2.0, tcp_at(0.0, 0.7, top + 0.2), true, vec![cube(top + 0.2, true)]));
    assert_eq!(success(&lift.score(&cell, &none).unwrap()), 0.0);
    assert_eq!(success(&lift.score(&cell, &reach).unwrap()), 0.5);
    assert_eq!(success(&lift.score(&cell, &both).unwrap()), 1.0);

    let mut push = p.task("push", ctx.clone()).unwrap();
    let centre = Point3::new(0.0, 0.675, top + 0.03);
    let bowl = |x: f64, y: f64| ObjectState::resting(Pose::translation(x, y, top + 0.03));
    let r0 = vec![frame(0.0, far, true, vec![bowl(0.25, 0.7)])];
    let r1 = vec![r0[0].clone(), frame(1.0, tcp_at(0.25 - 0.1, 0.7, top + 0.03), true, vec![bowl(0.25, 0.7)])];
    let mut r2 = r1.clone();
    r2.push(frame(3.0, tcp_at(-0.1, 0.675, top + 0.03), true, vec![bowl(centre.x + 0.02, centre.y)]));
    let no_reach_but_moved = vec![r0[0].clone(), frame(1.0, far, true, vec![bowl(centre.x, centre.y)])];
    assert_eq!(success(&push.score(&cell, &r0).unwrap()), 0.0);
    assert_eq!(success(&push.score(&cell, &r1).unwrap()), 0.5);
    assert_eq!(success(&push.score(&cell, &r2).unwrap()), 1.0);
    assert_eq!(success(&push.score(&cell, &no_reach_but_moved).unwrap()), 0.5);

    let mut pp = p.task("pick-place", ctx.clone()).unwrap();
    let bin = ObjectState::resting(Pose::translation(0.28, 0.86, top + 0.06));
    let block =
        |x: f64, y: f64, z: f64, held: bool| ObjectState { held, ..ObjectState::resting(Pose::translation(x, y, z)) };
    let f0 = frame(0.0, far, false, vec![block(-0.2, 0.6, top + 0.0225, false), bin]);
    let f1 = frame(1.0, tcp_at(-0.2, 0.6, top + 0.0225), true, vec![block(-0.2, 0.6, top + 0.0225, false), bin]);
    let f2 = frame(2.0, tcp_at(-0.2, 0.6, top + 0.2), true, vec![block(-0.2, 0.6, top + 0.2, true), bin]);
    let f3 = frame(4.0, tcp_at(0.28, 0.86, top + 0.3), false, vec![block(0.28, 0.86, top + 0.0325, false), bin]);
    let third =
        |r: &[Frame], pp: &mut Box<dyn l2d2_plugin::Task>| (success(&pp.score(&cell, r).unwrap()) * 3.0).round() as i32;
    assert_eq!(third(std::slice::from_ref(&f0), &mut pp), 0);
    assert_eq!(third(&[f0.clone(), f1.clone()], &mut pp), 1);
    assert_eq!(third(&[f0.clone(), f1.clone(), f2.clone()], &mut pp), 2);
    assert_eq!(third(&[f0, f1, f2, f3], &mut pp), 3);

    let mut st = p.task("set-table", ctx.clone()).unwrap();
    let can =
        |x: f64, y: f64, z: f64, held: bool| ObjectState { held, ..ObjectState::resting(Pose::translation(x, y, z)) };
    let can_z = top + 0.055;
    let g0 = frame(0.0, far, false, vec![bowl(0.25, 0.7), can(-0.32, 0.84, can_z, false)]);
    let g1 = frame(1.0, tcp_at(0.15, 0.7, top + 0.03), true, vec![bowl(0.25, 0.7), can(-0.32, 0.84, can_z, false)]);
    let g2 = frame(3.0, tcp_at(-0.1, 0.675, top + 0.03), false, vec![bowl(0.0, 0.675), can(-0.32, 0.84, can_z, false)]);
    let g3 = frame(5.0, tcp_at(-0.32, 0.84, top + 0.07), true, vec![bowl(0.0, 0.675), can(-0.32, 0.84, can_z, false)]);
    let g4 =
        frame(6.0, tcp_at(-0.32, 0.84, top + 0.25), true, vec![bowl(0.0, 0.675), can(-0.32, 0.84, top + 0.2, true)]);
    let g5 = frame(9.0, far, false, vec![bowl(0.0, 0.675), can(0.0, 0.675 - 0.16, can_z, false)]);
    let sc = |r: &[Frame], st: &mut Box<dyn l2d2_plugin::Task>| success(&st.score(&cell, r).unwrap());
    assert!((sc(std::slice::from_ref(&g0), &mut st) - 0.0).abs() < 1e-12);
    assert!((sc(&[g0.clone(), g1.clone()], &mut st) - 0.25).abs() < 1e-12);
    assert!((sc(&[g0.clone(), g1.clone(), g2.clone()], &mut st) - 0.5).abs() < 1e-12);
    assert!((sc(&[g0.clone(), g1.clone(), g2.clone(), g3.clone()], &mut st) - (0.5 + 1.0 / 6.0)).abs() < 1e-12);
    assert!(
        (sc(&[g0.clone(), g1.clone(), g2.clone(), g3.clone(), g4.clone()], &mut st) - (0.5 + 2.0 / 6.0)).abs() < 1e-12
    );
    assert!((sc(&[g0, g1, g2, g3, g4, g5], &mut st) - 1.0).abs() < 1e-12);

    let mut sp = p.task("scoop", ctx).unwrap();
    let grasp = Pose::from_parts(
        Translation3::new(0.0, 0.0, 0.15),
        UnitQuaternion::from_euler_angles(std::f64::consts::PI, 0.0, 0.0),
    );
    let spoon =
        |at: Point3<f64>, fill: f64| ObjectState { pose: Pose::translation(at.x, at.y, at.z), held: true, grasp, fill };
    let b = ObjectState { fill: 1.0, ..ObjectState::resting(Pose::translation(0.1, 0.7, top + 0.035)) };
    let h0 = frame(0.0, far, true, vec![spoon(Point3::new(0.3, 0.5, 0.25), 0.0), b]);
    let h1 = frame(1.0, far, true, vec![spoon(Point3::new(0.1, 0.7, top + 0.02), 0.0), b]);
    let h2 = frame(2.0, far, true, vec![spoon(Point3::new(0.1, 0.7, top + 0.15), 0.9), b]);
    assert_eq!(success(&sp.score(&cell, std::slice::from_ref(&h0)).unwrap()), 0.0);
    assert_eq!(success(&sp.score(&cell, &[h0.clone(), h1.clone()]).unwrap()), 0.5);
    assert_eq!(success(&sp.score(&cell, &[h0, h1, h2]).unwrap()), 1.0);
}

#[test]
fn objects_appear_where_the_camera_projects_them_and_occluded_ones_are_hidden() {
    let (p, s) = (plugins(), scene());
    let (_, cam) = s.camera_by_name_or_index(Some("front")).unwrap();
    let renderer = Renderer::new(&s, cam);
    let env = Env::new(&s, &p, &host(&s), "pick-place").unwrap();
    let specs = env.info().objects.clone();
    let top = s.table_top_z;
    // A block in the open, and a bin far away.
    let block = ObjectState::resting(Pose::translation(-0.2, 0.75, top + 0.0225));
    let bin = ObjectState::resting(Pose::translation(0.3, 0.9, top + 0.06));
    let img = renderer.render(&Pose3d { q: &s.home, gripper_opening: 0.085, specs: &specs, objects: &[block, bin] });
    let px = cam.project(&block.position()).pixel().unwrap();
    let c = img.color[px.v as usize * img.width as usize + px.u as usize];
    assert!(c[0] > 150 && c[1] > 120 && c[2] < 60, "the block's yellow at its projection, found {c:?}");
    // The same block under the table top (the top is nearer the camera): hidden.
    let behind = ObjectState::resting(Pose::translation(0.0, 0.7, top - 0.2));
    let img2 = renderer.render(&Pose3d { q: &s.home, gripper_opening: 0.085, specs: &specs, objects: &[behind, bin] });
    let hidden = cam.project(&behind.position()).pixel().unwrap();
    let c2 = img2.color[hidden.v as usize * img2.width as usize + hidden.u as usize];
    let table = crate::render::palette::TABLE;
    assert!(
        (0..3).all(|k| c2[k] <= table[k] && c2[k] as f32 >= table[k] as f32 * 0.35),
        "the table top hides the block, found {c2:?}"
    );
    let yellow = img2.color.iter().filter(|c| c[0] > 150 && c[1] > 120 && c[2] < 60).count();
    assert!(yellow < 20, "{yellow} yellow pixels visible");
}

#[test]
fn link_contacts_are_found_with_parry() {
    let s = scene();
    let world = CollisionWorld::new(&s);
    let spec = l2d2_core::world::ObjectSpec {
        name: "box".into(),
        prompt: "red box".into(),
        shape: l2d2_core::world::Shape::Box { size: [0.3, 0.3, 0.3] },
        color: [200, 30, 30],
        movable: true,
    };
    // At home nothing touches.
    let far = ObjectState::resting(Pose::translation(0.4, 1.0, s.table_top_z + 0.15));
    assert!(world.contacts(&s.robot, &s.home, std::slice::from_ref(&spec), &[far]).is_empty());
    // A box around the wrist touches the wrist links.
    let wrist = s.robot.fk_tcp(&s.home).translation.vector;
    let around = ObjectState::resting(Pose::translation(wrist.x, wrist.y, wrist.z + 0.15));
    let c = world.contacts(&s.robot, &s.home, std::slice::from_ref(&spec), &[around]);
    assert!(c.iter().any(|r| r.a.starts_with("wrist") && r.b == "box" && r.depth > 0.0), "{c:?}");
    // The shoulder folded down drives the arm into the table.
    let mut q = s.home.clone();
    q[1] = 0.6;
    let c = world.contacts(&s.robot, &q, &[], &[]);
    assert!(c.iter().any(|r| r.b == "table"), "{c:?}");
}
