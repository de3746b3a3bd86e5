//! The UR10 workcell simulation: joint state, a two-finger gripper with a finite speed, the
//! task's objects moved by its dynamics-rule plugins and by gravity, stepped at 100 Hz through
//! the end-effector velocity controller. Kinematic, not a physics engine: contact effects come
//! from the rules, the table stops the gripper, released objects fall.
//!
//! [`Env`] is the gym-like face: `reset(seed)` samples a scene from the task plugin,
//! `step(action)` advances 10 ms, `score()` asks the task to score the rollout.

pub mod collision;
pub mod expert;
pub mod physics;
pub mod rules;

use std::sync::Arc;

use nalgebra::Vector3;

use l2d2_core::robot::{ControlScratch, Robot, VelocityControl};
use l2d2_core::scene::{GripperGeometry, Scene};
use l2d2_core::spatial::{Pose, Twist};
use l2d2_core::world::{
    Frame, GripperAction, ObjectSpec, ObjectState, RobotState, SegmentScore, Shape, TaskInfo, Workcell,
};
use l2d2_plugin::{DynamicsRule, HostContext, PluginError, Plugins, Task};
pub use rules::RuleChain;

pub use collision::CollisionWorld;

/// Control period, s (100 Hz).
pub const DT_S: f64 = 0.01;
/// Clearance kept between the fingertips and the table, m.
pub const TABLE_CLEARANCE_M: f64 = 0.002;

/// What the controller commands each step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Action {
    /// End-effector velocity at the TCP, base frame.
    pub twist: Twist,
    /// Gripper command.
    pub gripper: GripperAction,
}

impl Action {
    /// Stand still with the gripper as commanded.
    pub fn hold(gripper: GripperAction) -> Self {
        Self { twist: Twist::default(), gripper }
    }
}

/// A failure inside the simulation (always a plugin's).
pub type SimError = PluginError;

/// The full simulated state.
#[derive(Debug, Clone, PartialEq)]
pub struct SimState {
    /// Joint angles.
    pub q: Vec<f64>,
    /// Finger distance, m.
    pub gripper_opening: f64,
    /// Commanded closed.
    pub gripper_closed: bool,
    /// Object states in task order.
    pub objects: Vec<ObjectState>,
    /// Vertical speed of falling objects, m/s (negative down).
    pub fall_speed: Vec<f64>,
    /// Seconds since reset.
    pub time: f64,
}

/// What a step returns.
#[derive(Debug, Clone, PartialEq)]
pub struct Observation {
    /// The robot as tasks see it.
    pub robot: RobotState,
    /// Joint angles.
    pub q: Vec<f64>,
    /// Objects.
    pub objects: Vec<ObjectState>,
    /// Seconds since reset.
    pub time: f64,
    /// Whether the table stopped the gripper this step.
    pub table_contact: bool,
}

/// The workcell with a task's objects and its rules.
pub struct Sim {
    robot: Robot,
    home: Vec<f64>,
    gripper: GripperGeometry,
    cell: Workcell,
    specs: Vec<ObjectSpec>,
    rules: RuleChain,
    control: VelocityControl,
    scratch: ControlScratch,
    collision: CollisionWorld,
    state: SimState,
    table_contact: bool,
}

/// Moves held objects with the gripper: each keeps its grasp offset from the TCP.
pub fn carry(objects: &mut [ObjectState], tcp: &Pose) {
    for o in objects.iter_mut().filter(|o| o.held) {
        o.pose = tcp * o.grasp;
    }
}

/// Width of an object across the closing direction `x` (unit, world frame).
pub fn width_along(shape: &Shape, pose: &Pose, x: &Vector3<f64>) -> f64 {
    let h = shape.half_extents();
    let r = pose.rotation;
    2.0 * ((r * Vector3::x()).dot(x).abs() * h.x
        + (r * Vector3::y()).dot(x).abs() * h.y
        + (r * Vector3::z()).dot(x).abs() * h.z)
}

impl Sim {
    /// A simulation of `scene` with objects `specs` moved by `rules` (in order).
    pub fn new(scene: &Scene, specs: Vec<ObjectSpec>, rules: Vec<Box<dyn DynamicsRule>>) -> Self {
        let n = specs.len();
        let dof = scene.robot.model.dof();
        Self {
            robot: scene.robot.clone(),
            home: scene.home.clone(),
            gripper: scene.gripper,
            cell: scene.workcell(),
            specs,
            rules: RuleChain::new(rules),
            control: VelocityControl::default(),
            scratch: ControlScratch::new(dof),
            collision: CollisionWorld::new(scene),
            state: SimState {
                q: scene.home.clone(),
                gripper_opening: scene.gripper.max_opening_m,
                gripper_closed: false,
                objects: Vec::new(),
                fall_speed: vec![0.0; n],
                time: 0.0,
            },
            table_contact: false,
        }
    }

    /// The workcell plugins see.
    pub fn workcell(&self) -> &Workcell {
        &self.cell
    }

    /// The objects' specs.
    pub fn specs(&self) -> &[ObjectSpec] {
        &self.specs
    }

    /// The robot.
    pub fn robot(&self) -> &Robot {
        &self.robot
    }

    /// The full state.
    pub fn state(&self) -> &SimState {
        &self.state
    }

    /// The collision solids.
    pub fn collision(&self) -> &CollisionWorld {
        &self.collision
    }

    /// The robot's state as tasks and rules see it.
    pub fn robot_state(&self) -> RobotState {
        RobotState {
            tcp: self.robot.fk_tcp(&self.state.q),
            gripper_opening: self.state.gripper_opening,
            gripper_closed: self.state.gripper_closed,
        }
    }

    /// The current moment as a rollout frame.
    pub fn frame(&self) -> Frame {
        Frame { time: self.state.time, robot: self.robot_state(), objects: self.state.objects.clone() }
    }

    /// Starts an episode: the arm at home, objects as given. Objects that start held (a spoon
    /// in the gripper) are put at the TCP and the gripper starts closed on them.
    pub fn reset(&mut self, objects: Vec<ObjectState>) -> Result<Observation, SimError> {
        self.reset_at(self.home.clone(), objects)
    }

    /// As [`Sim::reset`] with the arm at `q`.
    pub fn reset_at(&mut self, q: Vec<f64>, mut objects: Vec<ObjectState>) -> Result<Observation, SimError> {
        let tcp = self.robot.fk_tcp(&q);
        let mut opening = self.gripper.max_opening_m;
        let mut closed = false;
        let x = tcp.rotation * Vector3::x();
        for (spec, o) in self.specs.iter().zip(objects.iter_mut()) {
            if o.held {
                o.pose = tcp * o.grasp;
                closed = true;
                opening = opening.min(width_along(&spec.shape, &o.pose, &x));
            }
        }
        self.state = SimState {
            q,
            gripper_opening: opening,
            gripper_closed: closed,
            fall_speed: vec![0.0; objects.len()],
            objects,
            time: 0.0,
        };
        let robot = self.robot_state();
        self.rules.start(&self.cell, &self.specs, &self.state.objects, &robot)?;
        self.table_contact = false;
        Ok(self.observe())
    }

    fn observe(&self) -> Observation {
        Observation {
            robot: self.robot_state(),
            q: self.state.q.clone(),
            objects: self.state.objects.clone(),
            time: self.state.time,
            table_contact: self.table_contact,
        }
    }

    /// Advances 10 ms: gripper, arm (velocity control, table stop), rules, gravity.
    pub fn step(&mut self, action: &Action) -> Result<Observation, SimError> {
        self.advance(action)?;
        Ok(self.observe())
    }

    /// As [`Sim::step`] without building an observation (for long rollouts).
    pub fn advance(&mut self, action: &Action) -> Result<(), SimError> {
        let dt = DT_S;
        let s = &mut self.state;
        // Gripper: finite speed; closed fingers stop on a held object.
        s.gripper_closed = action.gripper == GripperAction::Close;
        let tcp_now = self.robot.fk_tcp(&s.q);
        let x = tcp_now.rotation * Vector3::x();
        let min_opening = self
            .specs
            .iter()
            .zip(&s.objects)
            .filter(|(_, o)| o.held)
            .map(|(sp, o)| width_along(&sp.shape, &o.pose, &x))
            .fold(0.0f64, f64::max);
        let step = self.gripper.speed_m_per_s * dt;
        s.gripper_opening = if s.gripper_closed {
            (s.gripper_opening - step).max(min_opening)
        } else {
            (s.gripper_opening + step).min(self.gripper.max_opening_m)
        };
        // Arm: the fingertips stop on the table, anything held on the surface under it.
        let mut twist = action.twist;
        let clearance = self.clearance(&tcp_now);
        // Descend at most to the surface (or rise out of it when already too low).
        self.table_contact = clearance + twist.linear.z * dt < 0.0;
        if self.table_contact {
            twist.linear.z = -clearance / dt;
        }
        self.control.step(&self.robot, &mut self.state.q, &twist, dt, &mut self.scratch);
        // Rotation about a point can still dip a corner: lift out along z if it did.
        let mut tcp = self.robot.fk_tcp(&self.state.q);
        let depth =
            self.collision.gripper_table_depth(&tcp, self.state.gripper_opening, &self.specs, &self.state.objects);
        if depth > 1e-4 {
            let up = Twist::new(Vector3::new(0.0, 0.0, (depth + TABLE_CLEARANCE_M) / dt), Vector3::zeros());
            self.control.step(&self.robot, &mut self.state.q, &up, dt, &mut self.scratch);
            self.table_contact = true;
            tcp = self.robot.fk_tcp(&self.state.q);
        }
        self.state.time += dt;
        let robot =
            RobotState { tcp, gripper_opening: self.state.gripper_opening, gripper_closed: self.state.gripper_closed };
        carry(&mut self.state.objects, &robot.tcp);
        // Rules, in order; each sees what the previous ones did.
        let claimed = self.rules.step(&robot, dt, &mut self.state.objects)?;
        // Gravity and support for everything neither held nor claimed.
        let cell = self.cell;
        let fell =
            physics::settle(&self.specs, &mut self.state.objects, &mut self.state.fall_speed, claimed, &cell, dt);
        if fell {
            self.rules.invalidate();
        }
        Ok(())
    }

    /// How far the fingertips may still descend before they touch the table, and each held
    /// object before it touches the surface under it (less [`TABLE_CLEARANCE_M`]); negative
    /// when already too low.
    fn clearance(&self, tcp: &Pose) -> f64 {
        let g = &self.gripper;
        let half = self.state.gripper_opening * 0.5 + g.finger_thickness_m;
        let hw = g.finger_width_m * 0.5;
        let mut lowest = f64::INFINITY;
        for sx in [-half, half] {
            for sy in [-hw, hw] {
                lowest = lowest.min((tcp * nalgebra::Point3::new(sx, sy, 0.0)).z);
            }
        }
        let mut clearance = lowest - (self.cell.table_top_z + TABLE_CLEARANCE_M);
        for (i, (spec, o)) in self.specs.iter().zip(&self.state.objects).enumerate() {
            if o.held {
                let support = physics::support_z(&self.specs, &self.state.objects, i, &self.cell);
                let gap = physics::lowest_point(&spec.shape, &o.pose) - (support + TABLE_CLEARANCE_M);
                clearance = clearance.min(gap);
            }
        }
        clearance
    }
}

/// A task in the simulator: reset from a seed, step, score.
pub struct Env {
    /// The simulator.
    pub sim: Sim,
    /// The task plugin.
    pub task: Box<dyn Task>,
    info: TaskInfo,
    rollout: Vec<Frame>,
    record_every: usize,
    steps: usize,
}

impl Env {
    /// Loads the task and its rules from the plugins, each instance seeing `host` (the
    /// command's one context, see [`crate::workbench::Workbench::env`]).
    pub fn new(scene: &Scene, plugins: &Plugins, host: &Arc<HostContext>, task: &str) -> Result<Self, PluginError> {
        let task = plugins.task(task, host.clone())?;
        Self::with_task(scene, plugins, host, task)
    }

    /// With an already loaded task.
    pub fn with_task(
        scene: &Scene,
        plugins: &Plugins,
        host: &Arc<HostContext>,
        task: Box<dyn Task>,
    ) -> Result<Self, PluginError> {
        let info = task.info().clone();
        let rules = info.dynamics.iter().map(|r| plugins.dynamics(r, host.clone())).collect::<Result<Vec<_>, _>>()?;
        Ok(Self {
            sim: Sim::new(scene, info.objects.clone(), rules),
            task,
            info,
            rollout: Vec::new(),
            record_every: 2,
            steps: 0,
        })
    }

    /// The task's description.
    pub fn info(&self) -> &TaskInfo {
        &self.info
    }

    /// Steps allowed by the task's horizon.
    pub fn horizon_steps(&self) -> usize {
        (self.info.horizon_s / DT_S).round() as usize
    }

    /// Samples the scene for `seed` and starts an episode.
    pub fn reset(&mut self, seed: u64) -> Result<Observation, PluginError> {
        let objects = self.task.sample_scene(seed, self.sim.workcell())?;
        self.reset_with(objects)
    }

    /// Starts an episode with given object states.
    pub fn reset_with(&mut self, objects: Vec<ObjectState>) -> Result<Observation, PluginError> {
        let obs = self.sim.reset(objects)?;
        self.rollout.clear();
        self.rollout.push(self.sim.frame());
        self.steps = 0;
        Ok(obs)
    }

    /// One 10 ms step (frames are recorded at 50 Hz for scoring).
    pub fn step(&mut self, action: &Action) -> Result<Observation, PluginError> {
        self.advance(action)?;
        Ok(self.sim.observe())
    }

    /// As [`Env::step`] without building an observation.
    pub fn advance(&mut self, action: &Action) -> Result<(), PluginError> {
        self.sim.advance(action)?;
        self.steps += 1;
        if self.steps.is_multiple_of(self.record_every) {
            self.rollout.push(self.sim.frame());
        }
        Ok(())
    }

    /// The recorded rollout.
    pub fn rollout(&self) -> &[Frame] {
        &self.rollout
    }

    /// Scores the rollout so far (the final frame included).
    pub fn score(&mut self) -> Result<Vec<SegmentScore>, PluginError> {
        if self.rollout.last().map(|f| f.time) != Some(self.sim.state().time) {
            self.rollout.push(self.sim.frame());
        }
        let cell = *self.sim.workcell();
        self.task.score(&cell, &self.rollout)
    }
}

#[cfg(test)]
mod tests;
