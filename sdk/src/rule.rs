//! Object-dynamics rules: how objects move when the robot moves.
//!
//! What the engine does every 10 ms step, in this order:
//!
//! 1. The gripper opens or closes at finite speed (closed fingers stop on a held object).
//! 2. The arm moves; the fingertips, and anything held, stop on the table and on the
//!    supporting surfaces under held objects.
//! 3. Held objects follow the TCP: `pose = tcp * grasp`.
//! 4. The task's rules run in the order its [`TaskInfo::dynamics`](crate::TaskInfo) lists
//!    them; each sees what the previous ones changed.
//! 5. Gravity and support: every movable object that is neither held nor claimed (see
//!    [`Claims`]) falls until it rests on the highest surface under its footprint.
//!
//! Which shapes support what, in step 5:
//!
//! | shape | supports |
//! |---|---|
//! | table | everything over it (off the table: the floor, 0.75 m lower) |
//! | box, cylinder | objects on its top face |
//! | bowl, bin | objects whose centre is over its floor on the floor, others on the rim |
//! | sphere, spoon | nothing |
//!
//! Footprints must overlap by at least 5 mm; a surface counts only when it is at most 3 cm
//! above the object's lowest point. Objects keep their orientation: nothing tips or slides.

use crate::Result;
use crate::types::{ObjectSpec, ObjectState, RobotState, Workcell};

pub use crate::dynamics_bindings::exports::l2d2::plugin::dynamics_api::{RuleInfo, StepOutcome};

/// The objects a rule controls for one step: gravity and support leave them where the rule
/// put them (a conveyor carrying a box, a magnet holding a plate).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Claims(u64);

impl Claims {
    /// No object.
    pub const NONE: Claims = Claims(0);

    /// Claims object `index` (in task order); a task has at most 64 objects.
    pub fn claim(&mut self, index: usize) {
        if index < 64 {
            self.0 |= 1 << index;
        }
    }

    /// These claims and object `index`.
    pub fn with(mut self, index: usize) -> Self {
        self.claim(index);
        self
    }

    /// Whether object `index` is claimed.
    pub fn contains(&self, index: usize) -> bool {
        index < 64 && self.0 & (1 << index) != 0
    }

    /// The bit mask the interface carries.
    pub fn bits(&self) -> u64 {
        self.0
    }
}

/// A dynamics rule applied to one scene. The engine starts one instance per scene with
/// [`DynamicsRule::start`] and calls [`DynamicsRule::step`] every 10 ms.
///
/// The SDK keeps the scene's object states for you: `step` gets them as a mutable slice,
/// already updated for whatever the engine and the other rules did, with held objects
/// already moved with the gripper. Change what your rule changes; the SDK tells the engine
/// which objects changed.
pub trait DynamicsRule: Sized + 'static {
    /// The rule's name (equal to the manifest's) and what it does.
    fn info() -> RuleInfo;

    /// Starts the rule on a scene; an error says why the rule cannot handle it.
    fn start(cell: &Workcell, specs: &[ObjectSpec], objects: &[ObjectState], robot: &RobotState) -> Result<Self>;

    /// The robot moved to `robot` over `dt` seconds: update `objects` and return the ones
    /// your rule controls this step.
    fn step(&mut self, robot: &RobotState, dt: f64, objects: &mut [ObjectState]) -> Result<Claims>;
}

#[doc(hidden)]
pub mod glue {
    use super::*;

    /// One scene's rule and its copy of the object states.
    pub struct Scene<R> {
        pub rule: R,
        pub states: Vec<ObjectState>,
        pub before: Vec<ObjectState>,
    }

    impl<R: DynamicsRule> Scene<R> {
        pub fn step(&mut self, robot: &RobotState, dt: f64) -> Result<StepOutcome> {
            for s in self.states.iter_mut().filter(|s| s.held) {
                s.pose = robot.tcp * s.grasp;
            }
            self.before.clone_from(&self.states);
            let claims = self.rule.step(robot, dt, &mut self.states)?;
            let mut changed = 0u64;
            for (i, (a, b)) in self.states.iter().zip(&self.before).enumerate() {
                if a != b {
                    changed |= if i < 64 { 1 << i } else { u64::MAX };
                }
            }
            Ok(StepOutcome { changed, claimed: claims.bits() })
        }
    }
}

/// Exports a type implementing [`DynamicsRule`](crate::DynamicsRule) as the plugin's rule.
#[macro_export]
macro_rules! export_dynamics {
    ($t:ty) => {
        const _: () = {
            use $crate::dynamics_bindings::exports::l2d2::plugin::dynamics_api as api;
            use $crate::types as t;

            struct Export;
            struct SceneExport(::core::cell::RefCell<$crate::rule::glue::Scene<$t>>);

            impl api::Guest for Export {
                type Rule = SceneExport;
                fn info() -> api::RuleInfo {
                    <$t as $crate::DynamicsRule>::info()
                }
            }

            impl api::GuestRule for SceneExport {
                fn create(
                    cell: t::Workcell,
                    specs: ::std::vec::Vec<t::ObjectSpec>,
                    states: ::std::vec::Vec<t::ObjectState>,
                    robot: t::RobotState,
                ) -> ::core::result::Result<api::Rule, ::std::string::String> {
                    let rule = <$t as $crate::DynamicsRule>::start(&cell, &specs, &states, &robot)?;
                    let scene = $crate::rule::glue::Scene { rule, before: states.clone(), states };
                    ::core::result::Result::Ok(api::Rule::new(SceneExport(::core::cell::RefCell::new(scene))))
                }
                fn set_states(&self, states: ::std::vec::Vec<t::ObjectState>) {
                    self.0.borrow_mut().states = states;
                }
                fn step(
                    &self,
                    robot: t::RobotState,
                    dt: f64,
                ) -> ::core::result::Result<api::StepOutcome, ::std::string::String> {
                    self.0.borrow_mut().step(&robot, dt).map_err(::std::string::String::from)
                }
                fn states(&self) -> ::std::vec::Vec<t::ObjectState> {
                    self.0.borrow().states.clone()
                }
            }

    $crate::dynamics_bindings::export!(Export with_types_in $crate::dynamics_bindings);
        };
    };
}
