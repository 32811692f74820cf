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

/// An output file written in pieces (so a large report need not be held
/// in memory) with the guarantee of [`write_atomic`]: the pieces go to a
/// temporary file next to `path`, which [`AtomicFile::commit`] renames over
/// it; dropped without a commit (an error, an early return), the temporary
/// is removed and `path` is untouched.
pub struct AtomicFile {
    path: PathBuf,
    /// None when `path` is not a regular file (`/dev/null`, a FIFO): it is
    /// written in place, since renaming over it would replace the device.
    tmp: Option<PathBuf>,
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
        let special = std::fs::metadata(path).is_ok_and(|m| !m.file_type().is_file());
        let tmp = (!special).then(|| temporary_name(path));
        let file = match &tmp {
            Some(tmp) => std::fs::OpenOptions::new()
                .write(true)
                .create_new(true)
                .open(tmp),
            None => std::fs::OpenOptions::new().write(true).open(path),
        }
        .map_err(|e| CliError::Usage(format!("error: cannot write {}: {e}", path.display())))?;
        Ok(AtomicFile {
            path: path.to_path_buf(),
            tmp,
            file: Some(std::io::BufWriter::with_capacity(1 << 16, file)),
        })
    }

    /// The error to report for a failed write.
    pub fn error(&self, e: std::io::Error) -> CliError {
        CliError::Usage(format!("error: cannot write {}: {e}", self.path.display()))
    }

    /// Flushes to disk and renames the file into place.
    pub fn commit(mut self) -> Result<(), CliError> {
        let Some(buffered) = self.file.take() else {
            return Ok(());
        };
        let Some(tmp) = self.tmp.take() else {
            return buffered
                .into_inner()
                .map(drop)
                .map_err(|e| self.error(e.into_error()));
        };
        let result = (|| {
            let f = buffered.into_inner().map_err(|e| e.into_error())?;
            if let Ok(meta) = std::fs::metadata(&self.path) {
                f.set_permissions(meta.permissions())?;
            }
            f.sync_all()?;
            drop(f);
            std::fs::rename(&tmp, &self.path)
        })();
        result.map_err(|e| {
            let _ = std::fs::remove_file(&tmp);
            self.error(e)
        })
    }
}

impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        match &mut self.file {
            Some(f) => f.write(buf),
            None => Err(std::io::Error::other("the file was already committed")),
        }
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.file.as_mut().map_or(Ok(()), |f| f.flush())
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if let (Some(_), Some(tmp)) = (self.file.take(), &self.tmp) {
            let _ = std::fs::remove_file(tmp);
        }
    }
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
    Stdout
        .write_all(text.as_bytes())
        .map_err(cannot_write_stdout)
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

/// Standard output as a writer, with [`print_stdout`]'s treatment of a
/// closed pipe (for output written in pieces; wrap it in a `BufWriter`).
pub struct Stdout;

impl Write for Stdout {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        if STDOUT_CLOSED.load(Ordering::Relaxed) {
            return Ok(buf.len());
        }
        let mut out = std::io::stdout().lock();
        match out.write_all(buf).and_then(|()| out.flush()) {
            Ok(()) => Ok(buf.len()),
            Err(e) if stdout_closed(&e) => Ok(buf.len()),
            Err(e) => Err(e),
        }
    }

    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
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
        // A FIFO (like /dev/null, not a regular file) is written in
        // place, never renamed over.
        let fifo = dir.join("fifo");
        let made = std::process::Command::new("mkfifo").arg(&fifo).status();
        assert!(made.is_ok_and(|s| s.success()), "mkfifo failed");
        let reader = {
            let fifo = fifo.clone();
            std::thread::spawn(move || std::fs::read(fifo).unwrap())
        };
        write_atomic(&fifo, b"through").unwrap();
        assert_eq!(reader.join().unwrap(), b"through");
        let meta = std::fs::metadata(&fifo).unwrap();
        assert!(
            !meta.file_type().is_file(),
            "the FIFO was replaced by a file"
        );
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
