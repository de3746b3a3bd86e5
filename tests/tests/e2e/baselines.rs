//! The sketch baselines as plugins in the experiment (RT-Traj).

use crate::{l2d2, temp_dir};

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
