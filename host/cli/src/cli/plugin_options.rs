//! How the commands that run plugins name them: a library in the plugin
//! folder, a library's path, or `iox2:NAME`, the process serving NAME in
//! a host run, with the time a call may take and the time a run waits for
//! a process that is gone.

use clap::Args;
use deformgen_ipc_schemas::plugin::abi::PluginKind;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Duration;

use crate::error::chain;
use crate::plugin::hot_swap::HotPlugin;
use crate::plugin::{
    DEFAULT_RUN, DEFAULT_TIMEOUT_MS, DEFAULT_WAIT_MS, Plugin, PluginRef, ProcessOptions,
    default_dir,
};

/// Where plugins are found (`perturb`, `warp`, `generate`).
#[derive(Clone, Debug, Args)]
pub struct PluginOptions {
    /// Folder of plugin libraries (default: the one holding this executable).
    #[arg(long, env = "DEFORMGEN_PLUGINS")]
    pub plugins: Option<PathBuf>,
    /// The host run whose plugin processes `iox2:NAME` reaches.
    #[arg(long = "run", default_value = DEFAULT_RUN)]
    pub run: String,
    /// The longest one call to a plugin process may take, in milliseconds.
    #[arg(long, default_value_t = DEFAULT_TIMEOUT_MS)]
    pub plugin_timeout_ms: u64,
    /// How long a run waits for a plugin process to come back under its
    /// name once it is gone, in milliseconds, before it stops.
    #[arg(long, default_value_t = DEFAULT_WAIT_MS)]
    pub plugin_wait_ms: u64,
}

impl PluginOptions {
    /// Libraries from `plugins` (default the executable's folder), processes in run `default`.
    pub fn libraries(plugins: Option<&Path>) -> Self {
        Self {
            plugins: plugins.map(Path::to_path_buf),
            run: DEFAULT_RUN.into(),
            plugin_timeout_ms: DEFAULT_TIMEOUT_MS,
            plugin_wait_ms: DEFAULT_WAIT_MS,
        }
    }

    fn reference(&self, name: &str) -> Result<PluginRef, String> {
        let dir = self.plugins.clone().unwrap_or_else(default_dir);
        PluginRef::parse(name, &dir, &self.run)
    }

    fn process(&self) -> ProcessOptions {
        ProcessOptions {
            timeout: Duration::from_millis(self.plugin_timeout_ms),
            wait: Duration::from_millis(self.plugin_wait_ms),
        }
    }

    /// Opens plugin `name` as a `kind` plugin, followed for rebuilds and
    /// replacements; `role` (`strategy`, `method`) names it in errors.
    pub fn open(&self, name: &str, kind: PluginKind, role: &str) -> Result<HotPlugin, String> {
        let reference = self.reference(name)?;
        HotPlugin::open(&reference, Some(kind), self.process()).map_err(|e| {
            let fix = match reference {
                PluginRef::Library(_) => "build the plugins with `cargo build --release --workspace`, or point --plugins at their folder",
                PluginRef::Process { .. } => "check the name and --run against the plugin process's",
            };
            format!("{} ({role} `{name}`; {fix})", chain(&e))
        })
    }

    /// Opens warp plugin `name`, followed for rebuilds and replacements.
    pub fn warp(&self, name: &str) -> Result<HotPlugin, String> {
        self.open(name, PluginKind::Warp, "method")
    }

    /// Opens warp plugin `name` as it is now, for one call.
    pub fn warp_once(&self, name: &str) -> Result<Arc<Plugin>, String> {
        Ok(self.warp(name)?.for_next_job().0)
    }
}
