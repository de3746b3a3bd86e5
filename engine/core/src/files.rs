//! Reading inputs and writing results safely.
//!
//! What an output path means, decided once here for every command:
//! - a regular file (or a path that does not exist yet): written to a temporary sibling and
//!   renamed into place, so an interrupted run never leaves a half-written file where a good
//!   one was;
//! - a symbolic link: its target is written that way (the user's link stays a link);
//! - `-`: standard output;
//! - a device, pipe or socket (`/dev/null`, `/dev/stdout`, a FIFO): written straight to it, and
//!   a failed write (`/dev/full`) is an error;
//! - a folder: refused ("is a folder, not a file").
//!
//! A set of files that belong together (a report folder) is written into a staging folder and
//! swapped in as a whole ([`OutputFolder`]). Temporaries left by killed runs are swept the next
//! time this program writes into that folder.

use std::io::Write;
use std::path::{Path, PathBuf};

/// Where an output path leads, once links are followed.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum OutputTarget {
    /// Standard output (`-`).
    Stdout,
    /// A device, pipe or socket: written straight to, never replaced.
    Stream(PathBuf),
    /// A regular file, existing or not: replaced atomically.
    File(PathBuf),
}

/// True for the path `-`, which means standard output.
pub fn is_stdout(path: &Path) -> bool {
    path.as_os_str() == "-"
}

fn invalid(message: String) -> std::io::Error {
    std::io::Error::new(std::io::ErrorKind::InvalidInput, message)
}

/// The system's error with the path it concerns ("cannot create /x/out: Read-only file
/// system"), its kind kept; the system's own message names no path.
fn at(action: &str, path: &Path, e: std::io::Error) -> std::io::Error {
    std::io::Error::new(e.kind(), format!("cannot {action} {}: {e}", path.display()))
}

/// Resolves what writing to `path` means (see the module docs).
pub fn output_target(path: &Path) -> std::io::Result<OutputTarget> {
    if is_stdout(path) {
        return Ok(OutputTarget::Stdout);
    }
    // Following links, a device or pipe is written where it is: /dev/stdout leads through
    // /proc/self/fd/1 to a target such as "pipe:[1234]" that is no path at all.
    if let Ok(meta) = std::fs::metadata(path)
        && !meta.is_file()
        && !meta.is_dir()
    {
        return Ok(OutputTarget::Stream(path.to_path_buf()));
    }
    let mut current = path.to_path_buf();
    // A chain of links longer than the kernel's own limit is a loop.
    for _ in 0..40 {
        let meta = match std::fs::symlink_metadata(&current) {
            Ok(m) => m,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(OutputTarget::File(current)),
            Err(e) => return Err(file_in_the_way(&current).unwrap_or(e)),
        };
        let kind = meta.file_type();
        if kind.is_symlink() {
            let link = std::fs::read_link(&current)?;
            current = if link.is_absolute() { link } else { parent_of(&current).join(link) };
            continue;
        }
        if kind.is_dir() {
            return Err(invalid(format!("{} is a folder, not a file", current.display())));
        }
        if kind.is_file() {
            return Ok(OutputTarget::File(current));
        }
        return Ok(OutputTarget::Stream(current));
    }
    Err(invalid(format!("{}: too many levels of symbolic links", path.display())))
}

fn parent_of(path: &Path) -> &Path {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    }
}

/// `path` made absolute with its existing part resolved (links followed) and the rest, which
/// does not exist yet, appended as written: where a path leads, for comparing two of them.
pub fn resolved(path: &Path) -> PathBuf {
    let absolute =
        if path.is_absolute() { path.to_path_buf() } else { std::env::current_dir().unwrap_or_default().join(path) };
    let mut rest = Vec::new();
    let mut existing = absolute.as_path();
    loop {
        if let Ok(real) = std::fs::canonicalize(existing) {
            let mut out = real;
            for part in rest.iter().rev() {
                match part {
                    std::path::Component::ParentDir => {
                        out.pop();
                    }
                    std::path::Component::CurDir => {}
                    other => out.push(other.as_os_str()),
                }
            }
            return out;
        }
        match (existing.parent(), existing.components().next_back()) {
            (Some(parent), Some(last)) => {
                rest.push(last);
                existing = parent;
            }
            _ => return absolute,
        }
    }
}

/// Whether folder `a` is folder `b` or lies inside it, or the other way round (links
/// followed): an output written there would replace or mix with the input.
pub fn nested(a: &Path, b: &Path) -> bool {
    let (a, b) = (resolved(a), resolved(b));
    a.starts_with(&b) || b.starts_with(&a)
}

/// Creates `dir` and its parents, saying which part of the path is in the way when one is a
/// file (instead of the system's bare "File exists").
pub fn create_folder(dir: &Path) -> std::io::Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| file_in_the_way(dir).unwrap_or(e))
}

/// "F is a file, not a folder" when a file (or a device) F stands where `path` needs a folder.
fn file_in_the_way(path: &Path) -> Option<std::io::Error> {
    let file = path.ancestors().find(|a| !a.as_os_str().is_empty() && a.exists() && !a.is_dir())?;
    let what = if file.is_file() { "a file" } else { "a device or pipe" };
    Some(invalid(format!("{} is {what}, not a folder", file.display())))
}

/// Writes `bytes` to `path` as the module docs describe: atomically for a file (temporary
/// sibling, then rename, creating the parent folder if needed), straight to a device, pipe or
/// standard output.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    match output_target(path)? {
        OutputTarget::Stdout => {
            let mut out = std::io::stdout().lock();
            out.write_all(bytes)?;
            out.flush()
        }
        OutputTarget::Stream(device) => {
            let mut f = std::fs::OpenOptions::new().write(true).open(&device)?;
            f.write_all(bytes)?;
            f.flush()
        }
        OutputTarget::File(file) => replace_file(&file, bytes),
    }
}

/// Writes a file of a folder this tool keeps (a teaching folder's drawing, image or session)
/// atomically and never through a link: a link planted where the file goes is replaced by the
/// file, so nothing outside the folder is written. (A path the user names on the command line
/// goes through [`write_atomic`], where a link stays a link.)
pub fn write_owned(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    replace_file(path, bytes)
}

/// The marker in the names of this program's temporary files: `.NAME.tmp-PID-N`.
const TMP_MARKER: &str = ".tmp-";
/// The marker in the names of staging folders: `.NAME.staging-PID-N`.
const STAGING_MARKER: &str = ".staging-";

/// A name unique to this writer: two threads of one process may write the same file at once
/// (e.g. the component cache), and each must rename its own complete file into place.
fn unique_suffix() -> String {
    static WRITES: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let n = WRITES.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    format!("{}-{n}", std::process::id())
}

fn replace_file(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let parent = parent_of(path);
    create_folder(parent)?;
    sweep_once(parent);
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "out".into());
    let tmp = parent.join(format!(".{name}{TMP_MARKER}{}", unique_suffix()));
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

/// The process id in a temporary's name after `marker`, if the name is one of ours.
fn owner_pid(name: &str, marker: &str) -> Option<i32> {
    if !name.starts_with('.') {
        return None;
    }
    let rest = &name[name.rfind(marker)? + marker.len()..];
    let (pid, n) = rest.split_once('-')?;
    n.parse::<u64>().ok()?;
    pid.parse().ok()
}

/// Whether a process with this id is running (a temporary of a live writer must stay).
fn alive(pid: i32) -> bool {
    if pid == std::process::id() as i32 {
        return true;
    }
    #[cfg(unix)]
    {
        // SAFETY: signal 0 only checks that the process exists; nothing is sent.
        let r = unsafe { libc::kill(pid, 0) };
        r == 0 || std::io::Error::last_os_error().raw_os_error() == Some(libc::EPERM)
    }
    #[cfg(not(unix))]
    {
        true
    }
}

/// Removes the temporary files and staging folders that killed runs of this program left in
/// `dir` (those of running processes stay). Returns how many entries were removed. A staging
/// folder that holds files this program did not write is left alone, with a warning.
pub fn sweep_stale_temporaries(dir: &Path) -> usize {
    let Ok(entries) = std::fs::read_dir(dir) else { return 0 };
    let mut removed = 0;
    for entry in entries.flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        let path = entry.path();
        if let Some(pid) = owner_pid(&name, TMP_MARKER) {
            if !alive(pid) && std::fs::remove_file(&path).is_ok() {
                removed += 1;
            }
        } else if let Some(pid) = owner_pid(&name, STAGING_MARKER) {
            if alive(pid) {
                continue;
            }
            let foreign = std::fs::read_dir(&path)
                .map(|d| d.flatten().any(|e| !is_report_entry(&e.file_name().to_string_lossy())))
                .unwrap_or(false);
            if foreign {
                crate::log::write(
                    crate::log::Level::Warn,
                    "files",
                    &format!(
                        "{} is left over from an interrupted run and holds files of yours; \
                     move them out and delete it",
                        path.display()
                    ),
                );
            } else if std::fs::remove_dir_all(&path).is_ok() {
                removed += 1;
            }
        }
    }
    removed
}

/// Sweeps each folder at most once per process (the first write into it).
fn sweep_once(dir: &Path) {
    static SWEPT: std::sync::Mutex<Vec<PathBuf>> = std::sync::Mutex::new(Vec::new());
    let Ok(mut swept) = SWEPT.lock() else { return };
    if swept.iter().any(|d| d == dir) {
        return;
    }
    swept.push(dir.to_path_buf());
    drop(swept);
    sweep_stale_temporaries(dir);
}

/// The entries a report folder's run writes; every other entry of the folder is the user's
/// and survives a new run.
pub const REPORT_ENTRIES: &[&str] =
    &["report.json", "report.md", "success.png", "teaching_time.png", "partial.json", "checkpoints", "baselines"];

fn is_report_entry(name: &str) -> bool {
    REPORT_ENTRIES.contains(&name) || owner_pid(name, TMP_MARKER).is_some()
}

/// A folder of files that belong together (a report, its charts and checkpoints), written
/// into a fresh staging sibling and swapped in as a whole by [`OutputFolder::commit`], so a
/// killed run leaves either the old set or the new one, never a mix. Dropped without a commit
/// (a failed run), the staging folder is removed and the target is untouched; a target that
/// did not exist is not created.
#[derive(Debug)]
pub struct OutputFolder {
    target: PathBuf,
    staging: PathBuf,
    committed: bool,
    /// Whether an entry of the target is this tool's (replaced) rather than the user's (kept).
    ours: fn(&str) -> bool,
}

impl OutputFolder {
    /// Starts a new set for `target`: refuses a target that is a file, sweeps temporaries of
    /// killed runs beside and inside it, and creates the staging folder.
    pub fn begin(target: &Path) -> std::io::Result<Self> {
        Self::begin_owning(target, is_report_entry)
    }

    /// [`OutputFolder::begin`] for a set whose own entries `ours` names (a report's are
    /// [`REPORT_ENTRIES`]; `synth` writes NNN.png, NNN.json and NNN.masks.png): every other entry
    /// of the target is the user's and survives.
    pub fn begin_owning(target: &Path, ours: fn(&str) -> bool) -> std::io::Result<Self> {
        // A link stays a link: the set is swapped in where it leads, not over the link.
        let resolved;
        let target = if std::fs::symlink_metadata(target).is_ok_and(|m| m.file_type().is_symlink()) {
            resolved = std::fs::canonicalize(target).map_err(|e| {
                invalid(format!("{} is a symbolic link that leads to no folder ({e})", target.display()))
            })?;
            resolved.as_path()
        } else {
            target
        };
        if let Ok(meta) = std::fs::metadata(target)
            && !meta.is_dir()
        {
            return Err(invalid(format!("{} is a file, not a folder", target.display())));
        }
        let parent = parent_of(target);
        // create_folder names a file in the way itself (InvalidInput); other failures get the path.
        create_folder(parent)
            .map_err(|e| if e.kind() == std::io::ErrorKind::InvalidInput { e } else { at("create", parent, e) })?;
        sweep_stale_temporaries(parent);
        sweep_stale_temporaries(target);
        let name = target.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "out".into());
        let staging = parent.join(format!(".{name}{STAGING_MARKER}{}", unique_suffix()));
        // The staging folder sits beside the target, so this is where an unwritable target
        // shows; the message names the target, the folder the user gave.
        std::fs::create_dir(&staging).map_err(|e| at("write", target, e))?;
        Ok(Self { target: target.to_path_buf(), staging, committed: false, ours })
    }

    /// The folder to write the new set into.
    pub fn path(&self) -> &Path {
        &self.staging
    }

    /// The folder the set ends in.
    pub fn target(&self) -> &Path {
        &self.target
    }

    /// Swaps the staged set in. The user's own files in the target (anything not in
    /// [`REPORT_ENTRIES`]) move into the new folder; the old run's files are deleted.
    pub fn commit(mut self) -> std::io::Result<()> {
        if std::fs::symlink_metadata(&self.target).is_err() {
            std::fs::rename(&self.staging, &self.target).map_err(|e| at("write", &self.target, e))?;
            self.committed = true;
            return Ok(());
        }
        exchange(&self.staging, &self.target).map_err(|e| at("replace", &self.target, e))?;
        self.committed = true;
        // `staging` now holds the old set: keep the user's files, drop the rest.
        let old = self.staging.clone();
        if let Ok(entries) = std::fs::read_dir(&old) {
            for entry in entries.flatten() {
                let name = entry.file_name();
                let name_text = name.to_string_lossy();
                if !(self.ours)(&name_text) && owner_pid(&name_text, TMP_MARKER).is_none() {
                    keep_user_files(&entry.path(), &self.target.join(&name))?;
                }
            }
        }
        std::fs::remove_dir_all(&old)
    }
}

/// Moves `old` (an entry of the replaced set) to `new` unless the new set wrote that name; a
/// folder both sets have is merged the same way inside, so a user's file in a sub-folder the
/// tool writes (a plugin's `model/`) survives.
fn keep_user_files(old: &Path, new: &Path) -> std::io::Result<()> {
    let Ok(new_meta) = std::fs::symlink_metadata(new) else {
        return std::fs::rename(old, new);
    };
    let old_is_dir = std::fs::symlink_metadata(old).is_ok_and(|m| m.is_dir());
    if old_is_dir && new_meta.is_dir() {
        for entry in std::fs::read_dir(old)?.flatten() {
            keep_user_files(&entry.path(), &new.join(entry.file_name()))?;
        }
    }
    Ok(())
}

impl Drop for OutputFolder {
    fn drop(&mut self) {
        if !self.committed {
            let _ = std::fs::remove_dir_all(&self.staging);
        }
    }
}

/// Swaps two folders: atomically where the system can (Linux `RENAME_EXCHANGE`), else by two
/// renames.
fn exchange(a: &Path, b: &Path) -> std::io::Result<()> {
    #[cfg(target_os = "linux")]
    {
        use std::os::unix::ffi::OsStrExt;
        let ca = std::ffi::CString::new(a.as_os_str().as_bytes()).map_err(|e| invalid(e.to_string()))?;
        let cb = std::ffi::CString::new(b.as_os_str().as_bytes()).map_err(|e| invalid(e.to_string()))?;
        // SAFETY: both paths are valid NUL-terminated strings for the duration of the call.
        let r =
            unsafe { libc::renameat2(libc::AT_FDCWD, ca.as_ptr(), libc::AT_FDCWD, cb.as_ptr(), libc::RENAME_EXCHANGE) };
        if r == 0 {
            return Ok(());
        }
        let err = std::io::Error::last_os_error();
        // Filesystems without RENAME_EXCHANGE answer EINVAL (or ENOSYS on old kernels).
        if !matches!(err.raw_os_error(), Some(libc::EINVAL) | Some(libc::ENOSYS)) {
            return Err(err);
        }
    }
    let aside = a
        .with_file_name(format!("{}.old", a.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default()));
    std::fs::rename(b, &aside)?;
    std::fs::rename(a, b)?;
    std::fs::rename(&aside, a)
}

/// The largest report file `read_capped` reads for merging (a partial report of a large sweep
/// is tens of megabytes).
pub const MAX_REPORT_BYTES: u64 = 512 << 20;

/// The largest input file (scene, URDF, drawing, CSV, manifest) a command reads.
pub const MAX_INPUT_BYTES: u64 = 64 << 20;

/// Reads a UTF-8 file of at most `max` bytes, refusing a larger one (or an endless one such
/// as /dev/zero) with a message instead of reading until memory runs out, and a folder as a
/// folder. A leading UTF-8 byte-order mark is dropped.
pub fn read_capped(path: &Path, max: u64) -> std::io::Result<String> {
    let data = |m: String| std::io::Error::new(std::io::ErrorKind::InvalidData, m);
    let bytes = read_bytes_capped(path, max)?;
    let text = String::from_utf8(bytes)
        .map_err(|e| data(format!("not UTF-8 text (invalid byte at offset {})", e.utf8_error().valid_up_to())))?;
    Ok(match text.strip_prefix('\u{feff}') {
        Some(rest) => rest.to_string(),
        None => text,
    })
}

/// Opens `path` for reading when it is a regular file (after links). A folder, device, pipe or
/// socket is refused by what it is: /dev/zero never ends, and a FIFO blocks the open itself
/// until something writes to it.
pub fn open_regular(path: &Path) -> std::io::Result<std::fs::File> {
    let meta = std::fs::metadata(path)?;
    if meta.is_dir() {
        return Err(invalid("is a folder, not a file".into()));
    }
    if !meta.is_file() {
        return Err(invalid("is not a regular file (a device, pipe or socket); expected a file".into()));
    }
    std::fs::File::open(path)
}

/// The bytes of a regular file of at most `max` bytes (see [`open_regular`]); a larger one is
/// refused with its cap instead of being read until memory runs out.
pub fn read_bytes_capped(path: &Path, max: u64) -> std::io::Result<Vec<u8>> {
    use std::io::Read;
    let f = open_regular(path)?;
    let mut bytes = Vec::new();
    f.take(max.saturating_add(1)).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > max {
        let cap = if max >= 1 << 20 { format!("{} MiB", max >> 20) } else { format!("{max} bytes") };
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("larger than {cap}; is this the right file?"),
        ));
    }
    Ok(bytes)
}

/// [`read_capped`] with [`MAX_INPUT_BYTES`], for the inputs of every command.
pub fn read_input(path: &Path) -> std::io::Result<String> {
    read_capped(path, MAX_INPUT_BYTES)
}

/// A TOML error without the echoed source line (a one-line 200 KB file would be printed
/// whole): the parser's message with the line and column.
pub fn toml_error(text: &str, e: &toml::de::Error) -> String {
    let message = e.message().trim().to_string();
    let Some(span) = e.span() else { return message };
    let start = span.start.min(text.len());
    let before = &text[..start];
    let line_no = before.matches('\n').count() + 1;
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    let line = text[line_start..].lines().next().unwrap_or("");
    let column = text[line_start..start].chars().count();
    // At most 60 characters of the line, around the error.
    let chars: Vec<char> = line.chars().collect();
    let from = column.saturating_sub(30).min(chars.len());
    let to = (from + 60).min(chars.len());
    let mut snippet: String = chars[from..to].iter().collect();
    if from > 0 {
        snippet.insert_str(0, "...");
    }
    if to < chars.len() {
        snippet.push_str("...");
    }
    format!("line {line_no}, column {}: {message} (at `{}`)", column + 1, snippet.trim())
}

/// A JSON error as serde gives it, with a hint where the value is one JSON has no word for
/// (`NaN`, `Infinity`: what some writers put for a non-finite number).
pub fn json_error(text: &str, e: &serde_json::Error) -> String {
    let message = e.to_string();
    let (line, column) = (e.line(), e.column());
    let at = text.lines().nth(line.saturating_sub(1)).and_then(|l| {
        let start = l.char_indices().nth(column.saturating_sub(1)).map(|(i, _)| i)?;
        Some(&l[start..])
    });
    match at {
        Some(rest) if ["NaN", "Infinity", "-Infinity", "nan", "inf", "-inf"].iter().any(|w| rest.starts_with(w)) => {
            format!("{message} (a non-finite number: JSON has no NaN or Infinity, and every value here must be finite)")
        }
        _ => message,
    }
}

/// Encodes an RGB buffer as PNG.
pub fn encode_png_rgb(width: u32, height: u32, rgb: &[u8]) -> Result<Vec<u8>, image::ImageError> {
    use image::ImageEncoder;
    let mut out = Vec::new();
    let enc = image::codecs::png::PngEncoder::new_with_quality(
        &mut out,
        image::codecs::png::CompressionType::Fast,
        image::codecs::png::FilterType::Adaptive,
    );
    enc.write_image(rgb, width, height, image::ExtendedColorType::Rgb8)?;
    Ok(out)
}

/// Encodes an RGB buffer as PNG and writes it (see [`write_atomic`]).
pub fn write_png_rgb(path: &Path, width: u32, height: u32, rgb: &[u8]) -> std::io::Result<()> {
    let out = encode_png_rgb(width, height, rgb).map_err(std::io::Error::other)?;
    write_atomic(path, &out)
}

/// The largest image side a command reads, pixels.
pub const MAX_IMAGE_SIDE: u32 = 8192;

/// Reads a PNG or JPEG image (a render or a photo) as RGBA, refusing a file over
/// [`MAX_INPUT_BYTES`], a side over [`MAX_IMAGE_SIDE`] pixels, or anything else with a
/// message that says what the file is not.
pub fn read_image(path: &Path) -> std::io::Result<image::RgbaImage> {
    let data = |m: String| std::io::Error::new(std::io::ErrorKind::InvalidData, m);
    if path.is_dir() {
        return Err(invalid("is a folder, not an image".into()));
    }
    let bytes = read_bytes_capped(path, MAX_INPUT_BYTES)?;
    let format = image::guess_format(&bytes)
        .ok()
        .filter(|f| matches!(f, image::ImageFormat::Png | image::ImageFormat::Jpeg))
        .ok_or_else(|| data("not a PNG or JPEG image".into()))?;
    let mut reader = image::ImageReader::with_format(std::io::Cursor::new(&bytes), format);
    let mut limits = image::Limits::default();
    limits.max_image_width = Some(MAX_IMAGE_SIDE);
    limits.max_image_height = Some(MAX_IMAGE_SIDE);
    reader.limits(limits);
    let img = reader.decode().map_err(|e| match e {
        image::ImageError::Limits(_) => data(format!(
            "the {format:?} image is larger than this tool reads: at most {MAX_IMAGE_SIDE} x {MAX_IMAGE_SIDE} pixels ({e})"
        )),
        e => data(format!("cannot decode the {format:?} image: {e}")),
    })?;
    if img.width() == 0 || img.height() == 0 {
        return Err(data("the image has no pixels".into()));
    }
    Ok(img.to_rgba8())
}

/// Encodes an RGBA image as PNG (without its alpha) and writes it (see [`write_atomic`]).
pub fn write_png_rgba(path: &Path, img: &image::RgbaImage) -> std::io::Result<()> {
    let rgb: Vec<u8> = img.pixels().flat_map(|p| [p.0[0], p.0[1], p.0[2]]).collect();
    write_png_rgb(path, img.width(), img.height(), &rgb)
}

#[cfg(test)]
mod tests;
