//! `l2d2 fk` and `l2d2 ik`.

use std::path::PathBuf;

use clap::Args;
use serde::Serialize;

use super::{CliError, CliResult, parse_numbers, print_json};
use l2d2_core::robot::{Robot, RobotModel};
use l2d2_core::spatial::{pose_from_rows, pose_to_rows, rotation_to_rpy};

#[derive(Debug, Args)]
pub struct RobotArgs {
    /// URDF of the arm (default: the built-in UR10).
    #[arg(long, value_name = "FILE")]
    urdf: Option<PathBuf>,
    /// Tip link of the chain.
    #[arg(long, default_value = "tool0", value_name = "LINK")]
    tip: String,
}

impl RobotArgs {
    fn robot(&self) -> Result<Robot, CliError> {
        let model = match &self.urdf {
            None => RobotModel::from_urdf_str(l2d2_core::robot::model::UR10_URDF, &self.tip, "builtin ur10.urdf")
                .map_err(CliError::domain)?,
            Some(p) => RobotModel::from_urdf_file(p, &self.tip).map_err(CliError::domain)?,
        };
        Ok(Robot::new(model, l2d2_core::spatial::Pose::identity()))
    }
}

/// Arguments of `l2d2 fk`.
#[derive(Debug, Args)]
#[command(after_help = "Example:\n  l2d2 fk --q -1.5708,-0.7854,-2.0944,-1.8326,1.5708,0 --json")]
pub struct FkArgs {
    /// Joint angles, radians, comma-separated, base to wrist (shoulder_pan ... wrist_3).
    #[arg(long, value_name = "q1,...,q6", allow_hyphen_values = true)]
    q: String,
    /// Print JSON: {"frame", "matrix"} with the 4x4 pose of the tip in base_link.
    #[arg(long)]
    json: bool,
    #[command(flatten)]
    robot: RobotArgs,
}

#[derive(Serialize)]
struct FkOut {
    frame: String,
    matrix: [[f64; 4]; 4],
}

pub fn fk(a: FkArgs) -> CliResult {
    let robot = a.robot.robot()?;
    let q = parse_numbers("--q", &a.q, Some(robot.model.dof()))?;
    let pose = robot.model.fk(&q);
    let out = FkOut { frame: robot.model.tip.clone(), matrix: pose_to_rows(&pose) };
    if a.json {
        return print_json(&out);
    }
    let t = pose.translation.vector;
    let rpy = rotation_to_rpy(&pose.rotation);
    println!("{} in {}:", robot.model.tip, robot.model.root);
    println!("  position (m):    x {:+.5}  y {:+.5}  z {:+.5}", t.x, t.y, t.z);
    println!("  rotation (rad):  roll {:+.5}  pitch {:+.5}  yaw {:+.5}", rpy[0], rpy[1], rpy[2]);
    for row in out.matrix {
        println!("  [{:+.6} {:+.6} {:+.6} {:+.6}]", row[0], row[1], row[2], row[3]);
    }
    Ok(())
}

/// Arguments of `l2d2 ik`.
#[derive(Debug, Args)]
#[command(after_help = "Example (the pose printed by `l2d2 fk` for the home configuration):\n  \
l2d2 ik --matrix 1,0,0,0.1639,0,-1,0,0.2357,0,0,-1,0.616,0,0,0,1 --near -1.57,-0.78,-2.09,-1.83,1.57,0 --json")]
pub struct IkArgs {
    /// Target pose of the tip in base_link: 16 numbers, a 4x4 homogeneous matrix row by row.
    #[arg(long, value_name = "m11,...,m44", allow_hyphen_values = true)]
    matrix: String,
    /// Seed configuration: the solution nearest it is reported as "nearest" (default: zeros).
    #[arg(long, value_name = "q1,...,q6", allow_hyphen_values = true)]
    near: Option<String>,
    /// Print JSON: {"solutions": [[q...]...], "nearest": [q...]}.
    #[arg(long)]
    json: bool,
    #[command(flatten)]
    robot: RobotArgs,
}

#[derive(Serialize)]
struct IkOut {
    solutions: Vec<Vec<f64>>,
    nearest: Vec<f64>,
}

pub fn ik(a: IkArgs) -> CliResult {
    let robot = a.robot.robot()?;
    let m = parse_numbers("--matrix", &a.matrix, Some(16))?;
    let mut rows = [[0.0; 4]; 4];
    for (i, v) in m.iter().enumerate() {
        rows[i / 4][i % 4] = *v;
    }
    let target = pose_from_rows(&rows).map_err(|e| CliError::usage(format!("--matrix: {e}")))?;
    let seed = match &a.near {
        Some(s) => parse_numbers("--near", s, Some(robot.model.dof()))?,
        None => vec![0.0; robot.model.dof()],
    };
    for (j, q) in robot.model.joints.iter().zip(&seed) {
        if !j.limits.contains(*q) {
            return Err(CliError::usage(format!(
                "--near: joint {} = {q} is outside its limits [{}, {}]",
                j.name, j.limits.lower, j.limits.upper
            )));
        }
    }
    let sols = robot.ik_tool0_all(&target, &seed).map_err(CliError::domain)?;
    let out = IkOut { solutions: sols.solutions, nearest: sols.nearest };
    if a.json {
        return print_json(&out);
    }
    println!("{} solution(s) within the joint limits:", out.solutions.len());
    for s in &out.solutions {
        println!("  {}", fmt_q(s));
    }
    println!("nearest the seed:\n  {}", fmt_q(&out.nearest));
    Ok(())
}

fn fmt_q(q: &[f64]) -> String {
    q.iter().map(|v| format!("{v:+.6}")).collect::<Vec<_>>().join(" ")
}
