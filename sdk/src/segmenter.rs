//! Segmenter plugins: find prompted objects in an image.

use crate::Result;
use crate::types::{Detection, Image};

pub use crate::segmenter_bindings::exports::l2d2::plugin::segmenter_api::SegmenterInfo;

/// A segmentation backend. One instance per loaded plugin (made with [`Default`]); it may
/// keep state (a loaded model) in `self`.
pub trait Segmenter: Default + 'static {
    /// Its name (equal to the manifest's) and what it does.
    fn info() -> SegmenterInfo;

    /// Detections for each prompt found in `image`: zero or more per prompt, each with the
    /// index of the prompt it answers, a score, a mask, a box and a centroid.
    ///
    /// Report each object once and each distinct object as a detection of its own: per prompt
    /// the engine takes the highest score, and two detections scoring 0.5 or more whose masks
    /// overlap less than half make the prompt ambiguous (`l2d2 segment` says so, `l2d2 synth`
    /// refuses it; a rollout takes the best). `l2d2 segment-eval --segmenter NAME` measures a
    /// backend against the renderer's ground-truth masks.
    fn segment(&mut self, image: &Image, prompts: &[String]) -> Result<Vec<Detection>>;
}

/// Exports a type implementing [`Segmenter`](crate::Segmenter) as the plugin's segmenter.
#[macro_export]
macro_rules! export_segmenter {
    ($t:ty) => {
        const _: () = {
            use $crate::segmenter_bindings::exports::l2d2::plugin::segmenter_api as api;
            use $crate::types as t;

            ::std::thread_local! {
                static INSTANCE: ::core::cell::RefCell<::core::option::Option<$t>> =
                    const { ::core::cell::RefCell::new(::core::option::Option::None) };
            }

            struct Export;

            impl api::Guest for Export {
                fn info() -> api::SegmenterInfo {
                    <$t as $crate::Segmenter>::info()
                }
                fn segment(
                    image: t::Image,
                    prompts: ::std::vec::Vec<::std::string::String>,
                ) -> ::core::result::Result<::std::vec::Vec<t::Detection>, ::std::string::String> {
                    $crate::__private::with_instance(&INSTANCE, |s| $crate::Segmenter::segment(s, &image, &prompts))
                        .map_err(::std::string::String::from)
                }
            }

    $crate::segmenter_bindings::export!(Export with_types_in $crate::segmenter_bindings);
        };
    };
}
