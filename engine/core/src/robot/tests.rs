//! Kinematics tests with real numbers: hand-computed DH forward kinematics, IK round trips,
//! the Jacobian against finite differences, velocity control.
#![allow(clippy::approx_constant)] // joint angles copied from the scene file

use std::f64::consts::PI;

use nalgebra::{Matrix4, Vector3};

use super::*;
use crate::rng::Rng;
use crate::spatial::{Pose, Twist, pose_error};

/// The UR10 DH table, computed here by hand (standard DH, base_link = DH base rotated pi
/// about z), independent of the URDF chain.
fn dh_by_hand(q: &[f64]) -> Matrix4<f64> {
    let d = [0.1273, 0.0, 0.0, 0.163941, 0.1157, 0.0922];
    let a = [0.0, -0.612, -0.5723, 0.0, 0.0, 0.0];
    let alpha = [PI / 2.0, 0.0, 0.0, PI / 2.0, -PI / 2.0, 0.0];
    let mut t = Matrix4::new(-1.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0);
    for i in 0..6 {
        let (st, ct) = q[i].sin_cos();
        let (sa, ca) = alpha[i].sin_cos();
        let ai = Matrix4::new(
            ct,
            -st * ca,
            st * sa,
            a[i] * ct,
            st,
            ct * ca,
            -ct * sa,
            a[i] * st,
            0.0,
            sa,
            ca,
            d[i],
            0.0,
            0.0,
            0.0,
            1.0,
        );
        t *= ai;
    }
    t
}

fn random_q(rng: &mut Rng) -> Vec<f64> {
    (0..6).map(|_| rng.range(-PI, PI)).collect()
}

fn errors(a: &Pose, b: &Pose) -> (f64, f64) {
    let e = pose_error(a, b);
    (Vector3::new(e[0], e[1], e[2]).norm(), Vector3::new(e[3], e[4], e[5]).norm())
}

#[test]
fn fk_matches_the_dh_table_by_hand() {
    let robot = Robot::ur10();
    let configs: [[f64; 6]; 5] = [
        [0.0; 6],
        [-PI / 2.0, -PI / 4.0, -2.0 * PI / 3.0, -1.8326, PI / 2.0, 0.0],
        [0.3, -1.2, 1.4, -0.7, 0.9, 2.1],
        [-2.5, -0.3, -2.8, 1.9, -1.4, -3.0],
        [1.0, 1.0, 1.0, 1.0, 1.0, 1.0],
    ];
    for q in &configs {
        let fk = robot.model.fk(q).to_homogeneous();
        let hand = dh_by_hand(q);
        assert!((fk - hand).norm() < 1e-12, "q {q:?}\nfk {fk}\nhand {hand}");
    }
    // A value worked out on paper: all joints zero puts tool0 at
    // Rz(pi) * (a2 + a3, -(d4 + d6)... ) -> x = -(a2 + a3) = 1.1843, y = d4 + d6 = 0.256141, z = d1 - d5 = 0.0116.
    let p = robot.model.fk(&[0.0; 6]).translation.vector;
    assert!((p - Vector3::new(1.1843, 0.256141, 0.0116)).norm() < 1e-12, "{p}");
}

#[test]
fn tool0_is_consistent_with_the_urdf_frames() {
    let robot = Robot::ur10();
    let q = [0.4, -1.1, 1.3, -0.2, 0.8, -0.6];
    let tool0 = robot.model.fk(&q);
    let i_tool0 = robot.model.link_index("tool0").unwrap();
    let i_w3 = robot.model.link_index("wrist_3_link").unwrap();
    let i_flange = robot.model.link_index("flange").unwrap();
    let i_shoulder = robot.model.link_index("shoulder_link").unwrap();
    // tool0 via the link API equals the chain tip.
    let (pe, re) = errors(&robot.model.fk_link(&q, i_tool0), &tool0);
    assert!(pe < 1e-12 && re < 1e-12);
    // In ur_description, tool0 has the wrist_3 frame's orientation (flange rpy 0,-pi/2,-pi/2 then
    // tool0 rpy pi/2,0,pi/2 cancel), and the flange's x axis is tool0's z.
    let (pe, re) = errors(&robot.model.fk_link(&q, i_w3), &tool0);
    assert!(pe < 1e-12 && re < 1e-9, "{pe} {re}");
    let flange = robot.model.fk_link(&q, i_flange);
    assert!((flange.rotation * Vector3::x() - tool0.rotation * Vector3::z()).norm() < 1e-9);
    // The shoulder sits d1 above base_link whatever the joint angles.
    let s = robot.model.fk_link(&q, i_shoulder).translation.vector;
    assert!((s - Vector3::new(0.0, 0.0, 0.1273)).norm() < 1e-12);
    assert_eq!(
        robot.model.joints.iter().map(|j| j.name.as_str()).collect::<Vec<_>>(),
        ["shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint", "wrist_2_joint", "wrist_3_joint"]
    );
    assert!((robot.model.joints[0].limits.velocity - 2.0944).abs() < 1e-4);
    assert!((robot.model.joints[2].limits.upper - PI).abs() < 1e-12);
    assert!(robot.ur.is_some(), "the UR10 chain is recognised for closed-form IK");
}

#[test]
fn closed_form_ik_round_trips_ten_thousand_poses() {
    let robot = Robot::ur10();
    let mut rng = Rng::new(42);
    let mut worst = (0.0f64, 0.0f64);
    let mut original_found = 0;
    let n = 10_000;
    for _ in 0..n {
        let q = random_q(&mut rng);
        let target = robot.model.fk(&q);
        let sols = robot.ik_tool0_all(&target, &q).expect("a pose from FK is reachable");
        assert!(!sols.solutions.is_empty() && sols.solutions.len() <= 8);
        for s in sols.solutions.iter().chain(std::iter::once(&sols.nearest)) {
            let (pe, re) = errors(&robot.model.fk(s), &target);
            worst = (worst.0.max(pe), worst.1.max(re));
            assert!(pe < 1e-9 && re < 1e-9, "q {q:?} sol {s:?}: {pe:e} m {re:e} rad");
            for (v, j) in s.iter().zip(&robot.model.joints) {
                assert!(j.limits.contains(*v));
            }
        }
        if sols.nearest.iter().zip(&q).all(|(a, b)| (a - b).abs() < 1e-6) {
            original_found += 1;
        }
    }
    // The seed's own branch comes back as the nearest solution (except near singularities).
    assert!(original_found as f64 > 0.999 * n as f64, "{original_found} of {n}");
    assert!(worst.0 < 1e-9 && worst.1 < 1e-9);
}

#[test]
fn ik_at_and_near_the_wrist_singularity_round_trips() {
    // q5 = 0 or pi (joints 4 and 6 aligned) and a hair away from it: FK round-off there once
    // made the closed form pick an arbitrary q6 and report reachable poses unreachable.
    let robot = Robot::ur10();
    let mut rng = Rng::new(7);
    let mut cases = 0;
    for q5 in [0.0, PI, -PI, 1e-12, 1e-9, 3e-8, 1e-7, 1e-6, 1e-5, PI - 1e-8, -1e-7] {
        for _ in 0..120 {
            let mut q = random_q(&mut rng);
            q[4] = q5;
            let target = robot.model.fk(&q);
            let sols = robot.ik_tool0_all(&target, &q).unwrap_or_else(|e| panic!("q {q:?}: {e}"));
            for s in sols.solutions.iter().chain(std::iter::once(&sols.nearest)) {
                let (pe, re) = errors(&robot.model.fk(s), &target);
                assert!(pe < 1e-9 && re < 1e-9, "q {q:?} sol {s:?}: {pe:e} m {re:e} rad");
            }
            // The seed solves the pose, so it is the nearest solution (to 1e-5: a random seed
            // may also sit near the elbow singularity, where 1e-6 rad moves the tip by 1e-10 m).
            let off = sols.nearest.iter().zip(&q).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
            assert!(off < 1e-5, "q5 {q5:e}: nearest {:?} is {off:e} from the seed {q:?}", sols.nearest);
            // No solution is listed twice.
            for (i, a) in sols.solutions.iter().enumerate() {
                for b in &sols.solutions[..i] {
                    let d = a.iter().zip(b).map(|(x, y)| ik::wrap(x - y).abs()).fold(0.0, f64::max);
                    assert!(d > 1e-9, "q5 {q5:e}: {a:?} listed twice");
                }
            }
            cases += 1;
        }
    }
    assert_eq!(cases, 11 * 120);
    // The upright configuration is singular and lists each distinct solution once.
    let upright = robot.model.fk(&[0.0; 6]);
    let sols = robot.ik_tool0_all(&upright, &[0.0; 6]).unwrap();
    assert!(sols.solutions.len() <= 4, "{:?}", sols.solutions);
}

#[test]
fn urdf_geometry_is_checked_when_loaded() {
    let ur10 = crate::robot::model::UR10_URDF;
    let first = ur10.find("<cylinder").expect("the UR10 has cylinders");
    let end = first + ur10[first..].find("/>").unwrap();
    for (bad, fragment) in [
        ("<cylinder radius=\"-0.1\" length=\"0.2\"", "cylinder radius is -0.1"),
        ("<cylinder radius=\"NaN\" length=\"0.2\"", "cylinder radius is NaN"),
        ("<cylinder radius=\"0.1\" length=\"0\"", "cylinder length is 0"),
        ("<cylinder radius=\"0.1\" length=\"900\"", "more than the 50 m"),
    ] {
        let text = format!("{}{bad}{}", &ur10[..first], &ur10[end..]);
        let e = RobotModel::from_urdf_str(&text, "tool0", "bad.urdf").unwrap_err().to_string();
        assert!(e.contains("bad.urdf") && e.contains(fragment) && e.contains("link '"), "{e}");
    }
}

#[test]
fn unreachable_and_bad_poses_give_reasons_not_nan() {
    let robot = Robot::ur10();
    let far = Pose::translation(3.0, 0.0, 0.5);
    let e = robot.ik_tool0(&far, &[0.0; 6]).unwrap_err();
    assert!(matches!(e, IkError::Unreachable(_)), "{e}");
    assert!(e.to_string().contains("reaches between"), "{e}");
    let mut bad = Pose::identity();
    bad.translation.vector.x = f64::NAN;
    assert_eq!(robot.ik_tool0(&bad, &[0.0; 6]).unwrap_err(), IkError::NotFinite);
    assert!(matches!(robot.ik_tool0(&Pose::identity(), &[0.0; 5]), Err(IkError::BadSeed(_))));
    let near_axis = Pose::translation(0.01, 0.0, 0.6);
    assert!(matches!(robot.ik_tool0(&near_axis, &[0.0; 6]), Err(IkError::Unreachable(_))));
}

#[test]
fn joint_limits_are_respected_by_ik() {
    // An arm whose elbow may only bend one way loses the other elbow branch.
    let urdf = crate::robot::model::UR10_URDF.replace(
        r#"<limit lower="-3.141592653589793" upper="3.141592653589793" effort="150""#,
        r#"<limit lower="0.0" upper="3.141592653589793" effort="150""#,
    );
    let model = RobotModel::from_urdf_str(&urdf, "tool0", "test").unwrap();
    let robot = Robot::new(model, Pose::identity());
    let q = [0.2, -1.0, 1.2, -0.5, 1.0, 0.3];
    let all = robot.ik_tool0_all(&robot.model.fk(&q), &q).unwrap();
    assert!(all.solutions.iter().all(|s| s[2] >= 0.0));
    assert!(all.solutions.len() < 8);
    // A pose that needs a negative elbow is refused with a limit error.
    let q_neg = [0.2, -1.0, -1.2, -0.5, 1.0, 0.3];
    let target = Robot::ur10().model.fk(&q_neg);
    match robot.ik_tool0_all(&target, &q_neg) {
        Ok(s) => assert!(s.nearest[2] >= 0.0),
        Err(e) => assert!(matches!(e, IkError::OutsideLimits { .. }), "{e}"),
    }
}

#[test]
fn dls_solver_converges_on_any_chain() {
    let robot = Robot::ur10();
    let mut rng = Rng::new(3);
    for _ in 0..200 {
        let q = random_q(&mut rng);
        let target = robot.model.fk(&q);
        let seed: Vec<f64> = q.iter().map(|v| v + rng.range(-0.3, 0.3)).collect();
        let sol =
            ik::solve_dls(&robot.model, &target, &seed, &DlsOptions::default()).expect("converges from a nearby seed");
        let (pe, re) = errors(&robot.model.fk(&sol), &target);
        assert!(pe < 1e-9 && re < 1e-9, "{pe:e} {re:e}");
    }
    // A 3-joint planar arm (not UR-type) uses DLS through the Robot API.
    let planar = r#"<robot name="planar">
      <link name="base"/><link name="l1"/><link name="l2"/><link name="tip"/>
      <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><origin xyz="0 0 0"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
      <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="0.5 0 0"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
      <joint name="j3" type="fixed"><parent link="l2"/><child link="tip"/><origin xyz="0.4 0 0"/></joint>
    </robot>"#;
    let m = RobotModel::from_urdf_str(planar, "tip", "planar").unwrap();
    let p = Robot::new(m, Pose::identity());
    assert!(p.ur.is_none());
    let target = p.model.fk(&[0.7, -0.9]);
    let sol = p.ik_tool0(&target, &[0.5, -0.5]).unwrap();
    assert!(errors(&p.model.fk(&sol), &target).0 < 1e-9);
}

#[test]
fn jacobian_matches_finite_differences() {
    let robot = Robot::new(RobotModel::ur10(), Pose::translation(0.0, 0.0, 0.16));
    let mut rng = Rng::new(11);
    let h = 1e-6;
    for _ in 0..50 {
        let q = random_q(&mut rng);
        let j = robot.jacobian_tcp(&q);
        let base = robot.fk_tcp(&q);
        for c in 0..6 {
            let mut qp = q.clone();
            qp[c] += h;
            let mut qm = q.clone();
            qm[c] -= h;
            let ep = pose_error(&base, &robot.fk_tcp(&qp));
            let em = pose_error(&base, &robot.fk_tcp(&qm));
            for r in 0..6 {
                let fd = (ep[r] - em[r]) / (2.0 * h);
                assert!((fd - j[(r, c)]).abs() < 1e-6, "row {r} col {c}: fd {fd} jac {}", j[(r, c)]);
            }
        }
    }
}

#[test]
fn velocity_control_reaches_a_target_and_respects_limits() {
    let robot = Robot::new(RobotModel::ur10(), Pose::translation(0.0, 0.0, 0.16));
    let ctl = VelocityControl::default();
    let mut scratch = ControlScratch::new(6);
    let mut q = vec![-1.294042, -1.397546, -1.880656, -1.434188, 1.570796, 0.276754];
    let start = robot.fk_tcp(&q);
    let mut target = start;
    target.translation.vector += Vector3::new(0.25, 0.2, -0.25);
    target.rotation = nalgebra::UnitQuaternion::from_euler_angles(0.0, 0.4, 0.3) * target.rotation;
    let dt = 0.01;
    let mut max_ratio: f64 = 0.0;
    for _ in 0..800 {
        let e = pose_error(&robot.fk_tcp(&q), &target);
        let twist = Twist::new(Vector3::new(e[0], e[1], e[2]) * 3.0, Vector3::new(e[3], e[4], e[5]) * 3.0);
        let step = ctl.step(&robot, &mut q, &twist, dt, &mut scratch);
        for (qd, j) in step.qdot.iter().zip(&robot.model.joints) {
            max_ratio = max_ratio.max(qd.abs() / j.limits.velocity);
        }
    }
    let (pe, re) = errors(&robot.fk_tcp(&q), &target);
    assert!(pe < 1e-5 && re < 1e-5, "{pe} {re}");
    assert!(max_ratio <= 1.0 + 1e-12, "velocity limit exceeded: {max_ratio}");

    // A huge command is scaled into the limits, and the TCP still moves along it.
    let mut q2 = vec![-1.294042, -1.397546, -1.880656, -1.434188, 1.570796, 0.276754];
    let before = robot.fk_tcp(&q2).translation.vector;
    let s = ctl.step(&robot, &mut q2, &Twist::new(Vector3::new(50.0, 0.0, 0.0), Vector3::zeros()), dt, &mut scratch);
    assert!(s.velocity_scale < 1.0);
    for (qd, j) in s.qdot.iter().zip(&robot.model.joints) {
        assert!(qd.abs() <= j.limits.velocity + 1e-12);
    }
    let moved = robot.fk_tcp(&q2).translation.vector - before;
    assert!(moved.x > 0.0 && moved.x.abs() > 10.0 * moved.y.abs().max(moved.z.abs()), "{moved}");

    // At the stretched-out singularity the damped inverse stays finite and small.
    let mut q3 = vec![0.0, -PI / 2.0, 0.0, -PI / 2.0, 0.0, 0.0];
    let s = ctl.step(&robot, &mut q3, &Twist::new(Vector3::new(0.0, 0.0, 1.0), Vector3::zeros()), dt, &mut scratch);
    assert!(s.qdot.iter().all(|v| v.is_finite()));
    assert!(s.manipulability < 0.02);
    // NaN commands do nothing.
    let mut q4 = vec![0.3; 6];
    let s =
        ctl.step(&robot, &mut q4, &Twist::new(Vector3::new(f64::NAN, 0.0, 0.0), Vector3::zeros()), dt, &mut scratch);
    assert!(s.qdot.iter().all(|v| *v == 0.0));
    assert_eq!(q4, vec![0.3; 6]);
}

#[test]
fn malformed_urdf_is_reported_with_the_origin() {
    let e = RobotModel::from_urdf_str("<robot name='x'><link name='a'/>", "tool0", "broken.urdf").unwrap_err();
    assert!(e.to_string().contains("broken.urdf"), "{e}");
    let e = RobotModel::from_urdf_str(crate::robot::model::UR10_URDF, "nope", "ur10").unwrap_err();
    assert!(e.to_string().contains("no link named 'nope'"), "{e}");
}
