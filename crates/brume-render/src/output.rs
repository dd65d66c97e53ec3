//! Output files: which paths brume may write, and writing them so that they appear whole or
//! not at all.
//!
//! Rules (README, "Output files"):
//! - an output must not be the same file (device and inode) as any input;
//! - an existing output must be a regular file: a folder, FIFO, socket or device node is refused,
//!   never replaced;
//! - a symbolic link is written through: its target is replaced, the link stays (a dangling link
//!   or a loop is refused);
//! - the file is written under a temporary name (`.NAME.tmp-PID`) in the same folder and renamed
//!   into place. Every temporary file is registered here, so that a signal handler can remove
//!   them ([`remove_temporary_files`]) and an error or a panic removes its own (on drop).

use crate::error::{Error, Result};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// The temporary files this process has open, for the signal handler.
static TEMPORARY: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

/// The longest file name most file systems take, in bytes.
const NAME_MAX: usize = 255;

fn output_error(path: &Path, message: String) -> Error {
    Error::Output { path: path.to_path_buf(), message }
}

/// Device and inode of an existing file (following links).
#[cfg(unix)]
fn identity(path: &Path) -> Option<(u64, u64)> {
    use std::os::unix::fs::MetadataExt;
    std::fs::metadata(path).ok().map(|m| (m.dev(), m.ino()))
}

#[cfg(not(unix))]
fn identity(path: &Path) -> Option<PathBuf> {
    std::fs::canonicalize(path).ok()
}

/// Checks that `path` may be written, before any work is done, and returns the path to write
/// (the target of a symbolic link). `inputs` are the files the output must not replace.
pub fn check(path: &Path, inputs: &[PathBuf]) -> Result<PathBuf> {
    let target = match std::fs::symlink_metadata(path) {
        Ok(m) if m.file_type().is_symlink() => match std::fs::canonicalize(path) {
            Ok(t) => t,
            Err(e) => {
                return Err(output_error(
                    path,
                    format!("is a symbolic link that cannot be followed ({e}); remove it or give another output"),
                ))
            }
        },
        _ => path.to_path_buf(),
    };
    match std::fs::metadata(&target) {
        Ok(m) if m.is_dir() => return Err(output_error(path, "is a folder; give a file name, e.g. out.exr".into())),
        Ok(m) if !m.is_file() => {
            return Err(output_error(path, "exists and is not a regular file (a FIFO, socket or device); brume never replaces one".into()))
        }
        _ => {}
    }
    if let Some(id) = identity(&target) {
        if let Some(input) = inputs.iter().find(|i| identity(i).as_ref() == Some(&id)) {
            return Err(output_error(path, format!("is the same file as the input {}; give another output", input.display())));
        }
    }
    let name = target.file_name().ok_or_else(|| output_error(path, "has no file name".into()))?;
    if name.len() > NAME_MAX {
        return Err(output_error(path, format!("its file name is {} bytes long; most file systems take at most {NAME_MAX}", name.len())));
    }
    let folder = target.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    if !folder.is_dir() {
        return Err(output_error(path, format!("the output folder {} does not exist", folder.display())));
    }
    // Creating the temporary file proves the folder writable before a long render.
    TemporaryFile::create(&target)?;
    Ok(target)
}

/// A file being written under a temporary name beside its final one. Dropped without
/// [`TemporaryFile::persist`], it is removed.
pub struct TemporaryFile {
    path: PathBuf,
    target: PathBuf,
}

/// `.NAME.tmp-PID`, with NAME shortened (on a character boundary) to keep within NAME_MAX.
fn temporary_name(target: &Path) -> PathBuf {
    let name = target.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let suffix = format!(".tmp-{}", std::process::id());
    let mut keep = NAME_MAX.saturating_sub(suffix.len() + 1).min(name.len());
    while !name.is_char_boundary(keep) {
        keep -= 1;
    }
    target.with_file_name(format!(".{}{suffix}", &name[..keep]))
}

impl TemporaryFile {
    /// Creates the temporary file of `target` (empty) and registers it.
    pub fn create(target: &Path) -> Result<TemporaryFile> {
        let path = temporary_name(target);
        std::fs::File::create(&path).map_err(|e| output_error(target, format!("cannot write in its folder: {e}")))?;
        TEMPORARY.lock().unwrap_or_else(|p| p.into_inner()).push(path.clone());
        Ok(TemporaryFile { path, target: target.to_path_buf() })
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Renames the temporary file into place.
    pub fn persist(self) -> Result<()> {
        std::fs::rename(&self.path, &self.target)
            .map_err(|e| output_error(&self.target, format!("cannot move the finished file into place: {e}")))
        // Drop deregisters it (and removes it if the rename failed).
    }
}

impl Drop for TemporaryFile {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
        TEMPORARY.lock().unwrap_or_else(|p| p.into_inner()).retain(|p| p != &self.path);
    }
}

/// Writes `bytes` to `target` through a temporary file.
pub fn write_atomically(target: &Path, bytes: &[u8]) -> Result<()> {
    let tmp = TemporaryFile::create(target)?;
    std::fs::write(tmp.path(), bytes).map_err(|e| output_error(target, format!("cannot write: {e}")))?;
    tmp.persist()
}

/// Removes every temporary file still registered: for a handler of SIGINT or SIGTERM, which then
/// exits (the handler runs on its own thread; no thread holds the lock for longer than a push).
pub fn remove_temporary_files() {
    for p in TEMPORARY.lock().unwrap_or_else(|p| p.into_inner()).iter() {
        let _ = std::fs::remove_file(p);
    }
}

/// Removes the temporary files in `folder` that brume processes which no longer run left there
/// (killed with SIGKILL, or the machine stopped): files named as [`temporary_name`] names them,
/// `.NAME.tmp-PID`, whose PID is gone. One pass over the folder.
pub fn remove_stale_temporary_files(folder: &Path) {
    let folder = if folder.as_os_str().is_empty() { Path::new(".") } else { folder };
    let Ok(entries) = std::fs::read_dir(folder) else { return };
    for e in entries.flatten() {
        let file = e.file_name().to_string_lossy().into_owned();
        if !file.starts_with('.') {
            continue;
        }
        let Some(pid) = file.rsplit_once(".tmp-").and_then(|(_, p)| p.parse::<u32>().ok()) else { continue };
        if pid != std::process::id() && !Path::new(&format!("/proc/{pid}")).exists() {
            let _ = std::fs::remove_file(e.path());
        }
    }
}
