//! Shifted scenes: the test of whether an outcome moves with its objects, and copies that move
//! the path and the objects together, stay among the task's scenes and see what a camera sees.

use super::*;
use l2d2_core::camera::Pixel;
use l2d2_core::demo::{DemoState, Source};
use l2d2_core::scene::Scene;
use l2d2_core::spatial::Aabb;
use l2d2_learn::mapping::{MappingConfig, PixelPairs};

/// A demonstration of two states, start and end, with the tracked objects at `start` and `end`
/// and the tool over the first object.
fn demo(start: &[Point3<f64>], end: &[Point3<f64>]) -> Demonstration {
    let state = |objects: &[Point3<f64>], closed: bool| DemoState {
        tcp: objects[0] + Vector3::new(0.0, 0.0, 0.1),
        rotation: [0.0; 3],
        closed,
        objects: objects.iter().map(|p| ObjectFeature { pixel: Pixel::new(0.0, 0.0), position: *p }).collect(),
        rule_objects: objects.to_vec(),
    };
    Demonstration { states: vec![state(start, false), state(end, true)], source: Source::Drawing }
}

/// Object starts spread over the table, seeded.
fn starts(n: usize, seed: u64) -> Vec<Point3<f64>> {
    let mut rng = Rng::new(seed);
    (0..n).map(|_| Point3::new(rng.range(-0.2, 0.2), rng.range(0.5, 0.8), 0.025)).collect()
}

fn lifts(n: usize) -> Vec<Demonstration> {
    starts(n, 1).iter().map(|s| demo(&[*s], &[s + Vector3::new(0.0, 0.0, 0.1)])).collect()
}

#[test]
fn a_lift_and_a_placement_move_with_their_objects_and_a_push_to_a_goal_does_not() {
    assert!(outcome_moves_with_objects(&lifts(5)), "a lifted cube ends above its own start");
    // A cube placed on a bin that starts anywhere: the cube ends above the bin's start.
    let (cubes, bins) = (starts(6, 2), starts(6, 3));
    let placements: Vec<Demonstration> =
        cubes.iter().zip(&bins).map(|(c, b)| demo(&[*c, *b], &[b + Vector3::new(0.0, 0.0, 0.05), *b])).collect();
    assert!(outcome_moves_with_objects(&placements));
    // A bowl pushed to the same goal (within 1 cm) from wherever it started.
    let goal = Point3::new(0.0, 0.9, 0.03);
    let mut rng = Rng::new(4);
    let pushes: Vec<Demonstration> = starts(6, 5)
        .iter()
        .map(|s| demo(&[*s], &[goal + Vector3::new(rng.range(-0.01, 0.01), rng.range(-0.01, 0.01), 0.0)]))
        .collect();
    assert!(!outcome_moves_with_objects(&pushes), "the goal stays where it is");
    assert!(!outcome_moves_with_objects(&lifts(2)), "two demonstrations are too few to tell");
    let untracked: Vec<Demonstration> = (0..4)
        .map(|_| demo(&[goal], &[goal]))
        .map(|mut d| {
            d.states.iter_mut().for_each(|s| s.rule_objects.clear());
            d
        })
        .collect();
    assert!(!outcome_moves_with_objects(&untracked), "no tracked object, nothing to move with");
}

#[test]
fn copies_move_the_path_and_objects_together_within_the_scenes_and_see_what_the_camera_sees() {
    let (_, camera) = Scene::builtin_default().drawing_camera().unwrap();
    let slab = Aabb::new(Point3::new(-0.4, 0.4, 0.02), Point3::new(0.4, 0.95, 0.03));
    let mapping = MappingNet::train(
        &PixelPairs::synthetic(&camera, &slab, 2000, 1),
        &MappingConfig { steps: 200, ..MappingConfig::default() },
        None,
        1,
    )
    .unwrap();
    let demos = lifts(4);
    // Objects placed as L2D2-A places them: on their ray at the cube's resting height.
    let positions = ObjectPositions::Resting(vec![0.025]);
    let copies = shifted_copies(&demos, &camera, &mapping, &positions, 7);
    assert_eq!(copies.len(), 4 * (SCENES_WANTED / 4 - 1), "topped up to {SCENES_WANTED}");
    let (lo, hi) = demos.iter().fold(([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]), |(lo, hi), d| {
        let p = d.states[0].rule_objects[0];
        ([lo[0].min(p.x), lo[1].min(p.y)], [hi[0].max(p.x), hi[1].max(p.y)])
    });
    let mut scratch = MapScratch::default();
    let mut moved = 0;
    for (k, copy) in copies.iter().enumerate() {
        let original = &demos[k / (SCENES_WANTED / 4 - 1)];
        let offset = copy.states[0].tcp - original.states[0].tcp;
        assert_eq!(offset.z, 0.0, "slid in the table's plane");
        moved += usize::from(offset.norm() > 0.01);
        for (c, o) in copy.states.iter().zip(&original.states) {
            assert!((c.tcp - o.tcp - offset).norm() < 1e-12 && c.closed == o.closed);
            assert!((c.rule_objects[0] - o.rule_objects[0] - offset).norm() < 1e-12, "the object moves with the path");
            let pixel = camera.project(&c.rule_objects[0]).pixel().unwrap();
            assert!(c.objects[0].pixel.distance(&pixel) < 1e-9, "the pixel is where the camera sees the object");
            // On its ray at its resting height: where it is while it rests, below it once lifted.
            let placed = c.objects[0].position;
            assert!(
                (placed.z - 0.025).abs() < 1e-9 && camera.project(&placed).pixel().unwrap().distance(&pixel) < 1e-6
            );
            if c.rule_objects[0].z == 0.025 {
                assert!((placed - c.rule_objects[0]).norm() < 1e-9, "{placed} for {}", c.rule_objects[0]);
            }
        }
        let s = copy.states[0].rule_objects[0];
        assert!(s.x >= lo[0] - 1e-9 && s.x <= hi[0] + 1e-9 && s.y >= lo[1] - 1e-9 && s.y <= hi[1] + 1e-9, "{s}");
    }
    assert!(moved > copies.len() / 2, "most copies show another scene: {moved} of {}", copies.len());
    assert_eq!(shifted_copies(&demos, &camera, &mapping, &positions, 7), copies, "seeded");
    // Enough demonstrations already, or a fixed goal: no copies.
    let by_mapping = shifted_copies(&demos, &camera, &mapping, &ObjectPositions::Mapping, 7);
    let f = by_mapping[0].states[0].objects[0];
    assert_eq!(f.position, mapping.map(&f.pixel, &mut scratch).0, "or f_phi of the pixel");
    assert!(shifted_copies(&lifts(SCENES_WANTED), &camera, &mapping, &positions, 7).is_empty());
    let goal = Point3::new(0.0, 0.9, 0.03);
    let pushes: Vec<Demonstration> = starts(5, 5).iter().map(|s| demo(&[*s], &[goal])).collect();
    assert!(shifted_copies(&pushes, &camera, &mapping, &positions, 7).is_empty());
}
