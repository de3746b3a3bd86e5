//! Task plugins: the objects of a scene, how scenes are sampled, what a skilled teacher would
//! do, and how a rollout is scored.

use crate::Result;
use crate::types::{Frame, Keyframe, ObjectState, RobotState, SegmentScore, Workcell};

pub use crate::task_bindings::exports::l2d2::plugin::task_api::{SegmentInfo, TaskInfo};

/// A task. The engine makes one instance per loaded plugin (with [`Default`]) and calls it
/// from one thread, so it may keep state in `self` (a parsed configuration, a cache).
///
/// Every call returns a [`Result`]: an error stops the engine's command with the plugin's
/// name, the call and your message, instead of a panic's backtrace.
pub trait Task: Default + 'static {
    /// What the task is: its name (equal to the manifest's), objects, rules, horizon,
    /// success segments. Read once when the plugin loads.
    fn info(&self) -> Result<TaskInfo>;

    /// The initial state of every object of [`Task::info`] (in that order) for `seed`; the
    /// same seed must give the same scene.
    fn sample_scene(&mut self, seed: u64, cell: &Workcell) -> Result<Vec<ObjectState>>;

    /// The keyframes a skilled teacher intends for this scene, starting from `robot`. The
    /// engine's simulated teachers follow them; `l2d2 plugins check` runs them and warns when
    /// they do not reach full success.
    fn expert_plan(&mut self, cell: &Workcell, robot: &RobotState, objects: &[ObjectState]) -> Result<Vec<Keyframe>>;

    /// Scores a rollout (frames every 50 ms) into the segments of [`Task::info`], in order.
    fn score(&mut self, cell: &Workcell, rollout: &[Frame]) -> Result<Vec<SegmentScore>>;
}

/// Exports a type implementing [`Task`](crate::Task) as the plugin's task.
///
/// ```ignore
/// #[derive(Default)]
/// struct Reach;
/// impl Task for Reach { /* ... */ }
/// l2d2_sdk::export_task!(Reach);
/// ```
#[macro_export]
macro_rules! export_task {
    ($t:ty) => {
        const _: () = {
            use $crate::task_bindings::exports::l2d2::plugin::task_api as api;
            use $crate::types as t;

            ::std::thread_local! {
                static INSTANCE: ::core::cell::RefCell<::core::option::Option<$t>> =
                    const { ::core::cell::RefCell::new(::core::option::Option::None) };
            }

            fn with<R>(
                f: impl FnOnce(&mut $t) -> $crate::Result<R>,
            ) -> ::core::result::Result<R, ::std::string::String> {
                $crate::__private::with_instance(&INSTANCE, f).map_err(::std::string::String::from)
            }

            struct Export;

            impl api::Guest for Export {
                fn info() -> ::core::result::Result<api::TaskInfo, ::std::string::String> {
                    with(|task| $crate::Task::info(task))
                }
                fn sample_scene(
                    seed: u64,
                    cell: t::Workcell,
                ) -> ::core::result::Result<::std::vec::Vec<t::ObjectState>, ::std::string::String> {
                    with(|task| $crate::Task::sample_scene(task, seed, &cell))
                }
                fn expert_plan(
                    cell: t::Workcell,
                    robot: t::RobotState,
                    objects: ::std::vec::Vec<t::ObjectState>,
                ) -> ::core::result::Result<::std::vec::Vec<t::Keyframe>, ::std::string::String> {
                    with(|task| $crate::Task::expert_plan(task, &cell, &robot, &objects))
                }
                fn score(
                    cell: t::Workcell,
                    rollout: ::std::vec::Vec<t::Frame>,
                ) -> ::core::result::Result<::std::vec::Vec<t::SegmentScore>, ::std::string::String> {
                    with(|task| $crate::Task::score(task, &cell, &rollout))
                }
            }

    $crate::task_bindings::export!(Export with_types_in $crate::task_bindings);
        };
    };
}
