//! Teaching folders filled by the simulated teachers through the command line.

use crate::{l2d2, temp_dir};

#[test]
fn simulated_teachers_fill_a_teaching_folder_a_person_could_have_made() {
    let root = temp_dir("teaching");
    let dir = root.join("lift");
    let d = dir.display().to_string();
    let r = l2d2(&["draw", "--task", "lift", "--data", &d, "-n", "3", "--seed", "5", "--profile", "novice", "--json"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let j = r.json();
    assert_eq!(j["written"], serde_json::json!(["lift-5", "lift-6", "lift-7"]));
    assert_eq!((j["drawings"].as_u64(), j["physical"].as_u64()), (Some(3), Some(0)));
    let session: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("session.json")).unwrap()).unwrap();
    assert_eq!((session["task"].as_str(), session["camera"].as_str()), (Some("lift"), Some("overhead")));
    // Each drawing points at its image, which is a PNG of the drawing camera's size, and the
    // engine's own drawing check accepts it.
    for name in ["lift-5", "lift-6", "lift-7"] {
        let png = std::fs::read(dir.join(format!("images/{name}.png"))).unwrap();
        assert_eq!(&png[1..4], b"PNG");
        let meta: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join(format!("images/{name}.json"))).unwrap()).unwrap();
        assert_eq!(meta["width"], 1080);
        assert_eq!(meta["object_pixels"][0]["prompt"], "red cube");
        let drawing = dir.join(format!("drawings/{name}.json"));
        let check = l2d2(&["drawing", "check", &drawing.display().to_string(), "--json"]);
        assert_eq!(check.code, 0, "{}", check.stderr);
        let text: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&drawing).unwrap()).unwrap();
        assert_eq!(text["image"]["id"], name);
        assert!(text["time_s"].as_f64().is_some_and(|t| t > 1.0), "{text}");
    }
    let r = l2d2(&["teleop", "--task", "lift", "--data", &d, "-n", "2", "--simulated", "--json"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert_eq!((r.json()["drawings"].as_u64(), r.json()["physical"].as_u64()), (Some(3), Some(2)));
    let demo: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("physical/teleop-lift-1.json")).unwrap()).unwrap();
    assert_eq!(demo["format"], "l2d2-physical-demo");
    assert_eq!(demo["success"], 1.0, "the expert tele-operator succeeds on lift");
    assert!(demo["frames"].as_array().is_some_and(|f| f.len() > 100));

    // The same command and seed give the same files.
    let again = root.join("again");
    let a = again.display().to_string();
    let r = l2d2(&["draw", "--task", "lift", "--data", &a, "-n", "3", "--seed", "5", "--profile", "novice"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    for f in ["drawings/lift-6.json", "images/lift-6.json", "images/lift-6.png"] {
        assert_eq!(std::fs::read(dir.join(f)).unwrap(), std::fs::read(again.join(f)).unwrap(), "{f}");
    }

    // Nothing is replaced without --force; a folder keeps its task; teleop needs a teacher.
    let before = std::fs::read(dir.join("drawings/lift-5.json")).unwrap();
    let r = l2d2(&["draw", "--task", "lift", "--data", &d, "-n", "1", "--seed", "5"]);
    assert_eq!(r.code, 1);
    assert!(r.stderr.contains("lift-5.png exists already (use --force to replace it)"), "{}", r.stderr);
    assert_eq!(std::fs::read(dir.join("drawings/lift-5.json")).unwrap(), before);
    let r = l2d2(&["draw", "--task", "lift", "--data", &d, "-n", "1", "--seed", "5", "--force"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let r = l2d2(&["draw", "--task", "push", "--data", &d, "-n", "1"]);
    assert_eq!(r.code, 1);
    assert!(r.stderr.contains("this folder teaches task 'lift', the command asked for 'push'"), "{}", r.stderr);
    let r = l2d2(&["teleop", "--task", "lift", "--data", &d, "-n", "1"]);
    assert_eq!(r.code, 2);
    assert!(r.stderr.contains("add --simulated"), "{}", r.stderr);
    let r = l2d2(&["draw", "--task", "lfit", "--data", &d, "-n", "1"]);
    assert_eq!(r.code, 2, "{}", r.stderr);

    // Train the default method (L2D2-A) on the folder as the reproduction trains it, then roll
    // its policy out.
    let model = root.join("model").display().to_string();
    let r = l2d2(&["train", "--data", &d, "--out", &model, "--json"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let mut j = r.json();
    // What this much data did in the measured sweep: 3 drawings + 2 physical is nearest its
    // 0-drawings, 1-physical cell on lift.
    let advice = j.as_object_mut().unwrap().remove("advice").unwrap();
    let advice = advice.as_str().unwrap();
    assert!(advice.contains("The nearest measured setting is 0 drawing(s) + 1 physical"), "{advice}");
    // Drawings whose reconstruction leaves the lift undone are named; with 3 drawings (fewer
    // than 20 passing) they are kept.
    if let Some(failing) = j.as_object_mut().unwrap().remove("failing_drawings") {
        assert_eq!(failing["left_out"], false, "{failing}");
        let images = failing["images"].as_array().unwrap();
        assert!((1..=3).contains(&images.len()), "{failing}");
        assert!(images.iter().all(|i| i.as_str().unwrap().starts_with("lift-")), "{failing}");
    }
    assert_eq!(j, serde_json::json!({"method": "L2D2-A", "drawings": 3, "physical": 2, "out": model}));
    let anim = root.join("rollouts");
    let a = anim.display().to_string();
    let (strip, trace) = (root.join("strip.png"), root.join("trace.jsonl"));
    let (sp, tp) = (strip.display().to_string(), trace.display().to_string());
    let r =
        l2d2(&["rollout", "--model", &model, "--seeds", "0..2", "--out", &a, "--json", "--strip", &sp, "--trace", &tp]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let j = r.json();
    // The first rollout as a film strip: 4 x 2 tiles of 480 x 360 with 4-pixel gutters.
    let png = image::open(&strip).unwrap();
    assert_eq!((png.width(), png.height()), (4 * 480 + 3 * 4, 2 * 360 + 4));
    // The trace: frames of both seeds, then each one's score as the table has it.
    let lines: Vec<serde_json::Value> =
        std::fs::read_to_string(&trace).unwrap().lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    let scores: Vec<&serde_json::Value> = lines.iter().filter(|l| l["type"] == "score").collect();
    assert_eq!(scores.len(), 2);
    for (k, s) in scores.iter().enumerate() {
        assert_eq!(s["seed"], k as u64);
        assert_eq!(s["success"], j["rollouts"][k]["success"]);
    }
    assert!(lines.iter().filter(|l| l["type"] == "frame" && l["seed"] == 1).count() > 50);
    // Each rollout as an animation, 480 pixels wide, one frame per 0.1 s of the task's horizon,
    // and the success table as printed.
    for seed in [0, 1] {
        let gif = std::fs::read(anim.join(format!("rollout-{seed}.gif"))).unwrap();
        let dec = image::codecs::gif::GifDecoder::new(std::io::Cursor::new(gif)).unwrap();
        let frames: Vec<image::Frame> = image::AnimationDecoder::into_frames(dec).collect::<Result<_, _>>().unwrap();
        assert_eq!(frames[0].buffer().dimensions(), (480, 360));
        assert!(frames.len() > 50, "seed {seed}: {} frames", frames.len());
        assert_ne!(frames[0].buffer(), frames[frames.len() - 1].buffer(), "the arm moves");
    }
    let table: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(anim.join("success.json")).unwrap()).unwrap();
    assert_eq!(table, j);
    let rollouts = j["rollouts"].as_array().unwrap();
    assert_eq!(rollouts.iter().map(|o| o["seed"].as_u64().unwrap()).collect::<Vec<_>>(), vec![0, 1]);
    let mean = j["success_mean"].as_f64().unwrap();
    let by_hand = rollouts.iter().map(|o| o["success"].as_f64().unwrap()).sum::<f64>() / 2.0;
    assert!((mean - by_hand).abs() < 1e-12 && (0.0..=1.0).contains(&mean), "{j}");
    assert_eq!(rollouts[0]["segments"][0]["name"], "reach");
    let r = l2d2(&["rollout", "--model", &model, "--task", "push"]);
    assert_eq!(r.code, 2);
    assert!(r.stderr.contains("the model was trained for 'lift'"), "{}", r.stderr);
    // Too little data for a method is named before any training.
    let only_physical = root.join("physical-only").display().to_string();
    assert_eq!(l2d2(&["teleop", "--task", "lift", "--data", &only_physical, "-n", "1", "--simulated"]).code, 0);
    let r = l2d2(&["train", "--data", &only_physical, "--method", "l2d2-d", "--out", &model]);
    assert_eq!(r.code, 1);
    assert!(r.stderr.contains("L2D2-D learns from drawings; the folder has 0 drawing(s)"), "{}", r.stderr);
    let r = l2d2(&["train", "--data", &only_physical, "--method", "sketchy", "--out", &model]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    let _ = std::fs::remove_dir_all(&root);
}

#[test]
fn draw_on_synthetic_images_moves_the_object_where_the_metadata_says() {
    let dir = temp_dir("draw-synthetic");
    let data = dir.join("lift");
    let r = l2d2(&[
        "draw",
        "--task",
        "lift",
        "--data",
        data.to_str().unwrap(),
        "-n",
        "3",
        "--images",
        "synthetic",
        "--json",
    ]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert_eq!(r.json()["drawings"], 3);
    let mut pixels = Vec::new();
    for k in 0..3 {
        let meta: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(data.join(format!("images/lift-{k}.json"))).unwrap())
                .unwrap();
        let p = &meta["object_pixels"][0]["pixel"];
        let (u, v) = (p[0].as_f64().unwrap(), p[1].as_f64().unwrap());
        // The image shows the red cube where its metadata says the moved pixels are.
        let img = image::open(data.join(format!("images/lift-{k}.png"))).unwrap().to_rgba8();
        let px = img.get_pixel(u.round() as u32, v.round() as u32);
        assert!(px[0] > 150 && px[1] < 90 && px[2] < 90, "image {k} at ({u:.0}, {v:.0}) is {px:?}, not the cube");
        pixels.push((u, v));
    }
    // Each variation puts the cube somewhere else.
    for k in 1..3 {
        let d = ((pixels[k].0 - pixels[0].0).powi(2) + (pixels[k].1 - pixels[0].1).powi(2)).sqrt();
        assert!(d > 5.0, "image {k}'s cube is {d:.1} px from the first's");
    }
}
