//! The sketch baselines as plugins in the experiment (RT-Traj, S2S) and the user study.

use crate::{LEAN_POLICY, install_fixture, l2d2, temp_dir};

#[test]
fn rt_traj_runs_in_the_reproduction_with_typed_heights_and_rolled_out_sketches() {
    let out = temp_dir("rt-traj");
    let r = l2d2(&[
        "reproduce",
        "--quick",
        "--methods",
        "rt-traj,L2D2",
        "--tasks",
        "lift",
        "--train-seeds",
        "1",
        "--out",
        out.to_str().unwrap(),
        "--json",
        "--trace-baselines",
    ]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let j = r.json();
    let rows = j["results"].as_array().unwrap();
    let row = |m: &str| rows.iter().find(|x| x["method"] == m).unwrap_or_else(|| panic!("no {m} row: {j}"));
    let (rt, l2d2) = (row("RT-Traj"), row("L2D2"));
    let b = &rt["baseline"];
    assert_eq!(b["training_demos"], 160);
    // The expert height typist is about a centimetre off; most recorded sketches still lift.
    let h = b["height_error_mm"].as_f64().unwrap();
    assert!((4.0..16.0).contains(&h), "typed height error {h} mm");
    let demos = b["demo_success"].as_f64().unwrap();
    assert!(demos >= 0.5, "recorded demonstrations that succeed: {demos}");
    // It learns something from 60 rolled-out sketches, and each cost a drawing, heights, a
    // reset and robot time: more than L2D2's drawings and few physical demonstrations.
    assert!(rt["success_mean"].as_f64().unwrap() >= 0.2, "{rt}");
    let (t_rt, t_l2d2) = (rt["teaching_time_s"].as_f64().unwrap(), l2d2["teaching_time_s"].as_f64().unwrap());
    assert!(t_rt > 2.0 * t_l2d2, "RT-Traj {t_rt} s, L2D2 {t_l2d2} s");
    assert_eq!(rt["n_rollouts"], 10);
    assert!(l2d2["baseline"].is_null());
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(md.contains("## Sketch baselines") && md.contains("| lift | RT-Traj | 160 |"), "{md}");
    // The picture of RT-Traj's first 3 sketches (L2D2 is no baseline plugin: none of its own).
    let mut traces: Vec<String> = std::fs::read_dir(out.join("baselines"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    traces.sort();
    assert_eq!(traces, ["lift-rt-traj-master0-seed0.json", "lift-rt-traj-master0-seed0.png"], "{traces:?}");
    let bytes = std::fs::read(out.join("baselines").join(&traces[1])).unwrap();
    let be = |i: usize| u32::from_be_bytes([bytes[i], bytes[i + 1], bytes[i + 2], bytes[i + 3]]);
    assert_eq!((&bytes[1..4], be(16), be(20)), (&b"PNG"[..], 960, 960), "3 sketches, a row each");
    let paths: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("baselines").join(&traces[0])).unwrap()).unwrap();
    let sketches = paths.as_array().unwrap();
    assert_eq!(sketches.len(), 3);
    for (k, t) in sketches.iter().enumerate() {
        assert_eq!(t["sketch"], k, "{t}");
        let states = t["reconstructed"].as_array().unwrap().len();
        assert_eq!(states, 64, "RT-Traj's 64 states");
        assert!(t["recorded"].as_array().unwrap().len() > states && !t["demonstrated"].as_array().unwrap().is_empty());
    }
}

#[test]
fn a_baselines_failed_reconstructions_are_skipped_and_counted() {
    let dir = temp_dir("bad-baseline-reproduce");
    install_fixture(&dir, "bad-baseline");
    let out = temp_dir("bad-baseline-report");
    let mut args = vec![
        "--plugins",
        dir.to_str().unwrap(),
        "reproduce",
        "--quick",
        "--methods",
        "fixture-bad-baseline",
        "--tasks",
        "lift",
        "--train-seeds",
        "1",
        "--out",
        out.to_str().unwrap(),
        "--json",
    ];
    args.extend_from_slice(&LEAN_POLICY);
    let r = l2d2(&args);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let j = r.json();
    let b = &j["results"][0]["baseline"];
    // Every other reconstruction is NaN: half of the sketches skipped, the run carried on.
    let failed = b["failed_reconstructions"].as_u64().unwrap();
    assert!(failed > 0, "{b}");
    assert!(r.stderr.contains("skipped, its reconstruction failed"), "{}", r.stderr);
    assert_eq!(b["demo_segments"][0][0], "reach", "{b}");
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(md.contains("failed reconstructions"), "{md}");
}

#[test]
fn an_unknown_method_names_the_methods_and_installed_baselines() {
    let out = temp_dir("rt-traj-unknown");
    let r = l2d2(&["reproduce", "--quick", "--methods", "rt-trajectory", "--out", out.to_str().unwrap()]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(
        r.stderr.contains("no method or baseline plugin named 'rt-trajectory'") && r.stderr.contains("RT-Traj"),
        "{}",
        r.stderr
    );
}

/// The user study: simulated first-time users in a Latin-square order, every method's
/// demonstrations pooled across them, per-participant teaching time and the paper's tests.
#[test]
fn the_user_study_pools_participants_and_tests_time_across_them() {
    let out = temp_dir("user-study");
    let mut args = vec![
        "reproduce",
        "--experiment",
        "user-study",
        "--quick",
        "--users",
        "6",
        "--tasks",
        "scoop",
        "--methods",
        "l2d2,teleop,rt-traj",
        "--train-seeds",
        "1",
        "--out",
        out.to_str().unwrap(),
        "--json",
    ];
    // The study's pooling and statistics are checked, not success rates.
    args.extend_from_slice(&super::LEAN_POLICY);
    let r = l2d2(&args);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let j = r.json();
    let c = &j["config"];
    // 6 participants x 5 demonstrations, L2D2's 4 + 1.
    assert_eq!((c["drawings"].as_u64(), c["physical_few"].as_u64()), (Some(24), Some(6)));
    assert_eq!(c["study"]["users"], 6);
    assert_eq!(c["drawer"]["jitter_px"], 3.5, "novices by default");
    let study = &j["study"];
    let times = study["time"].as_array().unwrap();
    assert_eq!(times.len(), 1, "one replicate: master seed 0, training seed 0");
    let t = &times[0];
    assert_eq!(t["methods"], serde_json::json!(["L2D2", "Teleop", "RT-Traj"]));
    let mean: Vec<f64> = t["mean_s"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    // Per participant: 4 drawings and 1 physical take less than 5 physical, which take less
    // than 5 sketches with typed heights, each rolled out.
    assert!(mean[0] < mean[1] && mean[1] < mean[2], "{mean:?}");
    let a = &t["rm_anova"];
    assert_eq!((a["df1"].as_f64(), a["df2"].as_f64()), (Some(2.0), Some(10.0)), "{a}");
    assert!(a["p_gg"].as_f64().unwrap() < 0.05, "{a}");
    assert_eq!(t["vs_l2d2"].as_array().unwrap().len(), 2);
    let s = &study["success"][0];
    assert_eq!(s["task"], "scoop");
    assert_eq!(s["anova"]["df_between"], 2.0);
    assert_eq!(s["anova"]["df_within"], 27.0, "30 rollouts, 3 methods");
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(md.contains("## User study (Section 5.2)") && md.contains("**H2**"), "{md}");
    assert!(md.contains("judged over rollouts: one master seed"), "{md}");
    // Participants only exist in the user study.
    let r = l2d2(&["reproduce", "--quick", "--users", "4", "--out", temp_dir("no-study").to_str().unwrap()]);
    assert_eq!(r.code, 2);
    assert!(r.stderr.contains("--users: only --experiment user-study"), "{}", r.stderr);
    let r = l2d2(&[
        "reproduce",
        "--experiment",
        "user-study",
        "--images",
        "synthetic",
        "--out",
        temp_dir("study-synthetic").to_str().unwrap(),
    ]);
    assert_eq!(r.code, 2);
    assert!(r.stderr.contains("--images synthetic: the user study"), "{}", r.stderr);
}
