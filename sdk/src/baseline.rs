//! Baseline-method plugins: what a sketch method asks of the teacher and how it turns that
//! into 3D demonstrations.

use crate::Result;
use crate::types::{FitReport, RobotState};

pub use crate::baseline_bindings::exports::l2d2::plugin::baseline_api::{
    BaselineInfo, Example, KeypointHeight, TeacherInput, TeacherInputs,
};

/// A baseline method. The engine makes one instance per training run with
/// [`Baseline::new`], fits it on task demonstrations, then asks it to reconstruct a
/// trajectory for each teacher input.
pub trait Baseline: Sized + 'static {
    /// Its name (equal to the manifest's), the inputs it asks of the teacher, how many
    /// demonstrations it trains on.
    fn info() -> BaselineInfo;

    /// A new, unfitted instance; every random choice should come from `seed`.
    fn new(seed: u64) -> Result<Self>;

    /// Fits the method to teacher inputs paired with demonstrated trajectories.
    fn fit(&mut self, examples: &[Example]) -> Result<FitReport>;

    /// The trajectory (robot states 10 ms apart or resampled, at least one) the method
    /// reconstructs from one teacher input.
    fn reconstruct(&mut self, inputs: &TeacherInputs) -> Result<Vec<RobotState>>;
}

/// Exports a type implementing [`Baseline`](crate::Baseline) as the plugin's method.
#[macro_export]
macro_rules! export_baseline {
    ($t:ty) => {
        const _: () = {
            use $crate::baseline_bindings::exports::l2d2::plugin::baseline_api as api;
            use $crate::types as t;

            struct Export;
            struct MethodExport(::core::cell::RefCell<$t>);

            impl api::Guest for Export {
                type Method = MethodExport;
                fn info() -> api::BaselineInfo {
                    <$t as $crate::Baseline>::info()
                }
            }

            impl api::GuestMethod for MethodExport {
                fn create(seed: u64) -> ::core::result::Result<api::Method, ::std::string::String> {
                    let m = <$t as $crate::Baseline>::new(seed)?;
                    ::core::result::Result::Ok(api::Method::new(MethodExport(::core::cell::RefCell::new(m))))
                }
                fn fit(
                    &self,
                    examples: ::std::vec::Vec<api::Example>,
                ) -> ::core::result::Result<t::FitReport, ::std::string::String> {
                    $crate::Baseline::fit(&mut *self.0.borrow_mut(), &examples).map_err(::std::string::String::from)
                }
                fn reconstruct(
                    &self,
                    inputs: api::TeacherInputs,
                ) -> ::core::result::Result<::std::vec::Vec<t::RobotState>, ::std::string::String> {
                    $crate::Baseline::reconstruct(&mut *self.0.borrow_mut(), &inputs)
                        .map_err(::std::string::String::from)
                }
            }

    $crate::baseline_bindings::export!(Export with_types_in $crate::baseline_bindings);
        };
    };
}
