//! SDK 0.3 and the platform around it: plugins built against 0.1.0 and 0.2.0 keep loading, the version
//! rule and identity checks, errors a plugin reports, rule claims against gravity, the
//! stacking task, `plugins new` for every kind, `plugins check --strict` and traces.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use l2d2::plugin::{DiscoveryOptions, Grants, PluginErrorKind, Plugins, PluginsOptions};
use l2d2::scene::Scene;
use l2d2::sim::{Action, Sim};
use l2d2::world::ObjectState;

use crate::{install_fixture, l2d2, root, temp_dir};

/// The plugins built against SDK 0.1.0 (and 0.2.0) that tests/data/sdk-v0.1 (sdk-v0.2) holds.
const V0_1: [&str; 4] = ["lift", "grasp-attach", "color", "fixture-learned-baseline"];
/// The built-ins those replace.
const V0_1_OVERRIDES: [&str; 3] = ["lift", "grasp-attach", "color"];

/// A folder with some of the plugins built against SDK `version` (0.1 or 0.2).
fn old_sdk_folder(version: &str, name: &str, plugins: &[&str]) -> PathBuf {
    let dir = temp_dir(name);
    for p in plugins {
        for ext in ["wasm", "toml"] {
            let file = format!("{p}.{ext}");
            std::fs::copy(root().join(format!("tests/data/sdk-v{version}")).join(&file), dir.join(&file)).unwrap();
        }
    }
    dir
}

/// A folder with some of the plugins built against SDK 0.1.0.
fn v0_1_folder(name: &str, plugins: &[&str]) -> PathBuf {
    old_sdk_folder("0.1", name, plugins)
}

fn plugins_in(dir: &Path, overrides: &[&str]) -> Plugins {
    Plugins::new(&PluginsOptions {
        discovery: DiscoveryOptions {
            dirs: vec![dir.to_path_buf()],
            use_env: false,
            overrides: overrides.iter().map(|s| s.to_string()).collect(),
        },
        grants: Grants::default(),
        sandbox: None,
        native_segmenters: vec![],
    })
    .unwrap()
}

#[test]
fn plugins_built_against_sdk_0_1_still_load_and_run() {
    old_plugins_load_and_run("0.1");
}

#[test]
fn plugins_built_against_sdk_0_2_still_load_and_run() {
    old_plugins_load_and_run("0.2");
}

/// The task, rule, segmenter and baseline built against SDK `version` replace the built-ins
/// and work as they do.
fn old_plugins_load_and_run(version: &str) {
    let tag = version.replace('.', "");
    let dir = old_sdk_folder(version, &format!("v{tag}"), &V0_1);
    let d = dir.to_str().unwrap();
    // The 0.1 lift task with the 0.1 grasp rule replace the built-ins, and the expert succeeds.
    let r = l2d2(&[
        "--plugins",
        d,
        "--override",
        "lift",
        "--override",
        "grasp-attach",
        "--override",
        "color",
        "expert",
        "--task",
        "lift",
        "--seeds",
        "0..4",
        "--json",
    ]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert_eq!(r.json()["success_mean"], 1.0, "{}", r.stdout);
    let r = l2d2(&[
        "--plugins",
        d,
        "--override",
        "lift",
        "--override",
        "grasp-attach",
        "--override",
        "color",
        "plugins",
        "list",
        "--json",
    ]);
    let rows = r.json();
    for name in ["lift", "grasp-attach", "color", "fixture-learned-baseline"] {
        let row = rows.as_array().unwrap().iter().find(|x| x["name"] == name && x["source"] != "builtin").unwrap();
        assert_eq!(row["interface"], format!("{version}.0"), "{name}");
    }
    // Each kind passes its self-test.
    for name in ["lift", "grasp-attach", "color", "fixture-learned-baseline"] {
        let wasm = dir.join(format!("{name}.wasm"));
        let r = l2d2(&["plugins", "check", wasm.to_str().unwrap(), "--json"]);
        assert_eq!(r.code, 0, "{name}: {}{}", r.stdout, r.stderr);
        assert_eq!(r.json()["interface"], format!("{version}.0"));
    }
    // The old segmenter finds what the current one finds.
    let plugins = plugins_in(&dir, &V0_1_OVERRIDES);
    let scene = Scene::builtin_default();
    let mut old = plugins.segmenter("color", Arc::new(l2d2::workbench::host_context(&scene))).unwrap();
    let builtin = plugins_in(&temp_dir(&format!("v{tag}-empty")), &[]);
    let mut new = builtin.segmenter("color", Arc::new(l2d2::workbench::host_context(&scene))).unwrap();
    let (img, prompts, n) = l2d2::render::test_pattern(320, 240);
    let (a, b) = (old.segment(&img, &prompts).unwrap(), new.segment(&img, &prompts).unwrap());
    assert_eq!((a.len(), b.len()), (n, n));
    for (x, y) in a.iter().zip(&b) {
        assert_eq!((x.prompt_index, x.mask.area()), (y.prompt_index, y.mask.area()));
    }
    // The old baseline fits and reconstructs through its version's host imports.
    crate::plugins::baseline_fits_and_reconstructs(&old_sdk_folder(
        version,
        &format!("v{tag}-baseline"),
        &["fixture-learned-baseline"],
    ));
}

#[test]
fn a_manifest_that_disagrees_with_its_component_names_the_field_once() {
    let dir = v0_1_folder("v01-lie", &["lift"]);
    let toml = dir.join("lift.toml");
    let text = std::fs::read_to_string(&toml).unwrap().replace("interface = \"0.1.0\"", "interface = \"0.2.0\"");
    std::fs::write(&toml, text).unwrap();
    let r =
        l2d2(&["--plugins", dir.to_str().unwrap(), "--override", "lift", "expert", "--task", "lift", "--seeds", "1"]);
    assert_eq!(r.code, 1, "{}", r.stderr);
    assert!(
        r.stderr.contains("field `interface`") && r.stderr.contains("0.2.0") && r.stderr.contains("0.1.0"),
        "{}",
        r.stderr
    );
    assert_eq!(r.stderr.matches("field `interface`").count(), 1, "printed once: {}", r.stderr);
    // An unsupported version is refused at the manifest, naming the field and what loads.
    let text = std::fs::read_to_string(&toml).unwrap().replace("interface = \"0.2.0\"", "interface = \"0.4.0\"");
    std::fs::write(&toml, text).unwrap();
    let r = l2d2(&["plugins", "check", dir.join("lift.wasm").to_str().unwrap(), "--json"]);
    assert_eq!(r.code, 1);
    let e = r.json();
    assert_eq!(e["error"]["kind"], "incompatible");
    let m = e["error"]["message"].as_str().unwrap();
    assert!(m.contains("field `interface`") && m.contains("0.4.0") && m.contains("0.1.*, 0.2.*, 0.3.*"), "{m}");
}

#[test]
fn a_manifest_name_that_differs_from_the_component_is_refused_with_both_names() {
    let dir = temp_dir("identity");
    let wasm = install_fixture(&dir, "wrong-length");
    let toml = dir.join("wrong-length.toml");
    let text =
        std::fs::read_to_string(&toml).unwrap().replace("name = \"fixture-wrong-length\"", "name = \"someone-else\"");
    std::fs::write(&toml, text).unwrap();
    let r = l2d2(&["plugins", "check", wasm.to_str().unwrap(), "--json"]);
    assert_eq!(r.code, 1);
    let m = r.json()["error"]["message"].as_str().unwrap().to_string();
    assert!(m.contains("'someone-else'") && m.contains("'fixture-wrong-length'"), "{m}");
}

#[test]
fn a_task_reports_its_own_error_by_plugin_call_and_message() {
    let dir = temp_dir("reported");
    let wasm = install_fixture(&dir, "reported-error");
    let r = l2d2(&["plugins", "check", wasm.to_str().unwrap(), "--json"]);
    assert_eq!(r.code, 1);
    let e = &r.json()["error"];
    assert_eq!(e["kind"], "reported");
    assert_eq!(e["call"], "sample-scene");
    assert_eq!(e["plugin"], "fixture-reported-error");
    assert!(e["message"].as_str().unwrap().starts_with("fixture: the table top is at"), "{e}");
    // On the command line: one line naming plugin, call and message, no backtrace.
    let r = l2d2(&["--plugins", dir.to_str().unwrap(), "expert", "--task", "fixture-reported-error", "--seeds", "1"]);
    assert_eq!(r.code, 1);
    assert!(
        r.stderr.contains("plugin 'fixture-reported-error' failed in sample-scene: reported: fixture: the table top"),
        "{}",
        r.stderr
    );
    assert!(!r.stderr.contains("panicked"), "{}", r.stderr);
}

#[test]
fn a_rule_that_claims_an_object_keeps_it_where_the_rule_puts_it() {
    let dir = temp_dir("claims");
    install_fixture(&dir, "claim-hover");
    let plugins = plugins_in(&dir, &[]);
    let scene = Scene::builtin_default();
    let ctx = Arc::new(l2d2::workbench::host_context(&scene));
    let specs = l2d2::sim::Env::new(&scene, &plugins, &Arc::new(l2d2::workbench::host_context(&scene)), "lift")
        .unwrap()
        .info()
        .objects
        .clone();
    let top = scene.table_top_z;
    let start = ObjectState::resting(l2d2::Pose::translation(0.3, 0.9, top + 0.3));
    let hold = Action::hold(l2d2::world::GripperAction::Open);
    // Claimed every step and raised 1 mm a step by the rule: gravity leaves it alone.
    let mut sim = Sim::new(&scene, specs.clone(), vec![plugins.dynamics("fixture-claim-hover", ctx.clone()).unwrap()]);
    sim.reset(vec![start]).unwrap();
    for _ in 0..50 {
        sim.step(&hold).unwrap();
    }
    let z = sim.state().objects[0].position().z - top;
    assert!((z - 0.35).abs() < 1e-9, "claimed cube at {z} m above the table, expected 0.35");
    // The same cube under a rule that claims nothing falls to the table.
    let mut sim = Sim::new(&scene, specs, vec![plugins.dynamics("grasp-attach", ctx).unwrap()]);
    sim.reset(vec![start]).unwrap();
    for _ in 0..100 {
        sim.step(&hold).unwrap();
    }
    let z = sim.state().objects[0].position().z - top;
    assert!((z - 0.025).abs() < 1e-9, "unclaimed cube at {z} m, expected resting on the table");
}

#[test]
fn the_stacking_task_expert_puts_one_cube_on_the_other() {
    let trace = temp_dir("stack").join("trace.jsonl");
    let r = l2d2(&["expert", "--task", "stack", "--seeds", "0..10", "--json", "--trace", trace.to_str().unwrap()]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert_eq!(r.json()["success_mean"], 1.0, "{}", r.stdout);
    // The trace's last frame of seed 0 shows the red cube resting on the blue one.
    let text = std::fs::read_to_string(&trace).unwrap();
    let lines: Vec<serde_json::Value> = text.lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert_eq!(lines.iter().filter(|l| l["type"] == "score").count(), 10);
    let last = lines.iter().take_while(|l| l["type"] == "frame").last().unwrap();
    let z = |i: usize| last["objects"][i]["position"][2].as_f64().unwrap();
    assert_eq!(last["objects"][0]["name"], "red-cube");
    assert!((z(0) - z(1) - (0.03 + 0.0225)).abs() < 1e-6, "red at {}, blue at {}", z(0), z(1));
    assert_eq!(last["objects"][0]["held"], false);
}

#[test]
fn plugins_check_warns_when_the_expert_misses_and_strict_fails() {
    let dir = temp_dir("misses");
    let wasm = install_fixture(&dir, "expert-misses");
    let r = l2d2(&["plugins", "check", wasm.to_str().unwrap()]);
    assert_eq!(r.code, 0, "{}{}", r.stdout, r.stderr);
    // One warning for the five seeds, naming the segment, its score and the seeds.
    let warnings: Vec<&str> = r.stdout.lines().filter(|l| l.starts_with("warning:")).collect();
    assert_eq!(warnings.len(), 1, "{}", r.stdout);
    assert!(
        warnings[0].contains(
            "falls short of success 1.00 on 5 of 5 seeds (mean 0.00): 'reach' scores 0.00 on seed(s) 0,1,2,3,4"
        ),
        "{}",
        r.stdout
    );
    let r = l2d2(&["plugins", "check", wasm.to_str().unwrap(), "--strict"]);
    assert_eq!(r.code, 1);
    assert!(r.stderr.contains("1 warning(s) above and --strict") && !r.stderr.contains("falls short"), "{}", r.stderr);
    let r = l2d2(&["plugins", "check", wasm.to_str().unwrap(), "--strict", "--json"]);
    assert_eq!(r.code, 1);
    assert_eq!(r.json()["warnings"].as_array().unwrap().len(), 1);
    // The simulated operator records a demonstration that fails: kept, and said.
    let data = temp_dir("misses-teleop");
    let r = l2d2(&[
        "--plugins",
        dir.to_str().unwrap(),
        "teleop",
        "--task",
        "fixture-expert-misses",
        "--data",
        data.to_str().unwrap(),
        "-n",
        "1",
        "--simulated",
        "--json",
    ]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert_eq!(r.json()["failed"][0]["name"], "teleop-fixture-expert-misses-0", "{}", r.stdout);
    assert!(
        r.stderr.contains("warning: teleop-fixture-expert-misses-0 fails the task (success 0.00 after"),
        "{}",
        r.stderr
    );
    // A good task passes --strict, found by name.
    let r = l2d2(&["plugins", "check", "stack", "--strict"]);
    assert_eq!(r.code, 0, "{}{}", r.stdout, r.stderr);
}

#[test]
fn an_expert_keyframe_out_of_reach_is_named_by_plugins_check_and_expert() {
    let dir = temp_dir("unreachable");
    let wasm = install_fixture(&dir, "unreachable-keyframe");
    let r = l2d2(&["plugins", "check", wasm.to_str().unwrap()]);
    assert_eq!(r.code, 1, "{}{}", r.stdout, r.stderr);
    for part in ["expert-plan", "keyframe 2 of 2", "x 1.600", "out of the arm's reach"] {
        assert!(r.stderr.contains(part), "{part}: {}", r.stderr);
    }
    let r = l2d2(&[
        "--plugins",
        dir.to_str().unwrap(),
        "expert",
        "--task",
        "fixture-unreachable-keyframe",
        "--seeds",
        "0..2",
        "--json",
    ]);
    assert_eq!(r.code, 1, "{}", r.stderr);
    let problems = r.json()["runs"][0]["problems"].as_array().unwrap().clone();
    assert_eq!(problems.len(), 1, "{problems:?}");
    assert!(problems[0].as_str().unwrap().starts_with("keyframe 2 of 2 (TCP at x 1.600"), "{problems:?}");
    assert!(r.stderr.contains("cannot follow on 2 of 2 seeds"), "{}", r.stderr);
    // A built-in task's plan is sound; one that strays 13 mm out of W on two seeds is told, and
    // followed.
    let r = l2d2(&["expert", "--task", "set-table", "--seeds", "0..10", "--json"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let runs = r.json()["runs"].as_array().unwrap().clone();
    let strays: Vec<u64> = runs
        .iter()
        .filter(|x| !x["problems"].as_array().unwrap().is_empty())
        .map(|x| x["seed"].as_u64().unwrap())
        .collect();
    assert_eq!(strays, [8, 9]);
    assert!(runs[8]["problems"][0].as_str().unwrap().contains("outside the working region W"), "{runs:?}");
}

#[test]
fn plugins_check_fits_a_baseline_and_finds_a_reconstruction_that_is_not_finite() {
    let dir = temp_dir("bad-baseline");
    let wasm = install_fixture(&dir, "bad-baseline");
    let r = l2d2(&["plugins", "check", wasm.to_str().unwrap()]);
    assert_eq!(r.code, 1, "{}{}", r.stdout, r.stderr);
    assert!(r.stderr.contains("fixture-bad-baseline") && r.stderr.contains("reconstruct"), "{}", r.stderr);
    assert!(r.stderr.contains("is not finite"), "{}", r.stderr);
    // RT-Traj, fitted on 20 demonstrations, stays near the demonstrated paths of new scenes.
    let picture = dir.join("rt-traj.png");
    let r = l2d2(&["plugins", "check", "rt-traj", "--json", "--picture", picture.to_str().unwrap()]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    // The paths drawn: a row per held-out sketch, from above and from the side.
    let png = image::open(&picture).unwrap();
    assert_eq!((png.width(), png.height()), (960, 3 * 320));
    let checks: Vec<String> =
        r.json()["checks"].as_array().unwrap().iter().map(|c| c.as_str().unwrap().to_string()).collect();
    assert!(checks.iter().any(|c| c.starts_with("fitted on 20 expert demonstration(s) of lift")), "{checks:?}");
    let held_out: Vec<&String> = checks.iter().filter(|c| c.starts_with("held-out scene")).collect();
    assert_eq!(held_out.len(), 3, "{checks:?}");
}

#[test]
fn plugins_new_writes_a_crate_of_every_kind_that_builds_and_passes_its_check() {
    let dir = temp_dir("new");
    let target = root().join("target/wasm-plugins");
    let lock = std::fs::read(root().join("examples/plugin-template/Cargo.lock")).unwrap();
    let plugins = temp_dir("new-installed");
    for (kind, name) in
        [("task", "my-poke"), ("dynamics", "my-magnet"), ("segmenter", "my-red"), ("baseline", "my-map")]
    {
        let r = l2d2(&[
            "plugins",
            "new",
            "--kind",
            kind,
            name,
            dir.to_str().unwrap(),
            "--sdk",
            root().join("sdk").to_str().unwrap(),
            "--json",
        ]);
        assert_eq!(r.code, 0, "{kind}: {}", r.stderr);
        let krate = dir.join(name);
        for f in ["Cargo.toml", "plugin.toml", "src/lib.rs", "README.md"] {
            assert!(krate.join(f).is_file(), "{kind}: {f}");
        }
        // The template's lock pins the dependencies the repository already built.
        std::fs::write(krate.join("Cargo.lock"), &lock).unwrap();
        assert!(
            crate::plugins::cargo_build(&krate.join("Cargo.toml"), &target, &["--target", "wasm32-wasip2"]),
            "{kind} builds"
        );
        let built = target.join(format!("wasm32-wasip2/release/{}.wasm", name.replace('-', "_")));
        std::fs::copy(&built, plugins.join(format!("{name}.wasm"))).unwrap();
        std::fs::copy(krate.join("plugin.toml"), plugins.join(format!("{name}.toml"))).unwrap();
        let r = l2d2(&["plugins", "check", plugins.join(format!("{name}.wasm")).to_str().unwrap(), "--strict"]);
        assert_eq!(r.code, 0, "{kind}: {}{}", r.stdout, r.stderr);
    }
    // A lab's own baseline, written from the template outside the repository, runs in the
    // experiment by its name, under the same protocol as the built-in methods.
    let out = temp_dir("new-reproduce");
    let r = l2d2(&[
        "reproduce",
        "--quick",
        "--plugins",
        plugins.to_str().unwrap(),
        "--methods",
        "my-map,teleop-min",
        "--tasks",
        "lift",
        "--train-seeds",
        "1",
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let j = r.json();
    let rows = j["results"].as_array().unwrap();
    let mine = rows.iter().find(|x| x["method"] == "my-map").expect("the lab's baseline has a row");
    assert_eq!(mine["n_rollouts"], 10);
    assert_eq!(mine["baseline"]["training_demos"], 20);
    assert!(mine["baseline"]["fit_loss"].as_f64().unwrap().is_finite());
    // 60 drawings of about 10 s (stroke and gripper marks), each on a photo of a scene reset
    // by hand (10 s), no rollout: the template asks for none.
    let t = mine["teaching_time_s"].as_f64().unwrap();
    assert!((1100.0..1400.0).contains(&t), "{mine}");
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(md.contains("| lift | my-map | 20 |"), "{md}");
    // Refuses to write over an existing folder, and bad names.
    let r = l2d2(&["plugins", "new", "--kind", "task", "my-poke", dir.to_str().unwrap()]);
    assert_eq!(r.code, 1);
    assert!(r.stderr.contains("already exists"), "{}", r.stderr);
    let r = l2d2(&["plugins", "new", "--kind", "task", "My Task", dir.to_str().unwrap()]);
    assert_eq!(r.code, 2);
    assert!(r.stderr.contains("lowercase letters"), "{}", r.stderr);
}

#[test]
fn plugins_of_every_interface_version_are_told_apart_by_the_registry() {
    // The 0.1 task and the built-in 0.2 rules work together in one simulation.
    let dir = v0_1_folder("v01-mixed", &V0_1);
    let plugins = plugins_in(&dir, &V0_1_OVERRIDES);
    let scene = Scene::builtin_default();
    let mut env =
        l2d2::sim::Env::new(&scene, &plugins, &Arc::new(l2d2::workbench::host_context(&scene)), "lift").unwrap();
    let o = l2d2::sim::expert::run_expert_env(&mut env, 3).unwrap();
    assert_eq!(l2d2::world::success(&o.scores), 1.0);
    let e = plugins.task("no-such-task", Arc::new(l2d2::workbench::host_context(&scene))).err().unwrap();
    assert_eq!(e.kind, PluginErrorKind::NotFound);
}
