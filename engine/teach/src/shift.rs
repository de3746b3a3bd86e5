//! Shifted scenes (L2D2-A, beyond the paper): a person's handful of drawings shows the task in
//! a handful of scenes, too few for a policy to generalise across the table (6 drawings and 2
//! physical demonstrations of Lift scored 0.25 on new scenes). Where the demonstrations show
//! that the task's outcome moves with its objects, each one is replayed with its whole scene
//! slid across the table: tool path and objects moved by the same offset in the table's plane,
//! what the camera would then see of each object recomputed (its pixel, and where that places
//! the object, as aggregation computes it). Topped up to [`SCENES_WANTED`] demonstrations, so the
//! protocol's 50 drawings + 10 physical get no copies.
//!
//! Whether an outcome moves with the objects is read from the demonstrations alone: for every
//! tracked object, where it ends up is better told by where some object started (a lifted cube
//! ends above its own start, a placed one above the bin's start) than by a fixed place on the
//! table (a bowl pushed to a goal ends at the goal wherever it started). A task with a fixed
//! goal gets no copies: sliding its demonstrations would teach a goal that moves.
//!
//! Nothing of a drawer's intent goes in: the reconstructed demonstrations (their tool path and
//! the dynamics rules' object positions) and the physical recordings.

use nalgebra::{Point3, Vector3};

use l2d2_core::camera::Camera;
use l2d2_core::demo::{Demonstration, ObjectFeature};
use l2d2_core::rng::Rng;
use l2d2_learn::mapping::{MapScratch, MappingNet};
use l2d2_workcell::perception::ObjectPositions;

/// Demonstrations (originals and shifted copies together) a task's data is topped up to: the
/// short-horizon protocol's 50 drawings + 10 physical demonstrations, the amount its policies
/// generalise from.
pub const SCENES_WANTED: usize = 60;

/// How much better (smaller) the spread of an object's end relative to some object's start
/// must be than the spread of its end on the table for the outcome to count as moving with
/// the objects.
const RELATIVE_MARGIN: f64 = 0.5;

/// Fewest demonstrations the test of [`outcome_moves_with_objects`] is made on.
const MIN_DEMOS: usize = 3;

/// Whether the demonstrations' outcome moves with their objects (see the module docs): for
/// every tracked object j, some tracked object k (j itself included) whose start tells j's
/// end in the table's plane with under [`RELATIVE_MARGIN`] of the spread of j's end itself.
/// False with fewer than 3 demonstrations, without tracked objects, or when the
/// demonstrations disagree on how many objects they track.
pub fn outcome_moves_with_objects(demos: &[Demonstration]) -> bool {
    let ends: Option<Vec<(Objects, Objects)>> = demos
        .iter()
        .map(|d| Some((d.states.first()?.rule_objects.as_slice(), d.states.last()?.rule_objects.as_slice())))
        .collect();
    let Some(ends) = ends else { return false };
    let objects = ends.first().map_or(0, |(s, _)| s.len());
    if ends.len() < MIN_DEMOS || objects == 0 || ends.iter().any(|(s, e)| s.len() != objects || e.len() != objects) {
        return false;
    }
    (0..objects).all(|j| {
        let on_table = spread(ends.iter().map(|(_, e)| e[j]));
        let relative = (0..objects)
            .map(|k| spread(ends.iter().map(|(s, e)| Point3::from(e[j] - s[k]))))
            .fold(f64::INFINITY, f64::min);
        relative < RELATIVE_MARGIN * on_table
    })
}

/// The tracked objects' positions in one state.
type Objects<'a> = &'a [Point3<f64>];

/// Root-mean-square distance of points from their mean, in the table's plane (x, y).
fn spread(points: impl Iterator<Item = Point3<f64>>) -> f64 {
    let p: Vec<(f64, f64)> = points.map(|p| (p.x, p.y)).collect();
    let n = p.len().max(1) as f64;
    let (mx, my) = p.iter().fold((0.0, 0.0), |a, b| (a.0 + b.0 / n, a.1 + b.1 / n));
    (p.iter().map(|(x, y)| (x - mx).powi(2) + (y - my).powi(2)).sum::<f64>() / n).sqrt()
}

/// Shifted copies of `demos` (originals not included), enough to top them up to
/// [`SCENES_WANTED`] (the same number of copies of each), when their outcome moves with their
/// objects; none otherwise. Each copy's offset keeps every tracked object's start within the
/// box (x, y) the demonstrations' starts of that object span, so the copies show scenes like
/// the task's own. `camera`, `mapping` and `positions` recompute what perception would report
/// of each moved object (its pixel, and where that places it); `seed` draws the offsets.
pub fn shifted_copies(
    demos: &[Demonstration],
    camera: &Camera,
    mapping: &MappingNet,
    positions: &ObjectPositions,
    seed: u64,
) -> Vec<Demonstration> {
    if demos.is_empty() || !outcome_moves_with_objects(demos) {
        return Vec::new();
    }
    let copies = (SCENES_WANTED / demos.len()).saturating_sub(1);
    if copies == 0 {
        return Vec::new();
    }
    let starts: Vec<&[Point3<f64>]> = demos.iter().map(|d| d.states[0].rule_objects.as_slice()).collect();
    let objects = starts[0].len();
    // Per object, the box its starts span.
    let boxes: Vec<([f64; 2], [f64; 2])> = (0..objects)
        .map(|j| {
            starts.iter().fold(([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]), |(lo, hi), s| {
                ([lo[0].min(s[j].x), lo[1].min(s[j].y)], [hi[0].max(s[j].x), hi[1].max(s[j].y)])
            })
        })
        .collect();
    let mut rng = Rng::derive(seed, "shifted-scenes");
    let mut scratch = MapScratch::default();
    let mut out = Vec::with_capacity(copies * demos.len());
    for (d, start) in demos.iter().zip(&starts) {
        // The offsets that keep every object's start inside its box (0 always does).
        let (mut lo, mut hi) = ([f64::NEG_INFINITY; 2], [f64::INFINITY; 2]);
        for (j, (bl, bh)) in boxes.iter().enumerate() {
            for (a, p) in [start[j].x, start[j].y].into_iter().enumerate() {
                lo[a] = lo[a].max(bl[a] - p);
                hi[a] = hi[a].min(bh[a] - p);
            }
        }
        for _ in 0..copies {
            let offset = Vector3::new(rng.range(lo[0], hi[0]), rng.range(lo[1], hi[1]), 0.0);
            out.push(shifted(d, offset, camera, mapping, positions, &mut scratch));
        }
    }
    out
}

/// `demo` with its tool path and objects moved by `offset`; each object's feature is what
/// perception would report of it there (a moved object the camera cannot see keeps its old
/// pixel, moved as far as its neighbourhood in the image moves).
fn shifted(
    demo: &Demonstration,
    offset: Vector3<f64>,
    camera: &Camera,
    mapping: &MappingNet,
    positions: &ObjectPositions,
    scratch: &mut MapScratch,
) -> Demonstration {
    let states = demo
        .states
        .iter()
        .map(|s| {
            let rule_objects: Vec<Point3<f64>> = s.rule_objects.iter().map(|p| p + offset).collect();
            let objects = s
                .objects
                .iter()
                .zip(&rule_objects)
                .enumerate()
                .map(|(k, (f, p))| match camera.project(p).pixel() {
                    Some(pixel) => {
                        ObjectFeature { pixel, position: positions.locate(k, &pixel, camera, mapping, scratch) }
                    }
                    None => ObjectFeature { pixel: f.pixel, position: f.position + offset },
                })
                .collect();
            l2d2_core::demo::DemoState { tcp: s.tcp + offset, objects, rule_objects, ..s.clone() }
        })
        .collect();
    Demonstration { states, source: demo.source }
}

#[cfg(test)]
mod tests;
