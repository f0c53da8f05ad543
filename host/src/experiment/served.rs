//! A trained checkpoint served on an iceoryx2 policy service from a thread
//! of the experiment's own process, for the evaluation stages to reach it
//! over shared memory as any policy server is reached.

use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;

use super::ExperimentError;
use crate::ipc::policy_server::{PolicyServeError, serve_policy};
use crate::train::policy::TrainedPolicy;

/// A policy being served; stopped when dropped.
pub struct ServedPolicy {
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<Result<u64, PolicyServeError>>>,
}

impl ServedPolicy {
    /// Serves the checkpoint in `checkpoint` on `service`, a new chunk
    /// every `replan` frames; returns once the server listens.
    pub fn start(checkpoint: &Path, service: &str, replan: usize) -> Result<Self, ExperimentError> {
        let failed = |detail: String| ExperimentError::Policy {
            checkpoint: checkpoint.into(),
            detail,
        };
        let mut policy =
            TrainedPolicy::load(checkpoint, Some(replan)).map_err(|e| failed(e.to_string()))?;
        let chunk = policy.config().shape.chunk;
        let stop = Arc::new(AtomicBool::new(false));
        let (ready_tx, ready_rx) = std::sync::mpsc::channel();
        let service = service.to_string();
        let thread = std::thread::spawn({
            let stop = Arc::clone(&stop);
            move || {
                serve_policy(
                    &service,
                    chunk,
                    &stop,
                    move || {
                        let _ = ready_tx.send(());
                    },
                    |header, payload| policy.answer(header, payload),
                )
            }
        });
        match ready_rx.recv() {
            Ok(()) => Ok(Self {
                stop,
                thread: Some(thread),
            }),
            // The server stopped before listening: its error says why.
            Err(_) => Err(failed(match thread.join() {
                Ok(Err(e)) => crate::error::chain(&e),
                _ => "the policy server stopped before it listened".into(),
            })),
        }
    }
}

impl Drop for ServedPolicy {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}
