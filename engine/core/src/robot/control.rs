//! End-effector velocity control: a commanded twist at the tool centre point becomes joint
//! velocities through the damped Jacobian pseudo-inverse, limited and integrated.

use nalgebra::{Matrix6, Matrix6xX, Vector6};

use super::Robot;
use crate::spatial::{Pose, Twist};

/// Settings of the velocity controller.
#[derive(Debug, Clone, Copy)]
pub struct VelocityControl {
    /// Largest damping factor, used at a singularity.
    pub max_damping: f64,
    /// Manipulability sqrt(det(J J^T)) below which damping starts to grow.
    pub manipulability_threshold: f64,
}

impl Default for VelocityControl {
    fn default() -> Self {
        Self { max_damping: 0.08, manipulability_threshold: 0.02 }
    }
}

/// What one control step did.
#[derive(Debug, Clone, PartialEq)]
pub struct ControlStep {
    /// Joint velocities applied (after limiting), rad/s.
    pub qdot: Vec<f64>,
    /// Factor (<= 1) by which the whole joint velocity was scaled to respect velocity limits.
    pub velocity_scale: f64,
    /// Joints stopped at a position limit this step.
    pub at_limit: Vec<usize>,
    /// Manipulability before the step.
    pub manipulability: f64,
    /// Tool-centre-point pose before the step.
    pub tcp_before: Pose,
}

/// Scratch memory reused across steps so a control loop does not allocate.
#[derive(Debug, Clone)]
pub struct ControlScratch {
    jac: Matrix6xX<f64>,
}

impl ControlScratch {
    /// Scratch for a robot with `dof` joints.
    pub fn new(dof: usize) -> Self {
        Self { jac: Matrix6xX::zeros(dof) }
    }
}

impl VelocityControl {
    /// Maps `twist` (base frame, at the TCP) to joint velocities with the damped
    /// pseudo-inverse J^T (J J^T + lambda^2 I)^-1, scales them uniformly so no joint exceeds
    /// its velocity limit (the motion keeps its direction), integrates over `dt_s` and stops
    /// any joint at its position limit. A non-finite twist is treated as zero.
    pub fn step(
        &self,
        robot: &Robot,
        q: &mut [f64],
        twist: &Twist,
        dt_s: f64,
        scratch: &mut ControlScratch,
    ) -> ControlStep {
        let n = robot.model.dof();
        let tcp_before =
            robot.model.jacobian_into(q, &robot.tcp.translation.vector, &mut scratch.jac) * robot.tcp_rotation_only();
        let jac = &scratch.jac;
        let mut jjt = Matrix6::zeros();
        jac.mul_to(&jac.transpose(), &mut jjt);
        let manipulability = jjt.determinant().max(0.0).sqrt();
        let w0 = self.manipulability_threshold;
        let lambda2 = if manipulability < w0 {
            let k = 1.0 - manipulability / w0;
            self.max_damping * self.max_damping * k * k
        } else {
            0.0
        };
        let v = if twist.is_finite() {
            Vector6::new(
                twist.linear.x,
                twist.linear.y,
                twist.linear.z,
                twist.angular.x,
                twist.angular.y,
                twist.angular.z,
            )
        } else {
            Vector6::zeros()
        };
        let mut qdot = vec![0.0; n];
        let mut a = jjt;
        for i in 0..6 {
            a[(i, i)] += lambda2 + 1e-12;
        }
        if let Some(chol) = a.cholesky() {
            let y = chol.solve(&v);
            for (i, qd) in qdot.iter_mut().enumerate() {
                *qd = jac.column(i).dot(&y);
            }
        }
        let mut scale: f64 = 1.0;
        for (i, j) in robot.model.joints.iter().enumerate() {
            let ratio = qdot[i].abs() / j.limits.velocity;
            if ratio > 1.0 {
                scale = scale.min(1.0 / ratio);
            }
        }
        let mut at_limit = Vec::new();
        for (i, j) in robot.model.joints.iter().enumerate() {
            qdot[i] *= scale;
            let next = q[i] + qdot[i] * dt_s;
            if next < j.limits.lower || next > j.limits.upper {
                q[i] = next.clamp(j.limits.lower, j.limits.upper);
                qdot[i] = 0.0;
                at_limit.push(i);
            } else {
                q[i] = next;
            }
        }
        ControlStep { qdot, velocity_scale: scale, at_limit, manipulability, tcp_before }
    }
}
