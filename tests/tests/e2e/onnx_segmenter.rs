//! The `onnx` segmenter: the built-in ONNX model against ground truth, `l2d2 segment-onnx`
//! wrapping a model as a folder plugin that `segment` runs, and models that break the
//! convention refused by name (test models: `tests/data/onnx/`, written by
//! `plugins/segmenters/onnx/model/make_model.py`).

use std::path::PathBuf;

use crate::{l2d2, root, temp_dir};

fn builtin_model() -> (PathBuf, PathBuf) {
    let dir = root().join("plugins/segmenters/onnx/model");
    (dir.join("model.onnx"), dir.join("labels.txt"))
}

#[test]
fn the_onnx_segmenter_meets_its_targets_against_ground_truth() {
    let args = ["--segmenter", "onnx", "--tasks", "push,pick-place,scoop", "--scenes", "4"];
    let j = crate::perception::segment_eval_meets_targets(&args, 6, 4);
    assert_eq!(j["segmenter"], "onnx");
}

#[test]
fn segment_onnx_wraps_a_model_that_segment_runs() {
    let dir = temp_dir("segment-onnx");
    let plugins = dir.join("plugins");
    let out = plugins.join("my-seg");
    let (model, labels) = builtin_model();
    let r = l2d2(&[
        "segment-onnx",
        "--model",
        model.to_str().unwrap(),
        "--labels",
        labels.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--name",
        "my-seg",
        "--json",
    ]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert_eq!(r.json()["labels"][2], "yellow block");
    for f in ["plugin.toml", "my-seg.wasm", "model/model.onnx", "model/labels.txt", "model/name.txt"] {
        assert!(out.join(f).is_file(), "{f} missing");
    }

    let img = dir.join("pick-place.png");
    assert_eq!(l2d2(&["render", "--task", "pick-place", "--seed", "1", "-o", img.to_str().unwrap()]).code, 0);
    let p = plugins.to_str().unwrap();
    let segment =
        |extra: &[&str], prompts: &str| crate::perception::segment_with(&plugins, extra, &img, prompts, "my-seg");
    let r = segment(&["--grant", "my-seg"], "yellow block,green bin");
    assert_eq!(r.code, 0, "{}", r.stderr);
    let j = r.json();
    assert_eq!(j["segmenter"], "my-seg");
    // Both found once: the block on the table, the bin around its own pixels only.
    for (k, (prompt, area)) in [("yellow block", 200..600), ("green bin", 6000..11000)].into_iter().enumerate() {
        assert_eq!(j["objects"][k]["outcome"], "found", "{prompt}: {j}");
        let d = &j["detections"][j["objects"][k]["detection"].as_u64().unwrap() as usize];
        assert!(area.contains(&d["area_px"].as_u64().unwrap()), "{prompt}: {d}");
    }

    // Without the grant the engine says which capability to grant.
    let r = segment(&[], "yellow block");
    assert_ne!(r.code, 0);
    assert!(r.stderr.contains("read:model") && r.stderr.contains("--grant my-seg"), "{}", r.stderr);
    // A prompt that is not a label is refused with the labels it knows.
    let r = segment(&["--grant", "my-seg"], "purple cow");
    assert_ne!(r.code, 0);
    assert!(
        r.stderr.contains("\"purple cow\" is not a label") && r.stderr.contains("it knows: red cube, blue bowl"),
        "{}",
        r.stderr
    );
    // A model of a fixed input size runs on the image resized to it, and finds the same block.
    let fixed = root().join("tests/data/onnx/fixed-size.onnx");
    let r = l2d2(&[
        "segment-onnx",
        "--model",
        fixed.to_str().unwrap(),
        "--labels",
        labels.to_str().unwrap(),
        "--out",
        plugins.join("fixed").to_str().unwrap(),
        "--name",
        "fixed",
    ]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let mut args = vec!["--plugins", p, "--grant", "fixed", "segment", "--image", img.to_str().unwrap()];
    args.extend(["--prompts", "yellow block", "--segmenter", "fixed", "--json"]);
    let r = l2d2(&args);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let (a, b) = (&r.json()["detections"][0]["centroid"], &j["detections"][0]["centroid"]);
    for i in 0..2 {
        assert!((a[i].as_f64().unwrap() - b[i].as_f64().unwrap()).abs() < 2.0, "{a} against {b}");
    }

    // A model replaced by something else afterwards is named when it is run.
    std::fs::write(out.join("model/model.onnx"), b"not a model").unwrap();
    let r = segment(&["--grant", "my-seg"], "yellow block");
    assert_ne!(r.code, 0);
    assert!(r.stderr.contains("model/model.onnx: not a readable ONNX model"), "{}", r.stderr);
    assert!(!r.stderr.contains("panicked"), "{}", r.stderr);
}

#[test]
fn segment_onnx_refuses_a_model_that_breaks_the_convention_and_writes_nothing() {
    let dir = temp_dir("segment-onnx-bad");
    let out = dir.join("plugins/bad");
    let data = root().join("tests/data/onnx");
    let (model, labels) = builtin_model();
    let junk = dir.join("junk.onnx");
    std::fs::write(&junk, [7u8; 64]).unwrap();
    let two_labels = dir.join("two.txt");
    std::fs::write(&two_labels, "red cube\nblue bowl\n").unwrap();
    let gap = dir.join("gap.txt");
    std::fs::write(&gap, "red cube\n\nblue bowl\n").unwrap();
    let cases: [(PathBuf, &PathBuf, &str); 5] = [
        (
            data.join("wrong-output-names.onnx"),
            &labels,
            "no output named `masks` (its outputs: probabilities, scores, class_ids)",
        ),
        (data.join("flat-masks.onnx"), &labels, "output `masks` is F32 [6, 1728], expected float32 [N, h, w]"),
        (junk, &labels, "not a readable ONNX model"),
        (model.clone(), &two_labels, "output `class_ids`[2] is 2, but labels.txt has 2 lines"),
        (model, &gap, "labels.txt: line 2 is empty"),
    ];
    for (m, l, message) in &cases {
        let r = l2d2(&[
            "segment-onnx",
            "--model",
            m.to_str().unwrap(),
            "--labels",
            l.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--name",
            "bad",
        ]);
        assert_eq!(r.code, 1, "{m:?}: {}", r.stderr);
        assert!(r.stderr.contains(message) && r.stderr.contains(m.to_str().unwrap()), "{m:?}: {}", r.stderr);
        assert!(!out.exists(), "{m:?} wrote {}", out.display());
    }
    let missing = dir.join("missing.onnx");
    let r =
        l2d2(&["segment-onnx", "--model", missing.to_str().unwrap(), "--labels", "x", "--out", out.to_str().unwrap()]);
    assert_eq!(r.code, 1);
    assert!(r.stderr.contains("--model") && r.stderr.contains("missing.onnx"), "{}", r.stderr);
}
