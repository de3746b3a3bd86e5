//! The plugin boundary end to end: discovery, every hostile fixture failing with its own named
//! error while the engine carries on, overrides, capabilities, the out-of-tree template and a
//! native segmenter.

use std::process::Command;
use std::sync::Arc;
use std::time::Duration;

use l2d2::plugin::{DiscoveryOptions, Grants, PluginErrorKind, Plugins, PluginsOptions, SandboxConfig};
use l2d2::scene::Scene;

use crate::{install_fixture, l2d2, root, temp_dir};

const FIXTURES: [(&str, &str, &str); 11] = [
    ("loop-forever", "timeout", "sample-scene"),
    ("alloc-unbounded", "out_of_memory", "sample-scene"),
    ("panic-message", "panic", "sample-scene"),
    ("trap", "trap", "sample-scene"),
    ("wrong-length", "bad_output", "sample-scene"),
    ("reported-error", "reported", "sample-scene"),
    ("oom-handled", "panic", "sample-scene"),
    ("nan-output", "bad_output", "states"),
    ("other-interface", "incompatible", "load"),
    ("wrong-world", "invalid", "load"),
    ("not-a-component", "invalid", "load"),
];

fn options(dir: &std::path::Path, sandbox: SandboxConfig) -> PluginsOptions {
    PluginsOptions {
        discovery: DiscoveryOptions { dirs: vec![dir.to_path_buf()], use_env: false, overrides: vec![] },
        grants: Grants::default(),
        sandbox: Some(SandboxConfig { cache_dir: None, ..sandbox }),
        native_segmenters: vec![],
    }
}

#[test]
fn list_shows_the_builtin_plugins() {
    let r = l2d2(&["plugins", "list", "--json"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let rows = r.json();
    let rows = rows.as_array().unwrap();
    for (name, kind) in [
        ("lift", "task"),
        ("push", "task"),
        ("pick-place", "task"),
        ("scoop", "task"),
        ("set-table", "task"),
        ("grasp-attach", "dynamics"),
        ("push-contact", "dynamics"),
        ("scoop", "dynamics"),
        ("color", "segmenter"),
        ("learned", "segmenter"),
        ("onnx", "segmenter"),
        ("stack", "task"),
    ] {
        let row = rows
            .iter()
            .find(|r| r["name"] == name && r["kind"] == kind)
            .unwrap_or_else(|| panic!("{name} ({kind}) missing"));
        assert_eq!(row["source"], "builtin");
        assert_eq!(row["interface"], "0.3.0");
        assert!(row["version"].is_string());
    }
}

#[test]
fn every_fixture_fails_with_its_own_named_error() {
    let dir = temp_dir("fixtures-cli");
    let mut costs = Vec::new();
    for (name, kind, call) in FIXTURES {
        let wasm = install_fixture(&dir, name);
        let (r, cost) =
            crate::l2d2_measured(&["plugins", "check", wasm.to_str().unwrap(), "--json", "--plugin-timeout-ms", "400"]);
        costs.push(format!("{name} {:.0} MiB {:.1} s", cost.peak_mib, cost.wall.as_secs_f64()));
        // The engine's memory and time stay bounded whatever the plugin does: the engine (about
        // 15 MiB; 300 MiB while it compiles components into a cold cache) plus the 64 MiB
        // instance cap; the 400 ms deadline.
        assert!(cost.peak_mib < 512.0, "{name}: the engine peaked at {:.0} MiB", cost.peak_mib);
        assert!(cost.wall < Duration::from_secs(30), "{name}: {:?}", cost.wall);
        assert_eq!(r.code, 1, "{name}: {}", r.stdout);
        let j = r.json();
        assert_eq!(j["error"]["kind"], kind, "{name}: {}", r.stdout);
        assert_eq!(j["error"]["call"], call, "{name}: {}", r.stdout);
        assert!(j["error"]["plugin"].as_str().unwrap().contains(name), "{name}: {}", r.stdout);
        assert!(!r.stderr.contains("panicked at engine"), "the engine itself must not panic: {}", r.stderr);
    }
    eprintln!("engine cost per hostile fixture: {}", costs.join("; "));
    // The messages say what happened.
    let msg = |name: &str| {
        let r = l2d2(&[
            "plugins",
            "check",
            dir.join(format!("{name}.wasm")).to_str().unwrap(),
            "--json",
            "--plugin-timeout-ms",
            "400",
        ]);
        r.json()["error"]["message"].as_str().unwrap().to_string()
    };
    assert!(msg("panic-message").contains("fixture panic: the cube is missing"));
    assert!(msg("oom-handled").contains("handled the refused growth"));
    assert!(msg("loop-forever").contains("400 ms deadline"));
    assert!(msg("alloc-unbounded").contains("64.0 MiB cap"));
    let m = msg("other-interface");
    assert!(m.contains("1.0.0") && m.contains("0.1.*, 0.2.*, 0.3.*"), "{m}");
    assert!(msg("wrong-world").contains("wrong world"));
    assert!(msg("not-a-component").contains("not a component"));
    assert!(msg("nan-output").contains("not finite"));
}

#[test]
fn the_engine_carries_on_after_each_failure() {
    let dir = temp_dir("fixtures-lib");
    for (name, _, _) in FIXTURES {
        install_fixture(&dir, name);
    }
    let sandbox = SandboxConfig { timeout: Duration::from_millis(300), ..SandboxConfig::default() };
    let plugins = Plugins::new(&options(&dir, sandbox)).unwrap();
    let scene = Scene::builtin_default();
    let cell = scene.workcell();
    let ctx = Arc::new(l2d2::workbench::host_context(&scene));
    for (name, kind, _) in FIXTURES.iter().filter(|f| f.2 == "sample-scene") {
        let mut t = plugins.task(&format!("fixture-{name}"), ctx.clone()).unwrap();
        let e = t.sample_scene(1, &cell).unwrap_err();
        assert_eq!(e.kind.as_str(), *kind, "{e}");
        // The same plugin can be called again (a fresh instance) and fails the same way...
        let e2 = t.sample_scene(2, &cell).unwrap_err();
        assert_eq!(e2.kind, e.kind);
        // ...and a good plugin loads and runs normally afterwards.
        let mut lift = plugins.task("lift", ctx.clone()).unwrap();
        let objects = lift.sample_scene(3, &cell).unwrap();
        assert_eq!(objects.len(), 1);
        let plan = lift
            .expert_plan(
                &cell,
                &l2d2::world::RobotState {
                    tcp: scene.robot.fk_tcp(&scene.home),
                    gripper_opening: 0.085,
                    gripper_closed: false,
                },
                &objects,
            )
            .unwrap();
        assert!(plan.len() >= 3);
    }
    let mut rule = plugins.dynamics("fixture-nan-output", ctx.clone()).unwrap();
    let e = l2d2::sim::expert::exercise_rule(&scene, rule.as_mut(), 10).unwrap_err();
    assert_eq!(e.kind, PluginErrorKind::BadOutput);
    let mut good = plugins.dynamics("grasp-attach", ctx.clone()).unwrap();
    assert_eq!(l2d2::sim::expert::exercise_rule(&scene, good.as_mut(), 100).unwrap(), 100);
    for name in ["other-interface", "wrong-world", "not-a-component"] {
        let kind =
            if name == "other-interface" { l2d2::plugin::PluginKind::Dynamics } else { l2d2::plugin::PluginKind::Task };
        let found = plugins.registry.find(kind, &format!("fixture-{name}"));
        let e = match found {
            Err(e) => e,
            Ok(_) if kind == l2d2::plugin::PluginKind::Task => {
                plugins.task(&format!("fixture-{name}"), ctx.clone()).err().unwrap()
            }
            Ok(_) => plugins.dynamics(&format!("fixture-{name}"), ctx.clone()).err().unwrap(),
        };
        assert!(matches!(e.kind, PluginErrorKind::Invalid | PluginErrorKind::Incompatible), "{name}: {e}");
    }
}

#[test]
fn fuel_gives_a_deterministic_limit() {
    let dir = temp_dir("fuel");
    install_fixture(&dir, "loop-forever");
    let sandbox =
        SandboxConfig { fuel: Some(50_000_000), timeout: Duration::from_secs(30), ..SandboxConfig::default() };
    let plugins = Plugins::new(&options(&dir, sandbox)).unwrap();
    let scene = Scene::builtin_default();
    let mut t = plugins.task("fixture-loop-forever", Arc::new(l2d2::workbench::host_context(&scene))).unwrap();
    let e = t.sample_scene(0, &scene.workcell()).unwrap_err();
    assert_eq!(e.kind, PluginErrorKind::Timeout);
    assert!(e.message.contains("fuel"), "{e}");
}

#[test]
fn a_user_plugin_replaces_a_builtin_only_when_asked() {
    let dir = temp_dir("override");
    let wasm = install_fixture(&dir, "wrong-length");
    let manifest = dir.join("wrong-length.toml");
    let text =
        std::fs::read_to_string(&manifest).unwrap().replace("name = \"fixture-wrong-length\"", "name = \"lift\"");
    std::fs::write(&manifest, text).unwrap();
    let mut opts = options(&dir, SandboxConfig::default());
    let e = Plugins::new(&opts).unwrap_err();
    assert!(e.message.contains("--override lift"), "{e}");
    opts.discovery.overrides = vec!["lift".into()];
    let p = Plugins::new(&opts).unwrap();
    let entry = p.registry.find(l2d2::plugin::PluginKind::Task, "lift").unwrap();
    assert_eq!(entry.source, l2d2::plugin::PluginSource::File(wasm.clone()));
    // On the command line too.
    let r = l2d2(&["--plugins", dir.to_str().unwrap(), "plugins", "list"]);
    assert_eq!(r.code, 1);
    assert!(r.stderr.contains("--override lift"), "{}", r.stderr);
    let r = l2d2(&["--plugins", dir.to_str().unwrap(), "--override", "lift", "plugins", "list", "--json"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert!(r.stdout.contains(wasm.to_str().unwrap()));
}

#[test]
fn capabilities_need_an_explicit_grant() {
    let dir = temp_dir("caps");
    install_fixture(&dir, "wrong-length");
    let manifest = dir.join("wrong-length.toml");
    let text = std::fs::read_to_string(&manifest).unwrap().replace("capabilities = []", "capabilities = [\"clock\"]");
    std::fs::write(&manifest, text).unwrap();
    let scene = Scene::builtin_default();
    let ctx = Arc::new(l2d2::workbench::host_context(&scene));
    let plugins = Plugins::new(&options(&dir, SandboxConfig::default())).unwrap();
    let e = plugins.task("fixture-wrong-length", ctx.clone()).err().expect("refused without a grant");
    assert_eq!(e.kind, PluginErrorKind::Invalid);
    assert!(e.message.contains("--grant fixture-wrong-length=clock"), "{e}");
    let mut opts = options(&dir, SandboxConfig::default());
    opts.grants = Grants::parse(&["fixture-wrong-length=clock".into()]).unwrap();
    let plugins = Plugins::new(&opts).unwrap();
    assert!(plugins.task("fixture-wrong-length", ctx).is_ok());
}

#[test]
fn a_failed_command_leaves_earlier_results_intact() {
    let dir = temp_dir("intact");
    install_fixture(&dir, "panic-message");
    let out = dir.join("scene.png");
    let r = l2d2(&["render", "--task", "lift", "--seed", "1", "-o", out.to_str().unwrap(), "--width", "270"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let before = std::fs::read(&out).unwrap();
    let r = l2d2(&[
        "--plugins",
        dir.to_str().unwrap(),
        "render",
        "--task",
        "fixture-panic-message",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(r.code, 1);
    assert!(r.stderr.contains("panic"), "{}", r.stderr);
    assert_eq!(std::fs::read(&out).unwrap(), before, "the earlier image is untouched");
}

fn cargo() -> String {
    std::env::var("CARGO").unwrap_or_else(|_| "cargo".into())
}

#[test]
fn the_template_builds_out_of_tree_and_runs_with_the_unchanged_binary() {
    let template = root().join("examples/plugin-template");
    let target = root().join("target/wasm-plugins");
    assert!(cargo_build(&template.join("Cargo.toml"), &target, &["--target", "wasm32-wasip2"]), "the template builds");
    let dir = temp_dir("template");
    std::fs::copy(target.join("wasm32-wasip2/release/my_task.wasm"), dir.join("my_task.wasm")).unwrap();
    std::fs::copy(template.join("plugin.toml"), dir.join("my_task.toml")).unwrap();
    let r = l2d2(&["--plugins", dir.to_str().unwrap(), "tasks", "--json"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let tasks = r.json();
    let mine = tasks.as_array().unwrap().iter().find(|t| t["name"] == "poke").expect("the template's task is listed");
    assert_eq!(mine["prompts"][0], "purple ball");
    let r = l2d2(&["--plugins", dir.to_str().unwrap(), "expert", "--task", "poke", "--seeds", "0..5", "--json"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert_eq!(r.json()["success_mean"], 1.0);
    let r = l2d2(&["plugins", "check", dir.join("my_task.wasm").to_str().unwrap()]);
    assert_eq!(r.code, 0, "{}{}", r.stdout, r.stderr);
}

#[test]
fn a_native_segmenter_loads_behind_the_same_trait() {
    let krate = root().join("tests/native-segmenter");
    let target = root().join("target/native-fixture");
    assert!(cargo_build(&krate.join("Cargo.toml"), &target, &[]), "the native fixture builds");
    let lib = target.join("release/libl2d2_native_segmenter_fixture.so");
    let scene = Scene::builtin_default();
    let ctx = Arc::new(l2d2::workbench::host_context(&scene));
    let mut opts = options(&temp_dir("native"), SandboxConfig::default());
    opts.native_segmenters = vec![lib.clone()];
    let plugins = Plugins::new(&opts).unwrap();
    let mut native = plugins.segmenter("native-color", ctx.clone()).unwrap();
    let mut wasm = plugins.segmenter("color", ctx).unwrap();
    let (img, prompts, n) = l2d2::render::test_pattern(320, 240);
    let a = native.segment(&img, &prompts).unwrap();
    let b = wasm.segment(&img, &prompts).unwrap();
    assert_eq!(a.len(), n);
    assert_eq!(b.len(), n);
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(x.prompt_index, y.prompt_index);
        assert!(x.centroid.distance(&y.centroid) < 0.5, "{:?} vs {:?}", x.centroid, y.centroid);
        assert_eq!(x.mask.area(), y.mask.area());
    }
    // A library that is not a segmenter: a clear error naming the symbol.
    let not = l2d2::plugin::native::NativeSegmenter::load(&root().join("no-such-lib.so")).unwrap_err();
    assert!(not.message.contains("cannot load"), "{not}");
    let libc = std::path::Path::new("/lib/x86_64-linux-gnu/libm.so.6");
    if libc.exists() {
        let e = l2d2::plugin::native::NativeSegmenter::load(libc).unwrap_err();
        assert!(e.message.contains("missing the symbol `l2d2_segmenter_abi_version`"), "{e}");
    }
}

#[test]
fn a_baseline_plugin_fits_an_engine_model_through_host_imports() {
    let dir = temp_dir("baseline");
    install_fixture(&dir, "learned-baseline");
    baseline_fits_and_reconstructs(&dir);
}

/// The learned-baseline fixture in `dir` (of any interface version) fits on straight strokes
/// and reconstructs a new one within 3 cm.
pub fn baseline_fits_and_reconstructs(dir: &std::path::Path) {
    use l2d2::camera::Pixel;
    use l2d2::plugin::{BaselineExample, TeacherInput, TeacherInputs};
    use l2d2::sketch::{Drawing, ImageRef};
    use l2d2::world::RobotState;
    let plugins = Plugins::new(&options(dir, SandboxConfig::default())).unwrap();
    let scene = Scene::builtin_default();
    let (_, cam) = scene.drawing_camera().unwrap();
    let mut b = plugins.baseline("fixture-learned-baseline", Arc::new(l2d2::workbench::host_context(&scene))).unwrap();
    assert_eq!(b.info().inputs, vec![TeacherInput::Drawing, TeacherInput::GripperMarks]);
    // Reconstructing before fitting is refused by name.
    let line = |a: (f64, f64), c: (f64, f64)| -> (Drawing, Vec<RobotState>) {
        let pts: Vec<nalgebra::Point3<f64>> = (0..30)
            .map(|i| {
                let t = i as f64 / 29.0;
                nalgebra::Point3::new(a.0 + (c.0 - a.0) * t, a.1 + (c.1 - a.1) * t, 0.15)
            })
            .collect();
        let stroke: Vec<Pixel> = pts.iter().map(|p| cam.project(p).pixel().unwrap()).collect();
        let traj = pts
            .iter()
            .map(|p| RobotState {
                tcp: l2d2::Pose::translation(p.x, p.y, p.z),
                gripper_opening: 0.085,
                gripper_closed: false,
            })
            .collect();
        (Drawing::new(ImageRef { id: "line".into(), width: 1080, height: 810 }, stroke, vec![], vec![]).unwrap(), traj)
    };
    let inputs =
        |d: Drawing| TeacherInputs { drawing: d, second_drawing: None, heights: vec![], object_pixels: vec![] };
    let (d, _) = line((0.0, 0.5), (0.1, 0.9));
    assert!(b.reconstruct(&inputs(d.clone())).is_err());
    let examples: Vec<BaselineExample> = [
        ((-0.4, 0.4), (0.4, 0.95)),
        ((0.4, 0.4), (-0.4, 0.95)),
        ((-0.4, 0.6), (0.4, 0.6)),
        ((0.0, 0.4), (0.0, 0.95)),
        ((-0.3, 0.9), (0.3, 0.45)),
        ((-0.4, 0.8), (0.4, 0.8)),
    ]
    .iter()
    .map(|(a, c)| {
        let (d, t) = line(*a, *c);
        BaselineExample { inputs: inputs(d), trajectory: t }
    })
    .collect();
    let loss = b.fit(4, &examples).unwrap();
    assert!(loss.is_finite());
    let (d, truth) = line((-0.2, 0.55), (0.25, 0.85));
    let rec = b.reconstruct(&inputs(d)).unwrap();
    assert_eq!(rec.len(), 30);
    let err: f64 =
        rec.iter().zip(&truth).map(|(r, t)| (r.tcp.translation.vector - t.tcp.translation.vector).norm()).sum::<f64>()
            / 30.0;
    assert!(err < 0.03, "mean reconstruction error {err} m");
}

#[test]
fn plugin_folders_come_from_the_environment_too() {
    let dir = temp_dir("envpath");
    let wasm = install_fixture(&dir, "wrong-length");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_l2d2-under-test"))
        .args(["plugins", "list", "--json"])
        .env("L2D2_PLUGIN_PATH", &dir)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let rows: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let row = rows
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["name"] == "fixture-wrong-length")
        .expect("found through L2D2_PLUGIN_PATH");
    assert_eq!(row["source"], wasm.display().to_string());
}

/// Builds a crate outside the workspace in release mode, with a clean environment (the test
/// runner's flags are for the host workspace, not for it); true on success.
pub fn cargo_build(manifest: &std::path::Path, target_dir: &std::path::Path, extra: &[&str]) -> bool {
    Command::new(cargo())
        .args(["build", "--release", "--manifest-path"])
        .arg(manifest)
        .arg("--target-dir")
        .arg(target_dir)
        .args(extra)
        .env_remove("RUSTFLAGS")
        .env_remove("CARGO_ENCODED_RUSTFLAGS")
        .env_remove("RUSTC_WORKSPACE_WRAPPER")
        .status()
        .expect("cargo runs")
        .success()
}
