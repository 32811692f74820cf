//! Every byte the CLI writes goes through here: output files are written
//! whole to a temporary file in the same directory and renamed over the
//! target (so a failed or interrupted run never leaves a truncated or
//! half-written report), and standard output treats a closed pipe
//! (`ctbt regions spec.json | head -1`) as the reader's choice, not an error.

use super::CliError;
use std::io::{ErrorKind, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

/// Set once standard output turned out to be a closed pipe: later output
/// is dropped quietly.
static STDOUT_CLOSED: AtomicBool = AtomicBool::new(false);

/// Writes `bytes` to `path` atomically: a temporary file next to it
/// (same directory, so the rename stays on one file system), flushed to
/// disk, then renamed over `path`. An existing file keeps its permissions.
/// On any failure the temporary file is removed and `path` is untouched.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), CliError> {
    let mut file = AtomicFile::create(path)?;
    file.write_all(bytes).map_err(|e| file.error(e))?;
    file.commit()
}

/// A file written atomically as a stream (see [`write_atomic`]): bytes go
/// to the temporary file as they come; [`AtomicFile::commit`] puts it in
/// place, and dropping it uncommitted (an error on the way) removes it.
pub struct AtomicFile {
    path: PathBuf,
    tmp: PathBuf,
    file: Option<std::io::BufWriter<std::fs::File>>,
}

impl AtomicFile {
    pub fn create(path: &Path) -> Result<AtomicFile, CliError> {
        if path.is_dir() {
            return Err(CliError::Usage(format!(
                "error: cannot write {}: it is a directory\n   = help: give a file name",
                path.display()
            )));
        }
        let tmp = temporary_name(path);
        let file = std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&tmp)
            .map_err(|e| cannot_write(path, e))?;
        Ok(AtomicFile {
            path: path.to_path_buf(),
            tmp,
            file: Some(std::io::BufWriter::with_capacity(1 << 16, file)),
        })
    }

    /// The message for a failed write.
    pub fn error(&self, e: std::io::Error) -> CliError {
        cannot_write(&self.path, e)
    }

    /// Flushes to disk and renames over the target.
    pub fn commit(mut self) -> Result<(), CliError> {
        let file = self.file.take().expect("committed once");
        let result = (|| {
            let f = file.into_inner().map_err(|e| e.into_error())?;
            if let Ok(meta) = std::fs::metadata(&self.path) {
                f.set_permissions(meta.permissions())?;
            }
            f.sync_all()?;
            drop(f);
            std::fs::rename(&self.tmp, &self.path)
        })();
        result.map_err(|e| cannot_write(&self.path, e))
    }
}

impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.file.as_mut().expect("not committed").write(buf)
    }

    fn write_all(&mut self, buf: &[u8]) -> std::io::Result<()> {
        self.file.as_mut().expect("not committed").write_all(buf)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.file.as_mut().expect("not committed").flush()
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        // Committed: renamed away already. Otherwise the temporary file
        // (whatever a failed commit left) must not stay behind.
        let _ = std::fs::remove_file(&self.tmp);
    }
}

fn cannot_write(path: &Path, e: std::io::Error) -> CliError {
    CliError::Usage(format!("error: cannot write {}: {e}", path.display()))
}

/// `dir/.name.ctbt-PID-N.tmp`: hidden, unique within this process, and in
/// the target's directory.
fn temporary_name(path: &Path) -> PathBuf {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    let name = path
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "output".into());
    let tmp = format!(".{name}.ctbt-{}-{n}.tmp", std::process::id());
    match path.parent() {
        Some(dir) if !dir.as_os_str().is_empty() => dir.join(tmp),
        _ => PathBuf::from(tmp),
    }
}

/// Writes `text` to standard output. A closed pipe is not an error: the
/// output is dropped (now and later) and the command ends with its usual
/// exit code.
pub fn print_stdout(text: &str) -> Result<(), CliError> {
    if STDOUT_CLOSED.load(Ordering::Relaxed) {
        return Ok(());
    }
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Ok(()) => Ok(()),
        Err(e) if stdout_closed(&e) => Ok(()),
        Err(e) => Err(cannot_write_stdout(e)),
    }
}

pub fn cannot_write_stdout(e: std::io::Error) -> CliError {
    CliError::Usage(format!("error: cannot write to standard output: {e}"))
}

/// Whether a failed write to standard output is a closed pipe (the
/// reader's choice): then later output is dropped quietly too.
pub fn stdout_closed(e: &std::io::Error) -> bool {
    let closed = e.kind() == ErrorKind::BrokenPipe;
    if closed {
        STDOUT_CLOSED.store(true, Ordering::Relaxed);
    }
    closed
}

/// `text` to `path` (atomically) or, without one, to standard output
/// (unless `quiet`).
pub fn emit_to(path: Option<&Path>, quiet: bool, text: &str) -> Result<(), CliError> {
    match path {
        Some(p) => write_atomic(p, text.as_bytes()),
        None if quiet => Ok(()),
        None => print_stdout(text),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn replaces_whole_and_leaves_no_temporary() {
        let dir = std::env::temp_dir().join(format!("ctbt-output-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("r.json");
        std::fs::write(&p, "old contents that are longer").unwrap();
        write_atomic(&p, b"new").unwrap();
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "new");
        let left: Vec<_> = std::fs::read_dir(&dir).unwrap().collect();
        assert_eq!(left.len(), 1, "a temporary file was left behind");
        // A directory as target: refused, nothing created.
        assert!(write_atomic(&dir, b"x").is_err());
        // A missing directory: refused, nothing created.
        assert!(write_atomic(&dir.join("no/such/file"), b"x").is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_stream_appears_only_when_committed() {
        let dir = std::env::temp_dir().join(format!("ctbt-stream-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("rows.csv");
        std::fs::write(&p, "old").unwrap();
        let mut f = AtomicFile::create(&p).unwrap();
        f.write_all(b"half a ").unwrap();
        drop(f); // an error on the way: nothing replaced, nothing left
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "old");
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1);
        let mut f = AtomicFile::create(&p).unwrap();
        f.write_all(b"whole\n").unwrap();
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "old");
        f.commit().unwrap();
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "whole\n");
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
