//! `deformgen plugin-host`: serves a plugin library out of process, on
//! `deformgen/<run>/plugin/<name>`, unchanged; the host reaches it as
//! `iox2:NAME`. A crash in the library then costs the host one state.

use clap::{Args, ValueEnum};
use std::io::Write;
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;

use crate::error::chain;
use crate::ipc::plugin_client::plugin_service;
use crate::ipc::plugin_server::{
    Ended, Identity, PluginAnswer, PluginCall, PluginRefusal, serve_plugin,
};
use crate::plugin::{CallError, DEFAULT_RUN, PerturbAnswer, Plugin, default_dir, resolve};

/// Options of `plugin-host`.
#[derive(Debug, Args)]
pub struct PluginHostArgs {
    /// The plugin library: a bundled plugin's name or a library's path.
    library: String,
    /// The name the host reaches it by (`iox2:NAME`; default: the plugin's own name).
    #[arg(long = "as")]
    name: Option<String>,
    /// The host run it serves.
    #[arg(long, default_value = DEFAULT_RUN)]
    run: String,
    /// Folder of plugin libraries (default: the one holding this executable).
    #[arg(long, env = "DEFORMGEN_PLUGINS")]
    plugins: Option<PathBuf>,
    /// A hook for tests: fail this way at the call given by --fault-at.
    #[arg(long, value_enum, hide = true, requires = "fault_at")]
    fault: Option<Fault>,
    /// A hook for tests: the call (from 1) at which --fault strikes.
    #[arg(long, hide = true, requires = "fault")]
    fault_at: Option<u64>,
}

/// How a test makes the process fail.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum Fault {
    /// Sends itself SIGKILL.
    Kill,
    /// Writes through a null pointer.
    Segfault,
    /// Aborts.
    Abort,
    /// Stops answering, forever.
    Hang,
}

impl Fault {
    fn strike(self) -> ! {
        match self {
            // SAFETY: signalling this process; it does not return.
            Fault::Kill => unsafe {
                libc::kill(libc::getpid(), libc::SIGKILL);
                unreachable!("SIGKILL is not handled")
            },
            // SAFETY: none; the write is meant to crash the process, as a buggy plugin would.
            Fault::Segfault => unsafe {
                std::ptr::write_volatile(std::ptr::null_mut::<u64>(), 1);
                unreachable!("a write through null returns no more")
            },
            Fault::Abort => std::process::abort(),
            Fault::Hang => loop {
                std::thread::park();
            },
        }
    }
}

/// Runs `plugin-host` until a newer process takes the name.
pub fn run(args: &PluginHostArgs) -> Result<(), String> {
    let dir = args.plugins.clone().unwrap_or_else(default_dir);
    let scratch = std::env::temp_dir();
    let plugin = Plugin::load_any(&resolve(&args.library, &dir), &scratch).map_err(|e| {
        format!(
            "{} (build the plugins with `cargo build --release --workspace`, or point --plugins at their folder)",
            chain(&e)
        )
    })?;
    let name = args
        .name
        .clone()
        .unwrap_or_else(|| plugin.name().to_string());
    let service = plugin_service(&args.run, &name);
    let identity = Identity {
        kind: plugin.kind(),
        name: plugin.name().into(),
        version: plugin.version().into(),
    };
    let mut calls = 0u64;
    let stop = AtomicBool::new(false);
    let ready = || {
        println!(
            "serving {} {} ({}) as iox2:{name} on {service}",
            identity.name,
            identity.version,
            identity.kind.name()
        );
        let _ = std::io::stdout().flush();
    };
    let (ended, answered) = serve_plugin(&service, &identity, &stop, ready, |call| {
        calls += 1;
        if let (Some(fault), Some(at)) = (args.fault, args.fault_at)
            && calls == at
        {
            fault.strike();
        }
        answer(&plugin, call)
    })
    .map_err(|e| chain(&e))?;
    if ended == Ended::Retired {
        println!("retired after {answered} calls: a newer process serves iox2:{name}");
    }
    Ok(())
}

/// What the library makes of one call.
fn answer(plugin: &Plugin, call: PluginCall<'_>) -> Result<PluginAnswer, PluginRefusal> {
    let refusal = |e: CallError| match e {
        CallError::Panicked { message, .. } => PluginRefusal::Panicked(message),
        CallError::Failed { message, .. } => PluginRefusal::Failed(message),
        other => PluginRefusal::Failed(other.to_string()),
    };
    match call {
        PluginCall::Perturb(input) => {
            let mut out = input.positions.to_vec();
            match plugin.perturb(&input, &mut out).map_err(refusal)? {
                PerturbAnswer::Edited => Ok(PluginAnswer::Edited(out)),
                PerturbAnswer::Plan(plan) => Ok(PluginAnswer::Plan(plan)),
            }
        }
        PluginCall::Warp(input) => {
            let mut out = input.trajectory.to_vec();
            plugin.warp(&input, &mut out).map_err(refusal)?;
            Ok(PluginAnswer::Warped(out))
        }
    }
}
