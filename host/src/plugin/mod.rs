//! Plugins: finding a library by name or path, loading it from a fresh copy
//! with its ABI version and kind checked (`library`), and following the file
//! as it is rebuilt (`hot_swap`).

pub mod hot_swap;
pub mod library;

use std::path::{Path, PathBuf};

/// The library file of plugin `name` in `dir`: `dynamics` is
/// `libdeformgen_plugin_dynamics.so` on Linux. A name with a folder or the
/// platform's library suffix is taken as a path.
pub fn resolve(name: &str, dir: &Path) -> PathBuf {
    let path = Path::new(name);
    if path.components().count() > 1 || name.ends_with(std::env::consts::DLL_SUFFIX) {
        return path.into();
    }
    dir.join(format!(
        "{}deformgen_plugin_{}{}",
        std::env::consts::DLL_PREFIX,
        name.replace('-', "_"),
        std::env::consts::DLL_SUFFIX
    ))
}

/// The default plugin folder: the one holding the running executable, where
/// `cargo build --workspace` puts the plugin libraries.
pub fn default_dir() -> PathBuf {
    std::env::current_exe()
        .ok()
        .and_then(|exe| exe.parent().map(Path::to_path_buf))
        .unwrap_or_else(|| PathBuf::from("."))
}
