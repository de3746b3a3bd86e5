//! Demonstrations as the policy learns from them: a sequence of states (TCP position, slider
//! rotation, gripper, and what perception reports of each object), from drawings (paper
//! Algorithm 2) or from physical runs, and their conversion into behaviour-cloning rows where
//! the action is the difference to the next state.

use nalgebra::Point3;
use serde::Serialize;

use crate::camera::Pixel;

/// What perception reports of an object: its image centroid and f_phi of it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObjectFeature {
    /// Centroid in the drawing camera's image, pixels.
    pub pixel: Pixel,
    /// f_phi(pixel), robot frame.
    pub position: Point3<f64>,
}

/// One state of a demonstration.
#[derive(Debug, Clone, PartialEq)]
pub struct DemoState {
    /// TCP position, robot frame.
    pub tcp: Point3<f64>,
    /// Slider angles of the gripper orientation (see [`crate::spatial::slider_angles`]).
    pub rotation: [f64; 3],
    /// Gripper commanded closed.
    pub closed: bool,
    /// Perceived objects, in the order the task lists the tracked ones.
    pub objects: Vec<ObjectFeature>,
    /// Where the tracked objects are in the robot frame as far as this demonstration knows
    /// (the dynamics rules' positions for drawings, the simulator's for physical runs). Not a
    /// policy input; used to measure reconstructions.
    pub rule_objects: Vec<Point3<f64>>,
}

/// Where a demonstration came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Source {
    /// Reconstructed from a drawing.
    Drawing,
    /// Recorded on the (simulated) robot.
    Physical,
}

/// A demonstration.
#[derive(Debug, Clone, PartialEq)]
pub struct Demonstration {
    /// Its states, evenly spaced along the motion.
    pub states: Vec<DemoState>,
    /// Drawing or physical.
    pub source: Source,
}

/// Zero-action rows appended at the end of each demonstration, so the policy learns to stop
/// (the paper's code appended 10).
pub const ZERO_ACTION_ROWS: usize = 10;

/// Image size used to scale pixel features to about -1..1.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImageSize {
    /// Width, pixels.
    pub width: f64,
    /// Height, pixels.
    pub height: f64,
}

/// What the policy remembers of its episode besides the current state: how often the gripper
/// command has changed so far. It tells the stages of a multi-stage task apart where the
/// current state alone does not (over the can after the bowl was pushed, or before), and a
/// robot knows it from its own commands, so drawings, physical runs and rollouts all have it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct EpisodeMemory {
    last_closed: Option<bool>,
    gripper_changes: u32,
}

impl EpisodeMemory {
    /// Notes the next state of the episode (call once per state, in order).
    pub fn observe(&mut self, s: &DemoState) {
        if self.last_closed.is_some_and(|c| c != s.closed) {
            self.gripper_changes += 1;
        }
        self.last_closed = Some(s.closed);
    }

    /// Gripper-command changes so far.
    pub fn gripper_changes(&self) -> u32 {
        self.gripper_changes
    }
}

/// Gripper-command changes beyond which the memory feature saturates.
const MAX_CHANGES: u32 = 6;

/// The width of [`features`] for a task whose policy tracks `objects` objects.
pub fn feature_width(objects: usize) -> usize {
    8 + 8 * objects
}

/// The policy's input for a state: TCP xyz, slider angles, gripper (0/1), the gripper
/// changes so far, then per object the centroid (scaled to -1..1), f_phi of it, and f_phi of
/// it relative to the TCP (what reaching needs, in a form that does not depend on where on the
/// table the object lies).
pub fn features(s: &DemoState, memory: &EpisodeMemory, image: ImageSize, out: &mut Vec<f32>) {
    out.clear();
    out.extend([s.tcp.x, s.tcp.y, s.tcp.z].map(|v| v as f32));
    out.extend(s.rotation.map(|v| v as f32));
    out.push(if s.closed { 1.0 } else { 0.0 });
    out.push(memory.gripper_changes.min(MAX_CHANGES) as f32);
    for o in &s.objects {
        out.push((2.0 * o.pixel.u / image.width - 1.0) as f32);
        out.push((2.0 * o.pixel.v / image.height - 1.0) as f32);
        out.extend([o.position.x, o.position.y, o.position.z].map(|v| v as f32));
        let d = o.position - s.tcp;
        out.extend([d.x, d.y, d.z].map(|v| v as f32));
    }
}

/// How demonstrations become behaviour-cloning rows.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RowOptions {
    /// Steps the target looks ahead: the action is the state `lookahead` steps on, less the
    /// current one (motion and rotation), and the gripper command then.
    pub lookahead: usize,
    /// Standard deviation of the TCP perturbation of the extra copies, m.
    pub perturbation_m: f64,
    /// Perturbed copies of each row.
    pub perturbed_copies: usize,
    /// Grasp-offset copies of each row taken with the gripper closed.
    pub grasp_copies: usize,
    /// Largest grasp offset of those copies, m.
    pub grasp_offset_m: f64,
    /// Seed of the perturbations.
    pub seed: u64,
}

impl RowOptions {
    /// The paper's rows: the next state's difference, no perturbed copies.
    pub fn next_state() -> Self {
        Self { lookahead: 1, perturbation_m: 0.0, perturbed_copies: 0, grasp_copies: 0, grasp_offset_m: 0.0, seed: 0 }
    }
}

/// Behaviour-cloning rows.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Rows {
    /// Inputs, row-major.
    pub inputs: Vec<f32>,
    /// Targets: delta xyz and delta slider angles to the state `lookahead` steps on, and the
    /// gripper state (0/1) then.
    pub targets: Vec<f32>,
    /// Rows.
    pub rows: usize,
    /// Per row, how much it teaches the gripper (0 for perturbed copies, whose gripper
    /// command nobody demonstrated).
    pub gripper_weights: Vec<f32>,
}

impl Rows {
    /// Appends a demonstration: for every step the state s_t and the action to the state
    /// `lookahead` steps on (s_{t+k} - s_t and its gripper command, clipped at the last
    /// state), plus perturbed copies; then zero-action rows at the final state.
    ///
    /// Why a lookahead: one step (60 ms) of a person's unsteady hand is mostly noise, and a
    /// policy that learns it drifts; 0.3 s ahead says where the teacher was going. The gripper
    /// target looks as far ahead, so the command anticipates the fingers' travel as the
    /// teacher's did. Why perturbed copies: a policy that strays a few millimetres from every
    /// demonstration has never seen its own state and its errors compound; each copy moves
    /// the TCP by Gaussian noise and aims the motion back at the same target (the teacher's
    /// correction, as in DART), while its gripper weight is 0: nobody demonstrated the
    /// gripper there, and labels smeared around a grasp point make the gripper close early.
    /// Why grasp-offset copies: a grasp closes a little early or late, so the held object
    /// hangs some way below the TCP instead of at it; a policy that only ever saw it at the
    /// TCP judges the release by the TCP's height and, holding it lower, presses it onto the
    /// surface and never lets go. Each row with the gripper closed gets copies whose TCP is
    /// higher by up to `grasp_offset_m` over the same objects, with the same action and
    /// gripper command: the whole carry as it would be with the object held that much lower,
    /// so the release is read from where the object is.
    pub fn push(&mut self, d: &Demonstration, image: ImageSize, opts: &RowOptions) {
        let mut f = Vec::new();
        let mut memory = EpisodeMemory::default();
        let n = d.states.len();
        let k = opts.lookahead.max(1);
        let mut rng = crate::rng::Rng::derive(opts.seed ^ self.rows as u64, "row-perturbations");
        for t in 0..n.saturating_sub(1) {
            let (a, ahead) = (&d.states[t], &d.states[(t + k).min(n - 1)]);
            memory.observe(a);
            features(a, &memory, image, &mut f);
            let dp = ahead.tcp - a.tcp;
            let mut target = [0f32; 7];
            target[..3].copy_from_slice(&[dp.x, dp.y, dp.z].map(|v| v as f32));
            for j in 0..3 {
                target[3 + j] = (ahead.rotation[j] - a.rotation[j]) as f32;
            }
            target[6] = if ahead.closed { 1.0 } else { 0.0 };
            self.add(&f, &target, 1.0);
            for _ in 0..opts.perturbed_copies {
                let sd = opts.perturbation_m;
                let e = nalgebra::Vector3::new(rng.gaussian(0.0, sd), rng.gaussian(0.0, sd), rng.gaussian(0.0, sd));
                let moved = DemoState { tcp: a.tcp + e, ..a.clone() };
                features(&moved, &memory, image, &mut f);
                let mut back = target;
                for j in 0..3 {
                    back[j] -= e[j] as f32;
                }
                self.add(&f, &back, 0.0);
            }
            if a.closed {
                for _ in 0..opts.grasp_copies {
                    let up = nalgebra::Vector3::new(0.0, 0.0, rng.range(0.0, opts.grasp_offset_m));
                    let held_lower = DemoState { tcp: a.tcp + up, ..a.clone() };
                    features(&held_lower, &memory, image, &mut f);
                    self.add(&f, &target, 1.0);
                }
            }
        }
        if let Some(last) = d.states.last() {
            memory.observe(last);
            features(last, &memory, image, &mut f);
            let mut stop = [0f32; 7];
            stop[6] = if last.closed { 1.0 } else { 0.0 };
            for _ in 0..ZERO_ACTION_ROWS {
                self.add(&f, &stop, 1.0);
            }
        }
    }

    fn add(&mut self, input: &[f32], target: &[f32; 7], gripper_weight: f32) {
        self.inputs.extend_from_slice(input);
        self.targets.extend_from_slice(target);
        self.gripper_weights.push(gripper_weight);
        self.rows += 1;
    }

    /// Rows of many demonstrations.
    pub fn of(demos: &[Demonstration], image: ImageSize, opts: &RowOptions) -> Self {
        let mut r = Self::default();
        for d in demos {
            r.push(d, image, opts);
        }
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn state(x: f64, closed: bool) -> DemoState {
        DemoState {
            tcp: Point3::new(x, 0.6, 0.2),
            rotation: [0.0, 0.0, 0.1 * x],
            closed,
            objects: vec![ObjectFeature { pixel: Pixel::new(540.0, 405.0), position: Point3::new(0.3, 0.6, 0.03) }],
            rule_objects: vec![],
        }
    }

    fn demo() -> Demonstration {
        // Ten states 1 cm apart along x; the gripper closes at the seventh.
        Demonstration { states: (0..10).map(|i| state(0.01 * i as f64, i >= 6)).collect(), source: Source::Physical }
    }

    const IMAGE: ImageSize = ImageSize { width: 1080.0, height: 810.0 };

    #[test]
    fn grasp_copies_hold_the_object_lower_under_the_tcp() {
        let opts =
            RowOptions { lookahead: 2, grasp_copies: 3, grasp_offset_m: 0.03, seed: 5, ..RowOptions::next_state() };
        let plain = Rows::of(&[demo()], IMAGE, &RowOptions { grasp_copies: 0, ..opts });
        let rows = Rows::of(&[demo()], IMAGE, &opts);
        // States 6, 7 and 8 have the gripper closed (state 9 is the last): 3 copies each.
        assert_eq!(rows.rows, plain.rows + 9);
        let width = rows.inputs.len() / rows.rows;
        let (row, copy) =
            (|r: usize| &rows.inputs[r * width..(r + 1) * width], |r: usize| &rows.targets[r * 7..r * 7 + 7]);
        // Row 6 is state 6; rows 7-9 its copies: TCP higher by 0-3 cm, same objects, same action.
        for c in 7..10 {
            let up = row(c)[2] - row(6)[2];
            assert!((0.0..=0.03).contains(&up) && up > 0.0, "copy raised {up}");
            assert_eq!(&row(c)[..2], &row(6)[..2]);
            assert_eq!(&row(c)[10..13], &row(6)[10..13], "object positions stay");
            assert!((row(c)[15] - (row(6)[15] - up)).abs() < 1e-6, "the object sits lower relative to the TCP");
            assert_eq!(copy(c), copy(6));
            assert_eq!(rows.gripper_weights[c], 1.0);
        }
    }

    #[test]
    fn targets_look_ahead_and_stop_at_the_last_state() {
        let opts = RowOptions { lookahead: 3, ..RowOptions::next_state() };
        let r = Rows::of(&[demo()], IMAGE, &opts);
        assert_eq!(r.rows, 9 + ZERO_ACTION_ROWS);
        let t = |row: usize| &r.targets[row * 7..row * 7 + 7];
        // Row 0 aims at state 3: 3 cm on, rotation 0.003 on, gripper still open.
        assert!((t(0)[0] - 0.03).abs() < 1e-6, "{:?}", t(0));
        assert!((t(0)[5] - 0.003).abs() < 1e-6);
        assert_eq!(t(0)[6], 0.0);
        // Row 3 aims at state 6, where the gripper is closed: the command anticipates it.
        assert_eq!(t(3)[6], 1.0);
        assert_eq!(t(2)[6], 0.0);
        // Row 8 is clipped at the last state (one step on), then the zero-action rows.
        assert!((t(8)[0] - 0.01).abs() < 1e-6);
        assert!(t(9)[..6].iter().all(|v| *v == 0.0));
        assert_eq!(t(9)[6], 1.0);
        assert!(r.gripper_weights.iter().all(|w| *w == 1.0));
    }

    #[test]
    fn perturbed_copies_aim_back_at_the_same_target_and_do_not_teach_the_gripper() {
        let opts =
            RowOptions { lookahead: 2, perturbation_m: 0.01, perturbed_copies: 2, seed: 7, ..RowOptions::next_state() };
        let r = Rows::of(&[demo()], IMAGE, &opts);
        assert_eq!(r.rows, 9 * 3 + ZERO_ACTION_ROWS);
        let width = r.inputs.len() / r.rows;
        let mut moved = 0.0;
        for step in 0..9 {
            let clean = step * 3;
            let aim = |row: usize| {
                let x = &r.inputs[row * width..row * width + 3];
                let t = &r.targets[row * 7..row * 7 + 3];
                [x[0] + t[0], x[1] + t[1], x[2] + t[2]]
            };
            let goal = aim(clean);
            for copy in [clean + 1, clean + 2] {
                let g = aim(copy);
                for k in 0..3 {
                    assert!((g[k] - goal[k]).abs() < 1e-6, "copy {copy} aims at {g:?}, not {goal:?}");
                }
                moved += (r.inputs[copy * width] - r.inputs[clean * width]).abs();
                // The object relative to the TCP moves with the perturbation.
                let rel = |row: usize| r.inputs[row * width + 13];
                let tcp = |row: usize| r.inputs[row * width];
                assert!(((rel(copy) + tcp(copy)) - (rel(clean) + tcp(clean))).abs() < 1e-6);
                assert_eq!(r.gripper_weights[copy], 0.0);
                assert_eq!(r.targets[copy * 7 + 6], r.targets[clean * 7 + 6]);
            }
            assert_eq!(r.gripper_weights[clean], 1.0);
        }
        assert!(moved / 18.0 > 0.003, "copies are perturbed by about a centimetre: mean |dx| {}", moved / 18.0);
        assert_eq!(Rows::of(&[demo()], IMAGE, &opts), r, "the same seed gives the same rows");
        let other = Rows::of(&[demo()], IMAGE, &RowOptions { seed: 8, ..opts });
        assert_ne!(other.inputs, r.inputs);
    }

    #[test]
    fn the_memory_counts_gripper_changes() {
        let mut m = EpisodeMemory::default();
        for closed in [false, false, true, true, false, true] {
            m.observe(&state(0.0, closed));
        }
        assert_eq!(m.gripper_changes(), 3);
        let mut f = Vec::new();
        features(&state(0.1, true), &m, IMAGE, &mut f);
        // tcp 3, rotation 3, gripper, changes; per object pixel 2, position 3, relative 3.
        assert_eq!(f.len(), 8 + 8);
        assert_eq!(f[7], 3.0);
        assert!((f[13] - 0.2).abs() < 1e-6, "object x relative to the TCP: {}", f[13]);
    }
}
