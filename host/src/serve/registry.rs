//! The plugins a running host holds, by name: loaded, listed and swapped
//! at run time. A job takes the plugin it starts with and keeps it to its
//! end, so a swap changes the next job only.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::Arc;

use deformgen_ipc_schemas::plugin::abi::PluginKind;
use deformgen_ipc_schemas::services::control::PluginEntry;

use thiserror::Error;

use crate::plugin::hot_swap::HotPlugin;
use crate::plugin::{LoadError, PluginRef, ProcessOptions};

/// Why the registry refused a request.
#[derive(Debug, Error)]
pub enum RegistryError {
    /// The library did not load as a plugin.
    #[error("could not load {library}")]
    Load {
        /// The library asked for.
        library: String,
        /// The loader's reason.
        #[source]
        source: LoadError,
    },
    /// The name is taken.
    #[error(
        "a plugin is already loaded as '{name}': swap it with `deformgen plugins swap {name} LIBRARY`"
    )]
    Taken {
        /// The name.
        name: String,
    },
    /// No plugin has the name.
    #[error(
        "no plugin is loaded as '{name}' (loaded: {loaded}); load it with `deformgen plugins load`"
    )]
    NotLoaded {
        /// The name asked for.
        name: String,
        /// The names that are loaded.
        loaded: String,
    },
}

/// The loaded plugins.
pub struct PluginRegistry {
    dir: PathBuf,
    run: String,
    entries: BTreeMap<String, Arc<HotPlugin>>,
}

impl PluginRegistry {
    /// An empty registry resolving plugin names in `dir`, and `iox2:NAME`
    /// as the process serving NAME in run `run`.
    pub fn new(dir: PathBuf, run: &str) -> Self {
        Self {
            dir,
            run: run.into(),
            entries: BTreeMap::new(),
        }
    }

    /// Loads `library` (a path, a bundled plugin's name or `iox2:NAME`) as
    /// a perturb or a warp plugin, whichever it is.
    fn open(&self, library: &str) -> Result<HotPlugin, RegistryError> {
        let load = |source| RegistryError::Load {
            library: library.into(),
            source,
        };
        let reference = PluginRef::parse(library, &self.dir, &self.run)
            .map_err(|e| load(LoadError::Name(e)))?;
        HotPlugin::open(&reference, None, ProcessOptions::default()).map_err(load)
    }

    /// Loads `library` under `name` (the plugin's own name when `None`);
    /// a name already taken is refused (use [`Self::swap`]).
    pub fn load(
        &mut self,
        library: &str,
        name: Option<&str>,
    ) -> Result<PluginEntry, RegistryError> {
        let plugin = self.open(library)?;
        let name = name.map_or_else(
            || plugin.for_next_job().0.name().to_string(),
            str::to_string,
        );
        if self.entries.contains_key(&name) {
            return Err(RegistryError::Taken { name });
        }
        self.entries.insert(name.clone(), Arc::new(plugin));
        Ok(self.entry(&name).expect("just inserted"))
    }

    /// Replaces the plugin registered as `name` with `library`; gives the
    /// new entry and the version it replaced. The old plugin stays in use
    /// by a job that holds it.
    pub fn swap(
        &mut self,
        name: &str,
        library: &str,
    ) -> Result<(PluginEntry, String), RegistryError> {
        let replaced = self.get(name)?.for_next_job().0.version().to_string();
        let plugin = self.open(library)?;
        self.entries.insert(name.into(), Arc::new(plugin));
        Ok((self.entry(name).expect("just inserted"), replaced))
    }

    /// The plugin registered as `name`.
    pub fn get(&self, name: &str) -> Result<Arc<HotPlugin>, RegistryError> {
        self.entries
            .get(name)
            .cloned()
            .ok_or_else(|| RegistryError::NotLoaded {
                name: name.into(),
                loaded: self.names(),
            })
    }

    /// Every entry, in name order.
    pub fn list(&self) -> Vec<PluginEntry> {
        self.entries
            .keys()
            .filter_map(|name| self.entry(name))
            .collect()
    }

    fn names(&self) -> String {
        match self.entries.is_empty() {
            true => "none".into(),
            false => self.entries.keys().cloned().collect::<Vec<_>>().join(", "),
        }
    }

    fn entry(&self, name: &str) -> Option<PluginEntry> {
        let hot = self.entries.get(name)?;
        let plugin = hot.listed();
        Some(PluginEntry {
            name: name.into(),
            kind: match plugin.kind() {
                PluginKind::Perturb => "perturb".into(),
                PluginKind::Warp => "warp".into(),
            },
            plugin: plugin.name().into(),
            version: plugin.version().into(),
            library: hot.origin(),
        })
    }
}
