//! UR10 kinematics: FK to the TCP, the Jacobian, closed-form IK (all eight branches), the full
//! IK call (branches + limits + nearest), damped-least-squares IK and one velocity-control step.
#![allow(clippy::approx_constant)] // joint angles copied from the scene file

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use l2d2::robot::{ControlScratch, DlsOptions, Robot, RobotModel, VelocityControl, ik};
use l2d2::spatial::{Pose, Twist};
use nalgebra::Vector3;

const Q: [f64; 6] = [-1.294042, -1.397546, -1.880656, -1.434188, 1.570796, 0.276754];

fn benches(c: &mut Criterion) {
    let robot = Robot::new(RobotModel::ur10(), Pose::translation(0.0, 0.0, 0.16));
    let target = robot.model.fk(&Q);
    let ur = robot.ur.expect("UR10 is UR-type");
    c.bench_function("fk_tcp", |b| b.iter(|| black_box(robot.fk_tcp(black_box(&Q)))));
    let tcp = robot.tcp.translation.vector;
    let mut jac = nalgebra::Matrix6xX::zeros(6);
    c.bench_function("jacobian_tcp", |b| {
        b.iter(|| black_box(robot.model.jacobian_into(black_box(&Q), &tcp, &mut jac)))
    });
    c.bench_function("ik_closed_form_all_branches", |b| b.iter(|| black_box(ur.solve(black_box(&target), 0.0))));
    c.bench_function("ik_nearest_within_limits", |b| b.iter(|| black_box(robot.ik_tool0_all(black_box(&target), &Q))));
    let seed: Vec<f64> = Q.iter().map(|q| q + 0.1).collect();
    c.bench_function("ik_dls", |b| {
        b.iter(|| black_box(ik::solve_dls(&robot.model, black_box(&target), &seed, &DlsOptions::default())))
    });
    let ctl = VelocityControl::default();
    let mut scratch = ControlScratch::new(6);
    let twist = Twist::new(Vector3::new(0.1, -0.05, 0.02), Vector3::new(0.0, 0.2, 0.0));
    c.bench_function("velocity_control_step", |b| {
        b.iter(|| {
            let mut q = Q.to_vec();
            black_box(ctl.step(&robot, &mut q, black_box(&twist), 0.01, &mut scratch));
        })
    });
}

criterion_group!(kinematics, benches);
criterion_main!(kinematics);
