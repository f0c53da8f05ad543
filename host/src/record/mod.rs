//! Recording episodes: H.264 video, LeRobot datasets (v3.0 and v2.1), MCAP
//! recordings with Foxglove schemas, and the statistics they carry.

pub mod lerobot;
pub mod lerobot_v21;
pub mod lerobot_v3;
pub mod mcap_episode;
pub mod staged;
pub mod stats;
pub mod table;
pub mod video;
