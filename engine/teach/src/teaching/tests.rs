use super::*;
use l2d2_core::sketch::{GripperEvent, ImageRef};
use l2d2_core::world::GripperAction;

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("l2d2-teaching-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn drawing() -> Drawing {
    Drawing::new(
        ImageRef { id: "lift-00003".into(), width: 1080, height: 810 },
        vec![Pixel::new(100.25, 200.5), Pixel::new(110.0, 220.125), Pixel::new(130.0, 260.0)],
        vec![],
        vec![GripperEvent { index: 1, action: GripperAction::Close }],
    )
    .unwrap()
}

fn demo() -> PhysicalDemo {
    let pose = Pose::from_parts(
        Translation3::new(0.1 + 1e-17, -0.7000000000000001, 0.3),
        UnitQuaternion::from_euler_angles(3.0, 0.1, -0.7),
    );
    let object = ObjectState { held: true, fill: 0.25, ..ObjectState::resting(pose) };
    let frames = (0..3)
        .map(|k| Recorded {
            time: k as f64 * 0.01,
            q: vec![0.1 * k as f64, -1.2, 1.0 / 3.0, 0.0, 1.5, -0.2],
            tcp: pose,
            gripper_opening: 0.085 / 3.0,
            closed: k > 0,
            objects: vec![object],
        })
        .collect();
    PhysicalDemo { frames, attempts: 2, robot_time_s: 12.34, success: 1.0 }
}

#[test]
fn a_folder_keeps_drawings_and_physical_demos_exactly() {
    let dir = tmp("round-trip");
    let f = TeachingFolder::open_or_create(&dir, Session::new("lift", "builtin", "overhead"), false).unwrap();
    f.save_drawing("lift-00003", &drawing(), Some(7.5)).unwrap();
    f.save_physical("teleop-00001", &demo(), Some(1)).unwrap();
    let again = TeachingFolder::open(&dir).unwrap();
    assert_eq!(again.session().task, "lift");
    let d = again.drawings().unwrap();
    assert_eq!(d.len(), 1);
    assert_eq!((d[0].name.as_str(), &d[0].drawing, d[0].time_s), ("lift-00003", &drawing(), Some(7.5)));
    let p = again.physical().unwrap();
    assert_eq!(p, vec![("teleop-00001".to_string(), demo())], "bit for bit");
    // The drawing file is the drawing format plus time_s: `drawing check` reads it.
    let text = std::fs::read_to_string(dir.join("drawings/lift-00003.json")).unwrap();
    assert!(text.contains("\"format\": \"l2d2-drawing\"") && text.contains("\"time_s\": 7.5"), "{text}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn nothing_is_replaced_without_force_and_a_folder_keeps_its_task() {
    let dir = tmp("force");
    let f = TeachingFolder::open_or_create(&dir, Session::new("lift", "builtin", "overhead"), false).unwrap();
    f.save_drawing("a", &drawing(), None).unwrap();
    let e = f.save_drawing("a", &drawing(), None).unwrap_err();
    assert!(matches!(e, TeachingError::Exists { .. }) && e.to_string().contains("use --force"), "{e}");
    let forced = TeachingFolder::open_or_create(&dir, Session::new("lift", "builtin", "overhead"), true).unwrap();
    forced.save_drawing("a", &drawing(), Some(1.0)).unwrap();
    assert_eq!(forced.drawings().unwrap()[0].time_s, Some(1.0));
    let e = TeachingFolder::open_or_create(&dir, Session::new("push", "builtin", "overhead"), false).unwrap_err();
    assert_eq!(
        e.to_string(),
        format!(
            "{}: this folder teaches task 'lift', the command asked for 'push' (use another --data folder)",
            dir.join("session.json").display()
        )
    );
    // A leftover temporary of an interrupted write is not a drawing.
    std::fs::write(dir.join("drawings/.a.json.tmp-1-0"), "{").unwrap();
    assert_eq!(forced.drawings().unwrap().len(), 1);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn names_stay_inside_the_folder_and_bad_files_are_named() {
    let dir = tmp("names");
    let f = TeachingFolder::open_or_create(&dir, Session::new("lift", "builtin", "overhead"), false).unwrap();
    for bad in ["../escape", "a/b", "", ".hidden", "x".repeat(101).as_str(), "a b"] {
        let e = f.save_drawing(bad, &drawing(), None).unwrap_err();
        assert!(e.to_string().contains("expected 1 to 100 letters"), "{bad}: {e}");
    }
    assert!(!dir.parent().unwrap().join("escape.json").exists());
    // A physical file of a future version, and one with a broken quaternion.
    f.save_physical("p", &demo(), None).unwrap();
    let path = dir.join("physical/p.json");
    let text = std::fs::read_to_string(&path).unwrap();
    std::fs::write(&path, text.replace("\"version\":1", "\"version\":7")).unwrap();
    let e = f.physical().unwrap_err().to_string();
    assert!(e.contains("version: this engine reads version 1 of l2d2-physical-demo, the file is version 7"), "{e}");
    let broken = text.replacen("\"quat_xyzw\":[", "\"quat_xyzw\":[5.0,", 1);
    std::fs::write(&path, broken).unwrap();
    let e = f.physical().unwrap_err().to_string();
    assert!(e.contains("p.json"), "{e}");
    let e = TeachingFolder::open(&dir.join("nothing")).unwrap_err().to_string();
    assert!(e.contains("not a teaching folder"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn an_edited_folder_is_refused_by_file_and_field_before_its_data_is_used() {
    let dir = tmp("edited");
    let f = TeachingFolder::open_or_create(&dir, Session::new("lift", "builtin", "overhead"), false).unwrap();
    let shape = DataShape { joints: 6, objects: 1 };
    f.save_physical("p", &demo(), None).unwrap();
    assert!(f.check_shape(shape).is_ok());
    let path = dir.join("physical/p.json");
    let text = std::fs::read_to_string(&path).unwrap();
    let edit = |from: &str, to: &str| {
        assert!(text.contains(from), "{from} not in the file");
        std::fs::write(&path, text.replacen(from, to, 1)).unwrap();
    };
    // Frames of two robots in one file.
    let q0 = "\"q\":[0.0,-1.2,";
    edit(q0, "\"q\":[");
    let e = f.physical().unwrap_err().to_string();
    assert!(e.contains("frames[1]: 6 joint angles and 1 objects; frames[0] has 4 and 1"), "{e}");
    // The same count in every frame, but not the robot's.
    let short: String = text.replace("-1.2,0.3333333333333333,", "");
    std::fs::write(&path, &short).unwrap();
    let e = f.check_shape(shape).unwrap_err().to_string();
    assert!(e.contains("frames[0].q: 4 joint angles; the robot has 6 joints"), "{e}");
    // No objects, another task, an absurd pose.
    std::fs::write(&path, text.replace("\"objects\":[{", "\"objects\":[],\"_\":[{")).unwrap();
    assert!(f.physical().is_err());
    let none = {
        let v: serde_json::Value = serde_json::from_str(&text).unwrap();
        let mut v = v;
        for fr in v["frames"].as_array_mut().unwrap() {
            fr["objects"] = serde_json::json!([]);
        }
        v.to_string()
    };
    std::fs::write(&path, none).unwrap();
    let e = f.check_shape(shape).unwrap_err().to_string();
    assert!(e.contains("frames[0].objects: 0 objects; task 'lift' has 1"), "{e}");
    edit("\"task\":\"lift\"", "\"task\":\"push\"");
    let e = f.physical().unwrap_err().to_string();
    assert!(e.contains("task: a demonstration of 'push'; this folder teaches 'lift'"), "{e}");
    let mut far: serde_json::Value = serde_json::from_str(&text).unwrap();
    far["frames"][0]["tcp"]["xyz"][0] = serde_json::json!(1e300);
    std::fs::write(&path, far.to_string()).unwrap();
    let e = f.physical().unwrap_err().to_string();
    assert!(e.contains("is more than 100 m from the robot's base"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[cfg(unix)]
#[test]
fn links_planted_in_a_folder_are_never_written_through() {
    let dir = tmp("links");
    let outside = tmp("links-outside");
    std::fs::create_dir_all(&outside).unwrap();
    std::fs::write(outside.join("victim.json"), b"keep me").unwrap();
    let f = TeachingFolder::open_or_create(&dir, Session::new("lift", "builtin", "overhead"), true).unwrap();
    std::fs::create_dir_all(dir.join("drawings")).unwrap();
    std::os::unix::fs::symlink(outside.join("victim.json"), dir.join("drawings/a.json")).unwrap();
    f.save_drawing("a", &drawing(), None).unwrap();
    assert_eq!(std::fs::read(outside.join("victim.json")).unwrap(), b"keep me");
    assert!(!std::fs::symlink_metadata(dir.join("drawings/a.json")).unwrap().file_type().is_symlink());
    // A planted folder link is refused by name.
    std::os::unix::fs::symlink(&outside, dir.join("physical")).unwrap();
    let e = f.save_physical("p", &demo(), None).unwrap_err().to_string();
    assert!(e.contains("physical") && e.contains("is a symbolic link"), "{e}");
    assert_eq!(std::fs::read_dir(&outside).unwrap().count(), 1, "nothing written outside");
    let _ = std::fs::remove_dir_all(&dir);
    let _ = std::fs::remove_dir_all(&outside);
}
