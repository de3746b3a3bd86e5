use super::*;
use crate::render::photo::PhotoStyle;
use crate::render::raster::{INSTANCE_ROBOT, object_instance};
use crate::render::{Pose3d, Renderer};
use l2d2_core::camera::Pixel;

fn square(w: u32, h: u32, x0: u32, y0: u32, side: u32) -> Mask {
    let mut m = Mask::empty(w, h);
    for y in y0..y0 + side {
        for x in x0..x0 + side {
            m.data[(y * w + x) as usize] = 1;
        }
    }
    m
}

fn det(prompt_index: usize, score: f64, mask: Mask) -> Detection {
    let centroid = mask.centroid().unwrap();
    let bbox = mask.bbox().unwrap();
    Detection { prompt_index, label: String::new(), score, mask, centroid, bbox }
}

#[test]
fn mask_geometry_counts_pixel_centres() {
    let m = square(20, 10, 4, 2, 3);
    assert_eq!(m.area(), 9);
    assert_eq!(m.centroid(), Some(Pixel::new(5.5, 3.5)));
    assert_eq!(m.bbox(), Some((Pixel::new(4.0, 2.0), Pixel::new(7.0, 5.0))));
    assert!(!m.touches_border());
    assert!(square(20, 10, 17, 2, 3).touches_border());
    assert!(square(20, 10, 4, 7, 3).touches_border());
    assert_eq!(Mask::empty(5, 5).centroid(), None);
    // Two 3 x 3 squares overlapping in a 3 x 2 strip: 6 / (9 + 9 - 6).
    let iou = square(20, 10, 4, 2, 3).iou(&square(20, 10, 4, 3, 3));
    assert!((iou - 0.5).abs() < 1e-12, "{iou}");
    assert_eq!(m.iou(&square(20, 11, 4, 2, 3)), 0.0, "different sizes");
}

#[test]
fn each_prompt_is_found_missed_or_ambiguous() {
    let (w, h) = (40, 30);
    let dets = vec![
        det(0, 0.9, square(w, h, 2, 2, 6)),
        // The same object reported twice: still found.
        det(0, 0.7, square(w, h, 2, 3, 6)),
        // A weak second blob is not a rival.
        det(1, 0.95, square(w, h, 20, 2, 6)),
        det(1, 0.3, square(w, h, 30, 20, 3)),
        // Two confident, separate detections.
        det(2, 0.6, square(w, h, 2, 20, 5)),
        det(2, 0.8, square(w, h, 20, 20, 5)),
    ];
    assert!(matches!(choose(&dets, 0), Choice::Found(d) if d.score == 0.9));
    assert!(matches!(choose(&dets, 1), Choice::Found(d) if d.score == 0.95));
    match choose(&dets, 2) {
        Choice::Ambiguous { first, second } => {
            assert_eq!((first.score, second.score), (0.8, 0.6));
        }
        other => panic!("expected ambiguous, got {}", other.label()),
    }
    assert!(matches!(choose(&dets, 3), Choice::NotFound));
    assert_eq!(choose(&dets, 2).best().map(|d| d.score), Some(0.8), "a rollout takes the best");
    assert_eq!(choose(&dets, 3).label(), "not-found");
}

#[test]
fn scores_compare_a_detection_with_the_truth() {
    let truth = square(40, 30, 10, 10, 4);
    let d = vec![det(0, 0.9, square(40, 30, 11, 10, 4))];
    let s = MaskScore::of(&choose(&d, 0), &truth);
    assert!((s.iou - 12.0 / 20.0).abs() < 1e-12, "{s:?}");
    assert!((s.centroid_error_px.unwrap() - 1.0).abs() < 1e-12);
    let missed = MaskScore::of(&choose(&d, 1), &truth);
    assert_eq!((missed.iou, missed.centroid_error_px), (0.0, None));
}

#[test]
fn the_overlay_marks_masks_boxes_and_centroids() {
    let img = image::RgbaImage::from_pixel(40, 30, image::Rgba([100, 100, 100, 255]));
    let d = det(1, 0.9, square(40, 30, 10, 10, 8));
    let out = overlay(&img, std::slice::from_ref(&d));
    assert_eq!(out.dimensions(), (40, 30));
    let c = OVERLAY_COLOURS[1];
    // Inside the mask: half tint. On the box: the colour. Far away: unchanged.
    let inside = out.get_pixel(12, 16).0;
    let tint: Vec<u8> = (0..3).map(|k| ((100 + u16::from(c[k])) / 2) as u8).collect();
    assert_eq!(&inside[..3], &tint[..]);
    assert_eq!(&out.get_pixel(10, 10).0[..3], &c);
    assert_eq!(&out.get_pixel(30, 25).0[..3], &[100, 100, 100]);
}

#[test]
fn the_renderer_knows_which_object_each_pixel_shows() {
    let scene = l2d2_core::Scene::builtin_default();
    let (_, camera) = scene.drawing_camera().unwrap();
    let renderer = Renderer::new(&scene, camera);
    let spec = l2d2_core::world::ObjectSpec {
        name: "cube".into(),
        prompt: "red cube".into(),
        shape: l2d2_core::world::Shape::Box { size: [0.05, 0.05, 0.05] },
        color: [205, 35, 35],
        movable: true,
    };
    let w = scene.workspace.center();
    let centre = nalgebra::Point3::new(w.x, w.y, scene.table_top_z + 0.025);
    let state = l2d2_core::world::ObjectState::resting(l2d2_core::Pose::translation(centre.x, centre.y, centre.z));
    let q = scene.home.clone();
    let canvas = renderer.render(&Pose3d {
        q: &q,
        gripper_opening: 0.08,
        specs: std::slice::from_ref(&spec),
        objects: &[state],
    });
    let truth = Mask { width: canvas.width, height: canvas.height, data: canvas.instance_pixels(object_instance(0)) };
    assert!(truth.area() > 300, "the cube covers {} px", truth.area());
    let projected = camera.project(&centre).pixel().unwrap();
    let c = truth.centroid().unwrap();
    assert!(c.distance(&projected) < 6.0, "mask centroid {c:?}, projected centre {projected:?}");
    // Every cube pixel is red-ish in the image, and the robot has pixels of its own.
    for (i, v) in truth.data.iter().enumerate() {
        if *v != 0 {
            let p = canvas.color[i];
            assert!(p[0] > 2 * p[1], "pixel {i} of the cube is {p:?}");
        }
    }
    assert!(canvas.instance_pixels(INSTANCE_ROBOT).iter().filter(|v| **v != 0).count() > 5000);
}

#[test]
fn photo_styles_are_seeded_and_keep_the_scene_recognisable() {
    let (img, _, _) = crate::render::test_pattern(160, 120);
    let a = PhotoStyle::sample(3).apply(&img, 3);
    let b = PhotoStyle::sample(3).apply(&img, 3);
    assert_eq!(a, b, "the same seed gives the same image");
    let c = PhotoStyle::sample(4).apply(&img, 4);
    assert_ne!(a, c);
    assert_ne!(a, img);
    // Mean absolute change per channel: visible, but not a different picture.
    let diff: f64 = a
        .pixels()
        .zip(img.pixels())
        .map(|(p, q)| (0..3).map(|k| (f64::from(p.0[k]) - f64::from(q.0[k])).abs()).sum::<f64>())
        .sum::<f64>()
        / (160.0 * 120.0 * 3.0);
    assert!((2.0..40.0).contains(&diff), "mean change {diff}");
}

/// `segment-eval`'s service on the built-in colour segmenter: flat Lift renders label one
/// visible cube each, and it finds every one with a mask close to the renderer's.
#[test]
fn the_evaluation_scores_the_colour_segmenter_against_the_renderers_masks() {
    use super::evaluation::{ImageStyle, evaluate};
    let plugins = l2d2_plugin::Plugins::new(&l2d2_plugin::PluginsOptions::default()).unwrap();
    let bench = crate::workbench::Workbench::new(l2d2_core::Scene::builtin_default(), plugins);
    let (_, camera) = bench.drawing_camera().unwrap();
    let renderer = Renderer::new(bench.scene(), camera);
    let mut env = bench.env("lift").unwrap();
    let mut seg = bench.segmenter("color").unwrap();
    let mut images = 0;
    let row = evaluate(&mut env, &renderer, seg.as_mut(), 0..4, ImageStyle::Flat, &mut || images += 1).unwrap();
    assert_eq!(images, 4);
    assert_eq!((row.task.as_str(), row.style, row.objects), ("lift", ImageStyle::Flat, 4), "{row:?}");
    assert_eq!((row.found, row.not_found, row.ambiguous), (4, 0, 0), "{row:?}");
    assert!(row.mean_iou > 0.8 && row.mean_centroid_error_px < 2.0, "{row:?}");
    assert!(row.p95_centroid_error_px >= row.mean_centroid_error_px && row.ms_per_image > 0.0, "{row:?}");
}
