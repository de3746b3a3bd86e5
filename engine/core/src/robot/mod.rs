//! The robot arm: a kinematic chain read from URDF, its tool centre point, forward and
//! inverse kinematics and end-effector velocity control.
//!
//! ```
//! use l2d2_core::robot::Robot;
//! let robot = Robot::ur10();
//! let home = [-1.5708, -0.7854, -2.0944, -1.8326, 1.5708, 0.0];
//! let tool0 = robot.model.fk(&home);
//! let q = robot.ik_tool0(&tool0, &home).unwrap();
//! assert!((robot.model.fk(&q).translation.vector - tool0.translation.vector).norm() < 1e-9);
//! ```

pub mod control;
pub mod ik;
pub mod kinematics;
pub mod model;

use nalgebra::Vector3;

pub use control::{ControlScratch, ControlStep, VelocityControl};
pub use ik::{DlsOptions, IkError, UrGeometry};
pub use kinematics::ConfigError;
pub use model::{ChainJoint, ChainLink, JointKind, JointLimits, LinkShape, RobotModel, RobotModelError};

use crate::spatial::Pose;

/// A robot arm: its chain (to `tool0` or another tip link) and the tool centre point of the
/// gripper mounted on the tip.
#[derive(Debug, Clone)]
pub struct Robot {
    /// The kinematic chain.
    pub model: RobotModel,
    /// Tool centre point in the tip frame (e.g. 0.16 m along z for a two-finger gripper).
    pub tcp: Pose,
    /// Closed-form IK data when the chain is a UR-type arm.
    pub ur: Option<UrGeometry>,
    revolute: Vec<bool>,
    tcp_frame: model::Frame,
}

/// Every inverse-kinematics solution of a pose, and the one nearest the seed.
#[derive(Debug, Clone, PartialEq)]
pub struct IkSolutions {
    /// All solutions within the joint limits, each revolute angle at the equivalent nearest
    /// zero.
    pub solutions: Vec<Vec<f64>>,
    /// The solution nearest the seed (each angle at its 2-pi equivalent nearest the seed).
    pub nearest: Vec<f64>,
}

impl Robot {
    /// A robot from a chain and a TCP offset.
    pub fn new(model: RobotModel, tcp: Pose) -> Self {
        let ur = UrGeometry::from_model(&model);
        let revolute = model.joints.iter().map(|j| j.kind == JointKind::Revolute).collect();
        Self { model, tcp, ur, revolute, tcp_frame: model::Frame::from_pose(&tcp) }
    }

    /// The built-in UR10 with no tool offset.
    pub fn ur10() -> Self {
        Self::new(RobotModel::ur10(), Pose::identity())
    }

    pub(crate) fn tcp_rotation_only(&self) -> Pose {
        Pose::from_parts(nalgebra::Translation3::identity(), self.tcp.rotation)
    }

    /// Pose of the tool centre point in the base frame.
    pub fn fk_tcp(&self, q: &[f64]) -> Pose {
        self.model.fk_frame(q).mul(&self.tcp_frame).to_pose()
    }

    /// Geometric Jacobian at the TCP (6 x dof, base frame).
    pub fn jacobian_tcp(&self, q: &[f64]) -> nalgebra::Matrix6xX<f64> {
        self.model.jacobian(q, &self.tcp.translation.vector)
    }

    /// All IK solutions of a tip (`tool0`) pose within the joint limits, and the one nearest
    /// `seed`. UR-type arms use the closed form; other chains run the damped-least-squares
    /// solver from the seed and return that one solution.
    pub fn ik_tool0_all(&self, target: &Pose, seed: &[f64]) -> Result<IkSolutions, IkError> {
        self.model.check_config(seed).map_err(|e| IkError::BadSeed(e.to_string()))?;
        let Some(ur) = &self.ur else {
            let q = ik::solve_dls(&self.model, target, seed, &DlsOptions::default())?;
            return Ok(IkSolutions { solutions: vec![q.clone()], nearest: q });
        };
        let raw = ur.solve(target, seed[5])?;
        let limits = self.model.limits();
        let zero = vec![0.0; 6];
        let mut solutions = Vec::new();
        let mut nearest: Option<(f64, Vec<f64>)> = None;
        let mut first_violation = None;
        for sol in raw {
            let sol = self.polish(target, sol.to_vec());
            let mut listed = sol.clone();
            if ik::fit_to_limits(&mut listed, &zero, &limits, &self.revolute).is_ok() {
                solutions.push(listed);
            }
            let mut near = sol.clone();
            match ik::fit_to_limits(&mut near, seed, &limits, &self.revolute) {
                Ok(()) => {
                    let d: f64 = near.iter().zip(seed).map(|(a, b)| (a - b) * (a - b)).sum();
                    if nearest.as_ref().is_none_or(|(bd, _)| d < *bd) {
                        nearest = Some((d, near));
                    }
                }
                Err(i) => {
                    first_violation.get_or_insert((i, sol[i]));
                }
            }
        }
        match nearest {
            Some((_, q)) => Ok(IkSolutions { solutions: ik::dedup_solutions(solutions), nearest: q }),
            None => {
                let (i, value) = first_violation.unwrap_or((0, f64::NAN));
                let lim = limits[i];
                Err(IkError::OutsideLimits {
                    joint: self.model.joints[i].name.clone(),
                    value,
                    lower: lim.lower,
                    upper: lim.upper,
                })
            }
        }
    }

    /// The IK solution of a tip pose nearest `seed`.
    pub fn ik_tool0(&self, target: &Pose, seed: &[f64]) -> Result<Vec<f64>, IkError> {
        self.ik_tool0_all(target, seed).map(|s| s.nearest)
    }

    /// The IK solution of a TCP pose nearest `seed`.
    pub fn ik_tcp(&self, target: &Pose, seed: &[f64]) -> Result<Vec<f64>, IkError> {
        self.ik_tool0(&(target * self.tcp.inverse()), seed)
    }

    /// One or two Newton steps when the closed form lost precision (near singular branches),
    /// so every solution meets 1e-12 where the geometry allows.
    fn polish(&self, target: &Pose, mut q: Vec<f64>) -> Vec<f64> {
        for _ in 0..3 {
            let e = crate::spatial::pose_error(&self.model.fk(&q), target);
            let norm: f64 = e.iter().map(|v| v * v).sum::<f64>().sqrt();
            if norm < 1e-13 {
                break;
            }
            let jac = self.model.jacobian(&q, &Vector3::zeros());
            let Some(inv) = (jac.clone() * jac.transpose() + nalgebra::Matrix6::identity() * 1e-14).try_inverse()
            else {
                break;
            };
            let y = inv * nalgebra::Vector6::from_row_slice(&e);
            let dq = jac.transpose() * y;
            for (qi, d) in q.iter_mut().zip(dq.iter()) {
                *qi += d;
            }
        }
        q
    }
}

#[cfg(test)]
mod tests;
