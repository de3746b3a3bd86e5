//! Inverse kinematics: the closed-form solution of UR-type arms (all eight branches) and a
//! Levenberg-Marquardt damped-least-squares solver that works on any chain.

use std::f64::consts::PI;

use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

use super::model::{Frame, JointLimits, RobotModel};
use crate::spatial::{Pose, pose_error};

/// Why inverse kinematics found no configuration.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IkError {
    /// The target pose holds NaN or infinity.
    #[error("the target pose is not finite")]
    NotFinite,
    /// No branch of the arm reaches the pose.
    #[error("unreachable: {0}")]
    Unreachable(String),
    /// Solutions exist, but each one puts some joint outside its limits.
    #[error("every solution violates a joint limit (e.g. {joint} = {value:.4} outside [{lower:.4}, {upper:.4}])")]
    OutsideLimits {
        /// A joint that is out of range in the nearest solution.
        joint: String,
        /// Its value there.
        value: f64,
        /// Its lower limit.
        lower: f64,
        /// Its upper limit.
        upper: f64,
    },
    /// The iterative solver stopped short of the tolerance.
    #[error(
        "no convergence after {iterations} iterations (position error {position_m:.3e} m, orientation error {orientation_rad:.3e} rad)"
    )]
    NoConvergence {
        /// Iterations run.
        iterations: usize,
        /// Remaining position error.
        position_m: f64,
        /// Remaining orientation error.
        orientation_rad: f64,
    },
    /// The seed configuration is unusable.
    #[error("bad seed configuration: {0}")]
    BadSeed(String),
}

/// The six DH lengths of a UR-type arm plus the fixed transforms that put its DH base and DH
/// end frame into the URDF's root and tip frames.
#[derive(Debug, Clone, Copy)]
pub struct UrGeometry {
    /// Shoulder height.
    pub d1: f64,
    /// Upper arm length (negative on UR arms).
    pub a2: f64,
    /// Forearm length (negative on UR arms).
    pub a3: f64,
    /// Wrist 1 offset.
    pub d4: f64,
    /// Wrist 2 offset.
    pub d5: f64,
    /// Wrist 3 offset (flange).
    pub d6: f64,
    base: Frame,
    base_inv: Frame,
    tip: Frame,
    tip_inv: Frame,
}

fn frame_inv(f: &Frame) -> Frame {
    let rt = f.r.transpose();
    Frame { r: rt, p: -(rt * f.p) }
}

/// One standard DH link transform Rz(theta) Tz(d) Tx(a) Rx(alpha).
fn dh(theta: f64, d: f64, a: f64, alpha: f64) -> Frame {
    let (st, ct) = theta.sin_cos();
    let (sa, ca) = alpha.sin_cos();
    Frame {
        r: Matrix3::new(ct, -st * ca, st * sa, st, ct * ca, -ct * sa, 0.0, sa, ca),
        p: Vector3::new(a * ct, a * st, d),
    }
}

const ALPHA: [f64; 6] = [PI / 2.0, 0.0, 0.0, PI / 2.0, -PI / 2.0, 0.0];

impl UrGeometry {
    /// Recognises a UR-type arm (six revolute joints about their local z axes with the UR
    /// offsets) and extracts its DH lengths; `None` for any other chain. The extraction is
    /// checked numerically against the chain's own forward kinematics.
    pub fn from_model(model: &RobotModel) -> Option<Self> {
        if model.dof() != 6 || model.fast.iter().any(|j| !j.z_axis || j.prismatic) {
            return None;
        }
        let o: Vec<Frame> = model.fast.iter().map(|j| j.origin).collect();
        let d1 = o[0].p.z;
        let a2 = o[2].p.x;
        let a3 = o[3].p.x;
        let d4 = o[3].p.z;
        let d5 = -o[4].p.y;
        let d6 = o[5].p.y;
        // The DH base: everything before joint 1 except its height d1.
        let base = o[0].mul(&Frame { r: Matrix3::identity(), p: Vector3::new(0.0, 0.0, -d1) });
        let tip = model.fast_tip;
        let g = Self { d1, a2, a3, d4, d5, d6, base, base_inv: frame_inv(&base), tip, tip_inv: frame_inv(&tip) };
        // Verify on a few fixed configurations.
        let probes = [
            [0.1, -0.7, 1.1, -0.4, 0.9, 0.3],
            [-2.0, -1.3, -2.1, 2.2, -0.8, 1.7],
            [3.0, 0.4, 0.2, -1.9, 2.5, -2.8],
            [0.0; 6],
        ];
        for q in &probes {
            let a = model.fk_frame(q);
            let b = g.fk_frame(q);
            if (a.r - b.r).norm() > 1e-9 || (a.p - b.p).norm() > 1e-9 {
                return None;
            }
        }
        Some(g)
    }

    fn d(&self) -> [f64; 6] {
        [self.d1, 0.0, 0.0, self.d4, self.d5, self.d6]
    }

    fn a(&self) -> [f64; 6] {
        [0.0, self.a2, self.a3, 0.0, 0.0, 0.0]
    }

    /// Forward kinematics through the DH parameters (root frame to tip frame).
    pub(crate) fn fk_frame(&self, q: &[f64; 6]) -> Frame {
        let (d, a) = (self.d(), self.a());
        let mut f = self.base;
        for i in 0..6 {
            f = f.mul(&dh(q[i], d[i], a[i], ALPHA[i]));
        }
        f.mul(&self.tip)
    }

    /// All closed-form solutions for a tip pose, each angle wrapped to (-pi, pi]. Up to eight;
    /// empty with a reason when the pose is out of reach. `q6_free` is used for joint 6 when
    /// the wrist is singular (joint 5 near 0 or pi), where joint 6 is not determined.
    pub fn solve(&self, target: &Pose, q6_free: f64) -> Result<Vec<[f64; 6]>, IkError> {
        let t = Frame::from_pose(target);
        if t.r.iter().chain(t.p.iter()).any(|v| !v.is_finite()) {
            return Err(IkError::NotFinite);
        }
        // Target of the DH end frame in the DH base.
        let t06 = self.base_inv.mul(&t).mul(&self.tip_inv);
        let (r, p) = (t06.r, t06.p);
        let z6 = r.column(2).into_owned();
        let p05 = p - z6 * self.d6;
        let rho = p05.x.hypot(p05.y);
        let ratio = self.d4 / rho;
        if !ratio.is_finite() || ratio.abs() > 1.0 + 1e-12 {
            return Err(IkError::Unreachable(format!(
                "the wrist centre is {rho:.4} m from the base axis, closer than the wrist offset {:.4} m",
                self.d4.abs()
            )));
        }
        let psi = p05.y.atan2(p05.x);
        let phi = ratio.clamp(-1.0, 1.0).acos();
        let mut out = Vec::with_capacity(8);
        let mut reason = String::new();
        for s1 in [1.0, -1.0] {
            let q1 = psi + s1 * phi + PI / 2.0;
            let (sn1, cs1) = q1.sin_cos();
            let c5 = (p.x * sn1 - p.y * cs1 - self.d4) / self.d6;
            if c5.abs() > 1.0 + 1e-12 {
                reason = format!("the tool axis cannot be reached with shoulder angle {q1:.3} (cos q5 = {c5:.4})");
                continue;
            }
            let q5a = c5.clamp(-1.0, 1.0).acos();
            // At the wrist singularity (joints 4 and 6 aligned) joint 6 is free: it takes the
            // seed's value and joints 2-4 absorb the rest, so a seed that solves the pose is
            // found again. The two signs of q5 then coincide: one branch, not two.
            let singular = q5a.sin().abs() < WRIST_SINGULAR_SIN;
            let q5s: &[f64] = if singular { if c5 > 0.0 { &[0.0] } else { &[PI] } } else { &[q5a, -q5a] };
            for &q5 in q5s {
                let s5 = q5.sin();
                let q6 = if singular {
                    q6_free
                } else {
                    let y = (-r[(0, 1)] * sn1 + r[(1, 1)] * cs1) / s5;
                    let x = (r[(0, 0)] * sn1 - r[(1, 0)] * cs1) / s5;
                    y.atan2(x)
                };
                // Frame 1 to frame 4 after removing joints 1, 5 and 6.
                let a1 = dh(q1, self.d1, 0.0, ALPHA[0]);
                let a5 = dh(q5, self.d5, 0.0, ALPHA[4]);
                let a6 = dh(q6, self.d6, 0.0, ALPHA[5]);
                let t14 = frame_inv(&a1).mul(&t06).mul(&frame_inv(&a6)).mul(&frame_inv(&a5));
                let (x, y) = (t14.p.x, t14.p.y);
                let c3 = (x * x + y * y - self.a2 * self.a2 - self.a3 * self.a3) / (2.0 * self.a2 * self.a3);
                if c3.abs() > 1.0 + 1e-12 {
                    let reach = (self.a2.abs() + self.a3.abs(), (self.a2.abs() - self.a3.abs()).abs());
                    reason = format!(
                        "the wrist is {:.4} m from the shoulder; the arm reaches between {:.4} and {:.4} m",
                        x.hypot(y),
                        reach.1,
                        reach.0
                    );
                    continue;
                }
                let q3a = c3.clamp(-1.0, 1.0).acos();
                for q3 in [q3a, -q3a] {
                    let (s3, c3) = q3.sin_cos();
                    let q2 = y.atan2(x) - (self.a3 * s3).atan2(self.a2 + self.a3 * c3);
                    let q234 = t14.r[(1, 0)].atan2(t14.r[(0, 0)]);
                    let q4 = q234 - q2 - q3;
                    out.push([wrap(q1), wrap(q2), wrap(q3), wrap(q4), wrap(q5), wrap(q6)]);
                }
            }
        }
        if out.is_empty() {
            return Err(IkError::Unreachable(reason));
        }
        Ok(dedup_solutions(out))
    }
}

/// |sin q5| below which the wrist counts as singular. A pose computed by forward kinematics
/// at q5 = 0 carries round-off of about 1e-16 in cos q5, which acos turns into |sin q5| up to
/// about 5e-8; dividing the wrist terms by that amplifies noise into an arbitrary q6 and,
/// through the wrist offset d5, an arbitrary (often unreachable) elbow. 1e-6 is well above
/// the noise, and snapping such a q5 to 0 moves the tip by less than 1e-7 m, which the
/// Newton polish removes.
pub const WRIST_SINGULAR_SIN: f64 = 1e-6;

/// Drops solutions equal (angles wrapped, within 1e-9 rad) to an earlier one.
pub fn dedup_solutions<Q: AsRef<[f64]>>(solutions: Vec<Q>) -> Vec<Q> {
    let mut kept: Vec<Q> = Vec::with_capacity(solutions.len());
    for s in solutions {
        let same = |k: &Q| k.as_ref().iter().zip(s.as_ref()).all(|(a, b)| wrap(a - b).abs() < 1e-9);
        if !kept.iter().any(same) {
            kept.push(s);
        }
    }
    kept
}

/// Wraps an angle to (-pi, pi].
pub fn wrap(a: f64) -> f64 {
    let mut x = a % (2.0 * PI);
    if x > PI {
        x -= 2.0 * PI;
    } else if x <= -PI {
        x += 2.0 * PI;
    }
    x
}

/// Puts each revolute angle of `q` at the 2-pi equivalent nearest `seed` within the limits.
/// Returns the first joint that has no equivalent in range.
pub fn fit_to_limits(q: &mut [f64], seed: &[f64], limits: &[JointLimits], revolute: &[bool]) -> Result<(), usize> {
    for i in 0..q.len() {
        let lim = limits[i];
        if !revolute[i] {
            if !lim.contains(q[i]) {
                return Err(i);
            }
            continue;
        }
        let mut best: Option<f64> = None;
        let base = q[i] + 2.0 * PI * ((seed[i] - q[i]) / (2.0 * PI)).round();
        for k in -2..=2 {
            let cand = base + 2.0 * PI * k as f64;
            if lim.contains(cand) && best.is_none_or(|b| (cand - seed[i]).abs() < (b - seed[i]).abs()) {
                best = Some(cand.clamp(lim.lower, lim.upper));
            }
        }
        match best {
            Some(b) => q[i] = b,
            None => return Err(i),
        }
    }
    Ok(())
}

/// Settings of the damped-least-squares solver.
#[derive(Debug, Clone, Copy)]
pub struct DlsOptions {
    /// Iteration cap.
    pub max_iterations: usize,
    /// Position tolerance, m.
    pub tol_position_m: f64,
    /// Orientation tolerance, rad.
    pub tol_orientation_rad: f64,
    /// Weight of the orientation error against position (metres per radian).
    pub orientation_weight: f64,
}

impl Default for DlsOptions {
    fn default() -> Self {
        Self { max_iterations: 200, tol_position_m: 1e-10, tol_orientation_rad: 1e-10, orientation_weight: 0.3 }
    }
}

/// Solves IK for the tip frame of any chain by Levenberg-Marquardt iterations with
/// error-dependent damping (Sugihara 2011), starting from `seed` and clamping to the joint
/// limits at every step.
pub fn solve_dls(model: &RobotModel, target: &Pose, seed: &[f64], opts: &DlsOptions) -> Result<Vec<f64>, IkError> {
    let t = target.to_homogeneous();
    if t.iter().any(|v| !v.is_finite()) {
        return Err(IkError::NotFinite);
    }
    model.check_config(seed).map_err(|e| IkError::BadSeed(e.to_string()))?;
    let n = model.dof();
    let limits = model.limits();
    let w = opts.orientation_weight;
    let weighted = |e: [f64; 6]| DVector::from_fn(6, |i, _| if i < 3 { e[i] } else { e[i] * w });
    let mut q: Vec<f64> = seed.iter().zip(&limits).map(|(v, l)| v.clamp(l.lower, l.upper)).collect();
    let mut err = pose_error(&model.fk(&q), target);
    let mut e = weighted(err);
    let mut cost = e.norm_squared();
    let zero = Vector3::zeros();
    let mut mu = 1.0; // scales the error-dependent damping; grows when a step is rejected
    let mut it = 0;
    while it < opts.max_iterations {
        it += 1;
        let pos = (err[0] * err[0] + err[1] * err[1] + err[2] * err[2]).sqrt();
        let rot = (err[3] * err[3] + err[4] * err[4] + err[5] * err[5]).sqrt();
        if pos < opts.tol_position_m && rot < opts.tol_orientation_rad {
            return Ok(q);
        }
        let mut jac = model.jacobian(&q, &zero);
        for c in 0..n {
            for r in 3..6 {
                jac[(r, c)] *= w;
            }
        }
        let jt = jac.transpose();
        let gradient = &jt * &e;
        let normal: DMatrix<f64> = &jt * &jac;
        let mut accepted = false;
        while mu < 1e12 {
            let mut lhs = normal.clone();
            for i in 0..n {
                lhs[(i, i)] += mu * cost + 1e-12;
            }
            let Some(chol) = lhs.cholesky() else {
                mu *= 10.0;
                continue;
            };
            let dq = chol.solve(&gradient);
            let trial: Vec<f64> =
                q.iter().zip(dq.iter()).zip(&limits).map(|((qi, d), l)| (qi + d).clamp(l.lower, l.upper)).collect();
            let trial_err = pose_error(&model.fk(&trial), target);
            let trial_e = weighted(trial_err);
            let trial_cost = trial_e.norm_squared();
            if trial_cost < cost {
                q = trial;
                err = trial_err;
                e = trial_e;
                cost = trial_cost;
                mu = (mu / 3.0).max(1e-3);
                accepted = true;
                break;
            }
            mu *= 10.0;
        }
        if !accepted {
            // No step reduces the error: a local minimum or a joint limit in the way.
            return Err(IkError::NoConvergence { iterations: it, position_m: pos, orientation_rad: rot });
        }
    }
    let pos = (err[0] * err[0] + err[1] * err[1] + err[2] * err[2]).sqrt();
    let rot = (err[3] * err[3] + err[4] * err[4] + err[5] * err[5]).sqrt();
    if pos < opts.tol_position_m && rot < opts.tol_orientation_rad {
        return Ok(q);
    }
    Err(IkError::NoConvergence { iterations: opts.max_iterations, position_m: pos, orientation_rad: rot })
}
