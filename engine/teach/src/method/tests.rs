//! Learning-from-drawings tests: f_phi learns a projection and is improved by fine-tuning on
//! task states; aggregation turns a hand-made drawing into the expected states, actions and
//! object motion; behaviour cloning fits a small dataset; checkpoints round-trip.

use l2d2_workcell::workbench::Workbench;

use nalgebra::{Point3, Vector3};

use crate::aggregate::Aggregator;
use l2d2_core::camera::Pixel;
use l2d2_core::demo::{DemoState, Demonstration, ImageSize, ObjectFeature, RowOptions, Rows, Source, ZERO_ACTION_ROWS};
use l2d2_core::scene::Scene;
use l2d2_core::sketch::{Drawing, GripperEvent, ImageRef, Smoothing};
use l2d2_core::spatial::Aabb;
use l2d2_core::world::GripperAction;
use l2d2_learn::mapping::{MapScratch, MappingConfig, MappingNet, PixelPairs};
use l2d2_learn::policy::{Policy, PolicyConfig, PolicyScratch};
use l2d2_plugin::{Plugins, PluginsOptions};

fn scene() -> Scene {
    Scene::builtin_default()
}

fn quick_mapping() -> MappingConfig {
    MappingConfig { steps: 2000, ..MappingConfig::default() }
}

/// A thin slab over the table: every pixel has one position, so f_phi can invert the camera.
fn slab() -> Aabb {
    Aabb::new(Point3::new(-0.4, 0.4, 0.02), Point3::new(0.4, 0.95, 0.03))
}

#[test]
fn the_mapping_learns_a_known_projection() {
    let s = scene();
    let cam = s.candidate("front-high").unwrap();
    let pairs = PixelPairs::synthetic(&cam, &slab(), 6000, 1);
    assert_eq!(pairs.len(), 6000);
    let net = MappingNet::train(&pairs, &quick_mapping(), None, 1).unwrap();
    let r = net.evaluate(&cam, &slab(), 2000, 2);
    assert!(r.mean_error_mm < 6.0, "mean error {} mm", r.mean_error_mm);
    assert!(r.p95_error_mm < 15.0, "p95 {} mm", r.p95_error_mm);
    // Over the full working region depth is ambiguous; the learned mapping still loses no more
    // of W's variance than the linear figure (paper Eq. 9).
    let (_, main) = s.drawing_camera().unwrap();
    let w = MappingNet::train(
        &PixelPairs::synthetic(&main, &s.workspace, 6000, 3),
        &quick_mapping(),
        Some(&s.workspace),
        3,
    )
    .unwrap();
    let rw = w.evaluate(&main, &s.workspace, 3000, 4);
    assert!(rw.i_loss_nonlinear <= rw.i_loss_linear + 0.01, "{rw:?}");
    assert!(rw.mean_error_mm > r.mean_error_mm, "depth ambiguity costs accuracy: {rw:?}");
}

#[test]
fn fine_tuning_reduces_the_error_on_task_states() {
    let s = scene();
    let (_, cam) = s.drawing_camera().unwrap();
    let net =
        MappingNet::train(&PixelPairs::synthetic(&cam, &s.workspace, 6000, 5), &quick_mapping(), Some(&s.workspace), 5)
            .unwrap();
    // Task states: TCP positions on straight paths from home down to objects on the table.
    let home = s.robot.fk_tcp(&s.home).translation.vector;
    let task_pairs = |seed: u64| {
        let mut rng = l2d2_core::rng::Rng::new(seed);
        let mut p = PixelPairs::default();
        for _ in 0..15 {
            let goal = Vector3::new(rng.range(-0.35, 0.35), rng.range(0.45, 0.9), 0.03);
            for k in 0..40 {
                let x: Point3<f64> = (home + (goal - home) * (k as f64 / 39.0)).into();
                if let Some(px) = cam.project(&x).pixel() {
                    p.pixels.push(px);
                    p.positions.push(x);
                }
            }
        }
        p
    };
    let error = |m: &MappingNet, pairs: &PixelPairs| {
        let mut sc = MapScratch::default();
        pairs.pixels.iter().zip(&pairs.positions).map(|(px, x)| (m.map(px, &mut sc).0 - x).norm()).sum::<f64>()
            / pairs.len() as f64
    };
    let held_out = task_pairs(99);
    let before = error(&net, &held_out);
    let tuned = net.fine_tune(&task_pairs(7), 7).unwrap();
    let after = error(&tuned, &held_out);
    assert!(after < 0.8 * before, "fine-tuning on task states: {:.1} mm -> {:.1} mm", before * 1e3, after * 1e3);
}

/// What the hand-made drawings' aggregation needs: lift's workcell seen by the front-high
/// camera, f_phi trained on the slab, lift's objects and its grasp rule.
struct HandBench {
    cam: l2d2_core::camera::Camera,
    net: MappingNet,
    cell: l2d2_core::world::Workcell,
    specs: Vec<l2d2_core::world::ObjectSpec>,
    rules: l2d2_workcell::sim::RuleChain,
}

impl HandBench {
    /// An aggregator over this bench for the one tracked cube, without smoothing.
    fn aggregator<'a>(&'a mut self, points: usize, lifting: crate::aggregate::Lifting<'a>) -> Aggregator<'a> {
        Aggregator {
            mapping: &self.net,
            camera: &self.cam,
            cell: &self.cell,
            specs: &self.specs,
            tracked: &[0],
            fills: &[],
            rules: &mut self.rules,
            points,
            smoothing: Smoothing { window: 1, order: 0 },
            lifting,
        }
    }
}

fn hand_bench() -> HandBench {
    let s = scene();
    let bench = Workbench::new(s.clone(), Plugins::new(&PluginsOptions::default()).unwrap());
    let cam = s.candidate("front-high").unwrap();
    let net = MappingNet::train(&PixelPairs::synthetic(&cam, &slab(), 6000, 11), &quick_mapping(), None, 11).unwrap();
    let env = bench.env("lift").unwrap();
    let specs = env.info().objects.clone();
    let rules = l2d2_workcell::sim::RuleChain::new(vec![bench.dynamics("grasp-attach").unwrap()]);
    HandBench { cam, net, cell: s.workcell(), specs, rules }
}

/// A drawing on the 1080 x 810 image with the close button pressed at stroke point `close_at`.
fn hand_drawing(stroke: Vec<Pixel>, close_at: usize) -> Drawing {
    Drawing::new(
        ImageRef { id: "hand".into(), width: 1080, height: 810 },
        stroke,
        vec![],
        vec![GripperEvent { index: close_at, action: GripperAction::Close }],
    )
    .unwrap()
}

#[test]
fn aggregation_of_a_hand_made_drawing() {
    let mut bench = hand_bench();
    let cam = bench.cam;
    // A straight stroke on the slab from A to the cube at B, closing there, then on to C.
    let (a, b, c) = (Point3::new(-0.2, 0.6, 0.025), Point3::new(0.0, 0.7, 0.025), Point3::new(0.2, 0.8, 0.025));
    let (pa, pb, pc) =
        (cam.project(&a).pixel().unwrap(), cam.project(&b).pixel().unwrap(), cam.project(&c).pixel().unwrap());
    let stroke = vec![pa, pb, pc];
    let d = hand_drawing(stroke, 1);
    let mut agg = bench.aggregator(21, crate::aggregate::Lifting::Mapping);
    let demo = agg.aggregate(&d, &[pb], &[]).unwrap();
    assert_eq!(demo.states.len(), 21);
    // Evenly spaced in the image, so not exactly in 3D: check the ends, the middle and the order.
    assert!((demo.states[0].tcp - a).norm() < 0.015, "{}", demo.states[0].tcp);
    assert!((demo.states[20].tcp - c).norm() < 0.015, "{}", demo.states[20].tcp);
    assert!(demo.states.windows(2).all(|w| w[1].tcp.x > w[0].tcp.x && w[1].tcp.y > w[0].tcp.y));
    // The gripper is open before the cube and closed from it on.
    let first_closed = demo.states.iter().position(|s| s.closed).unwrap();
    let at_b = (pa.distance(&pb) / (pa.distance(&pb) + pb.distance(&pc)) * 20.0).round() as usize;
    assert_eq!(first_closed, at_b);
    assert!(demo.states[first_closed..].iter().all(|s| s.closed));
    // The cube, attached by the rule at B, moves with the gripper towards C.
    let cube_start = demo.states[0].objects[0].position;
    let cube_end = demo.states[20].objects[0].position;
    assert!((cube_start - b).norm() < 0.015, "cube starts at f_phi(B): {cube_start}");
    assert!((cube_end - c).norm() < 0.03, "cube ends with the gripper near C: {cube_end}");
    assert!((demo.states[5].objects[0].position - cube_start).norm() < 1e-9, "before the grasp the cube stays put");
    // Rows: actions are state differences, then ten zero actions.
    let rows =
        Rows::of(std::slice::from_ref(&demo), ImageSize { width: 1080.0, height: 810.0 }, &RowOptions::next_state());
    assert_eq!(rows.rows, 20 + ZERO_ACTION_ROWS);
    let t = &rows.targets;
    for k in 0..20 {
        let dp = demo.states[k + 1].tcp - demo.states[k].tcp;
        assert!((f64::from(t[k * 7]) - dp.x).abs() < 1e-6 && (f64::from(t[k * 7 + 2]) - dp.z).abs() < 1e-6);
        assert_eq!(t[k * 7 + 6], if demo.states[k + 1].closed { 1.0 } else { 0.0 });
    }
    assert!(t[20 * 7..].chunks(7).all(|r| r[..6].iter().all(|v| *v == 0.0) && r[6] == 1.0));
    // A drawing on another image size is refused.
    let other =
        Drawing::new(ImageRef { id: "x".into(), width: 640, height: 480 }, vec![Pixel::new(1.0, 1.0)], vec![], vec![])
            .unwrap();
    let e = agg.aggregate(&other, &[pb], &[]).unwrap_err();
    assert!(e.to_string().contains("640 x 480"), "{e}");
}

#[test]
fn anchored_aggregation_puts_the_stroke_at_the_recorded_heights_and_speed() {
    use crate::anchor::{StageProfile, TcpSample};
    // The mapping knows nothing of heights: it was trained on the slab only.
    let mut bench = hand_bench();
    let (cam, cell, half) = (bench.cam, bench.cell, bench.specs[0].shape.half_extents().z);
    // A recording: at 0.25 m height over to the cube at 0.2 m/s, close, lift at 0.1 m/s.
    let recording = |x0: f64| -> Vec<TcpSample> {
        let mut r = Vec::new();
        for i in 0..=150 {
            let f = f64::from(i) / 150.0;
            let p = Point3::new(x0 + 0.3 * f, 0.7, 0.25 - 0.2 * f);
            r.push(TcpSample { time_s: 0.01 * f64::from(i), position: p, closed: false });
        }
        for i in 1..=150 {
            let p = Point3::new(x0 + 0.3, 0.7, 0.05 + 0.15 * f64::from(i) / 150.0);
            r.push(TcpSample { time_s: 1.5 + 0.01 * f64::from(i), position: p, closed: true });
        }
        r
    };
    let profile = StageProfile::fit(&[recording(-0.35), recording(-0.25)], &cam).unwrap();
    // The drawing: the same path (x from -0.3 to 0), seen only as pixels and a close mark.
    let truth: Vec<Point3<f64>> = (0..=20)
        .map(|i| {
            let f = f64::from(i) / 20.0;
            Point3::new(-0.3 + 0.3 * f, 0.7, 0.25 - 0.2 * f)
        })
        .chain((1..=10).map(|i| Point3::new(0.0, 0.7, 0.05 + 0.15 * f64::from(i) / 10.0)))
        .collect();
    let stroke: Vec<Pixel> = truth.iter().map(|p| cam.project(p).pixel().unwrap()).collect();
    let d = hand_drawing(stroke, 20);
    let cube = cam.project(&Point3::new(0.0, 0.7, 0.025)).pixel().unwrap();
    let mut agg = bench.aggregator(60, crate::aggregate::Lifting::Anchored { profile: &profile, step_s: 0.06 });
    let demo = agg.aggregate(&d, &[cube], &[]).unwrap();
    // 1.5 s of approach and 1.5 s of lift at 60 ms a state: about 50 states, not 60.
    assert!((45..=56).contains(&demo.states.len()), "{} states", demo.states.len());
    let grasp = demo.states.iter().position(|s| s.closed).unwrap();
    let g = demo.states[grasp].tcp;
    assert!((g - Point3::new(0.0, 0.7, 0.05)).norm() < 0.02, "grasp at {g}");
    // (The first closed state is the recording's first closed moment, a step into the lift.)
    assert!((g.z - 0.05).abs() < 0.0015, "at the recorded grasp height: {g}");
    let top = demo.states.last().unwrap().tcp;
    assert!((top - Point3::new(0.0, 0.7, 0.2)).norm() < 0.02, "lifted to {top}");
    // The cube starts on the table (its ray at its resting height) and is lifted with the gripper.
    let start = demo.states[0].rule_objects[0];
    assert!((start.z - (cell.table_top_z + half)).abs() < 1e-9 && (start.x.abs() < 0.01), "cube at {start}");
    let end = demo.states.last().unwrap().rule_objects[0];
    assert!(end.z > start.z + 0.1, "the cube is lifted: {start} -> {end}");
}

#[test]
fn the_task_test_scores_a_reconstruction_and_only_passing_ones_are_taught() {
    // Push's bowl 0.25 m from the workspace's centre; a closed-gripper stroke on the slab
    // pushes it home when aimed through its centre, and slides off it when 40 mm to the side.
    let s = scene();
    let bench = Workbench::new(s.clone(), Plugins::new(&PluginsOptions::default()).unwrap());
    let cam = s.candidate("front-high").unwrap();
    let net = MappingNet::train(&PixelPairs::synthetic(&cam, &slab(), 6000, 11), &quick_mapping(), None, 11).unwrap();
    let specs = bench.env("push").unwrap().info().objects.clone();
    let cell = s.workcell();
    let w = &cell.workspace;
    let centre = Point3::new(0.5 * (w.min.x + w.max.x), 0.5 * (w.min.y + w.max.y), 0.025);
    let bowl = centre + Vector3::new(0.25, 0.0, 0.0);
    let mut task = bench.task("push").unwrap();
    let mut push = |side: f64| {
        let off = Vector3::new(0.0, side, 0.0);
        let (from, to) = (bowl + Vector3::new(0.13, 0.0, 0.0) + off, centre + Vector3::new(0.09, 0.0, 0.0) + off);
        let stroke: Vec<Pixel> =
            (0..=10).map(|i| cam.project(&(from + (to - from) * (f64::from(i) / 10.0))).pixel().unwrap()).collect();
        let mut d = hand_drawing(stroke, 0);
        d.image.id = format!("side-{side}");
        let mut rules = l2d2_workcell::sim::RuleChain::new(vec![bench.dynamics("push-contact").unwrap()]);
        let mut agg = Aggregator {
            mapping: &net,
            camera: &cam,
            cell: &cell,
            specs: &specs,
            tracked: &[0],
            fills: &[],
            rules: &mut rules,
            points: 60,
            smoothing: Smoothing { window: 1, order: 0 },
            lifting: crate::aggregate::Lifting::Mapping,
        };
        let (demo, frames) = agg.aggregate_recorded(&d, &[cam.project(&bowl).pixel().unwrap()], &[]).unwrap();
        assert_eq!(frames.len(), demo.states.len());
        assert!(
            frames
                .iter()
                .zip(&demo.states)
                .all(|(f, s)| (Point3::from(f.robot.tcp.translation.vector) - s.tcp).norm() < 1e-9)
        );
        let end = frames.last().unwrap().objects[0].position();
        let drawn = super::DrawnScene {
            drawing: d,
            object_pixels: vec![],
            untracked: vec![],
            scene: vec![],
            intent: super::Intent::default(),
        };
        (l2d2_core::world::success(&task.score(&cell, &frames).unwrap()), end, demo, drawn)
    };
    let (home, end_home, good, good_drawing) = push(0.0);
    let (off, end_off, bad, bad_drawing) = push(0.04);
    assert!((end_home - centre).xy().norm() < 0.05, "pushed home: {end_home}");
    assert_eq!(home, 1.0);
    assert!((end_off - centre).xy().norm() > 0.1, "slid off: {end_off}");
    assert_eq!(off, 0.5, "reached, not pushed home");
    // The failing one is named; it is left out only when MIN_PASSING others pass.
    let many: Vec<_> = (0..super::MIN_PASSING).map(|_| (good.clone(), Some(home))).collect();
    let mut scored = many.clone();
    scored.push((bad.clone(), Some(off)));
    let mut drawings = vec![good_drawing; super::MIN_PASSING];
    drawings.push(bad_drawing);
    let (kept, failing) = super::passing(&scored, &drawings);
    assert_eq!(kept.len(), super::MIN_PASSING);
    assert_eq!(failing, super::FailingDrawings { images: vec!["side-0.04".into()], left_out: true });
    let (kept, failing) = super::passing(&scored[super::MIN_PASSING - 1..], &drawings[super::MIN_PASSING - 1..]);
    assert_eq!((kept, failing.left_out), (vec![good.clone(), bad.clone()], false));
    assert_eq!(failing.images, vec!["side-0.04".to_string()]);
    // Unscored reconstructions (the other methods) all pass.
    let (kept, failing) = super::passing(&[(good, None), (bad, None)], &drawings[super::MIN_PASSING - 1..]);
    assert_eq!((kept.len(), failing.is_empty()), (2, true));
}

fn toy_demos() -> Vec<Demonstration> {
    // Go from x = -0.2 to the object's x, then close.
    (0..6)
        .map(|k| {
            let target = -0.1 + 0.04 * k as f64;
            let obj = ObjectFeature {
                pixel: Pixel::new(500.0 + 100.0 * target, 400.0),
                position: Point3::new(target, 0.7, 0.03),
            };
            let mut states: Vec<DemoState> = (0..=20)
                .map(|i| {
                    let x = -0.2 + (target + 0.2) * i as f64 / 20.0;
                    DemoState {
                        tcp: Point3::new(x, 0.7, 0.1),
                        rotation: [0.0; 3],
                        closed: false,
                        objects: vec![obj],
                        rule_objects: vec![],
                    }
                })
                .collect();
            let last = states.last().unwrap().clone();
            states.push(DemoState { closed: true, ..last });
            Demonstration { states, source: Source::Physical }
        })
        .collect()
}

/// A small policy's settings and the toy demonstrations' rows for it.
fn toy_rows() -> (PolicyConfig, Rows) {
    let image = ImageSize { width: 1080.0, height: 810.0 };
    let cfg = PolicyConfig {
        hidden: vec![64, 64],
        ensemble: 2,
        steps: 1500,
        batch_size: 64,
        lookahead: 1,
        perturbed_copies: 0,
        ..PolicyConfig::default()
    };
    let rows = Rows::of(&toy_demos(), image, &cfg.rows(0));
    (cfg, rows)
}

#[test]
fn columns_the_rows_hold_constant_do_not_amplify_noise() {
    // The toy object's image row v (input 9) and its y and z never change, as a fixed bin's
    // pixel never changes in drawings. Perception noise of 1.5 px on it later must move the
    // action by little: before the floor on standard deviations it reached the net 3700
    // deviations wide.
    let (cfg, rows) = toy_rows();
    let ni = rows.inputs.len() / rows.rows;
    let (policy, _) = Policy::train(&rows, &cfg, 3, |_| {}).unwrap();
    assert!(policy.x_norm.std[9] >= l2d2_learn::policy::INPUT_STD_FLOOR, "{:?}", policy.x_norm.std);
    let mut sc = PolicyScratch::default();
    let mut worst = 0.0f64;
    for r in 0..rows.rows {
        let mut x = rows.inputs[r * ni..(r + 1) * ni].to_vec();
        x[9] += if r % 2 == 0 { 1.5 } else { -1.5 } * 2.0 / 810.0;
        let a = policy.act(&x, &mut sc);
        worst = worst.max((a.displacement[0] - f64::from(rows.targets[r * 7])).abs());
    }
    assert!(worst < 0.015, "largest x error {worst} m with 1.5 px of noise on a constant column (steps are 5 mm)");
    // A policy trained in two stages is standardised over both stages' rows.
    let mut second = rows.clone();
    for r in 0..second.rows {
        second.inputs[r * ni + 9] += 0.01 * (r % 3) as f32;
    }
    let both = Policy::untrained(&[&rows, &second], &cfg, 3).unwrap();
    let mean9 = (0..rows.rows).map(|r| rows.inputs[r * ni + 9] + second.inputs[r * ni + 9]).sum::<f32>()
        / (2 * rows.rows) as f32;
    assert!((both.x_norm.mean[9] - mean9).abs() < 1e-5, "{} vs {mean9}", both.x_norm.mean[9]);
    assert_eq!(both.x_norm.mean[0], policy.x_norm.mean[0]);
}

#[test]
fn behaviour_cloning_fits_a_small_dataset_and_checkpoints_round_trip() {
    let (cfg, rows) = toy_rows();
    let (policy, report) = Policy::train(&rows, &cfg, 3, |_| {}).unwrap();
    assert!(report.final_loss < 0.05, "loss {}", report.final_loss);
    let mut sc = PolicyScratch::default();
    let (ni, mut worst, mut wrong) = (rows.inputs.len() / rows.rows, 0.0f64, 0);
    for r in 0..rows.rows {
        let a = policy.act(&rows.inputs[r * ni..(r + 1) * ni], &mut sc);
        worst = worst.max((a.displacement[0] - f64::from(rows.targets[r * 7])).abs());
        if (a.close_probability > 0.5) != (rows.targets[r * 7 + 6] > 0.5) {
            wrong += 1;
        }
    }
    assert!(worst < 0.004, "largest x error {worst} m (steps are about 5 mm)");
    assert!(wrong <= rows.rows / 50, "{wrong} gripper labels wrong of {}", rows.rows);
    // Round trips.
    let dir = std::env::temp_dir().join(format!("l2d2-policy-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    policy.save(&dir.join("policy.bpk")).unwrap();
    let back = Policy::load(&dir.join("policy.bpk")).unwrap();
    assert_eq!(back, policy);
    let s = scene();
    let (_, cam) = s.drawing_camera().unwrap();
    let net = MappingNet::train(
        &PixelPairs::synthetic(&cam, &s.workspace, 1000, 1),
        &MappingConfig { steps: 50, ..MappingConfig::default() },
        Some(&s.workspace),
        1,
    )
    .unwrap();
    net.save(&dir.join("mapping.bpk")).unwrap();
    let back = MappingNet::load(&dir.join("mapping.bpk")).unwrap();
    assert_eq!(back, net);
    let mut a = MapScratch::default();
    let px = Pixel::new(500.0, 400.0);
    assert_eq!(back.map(&px, &mut a), net.map(&px, &mut a));
    // Edited or mismatched files are refused with the file and the field, not a panic later.
    let meta = dir.join("mapping.mapping.json");
    let mut j: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&meta).unwrap()).unwrap();
    j["y_norm"]["std"] = serde_json::json!([1.0, 1.0]);
    std::fs::write(&meta, j.to_string()).unwrap();
    let err = MappingNet::load(&dir.join("mapping.bpk")).unwrap_err().to_string();
    assert!(err.contains("mapping.mapping.json") && err.contains("y_norm: expected 3"), "{err}");
    let meta = dir.join("policy.policy.json");
    let mut j: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&meta).unwrap()).unwrap();
    j["x_norm"]["mean"] = serde_json::json!([]);
    std::fs::write(&meta, j.to_string()).unwrap();
    let err = Policy::load(&dir.join("policy.bpk")).unwrap_err().to_string();
    assert!(err.contains("x_norm: expected"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn recorded_pairs_load_from_csv_with_clear_errors() {
    let dir = std::env::temp_dir().join(format!("l2d2-pairs-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let good = dir.join("pairs.csv");
    std::fs::write(&good, "u,v,x,y,z\n# tracked with a marker\n512.5,300,0.1,0.6,0.2\n600,310.25,0.15,0.62,0.21\n")
        .unwrap();
    let p = PixelPairs::load_csv(&good).unwrap();
    assert_eq!(p.len(), 2);
    assert_eq!(p.pixels[1], Pixel::new(600.0, 310.25));
    assert_eq!(p.positions[0], Point3::new(0.1, 0.6, 0.2));
    let bad = dir.join("bad.csv");
    std::fs::write(&bad, "1,2,3\n").unwrap();
    let e = PixelPairs::load_csv(&bad).unwrap_err();
    let e = e.to_string();
    assert!(e.contains("bad.csv:1: expected five"), "{e}");
    std::fs::write(&bad, "1,2,3,4,x\n").unwrap();
    let e = PixelPairs::load_csv(&bad).unwrap_err();
    assert!(
        matches!(&e, l2d2_learn::LearnError::Input { path, line: Some(1), .. } if path.ends_with("bad.csv")),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn method_ids_read_built_in_names_paper_baselines_and_a_labs_plugin() {
    use super::{Method, MethodId};
    assert_eq!(MethodId::parse("teleop-min"), MethodId::Builtin(Method::TeleopMin));
    assert_eq!(MethodId::parse(" L2D2 "), MethodId::Builtin(Method::L2d2));
    let rt = MethodId::parse("RT-Traj");
    assert_eq!(rt, MethodId::Baseline("rt-traj".into()));
    assert_eq!(rt.label(), "RT-Traj");
    assert_eq!(MethodId::parse("my-map").label(), "my-map");
    assert!(MethodId::parse("l2d2-d").uses_drawings() && !rt.uses_drawings());
    // Written as reports name them, read back the same.
    let all = vec![MethodId::from(Method::L2d2Drawings), rt, MethodId::parse("my-map")];
    let json = serde_json::to_string(&all).unwrap();
    assert_eq!(json, r#"["L2D2-D","rt-traj","my-map"]"#);
    assert_eq!(serde_json::from_str::<Vec<MethodId>>(&json).unwrap(), all);
}

/// A stack demonstration at 100 Hz through straight key points: over the red cube, down to it,
/// close, up, over the blue cube, down until the red cube's bottom is `gap` above its top,
/// open, up. `red` and `blue` are the centres; the red cube is 45 mm, the blue 60 mm.
fn stack_path(red: Point3<f64>, blue: Point3<f64>, gap: f64) -> Vec<crate::anchor::TcpSample> {
    let up = |p: Point3<f64>| Point3::new(p.x, p.y, 0.25);
    let release = Point3::new(blue.x, blue.y, blue.z + 0.03 + 0.0225 + gap);
    let keys = [
        (Point3::new(0.0, 0.6, 0.4), false),
        (up(red), false),
        (red + Vector3::new(0.0, 0.0, 0.006), false),
        (red + Vector3::new(0.0, 0.0, 0.006), true),
        (up(red), true),
        (up(blue), true),
        (release, true),
        (release, false),
        (up(blue), false),
    ];
    let mut out: Vec<crate::anchor::TcpSample> = Vec::new();
    for w in keys.windows(2) {
        let ((a, _), (b, closed)) = (w[0], w[1]);
        let n = ((b - a).norm() / 0.002).ceil().max(1.0) as usize;
        for i in 1..=n {
            let t = out.last().map_or(0.0, |s| s.time_s) + 0.01;
            out.push(crate::anchor::TcpSample { time_s: t, position: a + (b - a) * (i as f64 / n as f64), closed });
        }
    }
    out
}

/// L2D2-A's reconstructions are perceived as its rollouts will be: each state rendered and
/// segmented, so the blue cube that the gripper and the red cube come down onto moves in the
/// policy's input (as it will when the policy runs) while it stays put in the workcell; the
/// red cube, released 6 mm above it, falls onto it. The paper's methods keep the projection
/// of where each object is, and a released object where it was let go.
#[test]
fn anchored_reconstructions_are_perceived_as_rollouts_are_and_what_is_released_falls() {
    let bench = Workbench::new(scene(), Plugins::new(&PluginsOptions::default()).unwrap());
    let (_, cam) = bench.drawing_camera().unwrap();
    let mut env = bench.env("stack").unwrap();
    let parts = crate::training::TaskParts::of(&mut env, 0).unwrap();
    assert_eq!(parts.tracked, vec![0, 1]);
    // Scenes begin as the task samples them: Scoop's bowl full, which no image measures.
    let scoop = crate::training::TaskParts::of(&mut bench.env("scoop").unwrap(), 0).unwrap();
    assert!(scoop.fills.iter().any(|&f| f > 0.5) && parts.fills == vec![0.0, 0.0], "{:?}", scoop.fills);
    let cell = bench.scene().workcell();
    let (red, blue) =
        (Point3::new(-0.15, 0.62, cell.table_top_z + 0.0225), Point3::new(0.15, 0.78, cell.table_top_z + 0.03));
    // The heights come from a physical demonstration of another scene.
    let other = stack_path(Point3::new(0.1, 0.6, red.z), Point3::new(-0.1, 0.8, blue.z), 0.006);
    let profile = crate::anchor::StageProfile::fit(&[other], &cam).unwrap();
    // The drawing: the path of this scene seen as pixels, with its two gripper marks.
    let path = stack_path(red, blue, 0.006);
    let seen: Vec<&crate::anchor::TcpSample> = path.iter().step_by(8).collect();
    let stroke: Vec<Pixel> = seen.iter().map(|s| cam.project(&s.position).pixel().unwrap()).collect();
    let close = seen.iter().position(|s| s.closed).unwrap();
    let open = close + seen[close..].iter().position(|s| !s.closed).unwrap();
    let (w, h) = (cam.intrinsics.width, cam.intrinsics.height);
    let drawing = Drawing::new(
        ImageRef { id: "stack".into(), width: w, height: h },
        stroke,
        vec![],
        vec![
            GripperEvent { index: close, action: GripperAction::Close },
            GripperEvent { index: open, action: GripperAction::Open },
        ],
    )
    .unwrap();
    let drawn = super::DrawnScene {
        drawing,
        object_pixels: vec![cam.project(&red).pixel().unwrap(), cam.project(&blue).pixel().unwrap()],
        untracked: vec![],
        scene: vec![],
        intent: super::Intent::default(),
    };
    let mapping = MappingNet::train(&PixelPairs::synthetic(&cam, &slab(), 2000, 3), &quick_mapping(), None, 3).unwrap();
    let settings = crate::training::TrainSettings::default();
    let ctx = settings.context(&bench, &parts, &mapping, cam, 5, 0.06);
    let anchored = crate::aggregate::Lifting::Anchored { profile: &profile, step_s: 0.06 };
    let demo = ctx.aggregate_with(std::slice::from_ref(&drawn), &mapping, anchored).unwrap().remove(0);
    // The blue cube never moves, but its perceived place does as it is covered.
    assert!(demo.states.iter().all(|s| (s.rule_objects[1] - blue).norm() < 1e-9));
    let seen_blue: Vec<Point3<f64>> = demo.states.iter().map(|s| s.objects[1].position).collect();
    let spread = seen_blue.iter().map(|p| (p - seen_blue[0]).xy().norm()).fold(0.0, f64::max);
    assert!(spread > 0.01, "the covered blue cube's perceived place moves {:.1} mm", spread * 1e3);
    // The red cube is released over the blue one and comes to rest on its top.
    let last = demo.states.last().unwrap();
    assert!(!last.closed);
    let rest = last.rule_objects[0];
    assert!((rest.z - (blue.z + 0.03 + 0.0225)).abs() < 1e-6, "the red cube rests at {rest}");
    assert!((rest - blue).xy().norm() < 0.02, "on the blue one: {rest} against {blue}");
    // So the task's own test passes it (its cube must rest on the other, let go of).
    let scored = ctx.aggregate_scored(std::slice::from_ref(&drawn), &mapping, anchored, true).unwrap();
    assert_eq!(scored[0].1, Some(1.0));
    // Dropped from 10 cm up by demonstrations and a drawing that ends at its open mark: the
    // test still sees the red cube come to rest, the world left to settle after the drawing.
    let drop = |r: Point3<f64>, b: Point3<f64>| {
        let p = stack_path(r, b, 0.1);
        let opened = p.iter().rposition(|s| s.closed).unwrap() + 1;
        p[..=opened].to_vec()
    };
    let profile =
        crate::anchor::StageProfile::fit(&[drop(Point3::new(0.1, 0.6, red.z), Point3::new(-0.1, 0.8, blue.z))], &cam)
            .unwrap();
    let dropped: Vec<crate::anchor::TcpSample> = drop(red, blue).into_iter().step_by(8).collect();
    let mut high = drawn.clone();
    let close = dropped.iter().position(|s| s.closed).unwrap();
    high.drawing = Drawing::new(
        ImageRef { id: "high".into(), width: w, height: h },
        dropped.iter().map(|s| cam.project(&s.position).pixel().unwrap()).collect(),
        vec![],
        vec![
            GripperEvent { index: close, action: GripperAction::Close },
            GripperEvent { index: dropped.len() - 1, action: GripperAction::Open },
        ],
    )
    .unwrap();
    let lifting = crate::aggregate::Lifting::Anchored { profile: &profile, step_s: 0.06 };
    let scored = ctx.aggregate_scored(std::slice::from_ref(&high), &mapping, lifting, true).unwrap();
    assert_eq!(scored[0].1, Some(1.0), "dropped 10 cm, it lands on the blue cube");
    // f_phi's lifting (the paper's L2D2) perceives by projection and applies no gravity.
    let paper = ctx.aggregate(std::slice::from_ref(&drawn), &mapping).unwrap().remove(0);
    let first = paper.states[0].objects[1].position;
    assert!(paper.states.iter().all(|s| (s.objects[1].position - first).norm() < 1e-9));
}
