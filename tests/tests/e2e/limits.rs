//! Engine limits that hold against hostile plugins: output that cannot flood the log or fail
//! an honest plugin, and engine-side learned-model memory and training bounded per plugin.

use std::sync::Arc;

use l2d2::plugin::{DiscoveryOptions, Grants, PluginErrorKind, Plugins, PluginsOptions};
use l2d2::scene::Scene;

use crate::{install_fixture, run_bin, temp_dir};

/// A two-point drawing as a baseline's training example (its trajectory left empty): what the
/// hostile baselines below are fed.
fn example() -> l2d2::plugin::BaselineExample {
    use l2d2::plugin::{BaselineExample, TeacherInputs};
    use l2d2::sketch::{Drawing, ImageRef};
    let drawing = Drawing::new(
        ImageRef { id: "x".into(), width: 1080, height: 810 },
        vec![l2d2::Pixel::new(10.0, 10.0), l2d2::Pixel::new(20.0, 20.0)],
        vec![],
        vec![],
    )
    .unwrap();
    BaselineExample {
        inputs: TeacherInputs { drawing, second_drawing: None, heights: vec![], object_pixels: vec![] },
        trajectory: vec![],
    }
}

#[test]
fn plugin_output_is_capped_tagged_and_never_fails_an_honest_plugin() {
    let dir = temp_dir("chatty");
    install_fixture(&dir, "chatty");
    // 2,000 calls of a line each: 90 KB, more than the 64 KiB one instance used to hold.
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_l2d2-under-test"))
        .args(["--plugins", dir.to_str().unwrap(), "expert", "--task", "fixture-chatty", "--seeds", "0..2000"])
        .env("L2D2_LOG", "info")
        .env_remove("L2D2_PLUGIN_PATH")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{}", stderr.lines().last().unwrap_or_default());
    for seed in [0, 1000, 1999] {
        assert!(stderr.contains(&format!("sampled seed {seed})")), "seed {seed}'s line reached the log");
        assert!(stderr.contains(&format!("logged seed {seed}")), "seed {seed}'s log call reached the log");
    }
    // The burst of seed 7 is cut at the per-call cap, with a note.
    let note = stderr.lines().find(|l| l.contains("bytes of output dropped")).expect("a note on dropped output");
    assert!(note.starts_with("[warn plugin fixture-chatty output]"), "{note}");
    let burst = stderr.lines().filter(|l| l.ends_with(&"x".repeat(199))).count();
    assert!((300..=340).contains(&burst), "{burst} burst lines reached the log; 64 KiB holds about 327");
    // A plugin cannot pose as the engine: every line it printed carries its tag.
    for line in stderr.lines().filter(|l| l.contains("error: engine failure")) {
        assert!(line.starts_with("[info plugin fixture-chatty stdout] "), "{line}");
    }
}

#[test]
fn learned_models_are_bounded_per_plugin_in_number_size_attention_and_training() {
    let dir = temp_dir("hoarder");
    install_fixture(&dir, "model-hoarder");
    let plugins = Plugins::new(&PluginsOptions {
        discovery: DiscoveryOptions { dirs: vec![dir.clone()], use_env: false, overrides: vec![] },
        grants: Grants::default(),
        sandbox: None,
        native_segmenters: vec![],
    })
    .unwrap();
    let scene = Scene::builtin_default();
    let mut b = plugins.baseline("fixture-model-hoarder", Arc::new(l2d2::workbench::host_context(&scene))).unwrap();
    let example = example();
    // Twice: a new method drops the old one's models, so the same totals hold again.
    for round in 0..2 {
        let e = b.fit(round, std::slice::from_ref(&example)).unwrap_err();
        assert_eq!(e.kind, PluginErrorKind::Reported, "{e}");
        let m = &e.message;
        assert!(m.starts_with("3 refusals; the small model trained 10 steps"), "{m}");
        assert!(m.contains("kept 7: this plugin holds 7 models with 28252056 parameters"), "{m}");
        assert!(m.contains("limit of 64 models and 32000000 parameters"), "{m}");
        assert!(m.contains("activations in training, over the 64000000 a batch may hold"), "{m}");
        assert!(m.contains("multiply-adds of training; one fit may ask for at most 1e12"), "{m}");
    }
    // A second instance, while the first holds its seven models: all instances together hold
    // at most 48 million parameters, so it gets four.
    let mut b2 = plugins.baseline("fixture-model-hoarder", Arc::new(l2d2::workbench::host_context(&scene))).unwrap();
    let e = b2.fit(7, std::slice::from_ref(&example)).unwrap_err();
    assert!(e.message.contains("kept 4: all plugin instances together hold models with 44"), "{}", e.message);
    assert!(e.message.contains("pass the 48000000 the engine holds for plugins"), "{}", e.message);
    drop(b2);
    // The largest attention the engine admits, predicted 8 rows at once: the engine runs
    // them in chunks it can hold (one row of activations is 135 MB; 8 at once would be 1 GB).
    let before = l2d2_tests::peak_rss_kib().unwrap_or(0);
    let t = std::time::Instant::now();
    let inputs = example.inputs.clone();
    let rec = b.reconstruct(&inputs).unwrap();
    assert_eq!(rec.len(), 8);
    let grew_mib = l2d2_tests::peak_rss_kib().unwrap_or(0).saturating_sub(before) / 1024;
    assert!(grew_mib < 700, "the process's peak memory grew by {grew_mib} MiB while predicting");
    assert!(t.elapsed().as_secs() < 120, "predicting took {:?}", t.elapsed());
    // The engine carries on.
    let r = run_bin(env!("CARGO_BIN_EXE_l2d2-under-test"), &["expert", "--task", "lift", "--seeds", "1"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
}

#[test]
fn the_engines_work_for_a_plugin_counts_against_its_time_budget() {
    use std::time::{Duration, Instant};
    let dir = temp_dir("engine-work");
    install_fixture(&dir, "engine-work-loop");
    // A budget below the per-call deadline: only the budget can end these calls, as the
    // plugin's own code takes almost no time between the engine's fits and predictions.
    let sandbox = l2d2::plugin::SandboxConfig { instance_budget: Duration::from_millis(1000), ..Default::default() };
    let plugins = plugins_with(&dir, sandbox, &[]);
    let scene = Scene::builtin_default();
    let ctx = Arc::new(l2d2::workbench::host_context(&scene));
    let example = example();
    let inputs = example.inputs.clone();

    let mut b = plugins.baseline("fixture-engine-work-loop", ctx.clone()).unwrap();
    let t = Instant::now();
    let e = b.fit(0, std::slice::from_ref(&example)).unwrap_err();
    let took = t.elapsed();
    let m = &e.message;
    assert!(
        m.contains("fit refused after")
            && (m.contains("time budget is spent") || m.contains("time allowed for it ran out"))
            || m.contains("ran out of its budget"),
        "{e}"
    );
    assert!(took < Duration::from_secs(10), "a 1 s budget took {took:?}");
    // The budget is spent: the next call does not start.
    let e = b.fit(1, std::slice::from_ref(&example)).unwrap_err();
    assert_eq!(e.kind, PluginErrorKind::Timeout, "{e}");
    assert!(e.message.contains("its budget for one run (1 s)"), "{e}");

    // A loop of predictions ends the same way, in a fresh instance.
    let mut b = plugins.baseline("fixture-engine-work-loop", ctx).unwrap();
    b.fit(1, std::slice::from_ref(&example)).unwrap();
    let t = Instant::now();
    let e = b.reconstruct(&inputs).unwrap_err();
    assert!(e.message.contains("budget"), "{e}");
    assert!(t.elapsed() < Duration::from_secs(10), "a 1 s budget took {:?}", t.elapsed());
}

fn plugins_with(dir: &std::path::Path, sandbox: l2d2::plugin::SandboxConfig, grants: &[&str]) -> Plugins {
    Plugins::new(&PluginsOptions {
        discovery: DiscoveryOptions { dirs: vec![dir.to_path_buf()], use_env: false, overrides: vec![] },
        grants: Grants::parse(&grants.iter().map(|g| g.to_string()).collect::<Vec<_>>()).unwrap(),
        sandbox: Some(l2d2::plugin::SandboxConfig { cache_dir: None, ..sandbox }),
        native_segmenters: vec![],
    })
    .unwrap()
}

#[test]
fn an_instance_has_a_time_budget_for_all_its_calls() {
    use std::time::{Duration, Instant};
    let dir = temp_dir("budget");
    install_fixture(&dir, "loop-forever");
    let sandbox = l2d2::plugin::SandboxConfig {
        timeout: Duration::from_millis(300),
        instance_budget: Duration::from_millis(1000),
        ..Default::default()
    };
    let plugins = plugins_with(&dir, sandbox, &[]);
    let scene = Scene::builtin_default();
    let cell = scene.workcell();
    let mut t = plugins.task("fixture-loop-forever", Arc::new(l2d2::workbench::host_context(&scene))).unwrap();
    let start = Instant::now();
    let mut messages = Vec::new();
    let mut refused_took = Duration::ZERO;
    for seed in 0..8 {
        let call = Instant::now();
        let e = t.sample_scene(seed, &cell).unwrap_err();
        assert_eq!(e.kind, PluginErrorKind::Timeout, "{e}");
        if e.message.contains("the command stops here") {
            refused_took += call.elapsed();
        }
        messages.push(e.message);
    }
    // Calls run to their 300 ms deadline (at most three fit in 1 s; fewer when a loaded machine
    // stops them late, as each call's overrun counts), one then runs into what is left of the
    // budget, and none may start after it.
    let deadlines = messages.iter().take_while(|m| m.contains("300 ms deadline")).count();
    assert!((1..=3).contains(&deadlines), "{messages:?}");
    assert!(messages[deadlines].contains("ran out of its budget for one run"), "{messages:?}");
    assert!(messages[deadlines + 1..].iter().all(|m| m.contains("its budget for one run (1 s)")), "{messages:?}");
    // Refused calls do not run the plugin at all; without the budget each would take 300 ms.
    assert!(refused_took < Duration::from_millis(300), "{} refused calls took {refused_took:?}", 7 - deadlines);
    let took = start.elapsed();
    assert!(took < Duration::from_millis(4000), "eight calls took {took:?}; the budget is 1 s");
}

#[test]
fn components_too_large_or_too_slow_to_compile_are_refused() {
    use std::time::Duration;
    let dir = temp_dir("compile");
    install_fixture(&dir, "wrong-length");
    let scene = Scene::builtin_default();
    let ctx = Arc::new(l2d2::workbench::host_context(&scene));
    let small = l2d2::plugin::SandboxConfig { max_component_bytes: 10_000, ..Default::default() };
    let e = plugins_with(&dir, small, &[]).task("fixture-wrong-length", ctx.clone()).err().unwrap();
    assert_eq!(e.kind, PluginErrorKind::Invalid);
    assert!(e.message.contains("the engine compiles components of at most 0.0 MiB"), "{e}");
    let slow = l2d2::plugin::SandboxConfig { compile_timeout: Duration::from_micros(1), ..Default::default() };
    let e = plugins_with(&dir, slow, &[]).task("fixture-wrong-length", ctx.clone()).err().unwrap();
    assert_eq!(e.kind, PluginErrorKind::Timeout);
    assert!(e.message.contains("did not compile within"), "{e}");
    // With the defaults the same component loads.
    assert!(plugins_with(&dir, Default::default(), &[]).task("fixture-wrong-length", ctx).is_ok());
}

#[test]
fn a_granted_folder_must_be_a_real_folder_inside_the_plugins_own() {
    let dir = temp_dir("grant-links");
    install_fixture(&dir, "wrong-length");
    let manifest = dir.join("wrong-length.toml");
    let text =
        std::fs::read_to_string(&manifest).unwrap().replace("capabilities = []", "capabilities = [\"read:weights\"]");
    std::fs::write(&manifest, text).unwrap();
    let scene = Scene::builtin_default();
    let ctx = Arc::new(l2d2::workbench::host_context(&scene));
    let load =
        || plugins_with(&dir, Default::default(), &["fixture-wrong-length"]).task("fixture-wrong-length", ctx.clone());
    // A link to a folder elsewhere.
    let elsewhere = temp_dir("grant-elsewhere");
    std::os::unix::fs::symlink(&elsewhere, dir.join("weights")).unwrap();
    let e = load().err().unwrap();
    assert!(e.message.contains("is a symbolic link"), "{e}");
    // A real folder inside: allowed.
    std::fs::remove_file(dir.join("weights")).unwrap();
    std::fs::create_dir(dir.join("weights")).unwrap();
    assert!(load().is_ok());
}

#[test]
fn all_plugin_instances_together_stay_within_the_hosts_memory_cap() {
    let dir = temp_dir("memory-pool");
    install_fixture(&dir, "alloc-unbounded");
    // Each instance may grow to 64 MiB, all of them together to 40 MiB.
    let sandbox = l2d2::plugin::SandboxConfig {
        memory_bytes: 64 << 20,
        total_memory_bytes: 40 << 20,
        ..l2d2::plugin::SandboxConfig::default()
    };
    let plugins = Plugins::new(&PluginsOptions {
        discovery: DiscoveryOptions { dirs: vec![dir.clone()], use_env: false, overrides: vec![] },
        grants: Grants::default(),
        sandbox: Some(sandbox),
        native_segmenters: vec![],
    })
    .unwrap();
    let scene = Scene::builtin_default();
    let ctx = Arc::new(l2d2::workbench::host_context(&scene));
    let cell = scene.workcell();
    // An honest instance stays loaded while the hostile ones run.
    let honest = plugins.task("lift", ctx.clone()).unwrap();
    let before = plugins.host().memory_in_use();
    assert!(before > 0 && before < 8 << 20, "one small instance holds {before} bytes");
    for round in 0..3 {
        let mut hog = plugins.task("fixture-alloc-unbounded", ctx.clone()).unwrap();
        let e = hog.sample_scene(1, &cell).unwrap_err();
        assert_eq!(e.kind, PluginErrorKind::OutOfMemory, "round {round}: {e}");
        assert!(e.message.contains("all plugin instances together held"), "round {round}: {e}");
        assert!(plugins.host().memory_in_use() <= 40 << 20);
        drop(hog);
        // What the hog held is back in the pool, so the next round meets the same limit.
        assert_eq!(plugins.host().memory_in_use(), before, "round {round}");
    }
    drop(honest);
    assert_eq!(plugins.host().memory_in_use(), 0);
}
