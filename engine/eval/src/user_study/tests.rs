use super::*;
use l2d2_core::scene::Scene;
use l2d2_plugin::{Plugins, PluginsOptions};

#[test]
fn the_latin_square_puts_every_method_in_every_position_and_after_every_other_once() {
    for n in [2, 4, 6] {
        let rows = latin_square(n);
        assert_eq!(rows.len(), n);
        for pos in 0..n {
            let mut firsts: Vec<usize> = rows.iter().map(|r| r[pos]).collect();
            firsts.sort_unstable();
            assert_eq!(firsts, (0..n).collect::<Vec<_>>(), "n {n}, position {pos}");
        }
        // Balanced for carry-over (even n): each ordered pair (a then b) once.
        let mut pairs: Vec<(usize, usize)> = rows.iter().flat_map(|r| r.windows(2).map(|w| (w[0], w[1]))).collect();
        pairs.sort_unstable();
        pairs.dedup();
        assert_eq!(pairs.len(), n * (n - 1), "n {n}: {rows:?}");
    }
}

fn methods() -> Vec<MethodId> {
    vec![
        Method::L2d2.into(),
        Method::Teleop.into(),
        MethodId::Baseline("rt-traj".into()),
        MethodId::Baseline("s2s".into()),
    ]
}

#[test]
fn participants_are_seeded_counterbalanced_and_learn_with_practice() {
    let study = StudyConfig::default();
    let a = participants(&study, &methods(), &HeightProfile::novice(), 7);
    assert_eq!(a, participants(&study, &methods(), &HeightProfile::novice(), 7));
    assert_ne!(a, participants(&study, &methods(), &HeightProfile::novice(), 8));
    // Three participants start with each method.
    for m in methods() {
        assert_eq!(a.iter().filter(|p| p.order[0] == m).count(), 3, "{m:?}");
    }
    let p = &a[0];
    let (first, last) = (&p.order[0], &p.order[3]);
    assert_eq!(p.level_for(first, &study), p.level);
    assert!((p.level_for(last, &study) - p.level * 0.8f64.powi(3)).abs() < 1e-12);
    assert!(p.time_factor(last, &study) < p.time_factor(first, &study));
    // People differ around the novice profile.
    let levels: Vec<f64> = a.iter().map(|p| p.level).collect();
    let spread =
        levels.iter().cloned().fold(f64::NEG_INFINITY, f64::max) - levels.iter().cloned().fold(f64::INFINITY, f64::min);
    assert!(spread > 0.2 && levels.iter().all(|l| (0.2..=3.0).contains(l)), "{levels:?}");
    let bad = StudyConfig { l2d2_drawings: 5, ..study };
    assert!(bad.validate().unwrap_err().contains("at least one physical"));
}

#[test]
fn the_study_pools_every_participants_demonstrations_per_method() {
    let bench = Workbench::new(Scene::builtin_default(), Plugins::new(&PluginsOptions::default()).unwrap());
    let study = StudyConfig { users: 4, demos_per_method: 2, l2d2_drawings: 1, ..StudyConfig::default() };
    let cfg = ExperimentConfig { methods: methods(), ..ExperimentConfig::user_study() };
    let s = teach(&bench, "lift", &cfg, &study, 0).unwrap();
    assert_eq!(s.participants.len(), 4);
    let counts: Vec<(usize, usize, usize)> =
        s.methods.iter().map(|(_, d, _)| (d.drawings.len(), d.physical.len(), d.sketches.len())).collect();
    assert_eq!(counts, vec![(4, 4, 0), (0, 8, 0), (0, 0, 8), (0, 0, 8)]);
    let (_, sketches, owners) = &s.methods[2];
    assert_eq!(owners.sketches, vec![0, 0, 1, 1, 2, 2, 3, 3]);
    assert_eq!(sketches.sketch_people.len(), 8);
    // Participant k's scenes are the same for every method: L2D2's drawing and RT-Traj's first
    // sketch show the same objects.
    assert_eq!(s.methods[0].1.drawings[0].scene, sketches.sketches[0].scene);
    // Times: drawings are cheaper than physical demonstrations, per participant.
    let time = TimeModel::default();
    let tele = user_times(&study, &s.participants, &s.methods[1].0, &s.methods[1].1, &s.methods[1].2, &[], &time);
    let l2d2 = user_times(&study, &s.participants, &s.methods[0].0, &s.methods[0].1, &s.methods[0].2, &[], &time);
    assert_eq!(tele.len(), 4);
    for (t, l) in tele.iter().zip(&l2d2) {
        assert!(t > l && *l > 0.0, "teleop {t} s, l2d2 {l} s");
    }
}
