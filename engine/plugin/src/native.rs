//! Trusted native segmentation backends (libloading), for detectors that need native libraries
//! a WebAssembly sandbox cannot host. Opt-in with `--native-segmenter PATH`: native code runs
//! unsandboxed in the engine's process.
//!
//! The C ABI, version 1 (all symbols required):
//!
//! ```c
//! uint32_t    l2d2_segmenter_abi_version(void);   /* returns 1 */
//! const char* l2d2_segmenter_name(void);          /* static, NUL-terminated */
//! /* Segments a row-major RGBA image. `prompts_json` is a JSON array of strings. On success
//!    returns 0 and sets *out to a JSON array of detections:
//!    {"prompt_index": 0, "label": "red cube", "score": 0.93, "centroid": [u, v],
//!     "bbox": [u0, v0, u1, v1], "mask_runs": [start, length, start, length, ...]}
//!    (runs of set pixels in row-major order). On failure returns non-zero and sets *out to an
//!    error message. Either way the engine frees *out with l2d2_segmenter_free. */
//! int32_t     l2d2_segmenter_segment(const uint8_t *rgba, uint32_t width, uint32_t height,
//!                                    const char *prompts_json, char **out);
//! void        l2d2_segmenter_free(char *s);
//! ```
//!
//! Wrapping a GPU runtime (ONNX Runtime with its CUDA or TensorRT provider, LibTorch, a
//! vendor SDK): build a `cdylib` that creates the runtime's session once, lazily, on the first
//! `l2d2_segmenter_segment` call (keep it in a `static OnceLock`, since the engine calls from
//! one thread at a time per loaded library but may load it early), copies the RGBA buffer into
//! the model's input layout, runs it, and turns the model's masks, boxes, scores and class ids
//! into the detection JSON above (one detection per instance; `prompt_index` from the label
//! each prompt maps to; any number per prompt: the engine calls two confident detections of
//! one prompt ambiguous). Return a message, not a crash, when the device or the model is
//! missing: the engine reports it with the library's path. `tests/native-segmenter/` is a
//! complete, CPU-only example of the ABI.

use std::ffi::{CStr, CString, c_char};
use std::path::Path;

use serde::Deserialize;

use super::error::PluginError;
use super::wasm::check_detection;
use super::{Detection, Mask, Segmenter};
use l2d2_core::camera::Pixel;

/// The ABI version this engine speaks.
pub const NATIVE_ABI_VERSION: u32 = 1;

type AbiVersionFn = unsafe extern "C" fn() -> u32;
type NameFn = unsafe extern "C" fn() -> *const c_char;
type SegmentFn = unsafe extern "C" fn(*const u8, u32, u32, *const c_char, *mut *mut c_char) -> i32;
type FreeFn = unsafe extern "C" fn(*mut c_char);

#[derive(Deserialize)]
struct NativeDetection {
    prompt_index: usize,
    label: String,
    score: f64,
    centroid: [f64; 2],
    bbox: [f64; 4],
    mask_runs: Vec<u64>,
}

/// A native segmentation library.
pub struct NativeSegmenter {
    // Keeps the library mapped while the function pointers below are in use.
    _lib: libloading::Library,
    name: String,
    origin: String,
    segment: SegmentFn,
    free: FreeFn,
}

impl std::fmt::Debug for NativeSegmenter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("NativeSegmenter").field("name", &self.name).field("origin", &self.origin).finish()
    }
}

impl NativeSegmenter {
    /// Loads a native segmenter library and checks its ABI version.
    pub fn load(path: &Path) -> Result<Self, PluginError> {
        let origin = path.display().to_string();
        let invalid = |m: String| PluginError::invalid(&origin, "load", m);
        // SAFETY: loading runs the library's initialisers; the user opted in to trusting this
        // file with --native-segmenter.
        let lib = unsafe { libloading::Library::new(path) }
            .map_err(|e| invalid(format!("cannot load native segmenter {origin}: {e}")))?;
        // SAFETY: the symbol types follow the documented ABI; a library exporting the names with
        // other signatures breaks the contract the user accepted.
        let (version, name_fn, segment, free) = unsafe {
            let sym = |name: &str| -> Result<*mut std::ffi::c_void, PluginError> {
                lib.get::<*mut std::ffi::c_void>(name.as_bytes()).map(|s| *s).map_err(|_| {
                    invalid(format!(
                        "{origin} is missing the symbol `{name}` of the l2d2 native segmenter ABI v{NATIVE_ABI_VERSION}"
                    ))
                })
            };
            (
                std::mem::transmute::<*mut std::ffi::c_void, AbiVersionFn>(sym("l2d2_segmenter_abi_version")?),
                std::mem::transmute::<*mut std::ffi::c_void, NameFn>(sym("l2d2_segmenter_name")?),
                std::mem::transmute::<*mut std::ffi::c_void, SegmentFn>(sym("l2d2_segmenter_segment")?),
                std::mem::transmute::<*mut std::ffi::c_void, FreeFn>(sym("l2d2_segmenter_free")?),
            )
        };
        // SAFETY: calling ABI functions of the loaded library.
        let v = unsafe { version() };
        if v != NATIVE_ABI_VERSION {
            return Err(PluginError::new(
                super::PluginErrorKind::Incompatible,
                origin.as_str(),
                "load",
                format!("{origin} implements native segmenter ABI v{v}; this engine speaks v{NATIVE_ABI_VERSION}"),
            ));
        }
        // SAFETY: the ABI returns a static NUL-terminated string.
        let name_ptr = unsafe { name_fn() };
        if name_ptr.is_null() {
            return Err(invalid(format!("{origin}: l2d2_segmenter_name returned null")));
        }
        // SAFETY: non-null, NUL-terminated per the ABI.
        let name = unsafe { CStr::from_ptr(name_ptr) }.to_string_lossy().into_owned();
        Ok(Self { _lib: lib, name, origin, segment, free })
    }
}

impl Segmenter for NativeSegmenter {
    fn name(&self) -> &str {
        &self.name
    }

    fn segment(&mut self, image: &image::RgbaImage, prompts: &[String]) -> Result<Vec<Detection>, PluginError> {
        let bad = |m: String| PluginError::bad_output(&self.name, "segment", m);
        let json = serde_json::to_string(prompts).map_err(|e| bad(e.to_string()))?;
        let prompts_c = CString::new(json).map_err(|e| bad(e.to_string()))?;
        let mut out: *mut c_char = std::ptr::null_mut();
        // SAFETY: the buffer holds width*height*4 bytes as the ABI requires; `out` is a valid
        // pointer to receive the library's string.
        let rc = unsafe {
            (self.segment)(image.as_raw().as_ptr(), image.width(), image.height(), prompts_c.as_ptr(), &mut out)
        };
        let text = if out.is_null() {
            String::new()
        } else {
            // SAFETY: the library returned a NUL-terminated string it owns; we copy it and hand
            // it back for freeing.
            let s = unsafe { CStr::from_ptr(out) }.to_string_lossy().into_owned();
            unsafe { (self.free)(out) };
            s
        };
        if rc != 0 {
            return Err(PluginError::bad_output(
                &self.name,
                "segment",
                format!("{} reported error {rc}: {text}", self.origin),
            ));
        }
        let raw: Vec<NativeDetection> =
            serde_json::from_str(&text).map_err(|e| bad(format!("malformed detections JSON: {e}")))?;
        let (w, h) = (image.width(), image.height());
        raw.into_iter()
            .map(|d| {
                let mut data = vec![0u8; (w * h) as usize];
                for run in d.mask_runs.chunks(2) {
                    let [start, len] = run else { return Err(bad("mask_runs must hold start/length pairs".into())) };
                    let (s, l) = (*start as usize, *len as usize);
                    if s.checked_add(l).is_none_or(|e| e > data.len()) {
                        return Err(bad(format!("mask run {s}+{l} is outside the image")));
                    }
                    data[s..s + l].fill(1);
                }
                let det = Detection {
                    prompt_index: d.prompt_index,
                    label: d.label,
                    score: d.score,
                    mask: Mask { width: w, height: h, data },
                    centroid: Pixel::new(d.centroid[0], d.centroid[1]),
                    bbox: (Pixel::new(d.bbox[0], d.bbox[1]), Pixel::new(d.bbox[2], d.bbox[3])),
                };
                check_detection(det, w, h, prompts.len()).map_err(bad)
            })
            .collect()
    }
}
