use super::*;
use l2d2_core::scene::Scene;
use l2d2_eval::experiment::{ExperimentConfig, TaskParts, eval_seed, teach_into, train_mapping};
use l2d2_plugin::{Plugins, PluginsOptions};
use l2d2_teach::teaching::Session;

/// The folder path (simulated teachers' data on disk, `train` on the folder) gives the numbers
/// the reproduction gives for the same data, seeds and settings: the same policy, bit for bit,
/// and the same rollouts. The quick protocol's settings keep the test short; `train` itself
/// uses the engine's defaults, which the short-horizon reproduction is built from.
#[test]
fn a_folder_of_the_reproductions_data_trains_the_reproductions_policy() {
    let bench = Workbench::new(Scene::builtin_default(), Plugins::new(&PluginsOptions::default()).unwrap());
    let cfg = ExperimentConfig {
        drawings: 4,
        physical_few: 2,
        physical_all: 2,
        methods: vec![Method::L2d2.into()],
        ..ExperimentConfig::short_horizon()
    }
    .quickened();
    let train_seed = 1;
    let dir = std::env::temp_dir().join(format!("l2d2-model-folder-parity-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let (camera_name, camera) = bench.drawing_camera().unwrap();
    let folder = TeachingFolder::open_or_create(&dir, Session::new("lift", "builtin", camera_name), false).unwrap();
    // What `reproduce` teaches (`teach`), written into the folder as it is made.
    let in_memory = teach_into(&bench, "lift", &cfg, train_seed, Some(&folder)).unwrap();
    // The folder gives back the reproduction's data (the drawers' intent is not on disk: it
    // only feeds the reconstruction diagnostics).
    let read = folder.teaching_data().unwrap();
    assert_eq!(read.physical, in_memory.physical);
    assert_eq!(read.few, 2);
    assert_eq!(read.drawings.len(), 4);
    for (r, m) in read.drawings.iter().zip(&in_memory.drawings) {
        assert_eq!((&r.drawing, &r.object_pixels, &r.untracked), (&m.drawing, &m.object_pixels, &m.untracked));
    }

    // The reproduction's job: f_phi and the method under the job seed, the task's parts from
    // the first evaluation scene.
    let seed = cfg.job_seed(train_seed);
    let mapping = train_mapping(bench.scene(), &camera, &cfg.mapping, seed).unwrap();
    let mut env = bench.env("lift").unwrap();
    let parts = TaskParts::of(&mut env, eval_seed(cfg.seed, 0)).unwrap();
    let settings = cfg.train_settings();
    let job = settings
        .context(&bench, &parts, &mapping, camera, seed, cfg.rollout.step_s)
        .train(Method::L2d2, &in_memory)
        .unwrap();

    let model = train_with(&bench, &folder, Method::L2d2, train_seed, &settings, &cfg.rollout, &mut |_| {}).unwrap();
    assert!(model.policy == job.policy, "the folder trains the reproduction's policy");
    assert!(model.mapping == job.mapping, "and its grounded f_phi");
    assert_eq!((model.info.drawings, model.info.physical), (4, 2));

    // Saved and loaded, it rolls out as the job's policy does.
    model.save(&dir.join("model")).unwrap();
    let loaded = TrainedModel::load(&dir.join("model")).unwrap();
    let job_model = TrainedModel { info: model.info.clone(), policy: job.policy, mapping: job.mapping };
    let seeds = [eval_seed(cfg.seed, 0), eval_seed(cfg.seed, 1)];
    let a = roll_out(&bench, &loaded, &seeds, None, &mut |_| {}, &mut |_, _| {}).unwrap();
    let b = roll_out(&bench, &job_model, &seeds, None, &mut |_| {}, &mut |_, _| {}).unwrap();
    assert_eq!(a, b);

    // An edited model folder is input like any other: refused by file and field, before the
    // engine allocates what it claims or rolls anything out.
    let m = dir.join("model");
    let shape = m.join("policy.json");
    let original = std::fs::read_to_string(&shape).unwrap();
    let mut cfg_json: serde_json::Value = serde_json::from_str(&original).unwrap();
    cfg_json["hidden"] = serde_json::json!(vec![4096; 16]);
    cfg_json["ensemble"] = serde_json::json!(64);
    std::fs::write(&shape, cfg_json.to_string()).unwrap();
    let e = TrainedModel::load(&m).unwrap_err().to_string();
    assert!(e.contains("policy.json") && e.contains("a model file may have at most 16000000"), "{e}");
    std::fs::write(&shape, &original).unwrap();
    // Weights that are not finite.
    let mut nan = loaded.clone();
    nan.policy.weights.as_mut().unwrap().layers[1].0[3] = f32::NAN;
    nan.save(&dir.join("nan")).unwrap();
    let e = TrainedModel::load(&dir.join("nan")).unwrap_err().to_string();
    assert!(e.contains("policy.bpk") && e.contains("layer 1 weights: value 3 is NaN"), "{e}");
    // A device instead of the weights.
    #[cfg(unix)]
    {
        std::fs::remove_file(dir.join("nan/policy.bpk")).unwrap();
        std::os::unix::fs::symlink("/dev/zero", dir.join("nan/policy.bpk")).unwrap();
        let e = TrainedModel::load(&dir.join("nan")).unwrap_err().to_string();
        assert!(e.contains("not a regular file"), "{e}");
    }
    // model.json naming another task: its policy reads other features.
    let mut other = loaded.clone();
    other.info.task = "stack".into();
    let e = roll_out(&bench, &other, &seeds, None, &mut |_| {}, &mut |_, _| {}).unwrap_err().to_string();
    assert!(e.contains("model.json says task 'stack'") && e.contains("trained for another task"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// An L2D2-A model keeps where its perception places the objects (on their rays at their
/// resting heights, as its training data did), and an edited `object_heights` is refused by
/// name before anything rolls out.
#[test]
fn an_anchored_model_places_objects_as_its_training_did_and_refuses_edited_heights() {
    let bench = Workbench::new(Scene::builtin_default(), Plugins::new(&PluginsOptions::default()).unwrap());
    let cfg = ExperimentConfig { drawings: 3, physical_few: 1, physical_all: 1, ..ExperimentConfig::short_horizon() }
        .quickened();
    let settings = cfg.train_settings();
    let dir = std::env::temp_dir().join(format!("l2d2-model-folder-anchored-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let (camera_name, _) = bench.drawing_camera().unwrap();
    let folder = TeachingFolder::open_or_create(&dir, Session::new("lift", "builtin", camera_name), false).unwrap();
    teach_into(&bench, "lift", &cfg, 2, Some(&folder)).unwrap();
    let model = train_with(&bench, &folder, Method::L2d2Anchored, 2, &settings, &cfg.rollout, &mut |_| {}).unwrap();
    let cube_rests_at = bench.scene().workcell().table_top_z + 0.025;
    let heights = model.info.object_heights.clone().expect("L2D2-A records its object heights");
    assert_eq!(heights.len(), 1);
    assert!((heights[0] - cube_rests_at).abs() < 1e-9, "{heights:?}");
    model.save(&dir.join("model")).unwrap();
    let json = std::fs::read_to_string(dir.join("model/model.json")).unwrap();
    assert!(json.contains("\"object_heights\""), "{json}");
    let loaded = TrainedModel::load(&dir.join("model")).unwrap();
    assert_eq!(loaded.info, model.info);
    let seeds = [eval_seed(0, 0)];
    roll_out(&bench, &loaded, &seeds, None, &mut |_| {}, &mut |_, _| {}).unwrap();
    // Another method writes none, and a folder without the field rolls out by f_phi as before.
    let paper = train_with(&bench, &folder, Method::TeleopMin, 2, &settings, &cfg.rollout, &mut |_| {}).unwrap();
    assert_eq!(paper.info.object_heights, None);
    paper.save(&dir.join("paper")).unwrap();
    assert!(!std::fs::read_to_string(dir.join("paper/model.json")).unwrap().contains("object_heights"));
    // Edited: a height out of bounds, or one height too many for the task's one tracked cube.
    let edit = |value: serde_json::Value| {
        let path = dir.join("model/model.json");
        let mut info: serde_json::Value = serde_json::from_str(&json).unwrap();
        info["object_heights"] = value;
        std::fs::write(&path, info.to_string()).unwrap();
    };
    edit(serde_json::json!([1e9]));
    let e = TrainedModel::load(&dir.join("model")).unwrap_err().to_string();
    assert!(e.contains("model.json") && e.contains("object_heights[0] is 1000000000"), "{e}");
    edit(serde_json::json!([0.025, 0.025]));
    let two = TrainedModel::load(&dir.join("model")).unwrap();
    let e = roll_out(&bench, &two, &seeds, None, &mut |_| {}, &mut |_, _| {}).unwrap_err().to_string();
    assert!(e.contains("object_heights lists 2 heights, but task 'lift' tracks 1 objects"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}
