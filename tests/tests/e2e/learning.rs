//! The reproduction and drawings through the command line.

use crate::{l2d2, temp_dir};

#[test]
fn a_seeded_quick_reproduction_is_deterministic_and_writes_its_report() {
    let (a, b) = (temp_dir("repro-a"), temp_dir("repro-b"));
    let args = |d: &std::path::Path| {
        vec![
            "reproduce",
            "--experiment",
            "short-horizon",
            "--quick",
            "--train-seeds",
            "1",
            "--tasks",
            "lift",
            "--threads",
            "1",
            "--out",
        ]
        .into_iter()
        .map(String::from)
        .chain(std::iter::once(d.display().to_string()))
        // The report and its determinism are checked, not success rates.
        .chain(super::LEAN_POLICY.iter().map(|f| f.to_string()))
        .collect::<Vec<_>>()
    };
    // Both runs at once: one core each. The second leaves S2S out (its fit on 160 two-view
    // demonstrations is most of a run): every other row must still come out the same, so a
    // method's numbers depend on its seed, not on which other methods ran.
    let (aa, mut ba) = (args(&a), args(&b));
    ba.extend(["--methods", "l2d2,l2d2-d,teleop,teleop-min,rt-traj"].map(String::from));
    let ta = std::thread::spawn(move || l2d2(&aa.iter().map(String::as_str).collect::<Vec<_>>()));
    let rb = l2d2(&ba.iter().map(String::as_str).collect::<Vec<_>>());
    let ra = ta.join().unwrap();
    assert_eq!(ra.code, 0, "{}", ra.stderr);
    assert_eq!(rb.code, 0, "{}", rb.stderr);
    let read = |d: &std::path::Path| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(d.join("report.json")).unwrap()).unwrap()
    };
    let (ja, jb) = (read(&a), read(&b));
    assert_eq!(ja["experiment"], "short-horizon");
    let results = ja["results"].as_array().unwrap();
    assert_eq!(results.len(), 6);
    for r in results {
        for key in ["task", "method", "success_mean", "success_sem", "n_rollouts", "teaching_time_s"] {
            assert!(r.get(key).is_some(), "{key} missing in {r}");
        }
        assert_eq!(r["n_rollouts"], 10);
        let s = r["success_mean"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&s));
    }
    let methods: Vec<&str> = results.iter().map(|r| r["method"].as_str().unwrap()).collect();
    for m in ["L2D2", "L2D2-D", "Teleop", "Teleop-min", "RT-Traj", "S2S"] {
        assert!(methods.contains(&m), "{m} missing: {methods:?}");
    }
    // S2S: fitted on 160 two-view demonstrations, no heights typed, and each of its 60
    // demonstrations cost two drawings and a scene reset.
    let s2s = results.iter().find(|r| r["method"] == "S2S").unwrap();
    assert_eq!(s2s["baseline"]["training_demos"], 160);
    assert!(s2s["baseline"]["height_error_mm"].is_null());
    assert!(s2s["baseline"]["demo_success"].as_f64().unwrap() > 0.0, "{s2s}");
    assert!(s2s["teaching_time_s"].as_f64().unwrap() > 60.0 * (2.0 * 8.0 + 10.0), "{s2s}");
    let without_s2s: Vec<&serde_json::Value> = results.iter().filter(|r| r["method"] != "S2S").collect();
    let b_rows: Vec<&serde_json::Value> = jb["results"].as_array().unwrap().iter().collect();
    assert_eq!(without_s2s, b_rows, "the same seed gives the same numbers");
    for f in ["report.md", "success.png", "teaching_time.png"] {
        assert!(a.join(f).is_file(), "{f} written");
    }
    assert!(std::fs::read_to_string(a.join("report.md")).unwrap().contains("| lift | L2D2 |"));
    let img = image::open(a.join("success.png")).unwrap();
    assert!(img.width() >= 800);
}

#[test]
fn bad_drawings_are_rejected_with_the_field() {
    let d = temp_dir("drawings");
    let good = d.join("good.json");
    std::fs::write(&good, r#"{"format":"l2d2-drawing","version":1,"image":{"id":"a","width":100,"height":80},"stroke":[[1,2],[30,40]],"gripper":[{"index":1,"action":"close"}]}"#).unwrap();
    let r = l2d2(&["drawing", "check", good.to_str().unwrap(), "--json"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert_eq!(r.json()[0]["points"], 2);
    for (name, text, needle) in [
        (
            "empty.json",
            r#"{"format":"l2d2-drawing","version":1,"image":{"id":"a","width":100,"height":80},"stroke":[]}"#,
            "the stroke is empty",
        ),
        (
            "outside.json",
            r#"{"format":"l2d2-drawing","version":1,"image":{"id":"a","width":100,"height":80},"stroke":[[1,2],[130,40]]}"#,
            "stroke[1]",
        ),
        (
            "index.json",
            r#"{"format":"l2d2-drawing","version":1,"image":{"id":"a","width":100,"height":80},"stroke":[[1,2]],"rotations":[{"index":4,"rpy_rad":[0,0,0]}]}"#,
            "rotations[0].index",
        ),
        (
            "nan.json",
            r#"{"format":"l2d2-drawing","version":1,"image":{"id":"a","width":100,"height":80},"stroke":[[1,NaN]]}"#,
            "not a drawing",
        ),
        (
            "version.json",
            r#"{"format":"l2d2-drawing","version":9,"image":{"id":"a","width":100,"height":80},"stroke":[[1,2]]}"#,
            "`version`",
        ),
    ] {
        let f = d.join(name);
        std::fs::write(&f, text).unwrap();
        let r = l2d2(&["drawing", "check", f.to_str().unwrap()]);
        assert_eq!(r.code, 1, "{name}");
        assert!(r.stderr.contains(name) && r.stderr.contains(needle), "{name}: {}", r.stderr);
    }
}

#[test]
fn behaviour_cloning_masters_a_three_stage_task_from_sixty_physical_demonstrations() {
    // Pick-and-place needs a precise grasp, a carry and a release in the bin: the learner
    // before the lookahead, the perturbed copies and the memory of gripper changes reached
    // 0.84 here (0.32 on set-table). L2D2 learns it from 50 drawings and 10 physical
    // demonstrations: before the floor on the policy's standard deviations the fixed bin's
    // pixel, constant in the drawings, turned perception noise into inputs thousands of
    // deviations wide and L2D2 scored 0.00 here (0.53 since).
    // The quick protocol (fewer training steps, projected perception), the same 60 physical
    // demonstrations: Teleop 1.00 and L2D2 0.67 / 0.50 / 0.50 on master seeds 0 / 1 / 2.
    let out = temp_dir("repro-pick");
    let r = l2d2(&[
        "reproduce",
        "--quick",
        "--methods",
        "teleop,l2d2",
        "--tasks",
        "pick-place",
        "--train-seeds",
        "1",
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let j: serde_json::Value = serde_json::from_str(&r.stdout).unwrap();
    let success = |method: &str| {
        let row = j["results"].as_array().unwrap().iter().find(|r| r["method"] == method).unwrap();
        row["success_mean"].as_f64().unwrap()
    };
    let s = success("Teleop");
    assert!(s >= 0.9, "Teleop on pick-place: {s} over 10 held-out configurations");
    let s = success("L2D2");
    assert!(s >= 0.4, "L2D2 on pick-place: {s} over 10 held-out configurations");
}

#[test]
fn master_seeds_are_independent_samples_and_the_report_tests_across_them() {
    let out = temp_dir("repro-seeds");
    let mut args = vec![
        "reproduce",
        "--quick",
        "--methods",
        "teleop,TELEOP-MIN",
        "--tasks",
        "lift",
        "--train-seeds",
        "1",
        "--master-seeds",
        "3",
        "--seed",
        "5",
        "--out",
        out.to_str().unwrap(),
    ];
    // Seeds and statistics are checked, not success rates.
    args.extend_from_slice(&super::LEAN_POLICY);
    let r = l2d2(&args);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    let results = j["results"].as_array().unwrap();
    let methods: Vec<&str> = results.iter().map(|r| r["method"].as_str().unwrap()).collect();
    assert_eq!(methods, ["Teleop", "Teleop-min"], "only the methods asked for, in report order");
    for r in results {
        assert_eq!(r["n_rollouts"], 30, "3 master seeds x 1 training seed x 10 configurations");
        let seeds: Vec<u64> = r["seeds"].as_array().unwrap().iter().map(|s| s["seed"].as_u64().unwrap()).collect();
        assert_eq!(seeds, [5, 6, 7]);
        let per: Vec<f64> =
            r["seeds"].as_array().unwrap().iter().map(|s| s["success_mean"].as_f64().unwrap()).collect();
        let mean = per.iter().sum::<f64>() / 3.0;
        assert!((r["across_seeds"]["mean"].as_f64().unwrap() - mean).abs() < 1e-12);
        assert!((r["success_mean"].as_f64().unwrap() - mean).abs() < 1e-9, "equal seeds: the means agree");
        let ci = r["across_seeds"]["ci95"].as_array().unwrap();
        let (lo, hi) = (ci[0].as_f64().unwrap(), ci[1].as_f64().unwrap());
        assert!(lo <= mean && mean <= hi, "{lo} <= {mean} <= {hi}");
    }
    assert!(results[1]["p_vs_l2d2_seeds"].is_null(), "no L2D2 in this run");
    let t = &j["tests"][0];
    assert_eq!(t["task"], "lift");
    assert_eq!(t["success_anova"]["df_between"], 1.0);
    assert_eq!(t["success_anova"]["df_within"], 4.0);
    assert_eq!(t["success_pairwise"].as_array().unwrap().len(), 1);
    assert_eq!(t["teaching_time_rm_anova"]["df1"], 1.0);
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(md.contains("## Tests across master seeds"), "{md}");
    assert!(md.contains("Teleop vs Teleop-min"), "{md}");
    // The prose follows the run: no L2D2 here, so no claim about the paper's method.
    assert!(md.contains("This run has no L2D2 rows (methods: Teleop, Teleop-min)"), "{md}");
    assert!(!md.contains("(paper: L2D2"), "{md}");
}

#[test]
fn reproduce_refuses_bad_settings_before_any_work() {
    let out = temp_dir("repro-bad");
    let dir = out.to_str().unwrap();
    for (args, needle) in [
        (vec!["--ensemble", "0"], "--ensemble must be within 1..=64, found 0"),
        (vec!["--train-seeds", "0"], "--train-seeds must be within 1..=100, found 0"),
        (vec!["--threads", "0"], "--threads must be within 1..=64, found 0"),
        (vec!["--camera", "nowhere"], "--camera: no camera 'nowhere' in scene"),
        (
            vec!["--methods", "teleop,nope"],
            "--methods: no method or baseline plugin named 'nope' (methods: L2D2, Teleop, L2D2-D, Teleop-min, L2D2-S, L2D2-A, RT-Traj, S2S)",
        ),
        (vec!["--master-seeds", "0"], "--master-seeds must be within 1..=100, found 0"),
    ] {
        let mut all = vec!["reproduce", "--experiment", "short-horizon", "--quick", "--out", dir];
        all.extend(args.iter().copied());
        let r = l2d2(&all);
        assert_eq!(r.code, 2, "{args:?}: {}", r.stderr);
        assert!(r.stderr.contains(needle), "{args:?}: {}", r.stderr);
    }
    assert!(!out.join("report.json").exists(), "nothing written");
}

#[test]
fn mapping_trains_from_w_or_from_recorded_pairs_and_saves_a_checkpoint() {
    use l2d2::camera::Projection;
    let dir = temp_dir("mapping");
    let out = dir.join("f-phi");
    let r = l2d2(&["mapping", "train", "--steps", "400", "--ensemble", "2", "--out", out.to_str().unwrap(), "--json"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let j = r.json();
    assert_eq!(j["data"], "sampled from W");
    let model = &j["camera_model"];
    let mean = model["mean_error_mm"].as_f64().unwrap();
    // The drawing camera cannot see depth: about 10 cm is what the full training reaches.
    assert!(mean > 20.0 && mean < 160.0, "mean error {mean} mm");
    assert!(model["i_loss_nonlinear"].as_f64().unwrap() <= model["i_loss_linear"].as_f64().unwrap() + 0.02);
    let net = l2d2::learn::mapping::MappingNet::load(&out.join("f-phi.bpk")).unwrap();
    assert_eq!(net.config.ensemble, 2);

    // Recorded pairs of a marker moved over a plane 10 cm above the table: a net trained on
    // them (and not on W) reconstructs the held-out ones to millimetres.
    let s = l2d2::scene::Scene::builtin_default();
    let (_, cam) = s.drawing_camera().unwrap();
    let (w, z) = (&s.workspace, s.table_top_z + 0.1);
    let mut csv = String::from("u,v,x,y,z\n# a plane above the table\n");
    for i in 0..40 {
        for k in 0..40 {
            let x = w.min.x + (w.max.x - w.min.x) * (f64::from(i) + 0.5) / 40.0;
            let y = w.min.y + (w.max.y - w.min.y) * (f64::from(k) + 0.5) / 40.0;
            if let Projection::InFront { pixel, .. } = cam.project(&nalgebra::Point3::new(x, y, z))
                && cam.in_image(&pixel)
            {
                csv.push_str(&format!("{},{},{x},{y},{z}\n", pixel.u, pixel.v));
            }
        }
    }
    let pairs = dir.join("plane.csv");
    std::fs::write(&pairs, &csv).unwrap();
    let r =
        l2d2(&["mapping", "train", "--pairs", pairs.to_str().unwrap(), "--steps", "1500", "--ensemble", "2", "--json"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let j = r.json();
    let held = &j["recorded_held_out"];
    assert!(held["pairs"].as_u64().unwrap() >= 100);
    let err = held["mean_mm"].as_f64().unwrap();
    assert!(err < 15.0, "held-out recorded error {err} mm");
    assert!(j["checkpoint"].is_null());

    // Bad files are named with the line or pair at fault.
    let bad = dir.join("bad.csv");
    std::fs::write(&bad, "u,v,x,y,z\n5000,10,0,0.7,0.1\n").unwrap();
    let r = l2d2(&["mapping", "train", "--pairs", bad.to_str().unwrap()]);
    assert_eq!(r.code, 1);
    assert!(r.stderr.contains("bad.csv") && r.stderr.contains("pair 1 has pixel (5000, 10) outside"), "{}", r.stderr);
    std::fs::write(&bad, "1,2,3\n").unwrap();
    let r = l2d2(&["mapping", "train", "--pairs", bad.to_str().unwrap()]);
    assert!(r.code == 1 && r.stderr.contains("bad.csv:1: expected five"), "{}", r.stderr);
}

#[test]
fn shards_merge_into_exactly_the_unsharded_report() {
    let whole = temp_dir("shard-whole");
    let common = ["reproduce", "--quick", "--methods", "teleop-min,teleop", "--tasks", "lift", "--train-seeds", "1"];
    let run = |extra: &[&str], out: &std::path::Path| {
        let mut args: Vec<&str> = common.to_vec();
        // Shards and threads are checked, not success rates.
        args.extend_from_slice(&super::LEAN_POLICY);
        args.extend_from_slice(&["--master-seeds", "2", "--out", out.to_str().unwrap()]);
        args.extend_from_slice(extra);
        let r = l2d2(&args);
        assert_eq!(r.code, 0, "{extra:?}: {}", r.stderr);
        r
    };
    run(&["--threads", "1"], &whole);
    // Determinism does not depend on the worker threads: two give the same report as one.
    let two = temp_dir("shard-two-threads");
    run(&["--threads", "2"], &two);
    assert!(
        std::fs::read(whole.join("report.json")).unwrap() == std::fs::read(two.join("report.json")).unwrap(),
        "report.json differs between 1 and 2 worker threads"
    );
    // Three shards of two jobs: the last one is empty, and still merges.
    let parts: Vec<std::path::PathBuf> = (0..3).map(|i| temp_dir(&format!("shard-{i}"))).collect();
    for (i, p) in parts.iter().enumerate() {
        let r = run(&["--threads", "1", "--shard", &format!("{i}/3")], p);
        assert!(r.stdout.contains(&format!("shard {i}/3")), "{}", r.stdout);
        assert!(p.join("partial.json").is_file());
        assert!(!p.join("report.json").exists(), "a shard writes only its partial report");
    }
    let merged = temp_dir("shard-merged");
    let dirs: Vec<&str> = parts.iter().rev().map(|p| p.to_str().unwrap()).collect();
    let mut args = vec!["report", "merge", "--out", merged.to_str().unwrap()];
    args.extend(dirs.iter().copied());
    let r = l2d2(&args);
    assert_eq!(r.code, 0, "{}", r.stderr);
    for f in ["report.json", "report.md", "success.png", "teaching_time.png"] {
        let (a, b) = (std::fs::read(whole.join(f)).unwrap(), std::fs::read(merged.join(f)).unwrap());
        assert!(a == b, "{f} differs between the unsharded run and the merged shards");
    }
    // What does not merge, and says why.
    let p = |i: usize| parts[i].to_str().unwrap();
    let out = merged.to_str().unwrap();
    for (inputs, needle) in [
        (vec![p(0), p(1)], "shards missing: 2/3 of 3 (have 2)"),
        (vec![p(0), p(1), p(1), p(2)], "shard 1/3 is given twice"),
    ] {
        let mut args = vec!["report", "merge", "--out", out];
        args.extend(inputs.iter().copied());
        let r = l2d2(&args);
        assert_eq!(r.code, 1, "{inputs:?}: {}", r.stderr);
        assert!(r.stderr.contains(needle), "{inputs:?}: {}", r.stderr);
    }
    let other = temp_dir("shard-other");
    let mut args: Vec<&str> = common.to_vec();
    args.extend_from_slice(&["--master-seeds", "2", "--seed", "9", "--shard", "2/3", "--out", other.to_str().unwrap()]);
    assert_eq!(l2d2(&args).code, 0);
    let r = l2d2(&["report", "merge", "--out", out, p(0), p(1), other.to_str().unwrap()]);
    assert_eq!(r.code, 1);
    assert!(r.stderr.contains("the configuration differs from the first partial report's"), "{}", r.stderr);
    let r = l2d2(&["reproduce", "--quick", "--shard", "3/3", "--out", out]);
    assert_eq!(r.code, 2);
    assert!(r.stderr.contains("--shard expects I/N with 0 <= I < N (e.g. 0/8), found '3/3'"), "{}", r.stderr);
}

#[test]
fn the_long_horizon_experiment_compares_l2d2_with_teleop_on_set_table() {
    let out = temp_dir("repro-long");
    let r = l2d2(&[
        "reproduce",
        "--experiment",
        "long-horizon",
        "--quick",
        "--train-seeds",
        "1",
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let j = r.json();
    let c = &j["config"];
    assert_eq!(
        (c["drawings"].as_u64(), c["physical_few"].as_u64(), c["physical_all"].as_u64()),
        (Some(100), Some(25), Some(125))
    );
    assert_eq!(c["tasks"], serde_json::json!(["set-table"]));
    let rows = j["results"].as_array().unwrap();
    let methods: Vec<&str> = rows.iter().map(|x| x["method"].as_str().unwrap()).collect();
    assert_eq!(methods, ["L2D2", "Teleop"]);
    let (l2d2, teleop) = (&rows[0], &rows[1]);
    assert!(rows.iter().all(|x| x["n_rollouts"] == 10));
    // Five stages: the bowl pushed (reach, push), then the can (reach, grasp-lift, place).
    assert_eq!(teleop["segments"].as_array().unwrap().len(), 5, "{teleop}");
    let s = teleop["success_mean"].as_f64().unwrap();
    assert!(s >= 0.5, "Teleop on set-table from 125 demonstrations: {s}");
    // 100 drawings and 25 physical take less time than 125 physical.
    assert!(l2d2["teaching_time_s"].as_f64().unwrap() < 0.75 * teleop["teaching_time_s"].as_f64().unwrap());
    // Drawn on synthetic images by default, and compared with L2D2 taught from rendered ones.
    assert_eq!(c["images"], "synthetic");
    assert_eq!(j["images"][0]["task"], "set-table", "{}", j["images"]);
    assert_eq!(j["images"][0]["synthetic"][0], l2d2["success_mean"]);
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(md.contains("Set-table as its long-horizon task") && md.contains("- set-table: L2D2"), "{md}");
}
