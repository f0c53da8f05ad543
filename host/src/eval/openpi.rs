//! A client of the OpenPI websocket policy protocol (formats.md): the
//! server sends one msgpack metadata message, then answers each msgpack
//! observation with a dict whose "actions" is an (horizon x 8) array.
//! Arrays travel as `{b"__ndarray__": True, b"data", b"dtype", b"shape"}`
//! with bin keys; an error arrives as a text frame. An empty (0 x 8) chunk
//! ends the episode.

use std::io::ErrorKind;
use std::net::{TcpStream, ToSocketAddrs};
use std::time::{Duration, Instant};

use deformgen_ipc_schemas::services::policy::PolicyRequestHeader;
use rmpv::Value;
use tungstenite::{Message, WebSocket};

use crate::error::BoxError;
use crate::policy::{PolicyAnswer, PolicyClient, PolicyError, check_chunk};

/// The observation keys, as OpenPI's LIBERO example names them.
pub const IMAGE_KEY: &str = "observation/image";
/// The wrist camera's key.
pub const WRIST_IMAGE_KEY: &str = "observation/wrist_image";
/// The robot state's key.
pub const STATE_KEY: &str = "observation/state";
/// The object keypoints' key (3 x K float32, robot base frame).
pub const ENVIRONMENT_KEY: &str = "observation/environment_state";
/// The instruction's key.
pub const PROMPT_KEY: &str = "prompt";

/// A connection to one OpenPI policy server.
pub struct OpenPiPolicy {
    url: String,
    socket: WebSocket<TcpStream>,
    timeout: Duration,
    front: Vec<u8>,
    wrist: Vec<u8>,
    round_trip: Duration,
}

impl OpenPiPolicy {
    /// Connects to `url` (`ws://host:port[/path]`) and reads the server's
    /// metadata; every later answer is waited for at most `timeout`.
    pub fn connect(url: &str, timeout: Duration) -> Result<Self, PolicyError> {
        let failed = |detail: String, source: Option<BoxError>| PolicyError::Connect {
            target: url.into(),
            detail,
            source,
        };
        let rest = url
            .strip_prefix("ws://")
            .ok_or_else(|| failed("only ws:// addresses are supported".into(), None))?;
        let authority = rest.split('/').next().unwrap_or_default();
        let address = authority
            .to_socket_addrs()
            .map_err(|e| failed(format!("'{authority}' is not host:port"), Some(e.into())))?
            .next()
            .ok_or_else(|| failed(format!("'{authority}' resolves to no address"), None))?;
        let stream = TcpStream::connect_timeout(&address, timeout).map_err(|e| {
            failed(
                "TCP connect (is the server running?)".into(),
                Some(e.into()),
            )
        })?;
        stream
            .set_read_timeout(Some(timeout))
            .and_then(|_| stream.set_nodelay(true))
            .map_err(|e| failed("socket options".into(), Some(e.into())))?;
        let (mut socket, _) = tungstenite::client(url, stream)
            .map_err(|e| failed("websocket handshake".into(), Some(e.into())))?;
        // The server's metadata: checked to be msgpack, not used.
        match socket
            .read()
            .map_err(|e| failed("reading the metadata".into(), Some(e.into())))?
        {
            Message::Binary(bytes) => {
                decode(&bytes)
                    .map_err(|e| failed("metadata: not msgpack".into(), Some(e.into())))?;
            }
            other => {
                return Err(failed(
                    format!("expected a msgpack metadata message, got {other:?}"),
                    None,
                ));
            }
        };
        Ok(Self {
            url: url.into(),
            socket,
            timeout,
            front: Vec::new(),
            wrist: Vec::new(),
            round_trip: Duration::ZERO,
        })
    }

    fn transport(&self, e: tungstenite::Error) -> PolicyError {
        match e {
            tungstenite::Error::Io(io)
                if matches!(io.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) =>
            {
                PolicyError::Timeout {
                    ms: self.timeout.as_millis() as u64,
                }
            }
            other => PolicyError::Gone {
                detail: self.url.clone(),
                source: Some(other.into()),
            },
        }
    }
}

impl PolicyClient for OpenPiPolicy {
    fn last_round_trip(&self) -> Duration {
        self.round_trip
    }

    fn act(
        &mut self,
        header: &PolicyRequestHeader,
        environment: &[f32],
        draw: &mut dyn FnMut(&mut [u8], &mut [u8]),
    ) -> Result<PolicyAnswer, PolicyError> {
        let mut observation = Vec::new();
        if header.camera_count > 0 {
            let bytes = header.image_bytes();
            self.front.resize(bytes, 0);
            self.wrist.resize(bytes, 0);
            draw(&mut self.front, &mut self.wrist);
            let (h, w) = (header.image_height as u64, header.image_width as u64);
            observation.push((IMAGE_KEY.into(), ndarray(&self.front, "|u1", &[h, w, 3])));
            observation.push((
                WRIST_IMAGE_KEY.into(),
                ndarray(&self.wrist, "|u1", &[h, w, 3]),
            ));
        }
        let started = Instant::now();
        let vector = |values: &[f32]| ndarray(&f32_bytes(values), "<f4", &[values.len() as u64]);
        observation.extend([
            (STATE_KEY.into(), vector(&header.state)),
            (ENVIRONMENT_KEY.into(), vector(environment)),
            (PROMPT_KEY.into(), header.task().into()),
            ("episode".into(), header.episode.into()),
            ("frame".into(), header.frame.into()),
        ]);
        let observation = Value::Map(observation);
        let mut packed = Vec::with_capacity(self.front.len() + self.wrist.len() + 1024);
        rmpv::encode::write_value(&mut packed, &observation)
            .map_err(|e| PolicyError::Malformed(e.to_string()))?;
        self.socket
            .send(Message::Binary(packed.into()))
            .map_err(|e| self.transport(e))?;
        loop {
            match self.socket.read().map_err(|e| self.transport(e))? {
                Message::Binary(reply) => {
                    let result = read_reply(&reply);
                    self.round_trip = started.elapsed();
                    return result;
                }
                Message::Text(text) => return Err(PolicyError::Server(text.to_string())),
                Message::Close(frame) => {
                    return Err(PolicyError::Gone {
                        detail: format!("the server closed the connection ({frame:?})"),
                        source: None,
                    });
                }
                Message::Ping(_) | Message::Pong(_) | Message::Frame(_) => {}
            }
        }
    }
}

/// A numpy array in openpi-client's msgpack form (bin marker keys).
pub fn ndarray(data: &[u8], dtype: &str, shape: &[u64]) -> Value {
    Value::Map(vec![
        (Value::Binary(b"__ndarray__".to_vec()), Value::Boolean(true)),
        (
            Value::Binary(b"data".to_vec()),
            Value::Binary(data.to_vec()),
        ),
        (Value::Binary(b"dtype".to_vec()), dtype.into()),
        (
            Value::Binary(b"shape".to_vec()),
            Value::Array(shape.iter().map(|&d| d.into()).collect()),
        ),
    ])
}

/// `values` as little-endian bytes, as a float32 array's data.
pub fn f32_bytes(values: &[f32]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}

/// One msgpack value read from `bytes`.
pub fn decode(bytes: &[u8]) -> Result<Value, rmpv::decode::Error> {
    rmpv::decode::read_value(&mut &bytes[..])
}

/// The value under `key` (a str or bin key) of a msgpack map.
pub fn get<'a>(map: &'a Value, key: &str) -> Option<&'a Value> {
    map.as_map()?.iter().find_map(|(k, v)| {
        let matches = k.as_str() == Some(key) || k.as_slice() == Some(key.as_bytes());
        matches.then_some(v)
    })
}

/// The answer an OpenPI server's msgpack `reply` carries: its action chunk
/// checked, the end of the episode, or what is wrong with it.
pub fn read_reply(reply: &[u8]) -> Result<PolicyAnswer, PolicyError> {
    let malformed = PolicyError::Malformed;
    let value = decode(reply).map_err(|e| malformed(format!("not msgpack: {e}")))?;
    let actions =
        get(&value, "actions").ok_or_else(|| malformed("the reply has no \"actions\"".into()))?;
    if get(actions, "__ndarray__").is_none() {
        return Err(malformed("\"actions\" is not a numpy array".into()));
    }
    let field = |name: &str| {
        get(actions, name).ok_or_else(|| malformed(format!("the actions array has no {name}")))
    };
    let data = field("data")?
        .as_slice()
        .ok_or_else(|| malformed("the actions' data is not bytes".into()))?;
    let dtype = field("dtype")?.as_str().unwrap_or_default();
    let shape: Vec<usize> = field("shape")?
        .as_array()
        .map(|dims| {
            dims.iter()
                .filter_map(|d| d.as_u64())
                .map(|d| d as usize)
                .collect()
        })
        .unwrap_or_default();
    let values: Vec<f32> = match dtype {
        "<f4" => data
            .chunks_exact(4)
            .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .collect(),
        "<f8" => data
            .chunks_exact(8)
            .map(|b| f64::from_le_bytes(b.try_into().expect("8 bytes")) as f32)
            .collect(),
        other => {
            return Err(malformed(format!(
                "actions of dtype '{other}'; send float32 or float64"
            )));
        }
    };
    match shape[..] {
        // OpenPI has no end-of-episode message; an empty chunk is one.
        [0, _] => Ok(PolicyAnswer::Done),
        [horizon, dim] => check_chunk(&values, horizon, dim).map(PolicyAnswer::Actions),
        _ => Err(malformed(format!(
            "actions of shape {shape:?}; send (horizon, 8)"
        ))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn reply(actions: Value) -> Vec<u8> {
        let mut out = Vec::new();
        let map = Value::Map(vec![("actions".into(), actions)]);
        rmpv::encode::write_value(&mut out, &map).unwrap();
        out
    }

    #[test]
    fn replies_decode_into_checked_chunks() {
        let action = [0.4f32, 0.0, 0.2, 0.0, 1.0, 0.0, 0.0, 0.5];
        let good = reply(ndarray(&f32_bytes(&action), "<f4", &[1, 8]));
        assert_eq!(
            read_reply(&good).unwrap(),
            PolicyAnswer::Actions(vec![action])
        );
        let wrong = reply(ndarray(&f32_bytes(&action[..7]), "<f4", &[1, 7]));
        assert!(
            read_reply(&wrong)
                .unwrap_err()
                .to_string()
                .contains("7 components")
        );
        let ints = reply(ndarray(&[0; 8], "|u1", &[1, 8]));
        assert!(
            read_reply(&ints)
                .unwrap_err()
                .to_string()
                .contains("dtype '|u1'")
        );
        assert!(read_reply(b"\xc1").is_err());
    }
}
