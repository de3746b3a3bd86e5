use super::*;
use crate::teacher::DrawerProfile;
use l2d2_plugin::{Plugins, PluginsOptions};
use l2d2_workcell::workbench::Workbench;

#[test]
fn a_synthetic_image_shows_the_scene_the_drawer_draws_on() {
    let bench = Workbench::new(l2d2_core::Scene::builtin_default(), Plugins::new(&PluginsOptions::default()).unwrap());
    let (_, camera) = bench.drawing_camera().unwrap();
    let renderer = Renderer::new(bench.scene(), camera);
    let mut segmenter = bench.segmenter("color").unwrap();
    let mut env = bench.env("pick-place").unwrap();
    let specs = env.info().objects.clone();
    let scenes = SyntheticScenes::new(&mut env, bench.scene(), &renderer, segmenter.as_mut(), &camera, 7).unwrap();
    let source = scenes.source.clone();
    let block = specs.iter().position(|s| s.movable).unwrap();
    let bin = specs.iter().position(|s| !s.movable).unwrap();
    let mut travel = Vec::new();
    for seed in 0..6 {
        let shown = scenes.scene(&mut env, seed).unwrap();
        let objects = &shown.obs.objects;
        // The fixed bin stays; the block moves on the table plane, at its height.
        assert_eq!(objects[bin].position(), source[bin].position());
        assert!((objects[block].position().z - source[block].position().z).abs() < 1e-9);
        travel.push((objects[block].position() - source[block].position()).norm());
        // Where the drawer takes the block to be is where the image shows it: the recorded
        // pixel (the moved mask's centroid) and the block's projected centre differ only as
        // a visible top and side differ from the centre in a render (a few pixels).
        let k = shown.tracked.iter().position(|&t| t == block).unwrap();
        let projected = camera.project(&objects[block].position()).pixel().unwrap();
        let e = projected.distance(&shown.object_pixels[k]);
        assert!(e < 8.0, "seed {seed}: {e:.1} px between the block's pixel and its projected centre");
        assert_eq!((shown.canvas.width, shown.canvas.height), (1080, 810));
        // The drawer draws on it; the drawing is a valid one for the image.
        let mut rng = l2d2_core::rng::Rng::new(seed);
        let sd =
            crate::scenes::draw_on(&mut env, shown, &camera, &DrawerProfile::expert(), "pick-place", seed, &mut rng)
                .unwrap();
        assert!(sd.drawn.drawing.stroke.len() > 10);
        assert!(sd.drawn.intent.object_travel_m > 0.05, "seed {seed}: the plan carries the block");
    }
    assert!(travel.iter().filter(|t| **t > 0.03).count() >= 4, "the block moves: {travel:?}");
}

/// A run's images through [`crate::scenes::SceneSource`]: rendered ones are the scene of
/// each seed as `render_scene` gives it; synthetic ones keep the source scene's fixed bin and
/// move its block, the same image for the same seed whichever seed came before.
#[test]
fn a_scene_source_gives_rendered_or_synthetic_images_by_seed() {
    use crate::scenes::{ImageSource, SceneSource, render_scene};
    let bench = Workbench::new(l2d2_core::Scene::builtin_default(), Plugins::new(&PluginsOptions::default()).unwrap());
    let (_, camera) = bench.drawing_camera().unwrap();
    let mut segmenter = bench.segmenter("color").unwrap();
    let mut env = bench.env("pick-place").unwrap();
    let specs = env.info().objects.clone();
    let (block, bin) = (specs.iter().position(|s| s.movable).unwrap(), specs.iter().position(|s| !s.movable).unwrap());

    let mut rendered = SceneSource::new(&bench, camera, ImageSource::Rendered, 7);
    let shown = rendered.show(&mut env, segmenter.as_mut(), 3).unwrap();
    let direct = render_scene(&mut env, rendered.renderer(), segmenter.as_mut(), &camera, 3).unwrap();
    assert_eq!(shown.obs.objects, direct.obs.objects);
    assert_eq!(shown.object_pixels, direct.object_pixels);
    assert_eq!(shown.canvas.rgb_bytes(), direct.canvas.rgb_bytes());

    let source = env.reset(7).unwrap().objects;
    let mut synthetic = SceneSource::new(&bench, camera, ImageSource::Synthetic, 7);
    let a = synthetic.show(&mut env, segmenter.as_mut(), 3).unwrap();
    let _ = synthetic.show(&mut env, segmenter.as_mut(), 4).unwrap();
    let again = synthetic.show(&mut env, segmenter.as_mut(), 3).unwrap();
    assert_eq!(a.obs.objects, again.obs.objects, "seed 3 shows the same scene");
    assert_eq!(a.canvas.rgb_bytes(), again.canvas.rgb_bytes());
    assert_eq!(a.obs.objects[bin].position(), source[bin].position(), "the bin stays");
    assert!((a.obs.objects[block].position() - source[block].position()).norm() > 1e-3, "the block moved");
    let sd = synthetic
        .draw(&mut env, segmenter.as_mut(), &DrawerProfile::expert(), "pick-place", 3, &mut l2d2_core::rng::Rng::new(3))
        .unwrap();
    assert_eq!(sd.objects, a.obs.objects, "the drawing is made on that scene");
}
