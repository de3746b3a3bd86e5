//! The geometry of L2D2-A: rays against the camera model, stage progress, and heights learned
//! from recordings that put a drawing's points back where the recordings went.

use super::*;
use l2d2_core::scene::Scene;

fn camera() -> Camera {
    Scene::builtin_default().drawing_camera().unwrap().1
}

#[test]
fn a_pixels_ray_meets_a_height_where_the_camera_sees_the_point() {
    let cam = camera();
    for p in [Point3::new(0.1, 0.7, 0.05), Point3::new(-0.3, 0.5, 0.3), Point3::new(0.25, 0.9, 0.0)] {
        let px = cam.project(&p).pixel().unwrap();
        let back = ray_at_height(&cam, &px, p.z).unwrap();
        assert!((back - p).norm() < 1e-9, "{p} came back as {back}");
    }
    // Above the camera, the ray meets the plane behind it.
    let px = cam.project(&Point3::new(0.0, 0.7, 0.0)).pixel().unwrap();
    assert_eq!(ray_at_height(&cam, &px, cam.eye().z + 1.0), None);
}

#[test]
fn places_run_from_0_to_1_within_each_stage() {
    let px: Vec<Pixel> = (0..7).map(|i| Pixel::new(10.0 * i as f64, 0.0)).collect();
    let closed = [false, false, false, true, true, true, false];
    let p = stage_places(&px, &closed);
    assert_eq!(p.iter().map(|x| x.stage).collect::<Vec<_>>(), vec![0, 0, 0, 1, 1, 1, 2]);
    assert_eq!(p[0].progress, 0.0);
    assert!((p[1].progress - 0.5).abs() < 1e-12 && (p[2].progress - 1.0).abs() < 1e-12);
    assert!((p[4].progress - 0.5).abs() < 1e-12);
    assert_eq!((p[6].stage, p[6].progress), (2, 0.0), "a stage of one point");
    // A stage without length (a pause) progresses by its count.
    let still = vec![Pixel::new(5.0, 5.0); 3];
    let q = stage_places(&still, &[false; 3]);
    assert_eq!(q.iter().map(|x| x.progress).collect::<Vec<_>>(), vec![0.0, 0.5, 1.0]);
}

/// A pick recorded at 100 Hz: from high over the start (at 0.5 m/s), down to the object
/// (0.1 m/s), a pause while the gripper closes, up (0.1 m/s) and across (0.5 m/s).
fn pick(start: Point3<f64>, object: Point3<f64>, place: Point3<f64>) -> Vec<TcpSample> {
    let mut path: Vec<TcpSample> = Vec::new();
    let mut go = |to: Point3<f64>, speed: f64, closed: bool| {
        let from = path.last().map_or(start, |s| s.position);
        let t0 = path.last().map_or(0.0, |s| s.time_s);
        let n = (((to - from).norm() / speed) / 0.01).ceil().max(1.0) as usize;
        for i in 1..=n {
            let f = i as f64 / n as f64;
            path.push(TcpSample { time_s: t0 + 0.01 * i as f64, position: from + (to - from) * f, closed });
        }
    };
    let above = object + nalgebra::Vector3::new(0.0, 0.0, 0.15);
    go(above, 0.5, false);
    go(object, 0.1, false);
    go(object, 1.0, true); // the pause: one frame per 10 ms at the same place
    go(object, 1.0, true);
    let lifted = object + nalgebra::Vector3::new(0.0, 0.0, 0.2);
    go(lifted, 0.1, true);
    go(place, 0.5, true);
    path
}

#[test]
fn heights_learned_from_recordings_put_a_new_drawing_back_in_3d() {
    let cam = camera();
    let start = Point3::new(0.0, 0.55, 0.45);
    let recordings: Vec<Vec<TcpSample>> = [(-0.2, 0.7), (0.1, 0.8), (0.2, 0.65)]
        .iter()
        .map(|&(x, y)| pick(start, Point3::new(x, y, 0.03), Point3::new(x + 0.1, y - 0.1, 0.25)))
        .collect();
    let heights = StageProfile::fit(&recordings, &cam).unwrap();
    assert_eq!(heights.stages(), 2);
    let start_of_stage = StagePlace { stage: 0, progress: 0.0 };
    assert!((heights.height(&start_of_stage) - 0.45).abs() < 0.02, "{}", heights.height(&start_of_stage));
    // A pick at a place none of the recordings went, seen only as pixels and marks.
    let new = pick(start, Point3::new(-0.05, 0.75, 0.03), Point3::new(0.05, 0.65, 0.25));
    let pixels: Vec<Pixel> = new.iter().map(|s| cam.project(&s.position).pixel().unwrap()).collect();
    let closed: Vec<bool> = new.iter().map(|s| s.closed).collect();
    let lifted = heights.lift(&cam, &pixels, &closed);
    let grasp = new.iter().position(|s| s.closed).unwrap();
    let at_grasp = lifted[grasp].unwrap();
    assert!((at_grasp - new[grasp].position).norm() < 0.002, "grasp point {at_grasp} against {}", new[grasp].position);
    let mean: f64 =
        lifted.iter().zip(&new).map(|(l, s)| (l.unwrap() - s.position).norm()).sum::<f64>() / new.len() as f64;
    assert!(mean < 0.03, "mean error {:.1} mm", mean * 1e3);
    // Speeds: fast across, slow down to the object and up from it, the pause left out.
    assert!((heights.speed(0, 0.2) - 0.5).abs() < 0.05, "{}", heights.speed(0, 0.2));
    assert!((heights.speed(1, 0.0) - 0.1).abs() < 0.05, "{}", heights.speed(1, 0.0));
}

/// A grasp lies at the end of a steep descent, a few pixels of a long approach: the bins
/// near a stage's end average the recordings over a stretch of that descent, while the stage's
/// end itself takes the height each recording had at its gripper change.
#[test]
fn a_stage_ends_at_the_height_its_gripper_change_was_recorded_at() {
    let cam = camera();
    let start = Point3::new(0.0, 0.55, 0.45);
    // Approaches of different lengths: the descent is a different share of each.
    let recordings: Vec<Vec<TcpSample>> = [(-0.3, 0.85), (0.05, 0.6), (0.3, 0.8)]
        .iter()
        .map(|&(x, y)| pick(start, Point3::new(x, y, 0.03), Point3::new(x, y - 0.1, 0.25)))
        .collect();
    let profile = StageProfile::fit(&recordings, &cam).unwrap();
    let end = |stage: usize, progress: f64| profile.height(&StagePlace { stage, progress });
    assert!((end(0, 1.0) - 0.03).abs() < 1e-9, "grasp at {:.4} m", end(0, 1.0));
    assert!((end(1, 0.0) - 0.03).abs() < 1e-9, "lift starts at {:.4} m", end(1, 0.0));
    // (The first recorded moment is a step into the approach.)
    assert!((end(0, 0.0) - 0.45).abs() < 0.005 && (end(1, 1.0) - 0.25).abs() < 1e-9);
    // The last bin's centre is still partway down the descents.
    let bin = end(0, 1.0 - 0.5 / StageProfile::BINS as f64);
    assert!(bin > 0.035, "the last bin averages the descent: {bin:.4} m");
    // Between the two, heights run from one to the other.
    let mid = end(0, 1.0 - 0.25 / StageProfile::BINS as f64);
    assert!((mid - (bin + 0.03) / 2.0).abs() < 1e-9);
}

#[test]
fn a_lifted_path_is_re_timed_at_the_demonstrations_speed() {
    let cam = camera();
    let start = Point3::new(0.0, 0.55, 0.45);
    let recordings = vec![pick(start, Point3::new(0.0, 0.7, 0.03), Point3::new(0.1, 0.6, 0.25))];
    let profile = StageProfile::fit(&recordings, &cam).unwrap();
    // A straight path of 0.5 m, drawn as 11 evenly spaced points, all of stage 0 at speed 0.5.
    let path: Vec<Point3<f64>> = (0..11).map(|i| Point3::new(-0.25 + 0.05 * i as f64, 0.6, 0.4)).collect();
    let place = |stage: usize, progress: f64| StagePlace { stage, progress };
    let progress: Vec<StagePlace> = (0..11).map(|i| place(0, 0.2 + 0.01 * i as f64)).collect();
    let timed = profile.retime(&path, &progress, 0.06);
    // 0.5 m at 0.5 m/s is 1 s: about 17 steps of 60 ms (3 cm each).
    assert!((17..=19).contains(&timed.len()), "{} states", timed.len());
    let steps: Vec<f64> = timed.windows(2).map(|w| (w[1].1 - w[0].1).norm()).collect();
    assert!(steps[..steps.len() - 1].iter().all(|s| (s - 0.03).abs() < 0.004), "{steps:?}");
    assert_eq!(timed.first().map(|t| t.0), Some(0.0));
    assert_eq!(timed.last().map(|t| (t.0, t.1)), Some((10.0, path[10])));
    // Two stages: each keeps its first and last point, so the gripper change stays in place.
    let two: Vec<StagePlace> = (0..11).map(|i| place(usize::from(i > 5), 0.5)).collect();
    let timed = profile.retime(&path, &two, 0.06);
    assert!(timed.iter().any(|t| t.0 == 5.0) && timed.iter().any(|t| t.0 == 6.0), "{timed:?}");
}

#[test]
fn no_recording_the_camera_sees_is_an_error() {
    let cam = camera();
    let behind = vec![vec![TcpSample { time_s: 0.0, position: cam.eye() - cam.view_direction(), closed: false }]];
    assert_eq!(StageProfile::fit(&behind, &cam), Err(AnchorError::NoDemonstrations));
    assert_eq!(StageProfile::fit(&[], &cam), Err(AnchorError::NoDemonstrations));
}
