//! Writing result files safely: every file is written to a temporary sibling and renamed into
//! place, so an interrupted run never leaves a half-written file where a good one was.

use std::io::Write;
use std::path::Path;

/// Writes `bytes` to `path` atomically (temporary file in the same folder, then rename),
/// creating the parent folder if needed.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let parent = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    std::fs::create_dir_all(parent)?;
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "out".into());
    // Unique per writer: two threads of one process may write the same file at once (e.g. the
    // component cache), and each must rename its own complete file into place.
    static WRITES: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let n = WRITES.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let tmp = parent.join(format!(".{name}.tmp-{}-{n}", std::process::id()));
    let written = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    // A failed write (a full disk) must not leave its temporary file behind.
    written.inspect_err(|_| {
        let _ = std::fs::remove_file(&tmp);
    })
}

/// The largest report file `read_capped` reads for merging (a partial report of a large sweep
/// is tens of megabytes).
pub const MAX_REPORT_BYTES: u64 = 512 << 20;

/// Reads a UTF-8 file of at most `max` bytes, refusing a larger one (or an endless one such
/// as /dev/zero) with a message instead of reading until memory runs out.
pub fn read_capped(path: &Path, max: u64) -> Result<String, String> {
    use std::io::Read;
    let f = std::fs::File::open(path).map_err(|e| e.to_string())?;
    let mut bytes = Vec::new();
    f.take(max + 1).read_to_end(&mut bytes).map_err(|e| e.to_string())?;
    if bytes.len() as u64 > max {
        return Err(format!("larger than {} MiB; is this the right file?", max >> 20));
    }
    String::from_utf8(bytes).map_err(|_| "not UTF-8 text".to_string())
}

/// Encodes an RGB buffer as PNG and writes it atomically.
pub fn write_png_rgb(path: &Path, width: u32, height: u32, rgb: &[u8]) -> std::io::Result<()> {
    let mut out = Vec::new();
    {
        use image::ImageEncoder;
        let enc = image::codecs::png::PngEncoder::new_with_quality(
            &mut out,
            image::codecs::png::CompressionType::Fast,
            image::codecs::png::FilterType::Adaptive,
        );
        enc.write_image(rgb, width, height, image::ExtendedColorType::Rgb8).map_err(std::io::Error::other)?;
    }
    write_atomic(path, &out)
}
