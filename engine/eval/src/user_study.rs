//! The user study (Section 5.2) with simulated participants: each of `users` first-time users
//! gives `demos_per_method` demonstrations with every method (Teleop: physical ones; L2D2:
//! drawings plus one physical; RT-Traj: sketches with typed heights; S2S: a sketch in each of
//! two views), in the order of a row of a balanced Latin square. Every method's demonstrations
//! are pooled across participants into its training data, as in the paper.
//!
//! A participant is a model of a person: they start at a personal distance from the expert
//! profiles (log-normal around the novice profile, `person_sd`), and every method they have
//! already used takes `skill_gain` of their remaining extra error away (practice with the
//! workcell and the study carries over) and `time_gain` of their time (they know the routine).
//! They draw, tele-operate and type heights with the same simulated hand, arm and eye as the
//! other experiments' teachers, and never see depth or a 3D path.

pub use crate::experiment::config::StudyConfig;
use crate::experiment::config::{ExperimentConfig, scene_seed};
use l2d2_core::rng::Rng;
use l2d2_teach::error::EngineError;
use l2d2_teach::method::{Method, MethodId, TeachingData};
use l2d2_teach::scenes::SceneSource;
use l2d2_teach::teacher::{DrawerProfile, HeightProfile, OperatorProfile, Person, TimeModel, teleoperate};
use l2d2_workcell::workbench::Workbench;

/// One simulated participant.
#[derive(Debug, Clone, PartialEq)]
pub struct Participant {
    /// Their number, from 0.
    pub index: usize,
    /// The methods in the order they use them.
    pub order: Vec<MethodId>,
    /// How far from the expert profile they start: 0 an expert, 1 the novice profile.
    pub level: f64,
    /// Their constant error judging heights from an image, m.
    pub height_bias: f64,
}

/// Rows of a balanced Latin square (Williams' design) over `n` conditions: each condition
/// comes in each position once, and for even `n` each follows every other once.
pub fn latin_square(n: usize) -> Vec<Vec<usize>> {
    // First row 0, 1, n-1, 2, n-2, ...; row r shifts it by r.
    let mut first = Vec::with_capacity(n);
    let (mut lo, mut hi) = (0usize, n);
    for k in 0..n {
        if k % 2 == 0 {
            first.push(lo);
            lo += 1;
        } else {
            hi -= 1;
            first.push(hi);
        }
    }
    (0..n).map(|r| first.iter().map(|c| (c + r) % n).collect()).collect()
}

/// The participants of one study replicate, drawn from `seed`: participant `u` takes row
/// `u mod |methods|` of the Latin square.
pub fn participants(study: &StudyConfig, methods: &[MethodId], heights: &HeightProfile, seed: u64) -> Vec<Participant> {
    let square = latin_square(methods.len().max(1));
    let mut rng = Rng::derive(seed, "study-participants");
    (0..study.users)
        .map(|u| {
            let level = (study.person_sd * rng.normal()).exp().min(3.0);
            let typist = HeightProfile::expert().toward(heights, level);
            Participant {
                index: u,
                order: square[u % square.len()].iter().filter_map(|&k| methods.get(k).cloned()).collect(),
                level,
                height_bias: typist.person_bias(&mut rng),
            }
        })
        .collect()
}

impl Participant {
    /// How many methods they used before `method`.
    pub fn position(&self, method: &MethodId) -> usize {
        self.order.iter().position(|m| m == method).unwrap_or(0)
    }

    /// Their distance from the expert profile when they use `method` (after practice).
    pub fn level_for(&self, method: &MethodId, study: &StudyConfig) -> f64 {
        self.level * (1.0 - study.skill_gain).powi(self.position(method) as i32)
    }

    /// What their teaching time is multiplied by when they use `method`.
    pub fn time_factor(&self, method: &MethodId, study: &StudyConfig) -> f64 {
        (1.0 - study.time_gain).powi(self.position(method) as i32)
    }

    /// The person drawing, typing heights and tele-operating with `method`.
    pub fn as_teacher(
        &self,
        method: &MethodId,
        study: &StudyConfig,
        cfg: &ExperimentConfig,
    ) -> (Person, OperatorProfile) {
        let level = self.level_for(method, study);
        let person = Person {
            drawer: DrawerProfile::expert().toward(&cfg.drawer, level),
            heights: HeightProfile::expert().toward(&cfg.heights, level),
            height_bias: self.height_bias,
        };
        (person, OperatorProfile::expert().toward(&cfg.operator, level))
    }
}

/// Whose each demonstration of one method's pooled data is.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Owners {
    /// Participant of each drawing.
    pub drawings: Vec<usize>,
    /// Participant of each physical demonstration.
    pub physical: Vec<usize>,
    /// Participant of each sketch.
    pub sketches: Vec<usize>,
}

/// What the participants of one (task, training seed) gave, pooled per method.
pub struct StudyData {
    /// The participants.
    pub participants: Vec<Participant>,
    /// Per method in the configuration's order: its pooled data and whose each item is.
    pub methods: Vec<(MethodId, TeachingData, Owners)>,
}

/// Every participant's demonstrations for `task` and training seed `train_seed`. Participant
/// `u`'s `k`-th demonstration with any method is on scene `k` of their own, the same scene for
/// every method.
pub fn teach(
    bench: &Workbench,
    task: &str,
    cfg: &ExperimentConfig,
    study: &StudyConfig,
    train_seed: u64,
) -> Result<StudyData, EngineError> {
    study.validate().map_err(EngineError::Teaching)?;
    let (_, camera) = bench.drawing_camera()?;
    let mut env = bench.env(task)?;
    // The study's participants draw on rendered images of their own scenes.
    let mut images = SceneSource::new(bench, camera, l2d2_teach::scenes::ImageSource::Rendered, 0);
    let mut segmenter = bench.segmenter(&cfg.segmenter)?;
    let people = participants(study, &cfg.methods, &cfg.heights, cfg.seed ^ train_seed);
    let mut methods = Vec::with_capacity(cfg.methods.len());
    for method in &cfg.methods {
        let mut data = TeachingData::default();
        let mut owners = Owners::default();
        for p in &people {
            let (person, operator) = p.as_teacher(method, study, cfg);
            let mut rng = Rng::derive(cfg.seed ^ train_seed, &format!("study-{task}-{}-{}", p.index, method.label()));
            let scene = |k: usize| scene_seed(train_seed, 5, p.index * study.demos_per_method + k);
            let drawings = match method {
                MethodId::Builtin(Method::Teleop | Method::TeleopMin) => 0,
                MethodId::Builtin(_) => study.l2d2_drawings,
                MethodId::Baseline(_) => study.demos_per_method,
            };
            for k in 0..study.demos_per_method {
                if k >= drawings {
                    data.physical.push(teleoperate(&mut env, scene(k), &operator, &mut rng)?);
                    owners.physical.push(p.index);
                    continue;
                }
                let sd = images.draw(&mut env, segmenter.as_mut(), &person.drawer, task, scene(k), &mut rng)?;
                if matches!(method, MethodId::Baseline(_)) {
                    data.sketches.push(sd.drawn);
                    data.sketch_people.push(person.clone());
                    owners.sketches.push(p.index);
                } else {
                    data.drawings.push(sd.drawn);
                    owners.drawings.push(p.index);
                }
            }
        }
        // All of a method's physical demonstrations are the ones it learns from.
        data.few = data.physical.len();
        methods.push((method.clone(), data, owners));
    }
    Ok(StudyData { participants: people, methods })
}

/// Each participant's teaching time with one method, s: the time model's figure for what they
/// made (`sketch_times_s`: a baseline's time per sketch, from its run), times their practice
/// factor.
pub fn user_times(
    study: &StudyConfig,
    participants: &[Participant],
    method: &MethodId,
    data: &TeachingData,
    owners: &Owners,
    sketch_times_s: &[f64],
    time: &TimeModel,
) -> Vec<f64> {
    let mut raw = vec![0.0; participants.len()];
    for (d, &u) in data.drawings.iter().zip(&owners.drawings) {
        raw[u] += time.drawing_s(&d.drawing);
    }
    for (d, &u) in data.physical.iter().zip(&owners.physical) {
        raw[u] += time.physical_s(d.attempts, d.robot_time_s);
    }
    for (t, &u) in sketch_times_s.iter().zip(&owners.sketches) {
        raw[u] += t;
    }
    participants.iter().zip(raw).map(|(p, t)| t * p.time_factor(method, study)).collect()
}

#[cfg(test)]
mod tests;
