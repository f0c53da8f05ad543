//! LeRobot dataset v2.1, what OpenPI and the paper's policy code read: one
//! parquet file and one MP4 per camera for every episode, and `meta/` with
//! info.json, episodes.jsonl, tasks.jsonl, episodes_stats.jsonl and stats.json.

use std::io::Write;
use std::path::Path;

use super::lerobot::{
    CHUNKS_SIZE, DatasetEpisode, DatasetError, DatasetInfo, FrameTable, parent_dir, write_info,
};
use super::staged::read_frames;
use super::video::write_mp4;
use crate::io::atomic::write_atomically;

/// Writes JSON lines atomically.
fn write_lines(path: &Path, lines: &[serde_json::Value]) -> Result<(), DatasetError> {
    parent_dir(path)?;
    Ok(write_atomically(path, |w| {
        lines.iter().try_for_each(|l| writeln!(w, "{l}"))
    })?)
}

/// Writes `episodes` (in order, indexed from 0) as a v2.1 dataset into `root` (made if missing).
pub fn write_v21(
    root: &Path,
    info: &DatasetInfo,
    episodes: &[DatasetEpisode],
) -> Result<(), DatasetError> {
    let mut frames = FrameTable::new(info);
    let mut episode_lines = Vec::new();
    let mut stats_lines = Vec::new();
    for (k, episode) in episodes.iter().enumerate() {
        let staged = read_frames(&episode.run, &episode.meta)?;
        let chunk = k / CHUNKS_SIZE;
        for ((_, key), samples) in info.cameras().iter().zip([&staged.front, &staged.wrist]) {
            let path = root.join(format!("videos/chunk-{chunk:03}/{key}/episode_{k:06}.mp4"));
            parent_dir(&path)?;
            write_mp4(&path, info.size, info.fps, samples.iter())?;
        }
        let rows = frames.push(k, &staged);
        let path = root.join(format!("data/chunk-{chunk:03}/episode_{k:06}.parquet"));
        parent_dir(&path)?;
        frames.write(rows.clone(), &path)?;
        episode_lines.push(serde_json::json!({
            "episode_index": k,
            "tasks": [info.task],
            "length": rows.len(),
        }));
        let mut stats: serde_json::Map<String, serde_json::Value> = frames
            .stats(rows)
            .into_iter()
            .map(|(name, s)| (name, s.to_json(false)))
            .collect();
        for (camera, key) in info.cameras() {
            if let Some(s) = episode.meta.image_stats.get(*camera) {
                stats.insert((*key).into(), s.to_json(true));
            }
        }
        stats_lines.push(serde_json::json!({"episode_index": k, "stats": stats}));
    }
    write_lines(&root.join("meta/episodes.jsonl"), &episode_lines)?;
    write_lines(&root.join("meta/episodes_stats.jsonl"), &stats_lines)?;
    write_lines(
        &root.join("meta/tasks.jsonl"),
        &[serde_json::json!({"task_index": 0, "task": info.task})],
    )?;
    let extra = serde_json::json!({
        "codebase_version": "v2.1",
        "total_videos": episodes.len() * info.cameras().len(),
        "total_chunks": episodes.len().div_ceil(CHUNKS_SIZE),
        "data_path": "data/chunk-{episode_chunk:03d}/episode_{episode_index:06d}.parquet",
        "video_path": info.cameras.then_some("videos/chunk-{episode_chunk:03d}/{video_key}/episode_{episode_index:06d}.mp4"),
    });
    write_info(root, info, &frames, episodes, extra)?;
    Ok(())
}
