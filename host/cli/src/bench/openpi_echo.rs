//! An OpenPI-protocol websocket server in Rust that answers each
//! observation with its state repeated: the Rust peer of the websocket
//! round-trip benchmark.

use std::net::TcpListener;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use rmpv::Value;
use tungstenite::Message;

use crate::eval::openpi::{STATE_KEY, decode, f32_bytes, get, ndarray};

/// Serves connections on `listener` one at a time until `stop` is set;
/// every answer holds `horizon` copies of the observed state.
pub fn serve_openpi_echo(listener: TcpListener, horizon: usize, stop: Arc<AtomicBool>) {
    listener
        .set_nonblocking(false)
        .expect("a blocking listener");
    for stream in listener.incoming() {
        if stop.load(Ordering::Relaxed) {
            return;
        }
        let Ok(stream) = stream else { continue };
        let _ = stream.set_nodelay(true);
        let Ok(mut socket) = tungstenite::accept(stream) else {
            continue;
        };
        let mut metadata = Vec::new();
        let _ = rmpv::encode::write_value(&mut metadata, &Value::Map(Vec::new()));
        if socket.send(Message::Binary(metadata.into())).is_err() {
            continue;
        }
        while let Ok(message) = socket.read() {
            let Message::Binary(bytes) = message else {
                continue;
            };
            let state: Vec<f32> = decode(&bytes)
                .ok()
                .and_then(|obs| {
                    let data = get(&obs, STATE_KEY).and_then(|a| get(a, "data"))?;
                    Some(
                        data.as_slice()?
                            .chunks_exact(4)
                            .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
                            .collect(),
                    )
                })
                .unwrap_or_default();
            let chunk: Vec<f32> = (0..horizon).flat_map(|_| state.iter().copied()).collect();
            let reply = Value::Map(vec![(
                "actions".into(),
                ndarray(
                    &f32_bytes(&chunk),
                    "<f4",
                    &[horizon as u64, state.len() as u64],
                ),
            )]);
            let mut packed = Vec::new();
            let _ = rmpv::encode::write_value(&mut packed, &reply);
            if socket.send(Message::Binary(packed.into())).is_err() {
                break;
            }
        }
    }
}
