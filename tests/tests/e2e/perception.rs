//! `l2d2 segment` and `l2d2 segment-eval`: detections on a render and a photo-like render,
//! the overlay, the outcomes per prompt, bad input, and the segmenter against ground truth.

use crate::{l2d2, temp_dir};

#[test]
fn segment_finds_the_prompted_objects_in_a_render_and_a_photo_like_render() {
    let dir = temp_dir("segment");
    let flat = dir.join("lift.png");
    let photo = dir.join("lift-photo.png");
    for (out, extra) in [(&flat, None), (&photo, Some("7"))] {
        let mut args = vec!["render", "--task", "lift", "--seed", "3", "-o", out.to_str().unwrap()];
        if let Some(seed) = extra {
            args.extend(["--photo", seed]);
        }
        let r = l2d2(&args);
        assert_eq!(r.code, 0, "{}", r.stderr);
    }
    assert_ne!(std::fs::read(&flat).unwrap(), std::fs::read(&photo).unwrap());
    let overlay = dir.join("seen.png");
    let mut centroids = Vec::new();
    for img in [&flat, &photo] {
        let r = l2d2(&[
            "segment",
            "--image",
            img.to_str().unwrap(),
            "--prompts",
            "red cube, green bowl",
            "--json",
            "-o",
            overlay.to_str().unwrap(),
        ]);
        assert_eq!(r.code, 0, "{}", r.stderr);
        let j = r.json();
        assert_eq!(j["segmenter"], "color");
        assert_eq!((j["width"].as_u64(), j["height"].as_u64()), (Some(1080), Some(810)));
        let objects = j["objects"].as_array().unwrap();
        assert_eq!(objects[0]["prompt"], "red cube");
        assert_eq!(objects[0]["outcome"], "found", "{j}");
        assert_eq!(objects[1]["outcome"], "not-found", "lift has no green bowl: {j}");
        let d = &j["detections"][objects[0]["detection"].as_u64().unwrap() as usize];
        assert_eq!(d["prompt"], "red cube");
        let area = d["area_px"].as_u64().unwrap();
        assert!((200..20_000).contains(&area), "{d}");
        let b: Vec<f64> = d["box"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
        let c: Vec<f64> = d["centroid"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
        assert!(b[0] < c[0] && c[0] < b[2] && b[1] < c[1] && c[1] < b[3], "centroid inside its box: {d}");
        centroids.push((c[0], c[1]));
        let seen = image::open(&overlay).unwrap().to_rgb8();
        assert_eq!(seen.dimensions(), (1080, 810));
    }
    // Lighting, blur, noise and JPEG move the centroid by under 3 px.
    let (a, b) = (centroids[0], centroids[1]);
    let moved = ((a.0 - b.0).powi(2) + (a.1 - b.1).powi(2)).sqrt();
    assert!(moved < 3.0, "the photo-like centroid is {moved:.2} px from the flat one");
}

#[test]
fn segment_refuses_bad_input_by_name() {
    let dir = temp_dir("segment-bad");
    let text = dir.join("notes.png");
    std::fs::write(&text, "not an image").unwrap();
    let missing = dir.join("missing.png");
    let cases: Vec<(Vec<String>, i32, String)> = vec![
        (vec!["--image".into(), text.display().to_string()], 1, format!("{}: not a PNG or JPEG image", text.display())),
        (vec!["--image".into(), missing.display().to_string()], 1, missing.display().to_string()),
        (vec!["--image".into(), dir.display().to_string()], 1, "is a folder, not an image".into()),
    ];
    for (args, code, message) in cases {
        let mut all = vec!["segment".to_string(), "--prompts".into(), "red cube".into()];
        all.extend(args);
        let r = l2d2(&all.iter().map(String::as_str).collect::<Vec<_>>());
        assert_eq!(r.code, code, "{all:?}: {}", r.stderr);
        assert!(r.stderr.contains(&message), "{all:?}: {}", r.stderr);
        assert!(!r.stderr.contains("panicked"), "{}", r.stderr);
    }
    let img = dir.join("lift.png");
    assert_eq!(l2d2(&["render", "--task", "lift", "-o", img.to_str().unwrap()]).code, 0);
    for (prompts, message) in
        [("red cube,,blue bowl", "prompt 2 is empty"), ("red cube,red cube", "\"red cube\" is given twice")]
    {
        let r = l2d2(&["segment", "--image", img.to_str().unwrap(), "--prompts", prompts]);
        assert_eq!(r.code, 2, "{prompts}: {}", r.stderr);
        assert!(r.stderr.contains(message), "{prompts}: {}", r.stderr);
    }
    let r = l2d2(&["segment", "--image", img.to_str().unwrap(), "--prompts", "red cube", "--segmenter", "nope"]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(r.stderr.contains("--segmenter") && r.stderr.contains("nope"), "{}", r.stderr);
    // A prompt the colour segmenter cannot read is not found, and it says why.
    let r = l2d2(&["segment", "--image", img.to_str().unwrap(), "--prompts", "the cube", "--json"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert_eq!(r.json()["objects"][0]["outcome"], "not-found");
    assert!(r.stderr.contains("names no colour"), "{}", r.stderr);
}

#[test]
fn two_objects_of_one_colour_are_ambiguous() {
    // Set-table's plate and bowl... any scene will do: paint a second red square beside the cube.
    let dir = temp_dir("segment-ambiguous");
    let img = dir.join("lift.png");
    assert_eq!(l2d2(&["render", "--task", "lift", "--seed", "3", "-o", img.to_str().unwrap()]).code, 0);
    let mut rgb = image::open(&img).unwrap().to_rgb8();
    for y in 100..140 {
        for x in 100..140 {
            rgb.put_pixel(x, y, image::Rgb([205, 35, 35]));
        }
    }
    let twice = dir.join("twice.png");
    rgb.save(&twice).unwrap();
    let r = l2d2(&["segment", "--image", twice.to_str().unwrap(), "--prompts", "red cube", "--json"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let j = r.json();
    assert_eq!(j["objects"][0]["outcome"], "ambiguous", "{j}");
    assert_eq!(j["detections"].as_array().unwrap().len(), 2);
    let r = l2d2(&["segment", "--image", twice.to_str().unwrap(), "--prompts", "red cube"]);
    assert!(r.stdout.contains("AMBIGUOUS"), "{}", r.stdout);
}

/// `l2d2 --plugins PLUGINS EXTRA... segment --image IMAGE --prompts PROMPTS --segmenter NAME
/// --json`: a folder plugin's segmenter run as a user runs it.
pub(crate) fn segment_with(
    plugins: &std::path::Path,
    extra: &[&str],
    image: &std::path::Path,
    prompts: &str,
    segmenter: &str,
) -> crate::Run {
    let mut args = vec!["--plugins", plugins.to_str().unwrap()];
    args.extend(extra);
    args.extend([
        "segment",
        "--image",
        image.to_str().unwrap(),
        "--prompts",
        prompts,
        "--segmenter",
        segmenter,
        "--json",
    ]);
    l2d2(&args)
}

/// Runs `segment-eval --json` with `args` (every task in both styles) and checks each of its
/// `rows` rows against the segmentation targets: at least `min_objects` objects, none missed,
/// IoU >= 0.9 flat and >= 0.8 photo-like, mean centroid error <= 3 px. Returns the JSON.
pub(crate) fn segment_eval_meets_targets(args: &[&str], rows: usize, min_objects: u64) -> serde_json::Value {
    let mut all = vec!["segment-eval", "--json"];
    all.extend(args);
    let r = l2d2(&all);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let j = r.json();
    let found = j["rows"].as_array().unwrap();
    assert_eq!(found.len(), rows, "every task in two styles");
    for row in found {
        let style = row["style"].as_str().unwrap();
        let iou = row["mean_iou"].as_f64().unwrap();
        let err = row["mean_centroid_error_px"].as_f64().unwrap();
        assert!(row["objects"].as_u64().unwrap() >= min_objects, "{row}");
        assert_eq!(row["not_found"], 0, "{row}");
        let target = if style == "flat" { 0.9 } else { 0.8 };
        assert!(iou >= target, "{row}");
        assert!(err <= 3.0, "{row}");
        assert!(row["ms_per_image"].as_f64().unwrap() > 0.0);
    }
    j
}

#[test]
fn the_colour_segmenter_meets_its_targets_against_ground_truth() {
    let j = segment_eval_meets_targets(&["--tasks", "lift,pick-place", "--scenes", "6"], 4, 6);
    assert_eq!(j["segmenter"], "color");
}

#[test]
fn synth_moves_the_objects_of_one_image_and_says_where_they_went() {
    let dir = temp_dir("synth");
    let first = dir.join("first.png");
    assert_eq!(l2d2(&["render", "--task", "pick-place", "--seed", "2", "-o", first.to_str().unwrap()]).code, 0);
    let out = dir.join("synth");
    let run = |out: &std::path::Path, extra: &[&str]| {
        let mut args = vec![
            "synth",
            "--task",
            "pick-place",
            "--image",
            first.to_str().unwrap(),
            "-n",
            "4",
            "--out",
            out.to_str().unwrap(),
            "--seed",
            "1",
            "--json",
        ];
        args.extend(extra);
        l2d2(&args)
    };
    let r = run(&out, &[]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let j = r.json();
    assert_eq!(j["images"].as_array().unwrap().len(), 4);
    assert!(j["ms_per_image"].as_f64().unwrap() > 0.0);
    let mut centroids = Vec::new();
    for i in 0..4 {
        let stem = format!("{i:03}");
        let side: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join(format!("{stem}.json"))).unwrap()).unwrap();
        assert_eq!(side["image"], format!("{stem}.png"));
        assert_eq!(side["source"], first.display().to_string());
        // The block moves; the task's fixed bin stays where it was.
        let mut objects = side["objects"].as_array().unwrap().clone();
        let prompts: Vec<&str> = objects.iter().map(|o| o["prompt"].as_str().unwrap()).collect();
        assert_eq!(prompts, ["yellow block"]);
        assert_eq!(side["fixed"][0]["prompt"], "green bin");
        assert_eq!(side["fixed"][0]["offset"], serde_json::json!([0, 0]));
        objects.push(side["fixed"][0].clone());
        let img = image::open(out.join(format!("{stem}.png"))).unwrap().to_rgb8();
        assert_eq!(img.dimensions(), (1080, 810));
        let labels = image::open(out.join(format!("{stem}.masks.png"))).unwrap().to_luma8();
        assert!(labels.pixels().filter(|p| p.0[0] == 1).count() > 200);
        assert_eq!(labels.pixels().filter(|p| p.0[0] == 2).count(), 0);
        // The segmenter finds each moved object where the sidecar says it is.
        let r = l2d2(&[
            "segment",
            "--image",
            out.join(format!("{stem}.png")).to_str().unwrap(),
            "--prompts",
            "yellow block,green bin",
            "--json",
        ]);
        assert_eq!(r.code, 0, "{}", r.stderr);
        let seen = r.json();
        for (k, o) in objects.iter().enumerate() {
            let d = &seen["detections"][seen["objects"][k]["detection"].as_u64().unwrap() as usize];
            let (a, b) = (&d["centroid"], &o["centroid"]);
            let e = ((a[0].as_f64().unwrap() - b[0].as_f64().unwrap()).powi(2)
                + (a[1].as_f64().unwrap() - b[1].as_f64().unwrap()).powi(2))
            .sqrt();
            assert!(e < 3.0, "{stem} {}: segmented {a}, sidecar {b}", o["prompt"]);
        }
        centroids.push(objects[0]["centroid"].clone());
    }
    assert!(centroids.windows(2).any(|w| w[0] != w[1]), "the block moves between images");
    // Seeded: the same seed gives the same images.
    let again = dir.join("again");
    assert_eq!(run(&again, &[]).code, 0);
    assert_eq!(std::fs::read(out.join("002.png")).unwrap(), std::fs::read(again.join("002.png")).unwrap());
    // Nothing is replaced without --force.
    let r = run(&out, &[]);
    assert_eq!(r.code, 1);
    assert!(r.stderr.contains("has files in it; pass --force"), "{}", r.stderr);
    // --force replaces synth's own files and keeps the user's; an --out behind a link stays a
    // link, its target replaced.
    std::fs::write(out.join("notes.txt"), b"mine").unwrap();
    std::fs::write(out.join("099.png"), b"an old run's image").unwrap();
    let link = dir.join("synth-link");
    std::os::unix::fs::symlink(&out, &link).unwrap();
    assert_eq!(run(&link, &["--force"]).code, 0);
    assert!(std::fs::symlink_metadata(&link).unwrap().file_type().is_symlink(), "the link stays a link");
    assert_eq!(std::fs::read(out.join("notes.txt")).unwrap(), b"mine");
    assert!(!out.join("099.png").exists(), "an old run's image does not mix with the new ones");
    assert_eq!(std::fs::read(out.join("002.png")).unwrap(), std::fs::read(again.join("002.png")).unwrap());
}

#[test]
fn synth_refuses_what_it_cannot_do_and_writes_nothing() {
    let dir = temp_dir("synth-bad");
    let first = dir.join("first.png");
    let small = dir.join("small.png");
    assert_eq!(l2d2(&["render", "--task", "lift", "--seed", "2", "-o", first.to_str().unwrap()]).code, 0);
    assert_eq!(l2d2(&["render", "--task", "lift", "--width", "540", "-o", small.to_str().unwrap()]).code, 0);
    let out = dir.join("out");
    let cases: [(&std::path::Path, &str, &str); 3] = [
        (&small, "red cube", "the image is 540 x 405; the drawing camera of this scene takes 1080 x 810"),
        (&first, "purple ball", "found no \"purple ball\""),
        (&first, "red cube,blue bowl", "found no \"blue bowl\""),
    ];
    for (img, prompts, message) in cases {
        let r = l2d2(&[
            "synth",
            "--task",
            "lift",
            "--image",
            img.to_str().unwrap(),
            "--prompts",
            prompts,
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_eq!(r.code, 1, "{prompts}: {}", r.stderr);
        assert!(r.stderr.contains(message), "{prompts}: {}", r.stderr);
        assert!(r.stderr.contains(img.to_str().unwrap()), "names the image: {}", r.stderr);
        assert!(!out.exists(), "nothing written");
    }
    let left: Vec<_> = std::fs::read_dir(&dir).unwrap().flatten().map(|e| e.file_name()).collect();
    assert_eq!(left.len(), 2, "no staging folder left behind: {left:?}");
}

#[test]
fn the_reproduction_draws_on_synthetic_images_by_default_and_compares_them_with_rendered() {
    let dir = temp_dir("reproduce-synthetic");
    let out = dir.join("report");
    let r = l2d2(&[
        "reproduce",
        "--quick",
        "--tasks",
        "lift",
        "--methods",
        "L2D2",
        "--train-seeds",
        "1",
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    assert_eq!(report["config"]["images"], "synthetic", "{}", report["config"]);
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(md.contains("Drawings on synthetic images"), "{md}");
    let success = report["results"][0]["success_mean"].as_f64().unwrap_or(-1.0);
    assert!(success >= 0.5, "L2D2 on lift from synthetic images: {success}\n{md}");
    // The same L2D2 taught again from rendered images, compared in the report.
    let row = &report["images"][0];
    assert_eq!(row["task"], "lift", "{report}");
    assert_eq!(row["synthetic"][0].as_f64().unwrap(), success, "{row}");
    let rendered = row["rendered"][0].as_f64().unwrap();
    assert!(rendered >= 0.5, "L2D2 on lift from rendered images: {rendered}\n{md}");
    assert_eq!(row["n_rollouts"], report["results"][0]["n_rollouts"], "{row}");
    assert!(row["p"].as_f64().is_some_and(|p| (0.0..=1.0).contains(&p)), "{row}");
    assert!(md.contains("## Synthetic against rendered images"), "{md}");
}

#[test]
fn an_image_larger_than_the_sandbox_holds_is_segmented_at_a_smaller_size() {
    // 7 x the render: 7560 x 5670 = 43 megapixels, 171 MiB of RGBA, far over what a 64 MiB
    // segmenter instance can hold; the engine shrinks it for the segmenter and scales back.
    let dir = temp_dir("segment-large");
    let img = dir.join("lift.png");
    assert_eq!(l2d2(&["render", "--task", "lift", "--seed", "3", "-o", img.to_str().unwrap()]).code, 0);
    let centroid = |path: &std::path::Path| {
        let r = l2d2(&["segment", "--image", path.to_str().unwrap(), "--prompts", "red cube", "--json"]);
        assert_eq!(r.code, 0, "{}", r.stderr);
        let j = r.json();
        assert_eq!(j["objects"][0]["outcome"], "found", "{j}");
        let d = &j["detections"][0];
        let c: Vec<f64> = d["centroid"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
        (c[0], c[1], d["area_px"].as_u64().unwrap(), j["width"].as_u64().unwrap())
    };
    let small = centroid(&img);
    let big = dir.join("lift-x7.png");
    let rgb = image::open(&img).unwrap().to_rgb8();
    image::imageops::resize(&rgb, 1080 * 7, 810 * 7, image::imageops::FilterType::Nearest).save(&big).unwrap();
    let large = centroid(&big);
    assert_eq!(large.3, 7560, "the detection is reported at the image's own size");
    let off = ((large.0 / 7.0 - small.0).powi(2) + (large.1 / 7.0 - small.1).powi(2)).sqrt();
    assert!(off < 1.5, "centroid {:.1} px (of the small image) from the render's", off);
    let ratio = large.2 as f64 / (small.2 as f64 * 49.0);
    assert!((0.8..1.25).contains(&ratio), "mask area {} against {} x 49", large.2, small.2);
}
