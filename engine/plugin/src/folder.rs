//! Folder plugins the engine writes itself: one of its built-in components, a manifest that
//! asks for `read:model`, and a model in `model/` (`l2d2 segment-train`, `l2d2 segment-onnx`).

use std::path::Path;

use l2d2_core::files::OutputFolder;

/// Whether `name` can name a plugin: 1 to 64 ASCII letters, digits, `-` or `_`.
pub fn valid_name(name: &str) -> bool {
    !name.is_empty() && name.len() <= 64 && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
}

/// Starts a folder plugin at `dir`: a staged folder holding `plugin.toml` (a segmenter named
/// `name`, asking for `read:model`) and `component` as `NAME.wasm`. The caller writes the model
/// into `model/` of [`OutputFolder::path`] and commits; dropped uncommitted, nothing is left.
pub fn stage_model_segmenter(
    dir: &Path,
    name: &str,
    description: &str,
    component: &[u8],
) -> std::io::Result<OutputFolder> {
    let out = OutputFolder::begin(dir)?;
    let manifest = format!(
        "name = {name:?}\nkind = \"segmenter\"\nversion = \"0.1.0\"\ninterface = {iface:?}\ndescription = {description:?}\ncapabilities = [\"read:model\"]\n",
        iface = crate::manifest::INTERFACE_VERSION,
    );
    std::fs::write(out.path().join("plugin.toml"), manifest)?;
    std::fs::write(out.path().join(format!("{name}.wasm")), component)?;
    std::fs::create_dir(out.path().join("model"))?;
    Ok(out)
}
