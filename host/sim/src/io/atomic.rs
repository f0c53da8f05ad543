//! Atomic file writes: a temporary file in the destination's folder,
//! flushed and renamed over the destination, so a killed run leaves either
//! the old file or the new one, never a mixture.

use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use thiserror::Error;

/// Why a file could not be written.
#[derive(Debug, Error)]
pub enum WriteError {
    /// Creating, writing or renaming failed.
    #[error("cannot write {path}: {source}")]
    Io {
        /// The destination.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The content could not be encoded.
    #[error("cannot write {path}: {reason}")]
    Encode {
        /// The destination.
        path: PathBuf,
        /// What the encoder said.
        reason: String,
    },
}

/// The suffix of the temporary files, named `.<destination name>.<random><suffix>`:
/// a killed run leaves at most these behind, never a half-written destination.
pub const TEMP_SUFFIX: &str = ".partial";

/// Removes temporaries a killed run left in `folder` for files whose names start with `prefix`.
pub fn remove_leftovers(folder: &Path, prefix: &str) -> std::io::Result<usize> {
    let mut removed = 0;
    for entry in std::fs::read_dir(folder)? {
        let name = entry?.file_name().to_string_lossy().into_owned();
        if name.starts_with(&format!(".{prefix}")) && name.ends_with(TEMP_SUFFIX) {
            std::fs::remove_file(folder.join(&name))?;
            removed += 1;
        }
    }
    Ok(removed)
}

/// Writes `path` atomically with `fill`, which gets a buffered writer.
pub fn write_atomically<F>(path: &Path, fill: F) -> Result<(), WriteError>
where
    F: FnOnce(&mut BufWriter<&mut std::fs::File>) -> std::io::Result<()>,
{
    let io = |source| WriteError::Io {
        path: path.into(),
        source,
    };
    let folder = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let name = path
        .file_name()
        .map_or("file".into(), |n| n.to_string_lossy().into_owned());
    let mut temp = tempfile::Builder::new()
        .prefix(&format!(".{name}."))
        .suffix(TEMP_SUFFIX)
        .tempfile_in(folder)
        .map_err(io)?;
    {
        let mut writer = BufWriter::new(temp.as_file_mut());
        fill(&mut writer).map_err(io)?;
        writer.flush().map_err(io)?;
    }
    readable_by_all(temp.as_file()).map_err(io)?;
    temp.as_file().sync_all().map_err(io)?;
    temp.persist(path).map_err(|e| io(e.error))?;
    Ok(())
}

/// Gives the temporary file the mode of an ordinary new file (it is created owner-only).
#[cfg(unix)]
fn readable_by_all(file: &std::fs::File) -> std::io::Result<()> {
    use std::os::unix::fs::PermissionsExt;
    file.set_permissions(std::fs::Permissions::from_mode(0o644))
}

#[cfg(not(unix))]
fn readable_by_all(_file: &std::fs::File) -> std::io::Result<()> {
    Ok(())
}

/// Writes `lines` as JSON lines (one compact JSON value a line), atomically.
pub fn write_json_lines<T: serde::Serialize>(path: &Path, lines: &[T]) -> Result<(), WriteError> {
    let mut text = Vec::new();
    for line in lines {
        serde_json::to_writer(&mut text, line).map_err(|e| WriteError::Encode {
            path: path.into(),
            reason: e.to_string(),
        })?;
        text.push(b'\n');
    }
    write_atomically(path, |w| w.write_all(&text))
}

/// Writes `value` as pretty JSON, atomically.
pub fn write_json<T: serde::Serialize>(path: &Path, value: &T) -> Result<(), WriteError> {
    let text = serde_json::to_vec_pretty(value).map_err(|e| WriteError::Encode {
        path: path.into(),
        reason: e.to_string(),
    })?;
    write_atomically(path, |w| w.write_all(&text))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_failed_write_keeps_the_old_file_and_leaves_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("out.txt");
        write_atomically(&path, |w| w.write_all(b"old")).unwrap();
        let failed = write_atomically(&path, |w| {
            w.write_all(b"half")?;
            Err(std::io::Error::other("disk full"))
        });
        assert!(failed.unwrap_err().to_string().contains("disk full"));
        assert_eq!(std::fs::read(&path).unwrap(), b"old");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }
}
