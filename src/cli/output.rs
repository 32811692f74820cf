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
    let fail =
        |e: std::io::Error| CliError::Usage(format!("error: cannot write {}: {e}", path.display()));
    if path.is_dir() {
        return Err(CliError::Usage(format!(
            "error: cannot write {}: it is a directory\n   = help: give a file name",
            path.display()
        )));
    }
    let tmp = temporary_name(path);
    let result = (|| {
        let mut f = std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&tmp)?;
        f.write_all(bytes)?;
        if let Ok(meta) = std::fs::metadata(path) {
            f.set_permissions(meta.permissions())?;
        }
        f.sync_all()?;
        drop(f);
        std::fs::rename(&tmp, path)
    })();
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(fail(e));
    }
    Ok(())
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
        Err(e) if e.kind() == ErrorKind::BrokenPipe => {
            STDOUT_CLOSED.store(true, Ordering::Relaxed);
            Ok(())
        }
        Err(e) => Err(CliError::Usage(format!(
            "error: cannot write to standard output: {e}"
        ))),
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
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
