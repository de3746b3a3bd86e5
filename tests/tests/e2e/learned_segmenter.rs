//! The `learned` segmenter: the built-in model against ground truth, `l2d2 segment-train`
//! writing a folder plugin that `segment` runs, and what goes wrong named.

use crate::{l2d2, temp_dir};

#[test]
fn the_learned_segmenter_meets_its_targets_against_ground_truth() {
    // Scene seeds 0.. are apart from the 1000000.. the built-in model was trained on.
    let args = ["--segmenter", "learned", "--tasks", "lift,pick-place,scoop", "--scenes", "4"];
    let j = crate::perception::segment_eval_meets_targets(&args, 6, 4);
    assert_eq!(j["segmenter"], "learned");
}

#[test]
fn segment_train_writes_a_folder_plugin_that_segment_runs() {
    let dir = temp_dir("segment-train");
    let plugins = dir.join("plugins");
    let out = plugins.join("cube-seg");
    let r = l2d2(&[
        "segment-train",
        "--out",
        out.to_str().unwrap(),
        "--name",
        "cube-seg",
        "--tasks",
        "lift",
        "--scenes",
        "4",
        "--styles",
        "flat",
        "--steps",
        "40",
        "--json",
    ]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let j = r.json();
    assert_eq!(j["classes"], serde_json::json!(["background", "red cube"]));
    assert_eq!(j["images"], 4);
    assert!(j["final_loss"].as_f64().unwrap().is_finite(), "{j}");
    for f in ["plugin.toml", "cube-seg.wasm", "model/fcn.json", "model/fcn.bin"] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let manifest = std::fs::read_to_string(out.join("plugin.toml")).unwrap();
    assert!(manifest.contains("name = \"cube-seg\"") && manifest.contains("read:model"), "{manifest}");

    let img = dir.join("lift.png");
    assert_eq!(l2d2(&["render", "--task", "lift", "--seed", "5", "-o", img.to_str().unwrap()]).code, 0);
    let p = plugins.to_str().unwrap();
    let segment =
        |extra: &[&str], prompts: &str| crate::perception::segment_with(&plugins, extra, &img, prompts, "cube-seg");
    let r = segment(&["--grant", "cube-seg"], "red cube");
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert_eq!(r.json()["segmenter"], "cube-seg");
    assert_eq!(r.json()["objects"][0]["prompt"], "red cube");

    // Without the grant the engine says which capability to grant.
    let r = segment(&[], "red cube");
    assert_ne!(r.code, 0);
    assert!(r.stderr.contains("read:model") && r.stderr.contains("--grant cube-seg"), "{}", r.stderr);
    // A prompt the model was not trained on is refused with the classes it knows.
    let r = segment(&["--grant", "cube-seg"], "blue bowl");
    assert_ne!(r.code, 0);
    assert!(
        r.stderr.contains("\"blue bowl\" is not a class") && r.stderr.contains("it knows: red cube"),
        "{}",
        r.stderr
    );
    // `plugins check` asks the model about the objects it knows, when told which.
    let check = |prompts: &[&str]| {
        let mut args = vec!["--plugins", p, "--grant", "cube-seg", "plugins", "check", "cube-seg", "--json"];
        args.extend(prompts);
        l2d2(&args)
    };
    let r = check(&["--prompts", "red cube"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert!(r.json()["checks"].to_string().contains("asked for red cube"), "{}", r.stdout);
    let r = check(&[]);
    assert_eq!(r.code, 1, "{}", r.stdout);
    assert!(r.stdout.contains("is not a class"), "{}", r.stdout);

    // A damaged checkpoint is named, not run.
    let bin = out.join("model/fcn.bin");
    let bytes = std::fs::read(&bin).unwrap();
    std::fs::write(&bin, &bytes[..bytes.len() - 4]).unwrap();
    let r = segment(&["--grant", "cube-seg"], "red cube");
    assert_ne!(r.code, 0);
    assert!(r.stderr.contains("model/fcn.bin") && r.stderr.contains("values"), "{}", r.stderr);
    assert!(!r.stderr.contains("panicked"), "{}", r.stderr);
}

#[test]
fn segment_train_refuses_bad_settings_by_name() {
    let dir = temp_dir("segment-train-bad");
    let out = dir.join("seg");
    let o = out.to_str().unwrap();
    for (args, message) in [
        (vec!["--crop", "40"], "--crop 40: expected a multiple of 16"),
        (vec!["--name", "my seg"], "--name \"my seg\""),
        (vec!["--scale", "0"], "--scale 0: expected 1 to 8"),
        (vec!["--tasks", "juggle"], "juggle"),
    ] {
        let mut all = vec!["segment-train", "--out", o, "--scenes", "1", "--steps", "1"];
        all.extend(args);
        let r = l2d2(&all);
        assert_eq!(r.code, 2, "{all:?}: {}", r.stderr);
        assert!(r.stderr.contains(message), "{all:?}: {}", r.stderr);
        assert!(!out.exists(), "{all:?} wrote {}", out.display());
    }
}
