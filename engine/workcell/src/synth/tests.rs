use super::*;

const W: u32 = 200;
const H: u32 = 150;

fn rect(x0: u32, y0: u32, x1: u32, y1: u32) -> Mask {
    let mut m = Mask::empty(W, H);
    for y in y0..y1 {
        for x in x0..x1 {
            m.data[(y * W + x) as usize] = 1;
        }
    }
    m
}

/// A grey table with a red and a blue square on it and a dark "arm" bar.
fn scene() -> (image::RgbaImage, Vec<SourceObject>, Mask, Mask) {
    let mut img = image::RgbaImage::from_pixel(W, H, image::Rgba([200, 190, 160, 255]));
    let red = rect(30, 30, 50, 50);
    let blue = rect(120, 90, 136, 106);
    let arm = rect(90, 0, 100, 60);
    for (m, c) in [(&red, [205, 35, 35]), (&blue, [35, 75, 205]), (&arm, [40, 40, 45])] {
        for (i, v) in m.data.iter().enumerate() {
            if *v != 0 {
                img.put_pixel(i as u32 % W, i as u32 / W, image::Rgba([c[0], c[1], c[2], 255]));
            }
        }
    }
    let objects = vec![
        SourceObject { prompt: "red cube".into(), mask: red },
        SourceObject { prompt: "blue bowl".into(), mask: blue },
    ];
    (img, objects, rect(10, 10, 190, 140), arm)
}

#[test]
fn objects_move_whole_onto_free_table_and_the_rest_stays() {
    let (img, objects, region, arm) = scene();
    let s = Synthesizer::new(&img, objects.clone(), &region, &arm, None).unwrap();
    // Where the objects were, the table colour is back.
    let bg = s.background();
    assert_eq!(bg.get_pixel(40, 40).0, [200, 190, 160, 255]);
    assert_eq!(bg.get_pixel(128, 98).0, [200, 190, 160, 255]);
    let mut moved_any = false;
    for seed in 0..20 {
        let out = s.sample(seed).unwrap();
        assert_eq!(out.objects.len(), 2);
        for (k, (p, o)) in out.objects.iter().zip(&objects).enumerate() {
            assert_eq!(p.prompt, o.prompt);
            moved_any |= p.offset != [0, 0];
            // Every pixel of the object arrives, with its colour, on the table and off the arm.
            let src = img.get_pixel(o.mask.centroid().unwrap().u as u32, o.mask.centroid().unwrap().v as u32).0;
            let n = out.labels.iter().filter(|l| **l == k as u8 + 1).count();
            assert_eq!(n, o.mask.area());
            for (i, l) in out.labels.iter().enumerate() {
                if *l == k as u8 + 1 {
                    let (x, y) = (i as u32 % W, i as u32 / W);
                    assert_eq!(out.image.get_pixel(x, y).0, src);
                    assert!(region.contains(x as i64, y as i64));
                    assert!(!dilate(&arm, GAP_PX - 1).contains(x as i64, y as i64), "seed {seed}: on the arm");
                }
            }
            let c = [p.centroid[0], p.centroid[1]];
            let expect = o.mask.centroid().unwrap();
            assert!((c[0] - expect.u - p.offset[0] as f64).abs() < 1e-9);
            assert!((c[1] - expect.v - p.offset[1] as f64).abs() < 1e-9);
        }
        // The arm is untouched.
        assert_eq!(out.image.get_pixel(95, 20).0, [40, 40, 45, 255]);
        // The two objects stay apart.
        let a = &out.objects[0].bbox;
        let b = &out.objects[1].bbox;
        let apart = a[2] + GAP_PX as f64 <= b[0] + 1.0
            || b[2] + GAP_PX as f64 <= a[0] + 1.0
            || a[3] + GAP_PX as f64 <= b[1] + 1.0
            || b[3] + GAP_PX as f64 <= a[1] + 1.0;
        assert!(apart, "seed {seed}: {a:?} and {b:?} overlap");
    }
    assert!(moved_any);
    assert_eq!(s.sample(5).unwrap().image, s.sample(5).unwrap().image, "seeded");
    assert_ne!(s.sample(5).unwrap().image, s.sample(6).unwrap().image);
}

#[test]
fn an_empty_scene_photo_fills_the_uncovered_pixels() {
    let (img, objects, region, arm) = scene();
    let empty = image::RgbaImage::from_pixel(W, H, image::Rgba([10, 200, 10, 255]));
    let s = Synthesizer::new(&img, objects, &region, &arm, Some(&empty)).unwrap();
    let out = s.sample(1).unwrap();
    let bg = out.labels.iter().position(|l| *l == 0).unwrap();
    assert_eq!(out.image.get_pixel(bg as u32 % W, bg as u32 / W).0, [10, 200, 10, 255]);
}

#[test]
fn impossible_requests_are_named() {
    let (img, mut objects, region, arm) = scene();
    // No room: a region barely larger than the red square.
    let tiny = rect(28, 28, 52, 52);
    let s = Synthesizer::new(&img, objects.clone(), &tiny, &Mask::empty(W, H), None).unwrap();
    match s.sample(0).unwrap_err() {
        SynthError::NoFreePlace { prompt, tries, .. } => {
            assert_eq!(tries, MAX_TRIES);
            assert!(prompt == "blue bowl" || prompt == "red cube");
        }
        e => panic!("{e}"),
    }
    let e = Synthesizer::new(&img, objects.clone(), &region, &rect(0, 0, W, H), None).unwrap_err();
    assert_eq!(e, SynthError::NoTable);
    objects[0].mask = rect(0, 40, 10, 50);
    let e = Synthesizer::new(&img, objects.clone(), &region, &arm, None).unwrap_err();
    assert_eq!(e.to_string(), "the mask of \"red cube\" touches the image border; the object may be cut off");
    objects[0].mask = Mask::empty(W, H);
    assert!(matches!(Synthesizer::new(&img, objects.clone(), &region, &arm, None), Err(SynthError::EmptyMask { .. })));
    let small = image::RgbaImage::new(10, 10);
    let e = Synthesizer::new(&img, vec![], &region, &arm, Some(&small)).unwrap_err();
    assert_eq!(e.to_string(), "the background image is 10 x 10, the source image 200 x 150");
}

#[test]
fn the_table_region_is_the_table_inside_the_working_region() {
    let scene = l2d2_core::Scene::builtin_default();
    let (_, camera) = scene.drawing_camera().unwrap();
    let (table, footprint) = crate::synth::table_corners(&scene);
    let region = table_region(&camera, &table, &footprint);
    assert!(region.area() > 50_000, "{} px", region.area());
    // W's centre on the table is inside; a point past the table's edge is not.
    let c = scene.workspace.center();
    let inside = camera.project(&Point3::new(c.x, c.y, scene.table_top_z)).pixel().unwrap();
    assert!(region.contains(inside.u as i64, inside.v as i64));
    let h = scene.table_size * 0.5;
    let t = scene.table_pose.translation.vector;
    let off = camera.project(&Point3::new(t.x + h.x + 0.3, t.y, scene.table_top_z)).pixel();
    if let Some(p) = off {
        assert!(!region.contains(p.u as i64, p.v as i64));
    }
}
