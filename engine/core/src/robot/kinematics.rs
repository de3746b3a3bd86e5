//! Forward kinematics and the geometric Jacobian of a [`RobotModel`] chain.

use nalgebra::{Matrix6xX, Vector3};

use super::model::{Frame, RobotModel};
use crate::spatial::Pose;

/// Why a joint configuration cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConfigError {
    /// The configuration has the wrong number of values.
    #[error("expected {expected} joint values, got {got}")]
    WrongLength {
        /// The chain's degrees of freedom.
        expected: usize,
        /// What was given.
        got: usize,
    },
    /// A value is NaN or infinite.
    #[error("joint value {index} ({value}) is not finite")]
    NotFinite {
        /// Joint index.
        index: usize,
        /// The value.
        value: f64,
    },
}

impl RobotModel {
    /// Checks that `q` has one finite value per joint.
    pub fn check_config(&self, q: &[f64]) -> Result<(), ConfigError> {
        if q.len() != self.dof() {
            return Err(ConfigError::WrongLength { expected: self.dof(), got: q.len() });
        }
        if let Some((index, &value)) = q.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(ConfigError::NotFinite { index, value });
        }
        Ok(())
    }

    /// Pose of the tip link (e.g. `tool0`) in the root frame. `q` must have `dof()` values
    /// (checked in debug builds; use [`RobotModel::check_config`] on user input).
    #[inline]
    pub fn fk(&self, q: &[f64]) -> Pose {
        self.fk_frame(q).to_pose()
    }

    #[inline]
    pub(crate) fn fk_frame(&self, q: &[f64]) -> Frame {
        debug_assert_eq!(q.len(), self.fast.len());
        let mut f = Frame::identity();
        for (j, &qi) in self.fast.iter().zip(q) {
            f = j.apply(&f, qi);
        }
        f.mul(&self.fast_tip)
    }

    /// Poses of every movable joint's frame (after its motion), root to tip.
    pub(crate) fn joint_frames(&self, q: &[f64], out: &mut Vec<Frame>) {
        out.clear();
        let mut f = Frame::identity();
        for (j, &qi) in self.fast.iter().zip(q) {
            f = j.apply(&f, qi);
            out.push(f);
        }
    }

    /// Pose of the link at `link_index` (see [`RobotModel::link_index`]) in the root frame.
    pub fn fk_link(&self, q: &[f64], link_index: usize) -> Pose {
        let link = &self.links[link_index];
        let base = match link.after_joint {
            None => Frame::identity(),
            Some(k) => {
                let mut f = Frame::identity();
                for (j, &qi) in self.fast.iter().zip(q).take(k + 1) {
                    f = j.apply(&f, qi);
                }
                f
            }
        };
        base.to_pose() * link.offset
    }

    /// Poses of all links on the chain, in the order of [`RobotModel::links`].
    pub fn fk_all_links(&self, q: &[f64]) -> Vec<Pose> {
        let mut frames = Vec::with_capacity(self.dof());
        self.joint_frames(q, &mut frames);
        self.links
            .iter()
            .map(|l| {
                let base = l.after_joint.map(|k| frames[k].to_pose()).unwrap_or_else(Pose::identity);
                base * l.offset
            })
            .collect()
    }

    /// The geometric Jacobian (6 x dof) at a point fixed to the tip frame, `tip_point` given in
    /// the tip frame: rows 0-2 map joint velocities to the point's linear velocity, rows 3-5 to
    /// the angular velocity, both in the root frame.
    pub fn jacobian(&self, q: &[f64], tip_point: &Vector3<f64>) -> Matrix6xX<f64> {
        let mut j = Matrix6xX::zeros(self.dof());
        self.jacobian_into(q, tip_point, &mut j);
        j
    }

    /// As [`RobotModel::jacobian`], writing into `out` (6 x dof) and returning the pose of the
    /// point's frame, so a control loop pays for one forward-kinematics pass.
    pub fn jacobian_into(&self, q: &[f64], tip_point: &Vector3<f64>, out: &mut Matrix6xX<f64>) -> Pose {
        let mut f = Frame::identity();
        let mut axes = [(Vector3::zeros(), Vector3::zeros()); 16];
        let n = self.fast.len();
        let mut heap: Vec<(Vector3<f64>, Vector3<f64>)> = Vec::new();
        let store = if n <= 16 {
            &mut axes[..n]
        } else {
            heap.resize(n, (Vector3::zeros(), Vector3::zeros()));
            &mut heap[..]
        };
        for (i, (j, &qi)) in self.fast.iter().zip(q).enumerate() {
            let before = f.mul(&j.origin);
            let axis_world = before.r * j.axis;
            store[i] = (axis_world, before.p);
            f = j.apply(&f, qi);
        }
        let tip = f.mul(&self.fast_tip);
        let point = tip.r * tip_point + tip.p;
        for (i, (axis, origin)) in store.iter().enumerate() {
            let (lin, ang) =
                if self.fast[i].prismatic { (*axis, Vector3::zeros()) } else { (axis.cross(&(point - origin)), *axis) };
            out.fixed_view_mut::<3, 1>(0, i).copy_from(&lin);
            out.fixed_view_mut::<3, 1>(3, i).copy_from(&ang);
        }
        Frame { r: tip.r, p: point }.to_pose()
    }
}
