//! The folder a running host's jobs may write under: a job whose output
//! lies outside it is refused before it starts.

use std::path::{Component, Path, PathBuf};

use thiserror::Error;

/// Why a jobs root or a job's output was refused.
#[derive(Debug, Error)]
pub enum JobsRootError {
    /// The root folder given does not exist or cannot be resolved.
    #[error("--jobs-root {}: give an existing folder", folder.display())]
    Root {
        /// The folder given.
        folder: PathBuf,
        /// The system's reason.
        #[source]
        source: std::io::Error,
    },
    /// A job's output does not lie under the root.
    #[error(
        "job output {} refused: {why}; this host writes only under {} (serve --jobs-root)",
        out.display(),
        root.display()
    )]
    Refused {
        /// The output asked for.
        out: PathBuf,
        /// The root.
        root: PathBuf,
        /// Why it is refused.
        why: String,
    },
}

/// A canonical folder that job outputs must lie under.
#[derive(Clone, Debug)]
pub struct JobsRoot(PathBuf);

impl JobsRoot {
    /// The root at `folder`, which must exist.
    pub fn new(folder: &Path) -> Result<Self, JobsRootError> {
        folder
            .canonicalize()
            .map(Self)
            .map_err(|source| JobsRootError::Root {
                folder: folder.into(),
                source,
            })
    }

    /// The root folder.
    pub fn path(&self) -> &Path {
        &self.0
    }

    /// `out` as a path under the root, or why it is refused. `out` must be
    /// absolute; it need not exist yet. Its longest existing part is
    /// resolved as the system does (links and `..` included); the part that
    /// does not exist yet may not hold a `..`.
    pub fn check(&self, out: &Path) -> Result<PathBuf, JobsRootError> {
        let refused = |why: &str| JobsRootError::Refused {
            out: out.into(),
            root: self.0.clone(),
            why: why.into(),
        };
        if !out.is_absolute() {
            return Err(refused("not an absolute path"));
        }
        // `out` is absolute and `/` exists, so the search ends there at the latest.
        let parts: Vec<Component> = out.components().collect();
        let mut existing = parts.len();
        let mut prefix = out.to_path_buf();
        while !prefix.exists() {
            existing -= 1;
            prefix = parts[..existing].iter().collect();
        }
        let rest = &parts[existing..];
        // A `..` in the part still to be made climbs from wherever its
        // parents will lead, which cannot be checked now.
        if rest.iter().any(|c| !matches!(c, Component::Normal(_))) {
            return Err(refused(
                "it climbs with `..` below a folder that does not exist yet",
            ));
        }
        let mut resolved = prefix.canonicalize().map_err(|e| refused(&e.to_string()))?;
        resolved.extend(rest);
        if resolved.starts_with(&self.0) {
            Ok(resolved)
        } else {
            Err(refused("it lies outside the jobs root"))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn outputs_under_the_root_pass_and_others_are_refused_with_the_root_named() {
        let dir = tempfile::tempdir().unwrap();
        let root = JobsRoot::new(&dir.path().join(".")).unwrap();
        let inside = dir.path().join("runs/new/folder");
        assert_eq!(
            root.check(&inside).unwrap(),
            root.path().join("runs/new/folder")
        );
        assert_eq!(root.check(dir.path()).unwrap(), root.path());
        let refused = |out: &Path| root.check(out).unwrap_err().to_string();
        let e = refused(Path::new("/etc/deformgen"));
        assert!(
            e.contains("/etc/deformgen refused: it lies outside the jobs root")
                && e.contains(&root.path().display().to_string()),
            "{e}"
        );
        let climbing = dir.path().join("runs/../../elsewhere");
        assert!(refused(&climbing).contains("`..`"));
        // A `..` through folders that exist is resolved as the system does.
        std::fs::create_dir(dir.path().join("sub")).unwrap();
        let back_in = dir.path().join("sub/../inside");
        assert_eq!(root.check(&back_in).unwrap(), root.path().join("inside"));
        let e = refused(&dir.path().join("sub/../.."));
        assert!(e.contains("outside the jobs root"), "{e}");
        assert!(refused(Path::new("relative/out")).contains("not an absolute path"));
        // A link inside the root that points out of it is followed, and refused.
        let outside = tempfile::tempdir().unwrap();
        std::os::unix::fs::symlink(outside.path(), dir.path().join("link")).unwrap();
        let e = refused(&dir.path().join("link/out"));
        assert!(e.contains("outside the jobs root"), "{e}");
        let e = crate::error::chain(&JobsRoot::new(Path::new("/no/such/root")).unwrap_err());
        assert!(
            e.starts_with("--jobs-root /no/such/root: give an existing folder: No such file"),
            "{e}"
        );
    }
}
