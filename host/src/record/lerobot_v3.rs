//! LeRobot dataset v3.0, as formats.md describes it: frames in
//! `data/chunk-XXX/file-YYY.parquet`, many episodes per constant-rate MP4 in
//! `videos/<key>/chunk-XXX/file-YYY.mp4`, and `meta/` with info.json,
//! stats.json, tasks.parquet (pandas index metadata) and the episodes table.

use std::path::Path;

use super::lerobot::{
    CHUNKS_SIZE, DatasetEpisode, DatasetError, DatasetInfo, FrameTable, parent_dir, write_info,
};
use super::staged::read_frames;
use super::stats::FeatureStats;
use super::table::Table;
use super::video::{Sample, write_mp4};

/// Budget of one data file (MB), as LeRobot's default.
const DATA_FILE_MB: usize = 100;
/// Budget of one video file (MB), as LeRobot's default.
const VIDEO_FILE_MB: usize = 200;
/// Bytes a frame row takes in a data file, for the budget (measured: 75 in a one-episode file).
const ROW_BYTES: usize = 100;

/// (chunk, file) of the `n`-th file of a kind.
fn chunk_file(n: usize) -> (usize, usize) {
    (n / CHUNKS_SIZE, n % CHUNKS_SIZE)
}

/// Where each episode's frames and videos went.
#[derive(Clone, Copy, Default)]
struct Placement {
    data_file: usize,
    video_file: usize,
    from_timestamp: f64,
}

/// Video files being filled, one per camera.
struct VideoFiles<'a> {
    root: &'a Path,
    info: &'a DatasetInfo,
    samples: [Vec<Sample>; 2],
    bytes: usize,
    file: usize,
}

impl VideoFiles<'_> {
    fn flush(&mut self) -> Result<(), DatasetError> {
        if self.samples[0].is_empty() {
            return Ok(());
        }
        let (chunk, file) = chunk_file(self.file);
        for ((_, key), samples) in self.info.cameras().iter().zip(&mut self.samples) {
            let path = self
                .root
                .join(format!("videos/{key}/chunk-{chunk:03}/file-{file:03}.mp4"));
            parent_dir(&path)?;
            write_mp4(&path, self.info.size, self.info.fps, samples.iter())?;
            samples.clear();
        }
        self.bytes = 0;
        self.file += 1;
        Ok(())
    }
}

/// Writes `episodes` (in order, indexed from 0) as a v3.0 dataset into `root` (made if missing).
pub fn write_v3(
    root: &Path,
    info: &DatasetInfo,
    episodes: &[DatasetEpisode],
) -> Result<(), DatasetError> {
    let mut frames = FrameTable::new(info);
    let mut rows = Vec::with_capacity(episodes.len());
    let mut placements = Vec::with_capacity(episodes.len());
    let mut videos = VideoFiles {
        root,
        info,
        samples: [Vec::new(), Vec::new()],
        bytes: 0,
        file: 0,
    };
    let (mut data_file, mut data_rows) = (0usize, 0usize);
    for (k, episode) in episodes.iter().enumerate() {
        let staged = read_frames(&episode.run, &episode.meta)?;
        let length = staged.states.len();
        if data_rows > 0 && (data_rows + length) * ROW_BYTES > DATA_FILE_MB << 20 {
            data_file += 1;
            data_rows = 0;
        }
        let bytes: usize = staged.front.iter().chain(&staged.wrist).map(Vec::len).sum();
        if videos.bytes > 0 && videos.bytes + bytes > VIDEO_FILE_MB << 20 {
            videos.flush()?;
        }
        placements.push(Placement {
            data_file,
            video_file: videos.file,
            from_timestamp: videos.samples[0].len() as f64 / info.fps as f64,
        });
        rows.push(frames.push(k, &staged));
        data_rows += length;
        videos.samples[0].extend(staged.front);
        videos.samples[1].extend(staged.wrist);
        videos.bytes += bytes;
    }
    videos.flush()?;
    for file in 0..=data_file {
        let members: Vec<usize> = (0..episodes.len())
            .filter(|&k| placements[k].data_file == file)
            .collect();
        let (Some(&first), Some(&last)) = (members.first(), members.last()) else {
            continue;
        };
        let (chunk, index) = chunk_file(file);
        let path = root.join(format!("data/chunk-{chunk:03}/file-{index:03}.parquet"));
        parent_dir(&path)?;
        frames.write(rows[first].start..rows[last].end, &path)?;
    }
    write_episodes(root, info, episodes, &frames, &rows, &placements)?;
    write_tasks(root, info)?;
    let extra = serde_json::json!({
        "codebase_version": "v3.0",
        "data_files_size_in_mb": DATA_FILE_MB,
        "video_files_size_in_mb": VIDEO_FILE_MB,
        "data_path": "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet",
        "video_path": info.cameras.then_some("videos/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4"),
    });
    write_info(root, info, &frames, episodes, extra)?;
    Ok(())
}

/// `meta/tasks.parquet`: the task string as the pandas index `task`, and `task_index`.
fn write_tasks(root: &Path, info: &DatasetInfo) -> Result<(), DatasetError> {
    let mut table = Table::new();
    table.int64("task_index", vec![0]);
    table.string("task", vec![info.task.clone()]);
    let pandas = serde_json::json!({
        "index_columns": ["task"],
        "column_indexes": [{"name": null, "field_name": null, "pandas_type": "unicode", "numpy_type": "object", "metadata": {"encoding": "UTF-8"}}],
        "columns": [
            {"name": "task_index", "field_name": "task_index", "pandas_type": "int64", "numpy_type": "int64", "metadata": null},
            {"name": "task", "field_name": "task", "pandas_type": "unicode", "numpy_type": "object", "metadata": null},
        ],
        "creator": {"library": "deformgen", "version": env!("CARGO_PKG_VERSION")},
        "pandas_version": "2.2.3",
    });
    table.metadata("pandas", pandas.to_string());
    let path = root.join("meta/tasks.parquet");
    parent_dir(&path)?;
    Ok(table.write(&path)?)
}

/// `meta/episodes/chunk-000/file-000.parquet`.
fn write_episodes(
    root: &Path,
    info: &DatasetInfo,
    episodes: &[DatasetEpisode],
    frames: &FrameTable,
    rows: &[std::ops::Range<usize>],
    placements: &[Placement],
) -> Result<(), DatasetError> {
    let n = episodes.len();
    let mut table = Table::new();
    let int = |f: &dyn Fn(usize) -> i64| (0..n).map(f).collect::<Vec<i64>>();
    table.int64("episode_index", int(&|k| k as i64));
    table.string_lists("tasks", &vec![vec![info.task.clone()]; n]);
    table.int64("length", int(&|k| rows[k].len() as i64));
    table.int64(
        "data/chunk_index",
        int(&|k| chunk_file(placements[k].data_file).0 as i64),
    );
    table.int64(
        "data/file_index",
        int(&|k| chunk_file(placements[k].data_file).1 as i64),
    );
    table.int64("dataset_from_index", int(&|k| rows[k].start as i64));
    table.int64("dataset_to_index", int(&|k| rows[k].end as i64));
    for (_, key) in info.cameras() {
        table.int64(
            &format!("videos/{key}/chunk_index"),
            int(&|k| chunk_file(placements[k].video_file).0 as i64),
        );
        table.int64(
            &format!("videos/{key}/file_index"),
            int(&|k| chunk_file(placements[k].video_file).1 as i64),
        );
        let from: Vec<f64> = placements.iter().map(|p| p.from_timestamp).collect();
        let to: Vec<f64> = (0..n)
            .map(|k| from[k] + rows[k].len() as f64 / info.fps as f64)
            .collect();
        table.float64(&format!("videos/{key}/from_timestamp"), from);
        table.float64(&format!("videos/{key}/to_timestamp"), to);
    }
    table.int64("meta/episodes/chunk_index", vec![0; n]);
    table.int64("meta/episodes/file_index", vec![0; n]);
    let numeric: Vec<_> = rows.iter().map(|r| frames.stats(r.clone())).collect();
    let features: Vec<String> = numeric
        .first()
        .map_or_else(Vec::new, |s| s.keys().cloned().collect());
    for feature in &features {
        add_stats(
            &mut table,
            feature,
            &numeric.iter().map(|s| &s[feature]).collect::<Vec<_>>(),
            false,
        );
    }
    for (camera, key) in info.cameras() {
        let images: Option<Vec<&FeatureStats>> = episodes
            .iter()
            .map(|e| e.meta.image_stats.get(*camera))
            .collect();
        if let Some(images) = images {
            add_stats(&mut table, key, &images, true);
        }
    }
    let path = root.join("meta/episodes/chunk-000/file-000.parquet");
    parent_dir(&path)?;
    Ok(table.write(&path)?)
}

/// The `stats/<feature>/<stat>` columns of one feature.
fn add_stats(table: &mut Table, feature: &str, per_episode: &[&FeatureStats], image: bool) {
    let Some(first) = per_episode.first() else {
        return;
    };
    for (k, (stat, _)) in first.named().into_iter().enumerate() {
        let name = format!("stats/{feature}/{stat}");
        let values: Vec<Vec<f64>> = per_episode
            .iter()
            .map(|s| s.named()[k].1.to_vec())
            .collect();
        if image {
            table.channel_lists(&name, &values);
        } else {
            table.float64_lists(&name, &values);
        }
    }
    let counts: Vec<Vec<i64>> = per_episode.iter().map(|s| vec![s.count as i64]).collect();
    table.int64_lists(&format!("stats/{feature}/count"), &counts);
}
