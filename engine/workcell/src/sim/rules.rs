//! The task's dynamics rules as one chain: run in order, each seeing what the previous ones
//! changed. The simulator and Algorithm 2's aggregation both step objects through it.

use l2d2_core::world::{ObjectSpec, ObjectState, RobotState, Workcell};
use l2d2_plugin::{DynamicsRule, PluginError};

/// A task's rules, in the task's order, with what each has seen.
pub struct RuleChain {
    rules: Vec<Box<dyn DynamicsRule>>,
    /// Rule k's copy of the object states is stale (another rule or the engine changed them).
    stale: Vec<bool>,
    buffer: Vec<ObjectState>,
}

impl RuleChain {
    /// The rules, in the order the task lists them.
    pub fn new(rules: Vec<Box<dyn DynamicsRule>>) -> Self {
        Self { stale: vec![true; rules.len()], rules, buffer: Vec::new() }
    }

    /// Starts every rule on a scene.
    pub fn start(
        &mut self,
        cell: &Workcell,
        specs: &[ObjectSpec],
        objects: &[ObjectState],
        robot: &RobotState,
    ) -> Result<(), PluginError> {
        for rule in &mut self.rules {
            rule.start(cell, specs, objects, robot)?;
        }
        self.stale.iter_mut().for_each(|s| *s = false);
        Ok(())
    }

    /// Runs every rule once for the robot's move over `dt`, applying their changes to
    /// `objects`; returns the objects claimed this step (bit i: object i).
    pub fn step(&mut self, robot: &RobotState, dt: f64, objects: &mut [ObjectState]) -> Result<u64, PluginError> {
        let mut claimed = 0u64;
        for r in 0..self.rules.len() {
            if self.stale[r] {
                self.rules[r].set_states(objects)?;
                self.stale[r] = false;
            }
            let outcome = self.rules[r].step(robot, dt)?;
            claimed |= outcome.claimed;
            if outcome.changed != 0 {
                self.rules[r].states(&mut self.buffer)?;
                for (i, o) in self.buffer.iter().enumerate() {
                    if i >= 64 || outcome.changed & (1u64 << i) != 0 {
                        objects[i] = *o;
                    }
                }
                for (k, s) in self.stale.iter_mut().enumerate() {
                    *s |= k != r;
                }
            }
        }
        Ok(claimed)
    }

    /// The engine changed objects outside the rules (gravity): every rule must re-read them.
    pub fn invalidate(&mut self) {
        self.stale.iter_mut().for_each(|s| *s = true);
    }
}
