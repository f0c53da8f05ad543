//! One episode as an MCAP recording with Foxglove's schemas: the particles
//! (in the object's own order) as `foxglove.PointCloud` on `/particles`,
//! each camera as `foxglove.CompressedVideo` (H.264) on `/camera/front` and
//! `/camera/wrist` (when rendered), the end effector as
//! `foxglove.FrameTransform` on `/tf`, the 8-D action and observed state as
//! JSON on `/action` and `/observation/state`, and the object keypoints'
//! positions as JSON on `/observation/environment_state`.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::Path;

use foxglove::Encode;
use foxglove::schemas::{
    CompressedVideo, FrameTransform, PackedElementField, PointCloud, Quaternion, Timestamp,
    Vector3, packed_element_field::NumericType,
};
use glam::Vec3;
use thiserror::Error;

/// The world frame's name.
pub const WORLD_FRAME: &str = "base";
/// The end effector's frame name.
pub const TOOL_FRAME: &str = "tool";

/// The camera topics of an episode recording.
const CAMERA_TOPICS: [&str; 2] = ["/camera/front", "/camera/wrist"];

const VECTOR_SCHEMA: &str = r#"{"type":"object","properties":{"frame":{"type":"integer"},"value":{"type":"array","items":{"type":"number"},"minItems":8,"maxItems":8}}}"#;
const ENVIRONMENT_SCHEMA: &str = r#"{"type":"object","properties":{"frame":{"type":"integer"},"value":{"type":"array","items":{"type":"number"}}}}"#;

/// Why a recording could not be written.
#[derive(Debug, Error)]
pub enum McapError {
    /// The file could not be created.
    #[error("cannot create {path}: {source}")]
    Create {
        /// The file.
        path: String,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The MCAP writer failed.
    #[error("MCAP writer: {0}")]
    Write(#[from] mcap::McapError),
    /// A message could not be encoded.
    #[error("encoding a {schema} message: {message}")]
    Encode {
        /// The schema.
        schema: &'static str,
        /// Why.
        message: String,
    },
}

/// What one frame records.
pub struct FrameRecord<'a> {
    /// The particle positions, in the object's own order.
    pub particles: &'a [Vec3],
    /// The observed 8-D state.
    pub state: &'a [f32; 8],
    /// The 8-D action.
    pub action: &'a [f32; 8],
    /// The object keypoints' positions (x, y, z of each).
    pub environment: &'a [f32],
    /// The front and wrist cameras' H.264 samples, when rendered.
    pub cameras: Option<[&'a [u8]; 2]>,
}

/// An episode recording being written.
pub struct McapEpisode {
    writer: mcap::Writer<BufWriter<File>>,
    channels: BTreeMap<&'static str, u16>,
    fps: u32,
    frame: u32,
}

fn encode<T: Encode>(message: &T, schema: &'static str) -> Result<Vec<u8>, McapError> {
    let mut buf = Vec::with_capacity(message.encoded_len().unwrap_or(256));
    message.encode(&mut buf).map_err(|e| McapError::Encode {
        schema,
        message: e.to_string(),
    })?;
    Ok(buf)
}

fn schema_of<T: Encode>(writer: &mut mcap::Writer<BufWriter<File>>) -> Result<u16, McapError> {
    let schema = T::get_schema().expect("Foxglove's messages carry their schemas");
    Ok(writer.add_schema(&schema.name, &schema.encoding, &schema.data)?)
}

impl McapEpisode {
    /// Starts a recording at `path` of frames at `fps`, with camera topics if `cameras`.
    pub fn create(path: &Path, fps: u32, cameras: bool) -> Result<Self, McapError> {
        let file = File::create(path).map_err(|source| McapError::Create {
            path: path.display().to_string(),
            source,
        })?;
        let mut writer = mcap::Writer::new(BufWriter::new(file))?;
        let none = BTreeMap::new();
        let cloud = schema_of::<PointCloud>(&mut writer)?;
        let video = schema_of::<CompressedVideo>(&mut writer)?;
        let transform = schema_of::<FrameTransform>(&mut writer)?;
        let vector =
            writer.add_schema("deformgen.Vector8", "jsonschema", VECTOR_SCHEMA.as_bytes())?;
        let environment = writer.add_schema(
            "deformgen.EnvironmentState",
            "jsonschema",
            ENVIRONMENT_SCHEMA.as_bytes(),
        )?;
        let mut topics = vec![("/particles", cloud, "protobuf")];
        if cameras {
            topics.extend(CAMERA_TOPICS.map(|t| (t, video, "protobuf")));
        }
        topics.extend([
            ("/tf", transform, "protobuf"),
            ("/action", vector, "json"),
            ("/observation/state", vector, "json"),
            ("/observation/environment_state", environment, "json"),
        ]);
        let mut channels = BTreeMap::new();
        for (topic, schema, encoding) in topics {
            channels.insert(topic, writer.add_channel(schema, topic, encoding, &none)?);
        }
        Ok(Self {
            writer,
            channels,
            fps,
            frame: 0,
        })
    }

    fn write(&mut self, topic: &str, time: u64, data: &[u8]) -> Result<(), McapError> {
        let header = mcap::records::MessageHeader {
            channel_id: self.channels[topic],
            sequence: self.frame,
            log_time: time,
            publish_time: time,
        };
        Ok(self.writer.write_to_known_channel(&header, data)?)
    }

    /// Records the next frame.
    pub fn frame(&mut self, record: &FrameRecord) -> Result<(), McapError> {
        let nanos = self.frame as u64 * 1_000_000_000 / self.fps as u64;
        let stamp = Some(Timestamp::new(
            (nanos / 1_000_000_000) as u32,
            (nanos % 1_000_000_000) as u32,
        ));
        let mut data = Vec::with_capacity(record.particles.len() * 12);
        for p in record.particles {
            for c in p.to_array() {
                data.extend_from_slice(&c.to_le_bytes());
            }
        }
        let field = |name: &str, offset| PackedElementField {
            name: name.into(),
            offset,
            r#type: NumericType::Float32 as i32,
        };
        let cloud = PointCloud {
            timestamp: stamp,
            frame_id: WORLD_FRAME.into(),
            pose: None,
            point_stride: 12,
            fields: vec![field("x", 0), field("y", 4), field("z", 8)],
            data: data.into(),
        };
        self.write("/particles", nanos, &encode(&cloud, "foxglove.PointCloud")?)?;
        if let Some(samples) = record.cameras {
            let cameras = CAMERA_TOPICS
                .into_iter()
                .zip(["front_camera", "wrist_camera"]);
            for ((topic, frame_id), sample) in cameras.zip(samples) {
                let video = CompressedVideo {
                    timestamp: stamp,
                    frame_id: frame_id.into(),
                    data: sample.to_vec().into(),
                    format: "h264".into(),
                };
                self.write(topic, nanos, &encode(&video, "foxglove.CompressedVideo")?)?;
            }
        }
        let s = record.state;
        let tf = FrameTransform {
            timestamp: stamp,
            parent_frame_id: WORLD_FRAME.into(),
            child_frame_id: TOOL_FRAME.into(),
            translation: Some(Vector3 {
                x: s[0] as f64,
                y: s[1] as f64,
                z: s[2] as f64,
            }),
            rotation: Some(Quaternion {
                w: s[3] as f64,
                x: s[4] as f64,
                y: s[5] as f64,
                z: s[6] as f64,
            }),
        };
        self.write("/tf", nanos, &encode(&tf, "foxglove.FrameTransform")?)?;
        for (topic, value) in [
            ("/action", record.action),
            ("/observation/state", record.state),
        ] {
            let json = serde_json::json!({"frame": self.frame, "value": value}).to_string();
            self.write(topic, nanos, json.as_bytes())?;
        }
        let json =
            serde_json::json!({"frame": self.frame, "value": record.environment}).to_string();
        self.write("/observation/environment_state", nanos, json.as_bytes())?;
        self.frame += 1;
        Ok(())
    }

    /// Writes the summary and closes the file.
    pub fn finish(mut self) -> Result<(), McapError> {
        self.writer.finish()?;
        Ok(())
    }
}
