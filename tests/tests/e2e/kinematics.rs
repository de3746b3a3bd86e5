//! `l2d2 fk` and `l2d2 ik`: JSON shapes, values and bad input.

use crate::l2d2;

const HOME: &str = "-1.294042,-1.397546,-1.880656,-1.434188,1.570796,0.276754";

#[test]
fn fk_prints_the_tool0_matrix() {
    let r = l2d2(&["fk", "--q", "0,0,0,0,0,0", "--json"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let j = r.json();
    assert_eq!(j["frame"], "tool0");
    let m = j["matrix"].as_array().unwrap();
    assert_eq!(m.len(), 4);
    assert!(m.iter().all(|row| row.as_array().unwrap().len() == 4));
    // All joints zero: tool0 at x = -(a2 + a3) = 1.1843, y = d4 + d6 = 0.256141, z = d1 - d5.
    assert!((m[0][3].as_f64().unwrap() - 1.1843).abs() < 1e-9);
    assert!((m[1][3].as_f64().unwrap() - 0.256141).abs() < 1e-9);
    assert!((m[2][3].as_f64().unwrap() - 0.0116).abs() < 1e-9);
    assert_eq!(m[3], serde_json::json!([0.0, 0.0, 0.0, 1.0]));
}

#[test]
fn ik_round_trips_through_fk() {
    let fk = l2d2(&["fk", "--q", HOME, "--json"]).json();
    let flat: Vec<String> = fk["matrix"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|r| r.as_array().unwrap().iter().map(|v| v.to_string()))
        .collect();
    let r = l2d2(&["ik", "--matrix", &flat.join(","), "--near", HOME, "--json"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let j = r.json();
    let sols = j["solutions"].as_array().unwrap();
    assert_eq!(sols.len(), 8, "a generic pose has all eight branches");
    let nearest: Vec<f64> = j["nearest"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
    let home: Vec<f64> = HOME.split(',').map(|v| v.parse().unwrap()).collect();
    for (a, b) in nearest.iter().zip(&home) {
        assert!((a - b).abs() < 1e-6, "nearest {nearest:?} vs seed {home:?}");
    }
}

#[test]
fn unreachable_pose_exits_1_with_one_line() {
    let r = l2d2(&["ik", "--matrix", "1,0,0,3,0,1,0,0,0,0,1,0.5,0,0,0,1", "--json"]);
    assert_eq!(r.code, 1);
    assert!(r.stdout.is_empty());
    assert_eq!(r.stderr.trim().lines().count(), 1, "{}", r.stderr);
    assert!(r.stderr.contains("unreachable"), "{}", r.stderr);
}

#[test]
fn bad_numbers_exit_2_and_name_the_option() {
    for (args, needle) in [
        (vec!["fk", "--q", "0,0,0"], "expected 6"),
        (vec!["fk", "--q", "0,0,0,0,zero,0"], "'zero') is not a number"),
        (vec!["fk", "--q", "0,0,0,0,NaN,0"], "not finite"),
        (vec!["ik", "--matrix", "1,0,0"], "--matrix: expected 16"),
        (vec!["ik", "--matrix", "2,0,0,0,0,1,0,0,0,0,1,0,0,0,0,1"], "not a rotation"),
        (vec!["ik", "--matrix", "1,0,0,0.5,0,1,0,0,0,0,1,0.5,0,0,0,1", "--near", "1,2"], "--near"),
        (vec!["fk"], "--q"),
    ] {
        let r = l2d2(&args);
        assert_eq!(r.code, 2, "{args:?}: {}", r.stderr);
        assert!(r.stderr.contains(needle), "{args:?}: {}", r.stderr);
        assert!(!r.stderr.contains("panicked"), "{}", r.stderr);
    }
}

#[test]
fn a_malformed_urdf_is_a_domain_error() {
    let d = crate::temp_dir("urdf");
    let f = d.join("broken.urdf");
    std::fs::write(&f, "<robot name='x'><link name='a'>").unwrap();
    let r = l2d2(&["fk", "--q", "0", "--urdf", f.to_str().unwrap()]);
    assert_eq!(r.code, 1, "{}", r.stderr);
    assert!(r.stderr.contains("broken.urdf"), "{}", r.stderr);
    let r = l2d2(&["fk", "--q", "0,0,0,0,0,0", "--urdf", d.join("missing.urdf").to_str().unwrap()]);
    assert_eq!(r.code, 1);
    assert!(r.stderr.contains("missing.urdf"), "{}", r.stderr);
}
