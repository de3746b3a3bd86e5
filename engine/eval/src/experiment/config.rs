//! What a run of the experiment is: [`ExperimentConfig`], its presets (`short_horizon`,
//! `user_study`, `long_horizon`, `quickened`), the user study's design ([`StudyConfig`]) and the
//! seeds and settings a job derives from it. It imports nothing else of the experiment: the
//! baseline and user-study runners below the job runner read it.

use serde::{Deserialize, Serialize};

use crate::rollout::RolloutConfig;
use l2d2_core::sketch::Smoothing;
use l2d2_learn::mapping::MappingConfig;
use l2d2_learn::policy::PolicyConfig;
use l2d2_teach::method::{Method, MethodId};
pub use l2d2_teach::scenes::ImageSource;
use l2d2_teach::teacher::{DrawerProfile, HeightProfile, OperatorProfile, TimeModel};
use l2d2_teach::training::TrainSettings;
use l2d2_workcell::perception::PerceptionMode;

/// Everything that defines a run of the experiment (and nothing that does not change its
/// numbers: worker threads, shards and the checkpoint folder stay out of reports).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ExperimentConfig {
    /// Experiment name.
    pub experiment: String,
    /// Tasks.
    pub tasks: Vec<String>,
    /// Methods: built in, or baseline plugins by name.
    pub methods: Vec<MethodId>,
    /// Drawings L2D2 and L2D2-D get.
    pub drawings: usize,
    /// Physical demonstrations L2D2 and Teleop-min get.
    pub physical_few: usize,
    /// Physical demonstrations Teleop gets.
    pub physical_all: usize,
    /// Held-out configurations per task.
    pub eval_configs: usize,
    /// Training seeds.
    pub train_seeds: usize,
    /// f_phi.
    pub mapping: MappingConfig,
    /// The policy.
    pub policy: PolicyConfig,
    /// Perception in rollouts and for physical demonstrations.
    pub perception: PerceptionMode,
    /// Perception, described.
    pub perception_label: String,
    /// The drawer.
    pub drawer: DrawerProfile,
    /// The tele-operator.
    pub operator: OperatorProfile,
    /// How the teacher judges heights (RT-Traj's key points).
    #[serde(default = "HeightProfile::expert")]
    pub heights: HeightProfile,
    /// Teaching-time model.
    pub time: TimeModel,
    /// Policy-to-command conversion.
    pub rollout: RolloutConfig,
    /// Stroke smoothing.
    pub smoothing: Smoothing,
    /// Points per demonstration.
    pub points: usize,
    /// Worker threads.
    #[serde(skip, default = "one_thread")]
    pub threads: usize,
    /// Master seed: the first of `master_seeds` consecutive ones.
    pub seed: u64,
    /// Independent repetitions of the whole experiment (new teaching data, new training, new
    /// held-out configurations), master seeds `seed..seed + master_seeds`. Claims are judged
    /// on the spread across them: the rollouts of one policy are not independent samples.
    pub master_seeds: usize,
    /// Segmenter plugin for image perception and for the drawings' object centroids.
    pub segmenter: String,
    /// Also evaluate one L2D2 policy with both perception modes.
    pub perception_check: bool,
    /// The images the drawer draws on.
    #[serde(default)]
    pub images: ImageSource,
    /// Also teach L2D2 from drawings on the other kind of image in every job (the same
    /// physical demonstrations and held-out configurations), for the report's comparison of
    /// synthetic and rendered images.
    #[serde(default)]
    pub image_check: bool,
    /// A user study's participants (`--experiment user-study`): each method learns from
    /// every participant's demonstrations, pooled, instead of one teacher's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub study: Option<StudyConfig>,
    /// Save every trained policy and mapping here (burn records with their configs).
    #[serde(skip)]
    pub checkpoints: Option<std::path::PathBuf>,
    /// Draw the first sketches of every baseline run here (`reproduce --trace-baselines`):
    /// demonstrated, reconstructed and recorded paths, one PNG a run.
    #[serde(skip)]
    pub trace_baselines: Option<std::path::PathBuf>,
}

impl ExperimentConfig {
    /// The paper's protocol: 50 drawings + 10 physical (L2D2), 60 physical (Teleop), 60
    /// sketches (RT-Traj), 60 demonstrations drawn in two views (S2S, 120 drawings), 10
    /// held-out configurations, 3 training seeds.
    pub fn short_horizon() -> Self {
        // The training settings are the engine's defaults, which the product trains with too.
        let TrainSettings { mapping, policy, perception, smoothing, points, segmenter, time } =
            TrainSettings::default();
        Self {
            experiment: "short-horizon".into(),
            tasks: vec!["lift".into(), "push".into()],
            methods: Method::PAPER
                .iter()
                .map(|&m| MethodId::from(m))
                .chain(l2d2_teach::method::PAPER_BASELINES.iter().map(|(name, _)| MethodId::Baseline((*name).into())))
                .collect(),
            drawings: 50,
            physical_few: 10,
            physical_all: 60,
            eval_configs: 10,
            train_seeds: 3,
            mapping,
            policy,
            perception,
            perception_label: String::new(),
            drawer: DrawerProfile::expert(),
            operator: OperatorProfile::expert(),
            heights: HeightProfile::expert(),
            time,
            rollout: RolloutConfig::default(),
            smoothing,
            points,
            threads: 2,
            seed: 0,
            master_seeds: 1,
            segmenter,
            perception_check: true,
            images: ImageSource::Synthetic,
            image_check: true,
            study: None,
            checkpoints: None,
            trace_baselines: None,
        }
        .labelled()
    }

    /// The long-horizon experiment (Section 5.3): Set-table (push the bowl to the centre, then
    /// pick the can and place it next to the bowl), L2D2 with 100 drawings + 25 physical
    /// against Teleop with 125 physical, 10 held-out configurations, 3 training seeds.
    pub fn long_horizon() -> Self {
        Self {
            experiment: "long-horizon".into(),
            tasks: vec!["set-table".into()],
            methods: vec![Method::L2d2.into(), Method::Teleop.into()],
            drawings: 100,
            physical_few: 25,
            physical_all: 125,
            ..Self::short_horizon()
        }
        .labelled()
    }

    /// The user study (Section 5.2): Pick-and-Place and Scooping, 12 simulated first-time
    /// users (novice drawer, tele-operator and height typist, each person at their own
    /// distance from the expert, with a practice effect), 5 demonstrations each per method
    /// (Teleop 5 physical, RT-Traj 5 sketches, S2S 5 sketches in two views, L2D2 4 drawings + 1
    /// physical) in a Latin-square order, pooled across users; 10 held-out configurations, 3
    /// training seeds.
    pub fn user_study() -> Self {
        let study = StudyConfig::default();
        Self {
            experiment: "user-study".into(),
            tasks: vec!["pick-place".into(), "scoop".into()],
            methods: [Method::L2d2, Method::Teleop]
                .into_iter()
                .map(MethodId::from)
                .chain(l2d2_teach::method::PAPER_BASELINES.iter().map(|(name, _)| MethodId::Baseline((*name).into())))
                .collect(),
            drawings: study.users * study.l2d2_drawings,
            physical_few: study.users * (study.demos_per_method - study.l2d2_drawings),
            physical_all: study.users * study.demos_per_method,
            drawer: DrawerProfile::novice(),
            operator: OperatorProfile::novice(),
            heights: HeightProfile::novice(),
            study: Some(study),
            // Participants draw on rendered images of the scenes they also tele-operate.
            images: ImageSource::Rendered,
            image_check: false,
            ..Self::short_horizon()
        }
        .labelled()
    }

    /// A smaller run with the same protocol shape (fewer training steps, one seed fewer,
    /// projected perception) for a first look in a couple of minutes.
    pub fn quick() -> Self {
        Self::short_horizon().quickened()
    }

    /// This protocol with fewer training steps, one training seed fewer and projected
    /// perception.
    pub fn quickened(self) -> Self {
        let mut c = self;
        c.train_seeds = 2;
        c.mapping.steps = 1500;
        c.policy.steps = 1500;
        c.perception = PerceptionMode::Projected { noise_px: 1.5 };
        c.perception_check = false;
        c.labelled()
    }

    /// Updates the perception label.
    pub fn labelled(mut self) -> Self {
        self.perception_label = self.perception.label();
        self
    }
}

fn one_thread() -> usize {
    1
}

impl ExperimentConfig {
    /// Every teacher of the run (drawer, tele-operator, height typist) an expert, or a novice.
    pub fn set_teachers(&mut self, novice: bool) {
        if novice {
            self.drawer = DrawerProfile::novice();
            self.operator = OperatorProfile::novice();
            self.heights = HeightProfile::novice();
        } else {
            self.drawer = DrawerProfile::expert();
            self.operator = OperatorProfile::expert();
            self.heights = HeightProfile::expert();
        }
    }

    /// A user study of `users` participants, with the demonstration counts that follow from
    /// the study's per-participant budget. Refused for a run that is no user study, or a count
    /// the study cannot balance.
    pub fn set_users(&mut self, users: usize) -> Result<(), String> {
        let Some(study) = self.study.as_mut() else {
            return Err("only --experiment user-study has participants".into());
        };
        study.users = users;
        study.validate()?;
        self.drawings = users * study.l2d2_drawings;
        self.physical_few = users * (study.demos_per_method - study.l2d2_drawings);
        self.physical_all = users * study.demos_per_method;
        Ok(())
    }

    /// The seed of f_phi and the methods for training seed `train_seed` under this master
    /// seed (for master seed 0, the training seed itself).
    pub fn job_seed(&self, train_seed: u64) -> u64 {
        self.seed.wrapping_mul(1_000_003) ^ train_seed
    }

    /// The settings its methods train under.
    pub fn train_settings(&self) -> TrainSettings {
        TrainSettings {
            mapping: self.mapping.clone(),
            policy: self.policy.clone(),
            perception: self.perception,
            smoothing: self.smoothing,
            points: self.points,
            segmenter: self.segmenter.clone(),
            time: self.time,
        }
    }
}

/// Seed of the `i`-th scene of `kind` (1 drawings, 2 physical, 3 the synthetic source, 4 a
/// baseline's training demonstrations) for training seed `train_seed`.
pub(crate) fn scene_seed(train_seed: u64, kind: u64, i: usize) -> u64 {
    1_000_000 * (train_seed + 1) + kind * 100_000 + i as u64
}

/// How the simulated participants of a user study behave.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StudyConfig {
    /// Participants.
    pub users: usize,
    /// Demonstrations each participant gives with each method.
    pub demos_per_method: usize,
    /// Of L2D2's, how many are drawings (the rest are physical).
    pub l2d2_drawings: usize,
    /// Share of a participant's remaining extra error (over the expert profile) that each
    /// method already used takes away.
    pub skill_gain: f64,
    /// Share of a participant's teaching time that each method already used saves.
    pub time_gain: f64,
    /// Spread between participants: the standard deviation of the log of how far from the
    /// expert profile a person starts (1 is the novice profile).
    pub person_sd: f64,
}

impl Default for StudyConfig {
    /// The paper's design: 12 participants, 5 demonstrations per method (L2D2: 4 drawings and
    /// 1 physical).
    fn default() -> Self {
        Self { users: 12, demos_per_method: 5, l2d2_drawings: 4, skill_gain: 0.2, time_gain: 0.05, person_sd: 0.3 }
    }
}

impl StudyConfig {
    /// Checks the design, naming the field.
    pub fn validate(&self) -> Result<(), String> {
        if !(1..=100).contains(&self.users) {
            return Err(format!("study.users must be 1..=100, found {}", self.users));
        }
        if !(1..=100).contains(&self.demos_per_method) {
            return Err(format!("study.demos_per_method must be 1..=100, found {}", self.demos_per_method));
        }
        if self.l2d2_drawings >= self.demos_per_method {
            return Err(format!(
                "study.l2d2_drawings must leave L2D2 at least one physical demonstration: {} of {}",
                self.l2d2_drawings, self.demos_per_method
            ));
        }
        for (name, v) in [("skill_gain", self.skill_gain), ("time_gain", self.time_gain)] {
            if !(0.0..1.0).contains(&v) {
                return Err(format!("study.{name} must be in [0, 1), found {v}"));
            }
        }
        if !(0.0..=2.0).contains(&self.person_sd) {
            return Err(format!("study.person_sd must be in [0, 2], found {}", self.person_sd));
        }
        Ok(())
    }
}
