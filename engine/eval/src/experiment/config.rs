//! What a run of the experiment is: [`ExperimentConfig`], its presets (`short_horizon`,
//! `user_study`, `long_horizon`, `quickened`) and the seeds and settings a job derives from it.

use serde::{Deserialize, Serialize};

use super::*;
use crate::rollout::RolloutConfig;
use l2d2_core::sketch::Smoothing;
use l2d2_learn::mapping::MappingConfig;
use l2d2_learn::policy::PolicyConfig;
use l2d2_teach::method::{Method, MethodId};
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
    pub study: Option<crate::user_study::StudyConfig>,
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
        let study = crate::user_study::StudyConfig::default();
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
